"""Rollouts as frames and GIFs, for any env: frames come from ``env.render()`` (rgb_array).

The lab's CartPole draws itself headless (``rllab3.envs.cartpole.render_cartpole``, PIL);
gymnasium's classic-control envs draw with pygame (pygame-ce, in the core through
``gymnasium[classic-control]``), MuJoCo's with OpenGL, both offscreen: :func:`headless`
points SDL at its dummy drivers (and MuJoCo at EGL, without a display) while an env renders,
so no display, sound device or ``XDG_RUNTIME_DIR`` is needed and SDL prints nothing.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

from rllab3 import rundir as rd
from rllab3.envs import is_wrapped, make_env
from rllab3.envs.cartpole import render_cartpole
from rllab3.evaluation import (
    EPISODE_KEY,
    VecObserved,
    action_converter,
    begin_episode,
    make_test_vec_env,
)
from rllab3.extras import needs_extra

Actor = Callable[[np.ndarray], np.ndarray]
# SDL's drivers for drawing offscreen: rgb_array frames need no window and no sound, and SDL's
# default probing (Wayland, PulseAudio) prints "error: XDG_RUNTIME_DIR is invalid or not set"
# on a machine without a desktop session.
HEADLESS_SDL = {"SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}
# MuJoCo's default OpenGL (GLFW) needs a display; without one, EGL renders offscreen.
HEADLESS_MUJOCO = {"MUJOCO_GL": "egl"}


@contextlib.contextmanager
def headless() -> Iterator[None]:
    """Offscreen rendering while the block runs: :data:`HEADLESS_SDL` (pygame), and without a
    display :data:`HEADLESS_MUJOCO`, for each variable the user has not set (a setting of their
    own is kept); the environment as it was afterwards."""
    wanted = dict(HEADLESS_SDL)
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        wanted |= HEADLESS_MUJOCO
    added = {k: v for k, v in wanted.items() if k not in os.environ}
    os.environ.update(added)
    try:
        yield
    finally:
        for key in added:
            os.environ.pop(key, None)


def check_renders(env_cfg: Any) -> None:
    """Render one frame of the env (raises what its ``render()`` raises, e.g. no pygame)."""
    with headless():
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
    with headless():
        if is_wrapped(env_cfg) or isinstance(act, VecObserved):
            return _rollout_vec(act, env_cfg, seed, max_frames)
        env = make_env(env_cfg, render_mode="rgb_array")
        try:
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
        finally:
            env.close()
    return frames, total


def _rollout_vec(
    act: Actor, env_cfg: Any, seed: int, max_frames: int
) -> tuple[list[np.ndarray], float]:
    """:func:`rollout_frames` of a wrapped config: its first whole episode in the test's env."""
    venv = make_test_vec_env(act, env_cfg, render_mode="rgb_array")
    to_env = action_converter(venv.action_space)
    venv.seed(seed)
    obs = venv.reset()
    frames = venv.get_images()[:1]
    try:
        while True:
            obs, _, _, infos = venv.step([to_env(np.asarray(act(obs))[0])])
            if EPISODE_KEY in infos[0]:
                return frames, infos[0][EPISODE_KEY][0]
            if len(frames) < max_frames:
                frames += venv.get_images()[:1]
    finally:
        venv.close()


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


__all__ = [
    "check_renders",
    "headless",
    "render_cartpole",
    "rollout_frames",
    "save_gif",
    "save_video",
]
