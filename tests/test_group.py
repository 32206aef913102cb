"""hydra/launcher=vectorized: REINFORCE seeds trained in lockstep, each still a complete run.

Grouping (which jobs group, which do not), the compiled CartPole against the scalar env seed by
seed, a group's run directories against a single run's, determinism, kill + resume of a group,
a failing seed inside a group, and a mixed sweep (REINFORCE + PPO).
"""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hydra import compose, initialize_config_dir

from hydra_plugins.rllab3_launcher.vectorized_launcher import plan_units
from inprocess import wait_for, without_wall_time
from rllab3 import sweep
from rllab3.algorithms.reinforce import Reinforce
from rllab3.envs.cartpole import ContinuousCartPoleEnv
from rllab3.launch.compose import conf_dir
from rllab3.launch.groups import group_key
from rllab3.registry import ALGORITHMS, validate
from rllab3.rundir import RunDir
from rllab3.runner import GroupRunner, Runner

TINY = ["algo.episodes=30", "eval.episodes=3", "progress=off"]
VECTORIZED = ["hydra/launcher=vectorized", "hydra.launcher.n_jobs=1"]
CSVS = ("rewards.csv", "losses.csv", "eval.csv")
# REINFORCE (constant baseline) and PPO on the quick study's budgets (conf/cell/quick/)
MIXED = [
    "+cell=quick/reinforce_constant,quick/ppo",
    "seed=0,1,2",
    "eval.episodes=3",
    "progress=off",
]
QUICK_EPISODES = 30


def _run_cfg(*overrides: str):
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        return validate(compose("config", overrides=list(overrides)))


def _jobs(sweep_dir: Path) -> dict[str, RunDir]:
    dirs = [p for p in sorted(sweep_dir.iterdir()) if p.is_dir() and not p.name.startswith(".")]
    return {p.name: RunDir(p) for p in dirs}


def _csvs(run: Path) -> dict[str, str]:
    return {name: without_wall_time(run / name) for name in CSVS}


# ----------------------------------------------------------------------------- grouping
def test_configs_that_differ_only_in_the_seed_share_a_group_key():
    a, b = _run_cfg("seed=0"), _run_cfg("seed=7", "progress=off", "overwrite=true")
    assert group_key(a) is not None and group_key(a) == group_key(b)
    assert group_key(_run_cfg("seed=0", "baseline=none")) != group_key(a)
    assert group_key(_run_cfg("seed=0", "algo.lr=0.001")) != group_key(a)
    assert group_key(_run_cfg("algo=ppo")) is None  # SB3 algorithms run one per process


def test_units_group_equal_keys_and_spread_them_over_the_workers():
    keys = ["a"] * 20 + [None, "b", "b", None]
    assert plan_units(keys, n_workers=1, max_group=None) == [
        (list(range(20)), True), ([20], False), ([21, 22], True), ([23], False),
    ]  # fmt: skip
    # null max_group: each group spread over the 2 processes, no part under 8 seeds
    assert plan_units(keys, n_workers=2, max_group=None) == [
        (list(range(10)), True), (list(range(10, 20)), True), ([20], False), ([21, 22], True),
        ([23], False),
    ]  # fmt: skip
    assert [len(u) for u, _ in plan_units(["a"] * 20, n_workers=8, max_group=None)] == [7, 7, 6]
    # max_group splits evenly: 6 seeds, at most 4 -> 3 + 3
    assert [u for u, _ in plan_units(["a"] * 6, n_workers=8, max_group=4)] == [[0, 1, 2], [3, 4, 5]]
    assert plan_units([None, None], 2, None) == [([0], False), ([1], False)]
    # a very large group: parts of at most MAX_PART seeds, so the first trains soon
    big = plan_units(["a"] * 100_000, n_workers=2, max_group=None)
    assert max(len(u) for u, _ in big) <= 64 and sum(len(u) for u, _ in big) == 100_000


