"""Rendering after `make setup`: `python -m rllab3.evaluate <run> --gif` on a gymnasium
classic-control env (pygame, in the core) works on a machine with no display and no desktop
session, and prints nothing on stderr (SDL's "XDG_RUNTIME_DIR is invalid or not set")."""

from __future__ import annotations

import os

from PIL import Image

from inprocess import train_run
from rllab3.envs import render
from rllab3.evaluate import main as evaluate_main

# What a desktop session (or a container's) may set, and SDL/MuJoCo read: none of it here.
SESSION = ("DISPLAY", "WAYLAND_DISPLAY", "XDG_RUNTIME_DIR", "MUJOCO_GL", *render.HEADLESS_SDL)


def test_gif_of_pendulum_is_quiet_and_has_frames(tmp_path, monkeypatch, capfd):
    """(``--video`` renders through the same path; tests/test_tracking.py writes one.)"""
    rundir, _ = train_run(
        ["env=pendulum", "algo.episodes=2", "eval.episodes=1", "progress=off"], tmp_path / "run"
    )
    gif = tmp_path / "pendulum.gif"
    for key in SESSION:
        monkeypatch.delenv(key, raising=False)
    capfd.readouterr()
    # in-process, so SDL's own C-level lines (fd 2) are what capfd sees
    assert evaluate_main([str(rundir.path), "--episodes", "1", "--gif", str(gif)]) == 0
    out, err = capfd.readouterr()
    assert err == ""  # no SDL, pygame or matplotlib line
    assert f"wrote {gif} (201 steps rendered" in out  # Pendulum: 200 steps + the reset
    with Image.open(gif) as image:
        assert image.n_frames > 50 and image.size == (500, 500)
    assert not any(key in os.environ for key in SESSION)  # as it was


def test_headless_keeps_the_users_own_settings(monkeypatch):
    for key in SESSION:
        monkeypatch.delenv(key, raising=False)
    monkeypatch.setenv("SDL_VIDEODRIVER", "x11")
    with render.headless():
        assert os.environ["SDL_VIDEODRIVER"] == "x11"  # theirs
        assert os.environ["SDL_AUDIODRIVER"] == "dummy"
        assert os.environ["MUJOCO_GL"] == "egl"  # no display
    assert os.environ["SDL_VIDEODRIVER"] == "x11"
    assert "SDL_AUDIODRIVER" not in os.environ and "MUJOCO_GL" not in os.environ
    monkeypatch.setenv("DISPLAY", ":0")
    with render.headless():
        assert "MUJOCO_GL" not in os.environ  # a display: MuJoCo's own default
