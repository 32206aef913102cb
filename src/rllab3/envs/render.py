"""Headless rendering of a cart-pole state to an RGB array (PIL; no display, no pygame)."""

from __future__ import annotations

import math

import numpy as np

from rllab3.envs.cartpole import HALF_LENGTH, X_THRESHOLD

WIDTH, HEIGHT = 600, 400


def render_cartpole(
    state: np.ndarray | None, step: int = 0, width: int = WIDTH, height: int = HEIGHT
) -> np.ndarray:
    """Draw track, cart, pole and a step counter; return an ``(height, width, 3)`` uint8 array."""
    from PIL import Image, ImageDraw

    x, _, theta, _ = (0.0, 0.0, 0.0, 0.0) if state is None else (float(v) for v in state)
    img = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    scale = width / (2 * X_THRESHOLD * 1.25)  # pixels per metre, track edges inside the frame
    track_y = int(height * 0.7)
    left, right = width / 2 - X_THRESHOLD * scale, width / 2 + X_THRESHOLD * scale
    draw.line([(0, track_y), (width, track_y)], fill=(0, 0, 0), width=1)
    for edge in (left, right):  # the +-2.4 m failure limits
        draw.line([(edge, track_y - 15), (edge, track_y + 15)], fill=(200, 0, 0), width=3)

    cart_x = width / 2 + x * scale
    cart_w, cart_h = 50, 30
    draw.rectangle(
        [cart_x - cart_w / 2, track_y - cart_h / 2, cart_x + cart_w / 2, track_y + cart_h / 2],
        fill=(40, 40, 40),
    )
    pole_len = 2 * HALF_LENGTH * scale
    # The pole as a rotated rectangle (PIL's thick lines get jagged at small angles).
    half_w = 5.0
    ux, uy = math.sin(theta), -math.cos(theta)  # along the pole, screen coordinates
    nx, ny = -uy, ux  # across it
    corners = [
        (
            cart_x + sx * half_w * nx + t * pole_len * ux,
            track_y + sx * half_w * ny + t * pole_len * uy,
        )
        for sx, t in ((-1, 0), (1, 0), (1, 1), (-1, 1))
    ]
    draw.polygon(corners, fill=(202, 152, 101))
    draw.ellipse([cart_x - 5, track_y - 5, cart_x + 5, track_y + 5], fill=(129, 132, 203))
    draw.text((10, 10), f"step {step}", fill=(0, 0, 0))
    draw.text((10, 25), f"x = {x:+.2f} m   theta = {math.degrees(theta):+.1f} deg", fill=(0, 0, 0))
    return np.asarray(img, dtype=np.uint8)