# ----------------------------------------------------------------------------- the env
@pytest.mark.parametrize(
    ("seed", "max_force"), [(0, 1.0), (1, 1.0), (2, 1.0), (3, 10.0), (4, 10.0)]
)
def test_the_compiled_cartpole_makes_the_scalar_envs_transitions(seed, max_force):
    """Random policies (std 5: forces inside and beyond the clip), one seed per lane: every
    state the kernel produced is the scalar env's after the kernel's own actions, at the lab's
    1 N and at CartPole's own 10 N (the force ablation)."""
    from rllab3.algorithms.reinforce_kernels import lab_rollout as kernel

    rng = np.random.default_rng(seed)
    n, hidden, limit = 3, 8, 500
    w1t = rng.normal(0, 1, (n, 4, hidden)).astype(np.float32)
    b1 = rng.normal(0, 1, (n, hidden)).astype(np.float32)
    w2 = rng.normal(0, 0.3, (n, hidden)).astype(np.float32)
    b2 = np.zeros(n, np.float32)
    envs = [ContinuousCartPoleEnv(max_force=max_force) for _ in range(n)]
    for lane, env in enumerate(envs):
        env.reset(seed=seed * 10 + lane)
    start = np.stack([env.state for env in envs])
    noise = rng.standard_normal((n, limit))
    states = np.zeros((n, limit, 4), np.float32)
    actions = np.zeros((n, limit))
    lengths = np.zeros(n, np.int64)
    kernel(start, w1t, b1, w2, b2, 5.0, False, noise, limit, max_force, states, actions, lengths)
    assert np.all(np.abs(actions[lengths > 1, 0]) > 0)
    for lane, env in enumerate(envs):
        length = int(lengths[lane])
        assert length >= 1
        assert np.array_equal(states[lane, 0], env.state.astype(np.float32))
        for t in range(length):
            obs, _, terminated, truncated, _ = env.step(float(actions[lane, t]))
            done = terminated or truncated
            assert done == (t == length - 1), (lane, t)
            if not done:
                assert np.array_equal(obs, states[lane, t + 1]), (lane, t)
    assert any(abs(a) < 1 for a in actions[0, : lengths[0]])  # forces inside +-1 N too
    assert any(abs(a) > max_force for a in actions[0, : lengths[0]])  # and beyond the clip


# ----------------------------------------------------------------------------- in-process
def _runners(tmp_path: Path, seeds: list[int], *overrides: str, learner=Reinforce):
    runners = []
    for seed in seeds:
        run = _run_cfg(f"seed={seed}", *TINY, *overrides)
        rundir = RunDir(tmp_path / f"seed={seed}")
        rundir.ensure_writable()
        rundir.write_start({}, [])
        runners.append(Runner(run, rundir, learner(run) if seed != 1 else _NaN(run)))
    return runners


class _NaN(Reinforce):
    """Seed 1's learner in the failing-seed test: a NaN weight, so its first loss is NaN."""

    poison = False

    def build(self, ctx):
        super().build(ctx)
        if self.poison:
            with torch.no_grad():
                self.policy.fc2.bias.fill_(float("nan"))


def _train_group(runners):
    group = ALGORITHMS["reinforce"].make_group([r.learner for r in runners])
    return GroupRunner(runners, group.learn).execute()


class _PruneAt:
    """A tuning trial's reporter that prunes its run at the report after ``at`` episodes."""

    every = 5

    def __init__(self, at: int | None):
        self.at = at

    def report(self, progress, value):
        return progress == self.at


def _stacked_mlp(gen, n: int, hidden: int, n_out: int) -> list[torch.Tensor]:
    return [
        (torch.randn(n, hidden, 4, generator=gen) * 0.5).requires_grad_(),
        torch.randn(n, hidden, generator=gen).requires_grad_(),
        (torch.randn(n, n_out, hidden, generator=gen) * 0.3).requires_grad_(),
        torch.randn(n, n_out, generator=gen).requires_grad_(),
    ]


def _kernel(params):
    from rllab3.algorithms.reinforce_compiled import _kernel_params

    return _kernel_params(params)


def _close(a, b) -> bool:  # float32 sums in another order: rounding apart, not more
    return torch.allclose(torch.as_tensor(a, dtype=torch.float64), b.double(), rtol=2e-5, atol=1e-6)


