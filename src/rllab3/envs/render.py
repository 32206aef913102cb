"""Rollouts as frames and GIFs, for any env: frames come from ``env.render()`` (rgb_array).

The lab's CartPole draws itself headless (``rllab3.envs.cartpole.render_cartpole``, PIL);
gymnasium's classic-control envs draw with pygame (``pip install "gymnasium[classic_control]"``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from rllab3 import rundir as rd
from rllab3.envs import make_env
from rllab3.envs.cartpole import render_cartpole
from rllab3.evaluation import action_converter, begin_episode
from rllab3.extras import needs_extra

Actor = Callable[[np.ndarray], np.ndarray]


def check_renders(env_cfg: Any) -> None:
    """Render one frame of the env (raises what its ``render()`` raises, e.g. no pygame)."""
    env = make_env(env_cfg, render_mode="rgb_array")
    try:
        env.reset(seed=0)
        if env.render() is None:
            raise ValueError(f"{env_cfg.id} renders no rgb_array frames")
    finally:
        env.close()


def rollout_frames(
    act: Actor, env_cfg: Any, seed: int, max_frames: int = 500
) -> tuple[list[np.ndarray], float]:
    """Frames (RGB arrays, ``env.render()``) of one deterministic episode, and its return."""
    env = make_env(env_cfg, render_mode="rgb_array")
    to_env = action_converter(env.action_space)
    obs, _ = env.reset(seed=seed)
    frames = [env.render()]
    begin_episode(act, env)
    total, done = 0.0, False
    while not done:
        action = np.asarray(act(obs[None]))[0]
        obs, reward, terminated, truncated, _ = env.step(to_env(action))
        total += float(reward)
        done = terminated or truncated
        if len(frames) < max_frames:
            frames.append(env.render())
    env.close()
    return frames, total


def save_gif(frames: list[np.ndarray], path: Path, fps: int = 50, every: int = 2) -> None:
    """Animated GIF of every ``every``-th frame (PIL; loops forever)."""
    from PIL import Image

    images = [Image.fromarray(f) for f in frames[::every]]
    if frames and (len(frames) - 1) % every:
        images.append(Image.fromarray(frames[-1]))
    path.parent.mkdir(parents=True, exist_ok=True)
    with rd.atomic_path(path) as tmp:
        images[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=images[1:],
            duration=int(1000 * every / fps),
            loop=0,
        )


def save_video(frames: list[np.ndarray], path: Path, fps: int = 50) -> None:
    """An H.264 mp4 of the frames (imageio-ffmpeg's own ffmpeg binary: no system ffmpeg, no
    display). Frames are padded to even sizes, which yuv420p needs."""
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ImportError(needs_extra("a video (imageio-ffmpeg)", "tracking")) from None
    height, width = frames[0].shape[:2]
    pad = ((0, height % 2), (0, width % 2), (0, 0))
    path.parent.mkdir(parents=True, exist_ok=True)
    with rd.atomic_path(path) as tmp:
        writer = imageio_ffmpeg.write_frames(
            str(tmp),
            (width + width % 2, height + height % 2),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=2,
            output_params=["-f", "mp4"],
            ffmpeg_log_level="error",
        )
        writer.send(None)  # start ffmpeg
        for frame in frames:
            writer.send(np.ascontiguousarray(np.pad(frame[..., :3], pad, mode="edge")))
        writer.close()


__all__ = ["check_renders", "render_cartpole", "rollout_frames", "save_gif", "save_video"]
