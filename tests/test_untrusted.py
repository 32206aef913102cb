"""Nothing from a run directory is unpickled unless the user trusts it (issue 12, section 1).

Each poisoned artifact carries a pickle that creates a marker file when it is unpickled: a
model zip whose ``data`` JSON holds a cloudpickle payload, and an SB3 ``replay_buffer.pkl``.
``python -m rllab3.evaluate``, ``resume=true`` and a sweep continuation must rebuild or refuse
it without running it, and with trust run it (after the warning).
"""

from __future__ import annotations

import base64
import contextlib
import dataclasses
import json
import pickle
import shutil
import zipfile
import zlib
from pathlib import Path

import cloudpickle
import numpy as np
import pytest
import torch
from stable_baselines3.common import save_util

from conftest import run_cli
from rllab3 import rundir as rd
from rllab3.algorithms import sb3_io
from rllab3.algorithms.sb3 import build_model, load_checkpoint, load_model, make_train_env
from rllab3.algorithms.sb3_config import algo_class
from rllab3.checkpoint import CheckpointError
from rllab3.evaluate import main as evaluate_main
from rllab3.registry import load_run_config, validate
from rllab3.rundir import RunDir

SCHEDULE = (  # what SB3 pickles as lr_schedule, for the trusted loads
    "(lambda u: u.FloatSchedule(u.ConstantSchedule(0.0003)))"
    "(__import__('stable_baselines3.common.utils', fromlist=['_']))"
)
TINY_PPO = ["algo=ppo", "algo.n_steps=64", "algo.batch_size=32", "algo.n_epochs=1"]
TINY_SAC = ["algo=sac", "algo.learning_starts=16", "algo.batch_size=16", "algo.buffer_size=1000"]
OFF_POLICY = ["algo.learning_starts=16", "algo.batch_size=16", "algo.buffer_size=1000"]
TINY_TD3 = ["algo=td3", *OFF_POLICY, "algo.action_noise={kind:ornstein_uhlenbeck,sigma:0.2}"]
TINY_DQN = ["algo=dqn", "env=cartpole", *OFF_POLICY]
CLI_PPO = [*TINY_PPO, "algo.total_timesteps=256", "algo.eval_freq=128"]
CLI_SAC = [*TINY_SAC, "algo.total_timesteps=64", "algo.eval_freq=64"]
# A sweep over one seed: the job's directory is named by the swept key alone (seed=3).
CLI_COMMON = ["eval.episodes=3", "progress=off", "seed=choice(3)"]


class RunsCode:
    """Unpickling this creates ``marker``, then evaluates to ``then`` (so a trusted load works)."""

    def __init__(self, marker: Path, then: str = "None") -> None:
        self.marker, self.then = str(marker), then

    def __reduce__(self):
        return (eval, (f"__import__('pathlib').Path({self.marker!r}).touch() or ({self.then})",))


def poison_zip(path: Path, key: str, marker: Path, then: str = "None") -> None:
    """Put a cloudpickle payload into ``key`` of the zip's ``data`` JSON (SB3's own encoding)."""
    with zipfile.ZipFile(path) as archive:
        members = {name: archive.read(name) for name in archive.namelist()}
    data = json.loads(members["data"])
    encoded = base64.b64encode(cloudpickle.dumps(RunsCode(marker, then))).decode()
    data[key] = {":type:": "<class 'object'>", ":serialized:": encoded}
    members["data"] = json.dumps(data).encode()
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)


def poison_replay_buffer(run_dir: Path, marker: Path) -> None:
    """Replace a checkpoint's replay buffer by SB3's pickle of it, with a payload inside."""
    run, folder = load_run_config(run_dir), _checkpoint(run_dir)
    model = build_model(run, make_train_env(run.env), seed=0)
    sb3_io.load_replay_buffer(model, folder)
    real = pickle.dumps(model.replay_buffer)
    (folder / sb3_io.REPLAY_PICKLE).write_bytes(
        pickle.dumps(RunsCode(marker, f"__import__('pickle').loads({real!r})"))
    )
    (folder / sb3_io.REPLAY_ARRAYS).unlink()
    (folder / sb3_io.REPLAY_STATE).unlink()