@pytest.mark.parametrize(("action_dim", "tanh"), [(1, False), (1, True), (3, False)])
def test_the_compiled_policy_gradient_is_autograds(action_dim, tanh):
    from rllab3.algorithms.reinforce_compiled import _torch_grads, mlp_forward
    from rllab3.algorithms.reinforce_kernels import normal_policy_grads

    gen = torch.Generator().manual_seed(action_dim + 2 * tanh)
    n, t_max, hidden, std = 6, 40, 16, 5.0
    params = _stacked_mlp(gen, n, hidden, action_dim)
    lengths = torch.tensor([40, 1, 7, 23, 40, 2])
    mask = (torch.arange(t_max)[None] < lengths[:, None]).float()
    states = torch.randn(n, t_max, 4, generator=gen) * mask[..., None]
    actions = torch.randn(n, t_max, action_dim, generator=gen) * 5
    weights = torch.randn(n, t_max, generator=gen) * 30 * mask

    out = mlp_forward(params, states)  # autograd over the padded batch
    mean = torch.tanh(out) if tanh else out
    lp = -((actions - mean) ** 2) / (2 * std**2) - math.log(std) - math.log(math.sqrt(2 * math.pi))
    losses = -(lp.sum(-1) * weights).sum(1) / lengths
    losses.sum().backward()

    mine, *grads = normal_policy_grads(
        *_kernel(params), states.numpy(), actions.numpy(), weights.numpy(), lengths.numpy(),
        std, tanh,
    )  # fmt: skip
    assert _close(mine, losses.detach())
    for p, g in zip(params, _torch_grads(grads), strict=True):
        assert g.shape == p.shape and g.is_contiguous() and _close(g, p.grad)


def test_the_compiled_critic_gradient_is_autograds():
    from rllab3.algorithms.reinforce_compiled import _torch_grads, mlp_forward
    from rllab3.algorithms.reinforce_kernels import mse_critic_grads

    gen = torch.Generator().manual_seed(11)
    n, t_max, hidden = 5, 30, 16
    params = _stacked_mlp(gen, n, hidden, 1)
    lengths = torch.tensor([30, 1, 12, 29, 5])
    mask = (torch.arange(t_max)[None] < lengths[:, None]).float()
    states = torch.randn(n, t_max, 4, generator=gen) * mask[..., None]
    target = torch.randn(n, t_max, generator=gen).abs() * 50 * mask
    values = mlp_forward(params, states).squeeze(-1)
    mse = (((values - target) ** 2) * mask).sum(1) / lengths
    mse.sum().backward()
    mine, mine_values, *grads = mse_critic_grads(
        *_kernel(params), states.numpy(), target.numpy(), lengths.numpy()
    )
    assert _close(mine, mse.detach())
    assert _close(mine_values, values.detach() * mask) and not mine_values[1, 1:].any()
    for p, g in zip(params, _torch_grads(grads), strict=True):
        assert g.shape == p.shape and _close(g, p.grad)


@pytest.mark.parametrize("baseline", ["constant", "value"])
def test_a_seeds_numbers_do_not_depend_on_its_group(tmp_path, baseline):
    """The same seed, bit for bit, in a group of three, of two (another partner) and alone:
    which seeds a sweep groups (and how the launcher splits them) changes nothing."""
    args = [f"baseline={baseline}", "algo.episodes=200"]
    for name, seeds in [("three", [0, 2, 3]), ("two", [4, 2]), ("alone", [2])]:
        outcomes = _train_group(_runners(tmp_path / name, seeds, *args))
        assert [o["status"] for o in outcomes] == ["completed"] * len(seeds)
    alone = _csvs(tmp_path / "alone" / "seed=2")
    assert _csvs(tmp_path / "three" / "seed=2") == alone == _csvs(tmp_path / "two" / "seed=2")
    assert len(alone["rewards.csv"].splitlines()) == 201


def test_a_noise_stream_draws_ahead_and_syncs_its_generator_to_the_draws_used():
    from rllab3.algorithms.reinforce_compiled import NoiseStream

    rng, twin = np.random.default_rng(3), np.random.default_rng(3)
    stream = NoiseStream(rng)
    stream.CHUNK = 10  # refills inside the test
    used = []
    for length in (4, 7, 1, 12, 9):  # episodes of these lengths, each handed 12 draws
        ahead = stream.peek(12)
        assert len(ahead) == 12
        used.extend(ahead[:length].tolist())
        stream.consume(length)
    assert used == [twin.standard_normal() for _ in range(len(used))]  # the single run's draws
    stream.sync()
    assert rng.bit_generator.state == twin.bit_generator.state
    assert stream.peek(3).tolist() == twin.standard_normal(3).tolist()  # and on from there


def test_a_pruned_seed_leaves_the_group_and_the_others_finish(tmp_path):
    runners = _runners(tmp_path, [0, 1, 2])
    for runner, at in zip(runners, (5, None, 10), strict=True):  # the lead seed pruned first
        runner.ctx.reporter = _PruneAt(at)
    outcomes = _train_group(runners)
    assert [o["status"] for o in outcomes] == ["pruned", "completed", "pruned"]
    assert [o["train_episodes"] for o in outcomes] == [5, 30, 10]


def test_a_failing_seed_is_recorded_and_the_others_finish(tmp_path, monkeypatch):
    monkeypatch.setattr(_NaN, "poison", True)
    outcomes = _train_group(_runners(tmp_path, [0, 1, 2]))
    assert [o["status"] for o in outcomes] == ["completed", "failed", "completed"]
    failed = RunDir(tmp_path / "seed=1")
    assert failed.read_summary()["error"].startswith("NumericalError: loss became nan at episode 0")
    assert "Traceback" in failed.file("error.log").read_text()
    for seed in (0, 2):
        run = RunDir(tmp_path / f"seed={seed}")
        assert run.is_completed()
        assert len(run.file("rewards.csv").read_text().splitlines()) == 31


@pytest.mark.parametrize("baseline", ["none", "constant", "normalized", "value"])
def test_a_group_gives_the_same_bytes_every_time(tmp_path, baseline):
    first = _train_group(_runners(tmp_path / "a", [0, 2, 3], f"baseline={baseline}"))
    again = _train_group(_runners(tmp_path / "b", [0, 2, 3], f"baseline={baseline}"))
    assert [o["status"] for o in first + again] == ["completed"] * 6
    for seed in (0, 2, 3):
        assert _csvs(tmp_path / "a" / f"seed={seed}") == _csvs(tmp_path / "b" / f"seed={seed}")
    # each seed trains its own policy: no two seeds' rewards are the same
    assert len({_csvs(tmp_path / "a" / f"seed={s}")["rewards.csv"] for s in (0, 2, 3)}) == 3


def _resumed_group(root: Path, seeds: list[int], align: bool) -> None:
    from rllab3.algorithms.reinforce_compiled import ReinforceGroup

    dirs = [RunDir(root / f"seed={s}") for s in seeds]
    if align:
        assert ReinforceGroup.align_checkpoints(dirs, [True] * len(dirs))
    runners = [
        Runner(
            _run_cfg(f"seed={s}", *TINY, *_KILLED),
            d,
            Reinforce(_run_cfg(f"seed={s}", *TINY, *_KILLED)),
            resume=True,
        )
        for s, d in zip(seeds, dirs, strict=True)
    ]
    assert [o["status"] for o in _train_group(runners)] == ["completed"] * len(seeds)


_KILLED = ["algo.episodes=60", "checkpoint.every_episodes=20"]


@pytest.mark.parametrize("killed", ["after some seeds' checkpoints", "during the first ones"])
def test_a_group_killed_while_it_checkpointed_resumes_every_seed_at_one_episode(tmp_path, killed):
    """Killed between two seeds' checkpoints, the seeds ahead go back to the one before: the
    group resumes whole and ends as the uninterrupted group."""
    import shutil

    seeds = [0, 2, 3]
    ref = _runners(tmp_path / "ref", seeds, *_KILLED)
    assert [o["status"] for o in _train_group(ref)] == ["completed"] * 3
    # the group as it was at episode 40: checkpoints at 40, the ones at 20 kept beside them
    _train_group(_runners(tmp_path / "run", seeds, "algo.episodes=40", _KILLED[1]))
    ckpts = {s: tmp_path / "run" / f"seed={s}" / "checkpoints" for s in seeds}
    assert all((c / "reinforce.prev.pt").is_file() for c in ckpts.values())
    if killed == "during the first ones":  # seed 0 wrote its first checkpoint, the others none
        (ckpts[0] / "reinforce.prev.pt").unlink()
        for s in (2, 3):
            shutil.rmtree(ckpts[s])
    else:  # seeds 0 and 2 wrote theirs at 40, seed 3 was still at 20
        os.replace(ckpts[3] / "reinforce.prev.pt", ckpts[3] / "reinforce.pt")
        shutil.copytree(tmp_path / "run", tmp_path / "unaligned")
        # trained on in two sets, the seeds still end as the reference: a Normal policy's
        # numbers do not depend on the group (the alignment matters for softmax policies,
        # whose update is batched over the group, and it keeps one set, not two)
        _resumed_group(tmp_path / "unaligned", seeds, align=False)
        for s in seeds:
            assert _csvs(tmp_path / "unaligned" / f"seed={s}") == _csvs(
                tmp_path / "ref" / f"seed={s}"
            )
    _resumed_group(tmp_path / "run", seeds, align=True)
    for s in seeds:
        assert _csvs(tmp_path / "run" / f"seed={s}") == _csvs(tmp_path / "ref" / f"seed={s}")