def _run(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    from rllab3.launch.compose import conf_dir

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        return validate(compose("config", overrides=overrides))


def _trained(overrides: list[str], steps: int):
    run = _run(overrides)
    model = build_model(run, make_train_env(run.env), seed=0)
    model.learn(steps)
    return run, model


def _equal(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, torch.Tensor):
        return torch.equal(a, b)
    return a == b


OBS = np.random.default_rng(0).normal(size=(9, 4)).astype(np.float32)


# ----------------------------------------------------------------------------- model zips
@pytest.mark.parametrize("overrides", [TINY_PPO, TINY_SAC, TINY_TD3, TINY_DQN])
def test_safe_load_equals_plain_sb3_load(tmp_path, overrides):
    run, model = _trained(overrides, 64)
    path = tmp_path / "model.zip"
    sb3_io.save_model(model, path)
    plain = algo_class(run.algo).load(path, device="cpu")  # SB3's own format still loads
    safe = load_model(run, path)
    assert set(sb3_io.serialised_keys(path)) >= {"lr_schedule", "policy_kwargs", "_last_obs"}
    assert _equal(plain.get_parameters(), safe.get_parameters())  # policy and optimisers
    assert np.array_equal(
        plain.predict(OBS, deterministic=True)[0], safe.predict(OBS, deterministic=True)[0]
    )
    assert safe.policy_kwargs == plain.policy_kwargs and safe.lr_schedule(1) == plain.lr_schedule(1)
    assert list(safe.ep_info_buffer) == list(plain.ep_info_buffer) != []
    assert np.array_equal(safe._last_obs, plain._last_obs)
    assert sorted(vars(safe)) == sorted(vars(plain))
    if "algo=td3" in overrides:  # rebuilt from algo.action_noise, not unpickled
        assert "action_noise" in sb3_io.serialised_keys(path)
        assert type(safe.action_noise) is type(plain.action_noise)
        assert type(safe.action_noise).__name__ == "OrnsteinUhlenbeckActionNoise"
        assert np.array_equal(safe.action_noise._sigma, plain.action_noise._sigma)
        assert (safe.action_noise._theta, safe.action_noise._dt) == (0.15, 0.01)
    if "algo=dqn" in overrides:  # the epsilon schedule: from the config
        assert "exploration_schedule" in sb3_io.serialised_keys(path)
        assert safe.exploration_schedule(0.5) == plain.exploration_schedule(0.5)


def test_sbx_safe_load_restores_the_jax_state(tmp_path):
    pytest.importorskip("sbx")
    import jax

    # No gradient step (learning_starts > steps): no train compile; a freshly built reference
    # has other random weights, so equal predictions show the saved state was restored.
    run, model = _trained(["algo=sac", "algo.backend=sbx", "algo.learning_starts=1000"], 16)
    path = tmp_path / "model.zip"
    sb3_io.save_model(model, path)
    assert {"policy", "ent_coef_state", "key"} <= set(sb3_io.serialised_keys(path))
    plain = algo_class(run.algo).load(path, device="cpu")
    safe = load_model(run, path)
    leaves = [jax.tree_util.tree_leaves(sb3_io._jax_tree(m)) for m in (plain, safe)]
    assert len(leaves[0]) == len(leaves[1]) > 0
    assert all(np.array_equal(a, b) for a, b in zip(*leaves, strict=True))
    assert np.array_equal(
        plain.predict(OBS, deterministic=True)[0], safe.predict(OBS, deterministic=True)[0]
    )

    with zipfile.ZipFile(path) as archive:  # an sbx zip from elsewhere: the policy is a pickle
        members = {n: archive.read(n) for n in archive.namelist() if n != sb3_io.JAX_MEMBER}
    with zipfile.ZipFile(path, "w") as archive:
        for name, content in members.items():
            archive.writestr(name, content)
    with pytest.raises(
        CheckpointError, match=r"model\.zip: data entry '(policy|ent_coef_state|key)' is a pickle"
    ):
        load_model(run, path)


def test_poisoned_zip_entries_are_rebuilt_or_refused_never_run(tmp_path, capsys):
    run, model = _trained(TINY_PPO, 64)
    path, marker = tmp_path / "model.zip", tmp_path / "ran"
    sb3_io.save_model(model, path)
    poison_zip(path, "lr_schedule", marker, SCHEDULE)
    assert load_model(run, path).lr_schedule(1) == pytest.approx(3e-4)  # from the config
    assert not marker.exists()

    poison_zip(path, "action_noise", marker)  # nothing rllab3 could rebuild it from
    with pytest.raises(CheckpointError) as err:
        load_model(run, path)
    assert str(err.value).startswith(f"{path}: data entry 'action_noise' is a pickle")
    assert "--trust" in str(err.value) and "\n" not in str(err.value)
    assert not marker.exists()

    trusted = load_model(dataclasses.replace(run, trust_pickles=True), path)
    assert marker.exists() and trusted.action_noise is None
    assert "rllab3: warning: trusting" in capsys.readouterr().err


def test_a_poisoned_action_noise_is_rebuilt_from_the_config(tmp_path):
    run, model = _trained(TINY_TD3, 32)
    path, marker = tmp_path / "model.zip", tmp_path / "ran"
    sb3_io.save_model(model, path)
    poison_zip(path, "action_noise", marker)
    assert type(load_model(run, path).action_noise).__name__ == "OrnsteinUhlenbeckActionNoise"
    assert not marker.exists()
    # without action noise in the config there is nothing to rebuild it from: refused
    no_noise = _run([*TINY_TD3, "algo.action_noise=null"])
    with pytest.raises(CheckpointError, match="data entry 'action_noise' is a pickle"):
        load_model(no_noise, path)
    assert not marker.exists()


def test_sb3_reads_the_zips_tensors_weights_only(tmp_path, monkeypatch):
    run, model = _trained(TINY_PPO, 64)
    path = tmp_path / "model.zip"
    sb3_io.save_model(model, path)
    calls = []
    real_load = torch.load

    def recording_load(*args, **kwargs):
        calls.append(kwargs.get("weights_only"))
        return real_load(*args, **kwargs)

    monkeypatch.setattr(save_util.th, "load", recording_load)
    load_model(run, path)
    with zipfile.ZipFile(path) as archive:
        pth = [n for n in archive.namelist() if n.endswith(".pth")]
    assert len(calls) == len(pth) == 3 and all(w is True for w in calls)


# ----------------------------------------------------------------------------- replay buffers
@pytest.mark.parametrize("buffer_size", [1000, 20])  # partly filled; wrapped around (full)
def test_replay_buffer_round_trips_array_for_array(tmp_path, buffer_size):
    overrides = [*TINY_SAC, f"algo.buffer_size={buffer_size}"]
    run, model = _trained(overrides, 40)
    buffer = model.replay_buffer
    assert buffer.full is (buffer_size == 20)
    sb3_io.save_replay_buffer(buffer, tmp_path)
    model.save_replay_buffer(tmp_path / "sb3.pkl")  # SB3's own format, for comparison

    ours, sb3s = (build_model(run, make_train_env(run.env), seed=1) for _ in range(2))
    sb3_io.load_replay_buffer(ours, tmp_path)
    sb3s.load_replay_buffer(tmp_path / "sb3.pkl")
    arrays = {k for k, v in vars(buffer).items() if isinstance(v, np.ndarray)}
    assert {"observations", "actions", "rewards", "dones", "timeouts"} <= arrays
    for restored in (ours.replay_buffer, sb3s.replay_buffer):
        assert (restored.pos, restored.full) == (buffer.pos, buffer.full)
        for name in arrays:
            a, b = getattr(buffer, name), getattr(restored, name)
            assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert np.load(tmp_path / sb3_io.REPLAY_ARRAYS, allow_pickle=False)["rewards"].shape[0] == (
        20 if buffer_size == 20 else 41
    )


def test_replay_buffer_that_does_not_fit_the_config_is_refused(tmp_path):
    _, model = _trained([*TINY_SAC, "algo.buffer_size=20"], 40)
    sb3_io.save_replay_buffer(model.replay_buffer, tmp_path)
    other = _run([*TINY_SAC, "algo.buffer_size=30"])
    fresh = build_model(other, make_train_env(other.env), seed=1)
    with pytest.raises(CheckpointError, match=r"replay_buffer\.npz: not a replay buffer of this"):
        sb3_io.load_replay_buffer(fresh, tmp_path)


# ----------------------------------------------------------------------------- the commands
def _sweep(args: list[str], sweep_dir: Path, cwd: Path):
    return run_cli(["-m", *args, *CLI_COMMON, f"hydra.sweep.dir={sweep_dir}"], cwd)


def _job(sweep_dir: Path) -> Path:
    (config,) = sweep_dir.glob("*/config.yaml")
    return config.parent


def _interrupted_copy(job: Path, to: Path) -> Path:
    """The finished job as if stopped at its last checkpoint (the pointer is at the end)."""
    shutil.copytree(job, to)
    (to / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    return to


def _trust_itself(run: Path) -> None:
    """A run directory cannot trust itself: trust comes from the command only."""
    with open(run / "config.yaml", "a", encoding="utf-8") as fh:
        fh.write("trust_pickles: true\n")


def _checkpoint(run: Path) -> Path:
    pointer = json.loads((run / "checkpoints" / "sb3_latest.json").read_text())
    return run / "checkpoints" / pointer["folder"]


@pytest.fixture(scope="module")
def ppo_sweep(tmp_path_factory):
    """A one-job PPO sweep (checkpoints at steps 128 and 256)."""
    root = tmp_path_factory.mktemp("ppo")
    res = _sweep([*CLI_PPO, "checkpoint.every_steps=128"], root / "sweep", root)
    assert res.returncode == 0, res.stderr
    assert "trust_pickles" not in (_job(root / "sweep") / "config.yaml").read_text()
    return root / "sweep"


@pytest.fixture(scope="module")
def sac_sweep(tmp_path_factory):
    root = tmp_path_factory.mktemp("sac")
    res = _sweep([*CLI_SAC, "checkpoint.every_steps=32"], root / "sweep", root)
    assert res.returncode == 0, res.stderr
    return root / "sweep"


def test_evaluate_rebuilds_or_refuses_a_poisoned_best_model(ppo_sweep, tmp_path, capsys):
    run, marker = shutil.copytree(_job(ppo_sweep), tmp_path / "run"), tmp_path / "ran"
    best = run / "best_model.zip"
    poison_zip(best, "lr_schedule", marker, SCHEDULE)
    assert evaluate_main([str(run)]) == 0
    assert not marker.exists()

    poison_zip(best, "action_noise", marker)
    _trust_itself(run)
    capsys.readouterr()
    assert evaluate_main([str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rllab3.evaluate: error: {best}: data entry 'action_noise' is a pickle")
    assert len(err.strip().splitlines()) == 1 and not marker.exists()

    assert evaluate_main([str(run), "--trust"]) == 0
    assert marker.exists() and "rllab3: warning: trusting" in capsys.readouterr().err


@pytest.mark.parametrize("trust", [False, True])
def test_resume_rebuilds_a_poisoned_checkpoint(ppo_sweep, tmp_path, trust):
    run, marker = _interrupted_copy(_job(ppo_sweep), tmp_path / "run"), tmp_path / "ran"
    for name in ("model.zip", "best_model.zip"):  # the model and the best model it restores
        poison_zip(_checkpoint(run) / name, "lr_schedule", marker, SCHEDULE)
    if not trust:
        _trust_itself(run)
    args = ["resume=true", f"hydra.run.dir={run}", "progress=off"]
    res = run_cli([*args, *(["trust_pickles=true"] if trust else [])], tmp_path)
    assert res.returncode == 0, res.stderr
    assert json.loads((run / "summary.json").read_text())["status"] == "completed"
    assert marker.exists() is trust
    assert ("rllab3: warning: trusting" in res.stderr) is trust


def test_sweep_continuation_refuses_a_pickle_it_cannot_rebuild(ppo_sweep, tmp_path):
    sweep, marker = tmp_path / "sweep", tmp_path / "ran"
    shutil.copytree(ppo_sweep, sweep)
    job = _job(sweep)
    (job / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    poison_zip(_checkpoint(job) / "model.zip", "action_noise", marker)
    res = _sweep([*CLI_PPO, "checkpoint.every_steps=128"], sweep, tmp_path)
    # The job is refused in one line, the sweep goes on and its last line counts it (exit 1).
    assert res.returncode == 1, res.stderr
    refused = [line for line in res.stderr.splitlines() if line.startswith("rllab3: job refused")]
    assert len(refused) == 1 and "data entry 'action_noise' is a pickle" in refused[0]
    assert "Traceback" not in res.stderr and "1 interrupted" in res.stdout + res.stderr
    assert json.loads((job / "summary.json").read_text()) == {"status": "interrupted"}
    assert not marker.exists()


def test_a_pickled_replay_buffer_is_refused_on_resume(sac_sweep, tmp_path):
    # load_checkpoint is what resume=true and a sweep continuation call (the CLI: below)
    run, marker = _interrupted_copy(_job(sac_sweep), tmp_path / "run"), tmp_path / "ran"
    poison_replay_buffer(run, marker)
    config = load_run_config(run)
    with pytest.raises(CheckpointError) as err:
        load_checkpoint(config, RunDir(run), make_train_env(config.env))
    pkl = _checkpoint(run) / "replay_buffer.pkl"
    assert str(err.value).startswith(f"{pkl}: a pickled replay buffer (SB3's format) runs any")
    assert not marker.exists()


def test_trusted_sweep_continuation_loads_a_pickled_replay_buffer(sac_sweep, tmp_path):
    sweep, marker = tmp_path / "sweep", tmp_path / "ran"
    shutil.copytree(sac_sweep, sweep)
    job = _job(sweep)
    (job / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    poison_replay_buffer(job, marker)
    res = _sweep([*CLI_SAC, "checkpoint.every_steps=32", "trust_pickles=true"], sweep, tmp_path)
    assert res.returncode == 0, res.stderr
    assert marker.exists() and "rllab3: warning: trusting" in res.stderr
    assert json.loads((job / "summary.json").read_text())["status"] == "completed"


# ----------------------------------------------------------------------------- everything else
@pytest.fixture(scope="module")
def reinforce_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("reinforce")
    res = run_cli(["algo.episodes=5", "eval.episodes=2", "progress=off", "hydra.run.dir=r"], root)
    assert res.returncode == 0, res.stderr
    return root / "r"


def test_a_reinforce_model_with_a_pickle_is_refused(reinforce_run, tmp_path, capsys):
    run, marker = shutil.copytree(reinforce_run, tmp_path / "run"), tmp_path / "ran"
    model = torch.load(run / "best_model.pt", weights_only=True)
    torch.save({**model, "info": RunsCode(marker)}, run / "best_model.pt")
    assert evaluate_main([str(run), "--trust"]) == 2  # weights_only, trusted or not
    err = capsys.readouterr().err
    assert "best_model.pt: holds a pickled Python object (" in err
    assert "weights_only" not in err and len(err.strip().splitlines()) == 1  # not torch's advice
    assert not marker.exists()


def test_a_python_tag_in_config_yaml_never_runs(reinforce_run, tmp_path):
    run, marker = shutil.copytree(reinforce_run, tmp_path / "run"), tmp_path / "ran"
    with open(run / "config.yaml", "a", encoding="utf-8") as fh:
        fh.write(f"extra: !!python/object/apply:os.system ['touch {marker}']\n")
    with contextlib.suppress(Exception):  # how it is reported is issue 12's section 5
        evaluate_main([str(run)])
    assert not marker.exists()


# ----------------------------------------------------------------------------- names of code
# Issue 28, item 1: config.yaml's ``env.id: <module>:<EnvId>`` is imported when the env is made.
# A run directory that ships the module (``payload.py``: a namespace package needs no
# ``__init__.py``) would run it from the working directory; each command refuses it unless
# trusted, and the report never imports it.
def _ships_code(run: Path, marker: Path) -> str:
    """Make ``run`` name its own ``payload.py`` (which creates ``marker``) in ``env.id``."""
    (run / "payload.py").write_text(f"import pathlib\npathlib.Path({str(marker)!r}).touch()\n")
    env_id = f"{run.name}.payload:ContinuousCartPole-v0"
    config = (run / "config.yaml").read_text()
    assert "  id: ContinuousCartPole-v0\n" in config
    (run / "config.yaml").write_text(config.replace("id: ContinuousCartPole-v0", f"id: {env_id}"))
    summary = json.loads((run / "summary.json").read_text())  # as consistent as a forgery is
    (run / "summary.json").write_text(json.dumps({**summary, "env_id": env_id}))
    return env_id


@pytest.fixture
def code_run(reinforce_run, tmp_path, monkeypatch, request):
    """A copy of the REINFORCE run that ships code, importable from the working directory
    (a name of its own per test: a trusted import stays in ``sys.modules``)."""
    name = f"evil{zlib.crc32(request.node.name.encode()):08x}"
    run, marker = shutil.copytree(reinforce_run, tmp_path / name), tmp_path / "ran"
    env_id = _ships_code(run, marker)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))  # what `python -m` puts first on sys.path
    return run, marker, env_id


def test_evaluate_refuses_a_module_env_id_unless_trusted(code_run, capsys):
    run, marker, env_id = code_run
    assert evaluate_main([str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rllab3.evaluate: error: {run}/config.yaml: env.id: {env_id!r} would")
    assert "--trust" in err and len(err.strip().splitlines()) == 1
    assert not marker.exists()

    assert evaluate_main([str(run), "--trust"]) == 0
    assert marker.exists()
    assert f"rllab3: warning: trusting {run}/config.yaml: env.id" in capsys.readouterr().err


def test_the_report_never_imports_a_module_env_id(code_run, tmp_path, capsys):
    from rllab3.report.__main__ import main as report_main

    run, marker, _ = code_run  # importable as it stands: the report must not import it
    out = tmp_path / "report"
    assert report_main([str(run), "--out", str(out), "--quiet"]) == 0  # the figures too
    assert "1 runs in 1 settings, 0 skipped" in capsys.readouterr().out
    assert list(out.glob("*.png"))  # the figures draw the env's reference line
    assert not marker.exists()


def test_return_reference_reads_the_registry_only(tmp_path, monkeypatch):
    from rllab3.envs import return_reference

    marker = tmp_path / "ran"
    (tmp_path / "shipped").mkdir()
    (tmp_path / "shipped" / "payload.py").write_text(
        f"import pathlib\npathlib.Path({str(marker)!r}).touch()\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    assert return_reference("shipped.payload:Pendulum-v1", None) is None  # Pendulum: no threshold
    assert return_reference("shipped.payload:Acrobot-v1", None) == (
        -100.0,
        "reward threshold (-100)",
    )
    assert not marker.exists()


@pytest.mark.parametrize("trust", [False, True])
def test_resume_refuses_a_module_env_id_unless_trusted(code_run, tmp_path, trust):
    run, marker, env_id = code_run
    (run / "summary.json").write_text(json.dumps({"status": "interrupted"}))
    args = ["resume=true", f"hydra.run.dir={run}", "progress=off"]
    res = run_cli([*args, *(["trust_pickles=true"] if trust else [])], tmp_path)
    assert marker.exists() is trust
    if trust:
        assert res.returncode == 0, res.stderr
        assert json.loads((run / "summary.json").read_text())["status"] == "completed"
        assert res.stderr.count(f"rllab3: warning: trusting {run}/config.yaml: env.id") == 1
        return
    assert res.returncode == 2 and res.stderr.count("\n") == 1, res.stderr
    assert res.stderr.startswith(
        f"rllab3: error: resume=true: cannot read {run}/config.yaml: env.id: {env_id!r} would"
    )
    assert "trust_pickles=true" in res.stderr
    assert json.loads((run / "summary.json").read_text()) == {"status": "interrupted"}


def test_code_names_of_an_env_config():
    from rllab3.envs import code_names

    assert code_names({"id": "ContinuousCartPole-v0"}) == []
    assert code_names({"id": "rllab3:ContinuousCartPole-v0"}) == []  # rllab3's own
    assert code_names({"id": "Pendulum-v1", "kwargs": {"env_id": "x:Y"}}) == []
    assert code_names({"id": "pkg.mod:Env-v0"}) == [("env.id", "pkg.mod:Env-v0")]
    shimmy = {"id": "GymV26Environment-v0", "kwargs": {"env_id": "evil:Env-v0"}}
    assert code_names(shimmy) == [("env.kwargs.env_id", "evil:Env-v0")]
    assert code_names({"id": 3}) == code_names(None) == []


# ----------------------------------------------------------------------------- bounded reading
# Issue 28, item 7: ~1 kB of YAML aliases (9 levels of 10) expands to 10**9 nodes once walked.
def _alias_bomb(levels: int = 9, width: int = 10) -> str:
    lines = [f"  l0: &l0 [{', '.join(['x'] * width)}]"]
    for i in range(1, levels):
        lines.append(f"  l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * width)}]")
    return "\n".join(lines) + "\n"


def _bomb_config(run: Path) -> str:
    """Put the bomb into ``env.kwargs``; how an error names its first alias."""
    config = (run / "config.yaml").read_text()
    assert "  kwargs: {}\n" in config
    bomb = config.replace("  kwargs: {}\n", "  kwargs:\n" + _alias_bomb())
    (run / "config.yaml").write_text(bomb)
    lines = bomb.splitlines()
    line = next(i for i, text in enumerate(lines) if "*l0" in text)
    where = f"line {line + 1}, column {lines[line].index('*l0') + 1}"
    return f"an alias (*l0), which rllab3 never writes ({where})"


def test_run_dir_yaml_refuses_aliases_and_rllab3_writes_none(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text("env:\n" + _alias_bomb())
    with pytest.raises(ValueError, match=r"^not plain YAML: an alias \(\*l0\), which rllab3 never"):
        rd.read_yaml(path)
    path.write_text("a: &x 1\nb: [*x]\n")  # even one alias, and a merge key
    with pytest.raises(ValueError, match="an alias"):
        rd.read_yaml(path)
    path.write_text("a: &x {k: 1}\nb:\n  <<: *x\n")
    with pytest.raises(ValueError, match="an alias"):
        rd.read_yaml(path)
    path.write_text("a: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(ValueError, match=r"^not plain YAML"):
        rd.read_yaml(path)

    shared = [64, 64]  # one object met twice: yaml.safe_dump would write &id001 / *id001
    run = RunDir(tmp_path / "run")
    run.path.mkdir()
    run.write_start({"algo": {"a": shared, "b": shared}}, ["python"])
    text = run.file("config.yaml").read_text()
    assert "&" not in text and "*" not in text
    assert run.read_config() == {"algo": {"a": [64, 64], "b": [64, 64]}}


def test_run_dir_files_are_read_with_a_size_cap(tmp_path):
    run = RunDir(tmp_path)
    run.file("config.yaml").write_text("a: 1\n" + "#" * rd.MAX_FILE_BYTES + "\n")
    run.file("summary.json").write_text("{}" + " " * rd.MAX_FILE_BYTES)
    run.file("meta.json").write_text("[" * 100_000 + "]" * 100_000)  # past json's depth
    with pytest.raises(ValueError, match=r"^larger than 1024 KiB"):
        run.read_config()
    with pytest.raises(ValueError, match=r"^larger than 1024 KiB"):
        run.read_summary()
    with pytest.raises(ValueError, match="nested too deeply"):
        run.read_meta()


def test_evaluate_refuses_an_alias_bomb_at_once(reinforce_run, tmp_path, capsys):
    run = shutil.copytree(reinforce_run, tmp_path / "run")
    alias = _bomb_config(run)
    assert evaluate_main([str(run)]) == 2
    err = capsys.readouterr().err
    assert err == f"rllab3.evaluate: error: {run}/config.yaml: not plain YAML: {alias}\n"


def test_the_report_skips_an_alias_bomb_and_reports_the_run_beside_it(
    reinforce_run, tmp_path, capsys
):
    from rllab3.report.__main__ import main as report_main

    shutil.copytree(reinforce_run, tmp_path / "runs" / "good")
    bad = shutil.copytree(reinforce_run, tmp_path / "runs" / "bad")
    alias = _bomb_config(bad)
    out = tmp_path / "report"
    assert report_main([str(tmp_path / "runs"), "--out", str(out), "--no-figures"]) == 0
    captured = capsys.readouterr()
    assert "1 runs in 1 settings, 1 skipped" in captured.out
    skipped = [line for line in captured.err.splitlines() if "skipped" in line]
    assert skipped == [f"  skipped {bad}: config.yaml unreadable (not plain YAML: {alias})"]


def test_resume_refuses_an_alias_bomb_in_one_line(reinforce_run, tmp_path):
    run = _interrupted_copy(reinforce_run, tmp_path / "run")
    alias = _bomb_config(run)
    res = run_cli(["resume=true", f"hydra.run.dir={run}", "progress=off"], tmp_path, timeout=120)
    assert res.returncode == 2, res.stderr
    assert res.stderr == (
        f"rllab3: error: resume=true: cannot read {run}/config.yaml: not plain YAML: {alias}\n"
    )