def test_a_seed_more_than_one_checkpoint_ahead_stays_where_it_is(tmp_path):
    from rllab3.algorithms.reinforce_checkpoint import align_group_checkpoints

    _train_group(_runners(tmp_path, [0, 2], "algo.episodes=40", "checkpoint.every_episodes=10"))
    dirs = [RunDir(tmp_path / f"seed={s}") for s in (0, 2)]
    # seed 2 starts afresh (a new seed in the sweep): seed 0 is three checkpoints ahead
    assert align_group_checkpoints(dirs, [True, False]) == []
    assert (tmp_path / "seed=0" / "checkpoints" / "reinforce.pt").is_file()


@pytest.mark.parametrize("env", ["cartpole", "pendulum"])
def test_a_group_trains_on_any_env(tmp_path, env):
    """Discrete (softmax) and Box actions: each seed's env in turn, the update batched."""
    first = _train_group(_runners(tmp_path / "a", [0, 2], f"env={env}", "algo.episodes=4"))
    again = _train_group(_runners(tmp_path / "b", [0, 2], f"env={env}", "algo.episodes=4"))
    assert [o["status"] for o in first + again] == ["completed"] * 4
    for seed in (0, 2):
        rows = (tmp_path / "a" / f"seed={seed}" / "rewards.csv").read_text().splitlines()
        assert len(rows) == 5
        assert _csvs(tmp_path / "a" / f"seed={seed}") == _csvs(tmp_path / "b" / f"seed={seed}")


def test_a_grouped_seed_starts_as_its_single_run(tmp_path, cli):
    """Same initial weights, env and noise: the first episodes are the single run's (the
    batched update's rounding then lets the two drift apart, as the module says)."""
    _train_group(_runners(tmp_path / "g", [0, 2]))
    res = cli("seed=2", *TINY, "hydra.run.dir=single")
    assert res.returncode == 0, res.stderr
    grouped = (tmp_path / "g" / "seed=2" / "rewards.csv").read_text().splitlines()[:6]
    single = (tmp_path / "single" / "rewards.csv").read_text().splitlines()[:6]
    cut = (
        [",".join(line.split(",")[:4]) for line in grouped],
        [",".join(line.split(",")[:4]) for line in single],
    )
    assert cut[0] == cut[1]


# ----------------------------------------------------------------------------- the CLI
def test_a_mixed_sweep_groups_reinforce_and_runs_ppo_alone(cli, tmp_path):
    res = cli(
        "-m", *MIXED, *VECTORIZED, "hydra.sweep.dir=sweep", timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert "6 jobs in 4 processes (1 groups)" in res.stdout
    jobs = _jobs(tmp_path / "sweep")
    assert len(jobs) == 6 and all(run.is_completed() for run in jobs.values())
    single = cli("+cell=quick/reinforce_constant", "seed=0", *MIXED[2:], "hydra.run.dir=single")
    assert single.returncode == 0, single.stderr
    reference = sorted(p.name for p in (tmp_path / "single").iterdir() if p.name != "rllab3.log")
    for name, run in jobs.items():
        meta = json.loads(run.file("meta.json").read_text())
        if "reinforce" in name:
            assert meta["group"]["seeds"] == [0, 1, 2] and meta["group"]["size"] == 3
            files = sorted(p.name for p in run.path.iterdir() if not p.name.endswith(".log"))
            assert files == reference, name  # the same files as a single run
            summary = run.read_summary()
            assert summary["train_episodes"] == QUICK_EPISODES and summary["eval_episodes"] == 3
        else:
            assert "group" not in meta
    assert sweep.SweepTally.scan(tmp_path / "sweep").all_completed
    # a re-run skips every completed job, grouped or not
    again = cli("-m", *MIXED, *VECTORIZED, "hydra.sweep.dir=sweep")
    assert again.returncode == 0, again.stderr
    assert again.stdout.count("already completed with the same config") == 6, again.stdout


def _wait_for_checkpoints(dirs: list[Path], proc: subprocess.Popen) -> None:
    def all_have_one() -> bool:  # the file in force, not an atomic write's temporary file
        return all((d / "checkpoints" / "reinforce.pt").is_file() for d in dirs)

    wait_for(all_have_one, proc, f"a checkpoint in each of {dirs}")


@pytest.mark.slow
def test_a_killed_group_resumes_to_the_uninterrupted_results(tmp_path):
    # 400 episodes were once a fraction of a second's training for the group, which finished
    # between two polls for its checkpoints: the budget leaves seconds between them and the end
    budget = ["algo.episodes=3000", "eval.episodes=3", "progress=off"]
    budget.append("checkpoint.every_episodes=25")
    cmd = [sys.executable, "-m", "rllab3", "-m", "seed=0,1,2", *budget, *VECTORIZED]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    ref = subprocess.run(
        [*cmd, "hydra.sweep.dir=ref"], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert ref.returncode == 0, ref.stderr

    proc = subprocess.Popen(
        [*cmd, "hydra.sweep.dir=sweep"], cwd=tmp_path, env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    dirs = [tmp_path / "sweep" / f"seed={s}" for s in range(3)]
    _wait_for_checkpoints(dirs, proc)
    os.killpg(proc.pid, signal.SIGKILL)  # the launcher and its worker: no chance to clean up
    proc.wait(timeout=60)
    assert not any(RunDir(d).is_completed() for d in dirs)

    res = subprocess.run(
        [*cmd, "hydra.sweep.dir=sweep"], cwd=tmp_path, env=env, capture_output=True, text=True,
        timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("resuming from its checkpoint") == 3, res.stdout
    for seed in range(3):
        assert _csvs(tmp_path / "sweep" / f"seed={seed}") == _csvs(
            tmp_path / "ref" / f"seed={seed}"
        )


@pytest.mark.slow
def test_sigterm_stops_a_group_with_checkpoints_and_the_sweep_continues_it(tmp_path):
    budget = ["algo.episodes=4000", "eval.episodes=3", "progress=off"]  # seconds, not less
    budget.append("checkpoint.every_episodes=50")
    cmd = [sys.executable, "-m", "rllab3", "-m", "seed=0,1", *budget, *VECTORIZED]
    cmd.append("hydra.sweep.dir=sweep")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    proc = subprocess.Popen(
        cmd, cwd=tmp_path, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    rewards = tmp_path / "sweep" / "seed=1" / "rewards.csv"

    def started() -> bool:
        return rewards.exists() and rewards.read_text().count("\n") > 120

    wait_for(started, proc, "the group trained 120 episodes")
    proc.send_signal(signal.SIGTERM)  # to the launching process: it passes it on
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == 128 + signal.SIGTERM, err
    runs = [RunDir(tmp_path / "sweep" / f"seed={s}") for s in (0, 1)]
    assert [r.status() for r in runs] == ["interrupted", "interrupted"], err
    assert all(any(r.checkpoint_dir.iterdir()) for r in runs)

    res = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("resuming from its checkpoint") == 2, res.stdout
    ref = subprocess.run(
        [*cmd[:-1], "hydra.sweep.dir=ref"], cwd=tmp_path, env=env, capture_output=True,
        text=True, timeout=900,
    )  # fmt: skip
    assert ref.returncode == 0, ref.stderr
    for seed in (0, 1):
        assert _csvs(tmp_path / "sweep" / f"seed={seed}") == _csvs(
            tmp_path / "ref" / f"seed={seed}"
        )


def test_the_launcher_option_composes_with_its_defaults(compose_cfg):
    cfg = compose_cfg(["hydra/launcher=vectorized"], return_hydra_config=True)
    launcher = cfg.hydra.launcher
    assert launcher._target_.endswith("rllab3_launcher.vectorized_launcher.VectorizedLauncher")
    assert launcher.n_jobs == -1 and launcher.max_group is None


@pytest.mark.parametrize(
    ("override", "key"),
    [("hydra.launcher.max_group=0", "max_group"), ("hydra.launcher.n_jobs=0", "n_jobs")],
)
def test_bad_launcher_keys_are_one_line_before_anything_runs(cli, tmp_path, override, key):
    res = cli("-m", "seed=0,1", *TINY, *VECTORIZED[:1], override, "hydra.sweep.dir=sweep")
    assert res.returncode == 2
    assert res.stderr.startswith(f"rllab3: error: hydra.launcher.{key}:"), res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "sweep").exists()
