"""Envs by gymnasium id (issue #13 items 1 and 2): every preset, any registered id, REINFORCE and
the test phase on any Box or Discrete env, refusals read from the action space, old run
directories, and the report's figures for envs with negative returns.

The CLI runs are tiny (3 training episodes, 2 test episodes) so each costs its interpreter's
start-up and little more. Run with an absolute ``PYTHONPATH`` (``$PWD/src``): the CLI's
subprocesses start in a temporary directory, where a relative one finds another checkout.
"""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from gymnasium import spaces

from inprocess import run_config, train_run
from rllab3 import rundir as rd
from rllab3.algorithms.reinforce import Policy, load_policy, save_policy
from rllab3.config import ConfigError, to_container
from rllab3.envs import env_spaces, make_env, return_reference
from rllab3.evaluate import main as evaluate_main
from rllab3.evaluation import evaluate_policy, evaluate_sequential
from rllab3.launch import plan
from rllab3.launch.compose import conf_dir
from rllab3.registry import load_run_config, validate

TESTS = Path(__file__).resolve().parent
TINY = ["algo.episodes=3", "eval.episodes=2", "progress=off"]
PLANE = "rllab3_test_envs:PlaneReach-v0"  # tests/rllab3_test_envs.py registers it

PRESETS = {  # preset -> (gymnasium id, action space class)
    "continuous_cartpole": ("ContinuousCartPole-v0", spaces.Box),
    "cartpole": ("CartPole-v1", spaces.Discrete),
    "pendulum": ("Pendulum-v1", spaces.Box),
    "mountain_car_continuous": ("MountainCarContinuous-v0", spaces.Box),
    "acrobot": ("Acrobot-v1", spaces.Discrete),
    "masked_choice": ("MaskedChoice-v0", spaces.Discrete),  # rllab3's, for algo=maskable_ppo
}


# ----------------------------------------------------------------------------- composition
def test_every_env_option_has_a_test_here():
    options = {p.stem for p in (conf_dir() / "env").glob("*.yaml")}
    assert options == {*PRESETS, "gymnasium", "atari"}  # atari: tests/test_wrappers.py


def test_an_env_id_on_a_preset_is_refused_naming_the_generic_env(tmp_path):
    """``env.id=Pendulum-v1`` alone would train Pendulum with the lab preset's 500-step terminal
    limit and record it as continuous_cartpole (issue #30): one line, nothing written."""
    from rllab3.launch.preflight import prevalidate

    out = f"hydra.run.dir={tmp_path}/run"
    with pytest.raises(ConfigError) as err:
        prevalidate(["env.id=Pendulum-v1", out])
    assert err.value.key == "env.id" and "env=gymnasium env.id=Pendulum-v1" in str(err.value)
    assert "env=continuous_cartpole is the preset of ContinuousCartPole-v0" in str(err.value)
    assert not any(tmp_path.iterdir())
    # the generic env takes any id, and a preset its own
    assert prevalidate(["env=gymnasium", "env.id=Pendulum-v1", "algo.episodes=1", out])
    assert prevalidate(["env=pendulum", "env.id=Pendulum-v1", "algo.episodes=1", out])


@pytest.mark.parametrize(
    "overrides, name",
    [
        ([], "reinforce_constant_ContinuousCartPole-v0_seed0"),
        (["baseline=none", "seed=3"], "reinforce_none_ContinuousCartPole-v0_seed3"),
        (["algo=ppo", "env=pendulum"], "ppo_Pendulum-v1_seed0"),
        (
            ["algo=sac", "env=gymnasium", f"env.id={PLANE}"],
            "sac_rllab3_test_envs_PlaneReach-v0_seed0",
        ),
    ],
)
def test_a_run_directory_is_named_by_its_algorithm_baseline_and_env_id(
    compose_cfg, overrides, name
):
    from hydra.core.utils import setup_globals

    setup_globals()  # Hydra's ${now:...}
    cfg = compose_cfg(overrides, return_hydra_config=True)
    assert str(cfg.hydra.run.dir).split("_", 2)[2] == name  # after the date and the time


@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_every_env_preset_composes_validates_and_reads_its_spaces(compose_cfg, preset):
    env_id, space = PRESETS[preset]
    run = validate(compose_cfg([f"env={preset}"]))
    assert (run.env.name, run.env.id, run.env.kwargs) == (preset, env_id, {})
    assert run.env.time_limit_terminal is (preset == "continuous_cartpole")
    obs_space, action_space = env_spaces(run.env)
    assert isinstance(action_space, space) and isinstance(obs_space, spaces.Box)


def test_null_limit_is_the_specs(compose_cfg):
    run = validate(compose_cfg(["env=pendulum"]))
    assert run.env.max_episode_steps is None
    assert make_env(run.env).spec.max_episode_steps == 200
    run = validate(compose_cfg(["env=pendulum", "env.max_episode_steps=7"]))
    assert make_env(run.env).spec.max_episode_steps == 7


def test_the_default_env_is_still_built_without_wrappers(compose_cfg):
    from rllab3.envs.cartpole import ContinuousCartPoleEnv

    env = make_env(validate(compose_cfg()).env)
    assert type(env) is ContinuousCartPoleEnv


def test_generic_option_takes_any_id_with_kwargs(compose_cfg):
    run = validate(compose_cfg(["env=gymnasium", "env.id=Pendulum-v1", "env.kwargs={g: 3.5}"]))
    assert run.env.kwargs == {"g": 3.5}
    assert make_env(run.env).unwrapped.g == 3.5
    run = validate(compose_cfg(["env=pendulum", "+env.kwargs.g=4.0"]))
    assert make_env(run.env).unwrapped.g == 4.0


def test_module_colon_id_is_imported_as_gymnasium_does(compose_cfg):
    run = validate(compose_cfg(["env=gymnasium", f"env.id={PLANE}"]))
    obs_space, action_space = env_spaces(run.env)
    assert obs_space.shape == (2, 2) and action_space.shape == (2,)


@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        (["env=gymnasium"], "env.id", "required"),
        (["env=gymnasium", "env.id=NoSuchEnv-v0"], "env.id", "not a registered gymnasium id"),
        (["env=gymnasium", "env.id=CartPole-v9"], "env.id", "not a registered gymnasium id"),
        (["env=gymnasium", "env.id=no_such_module:X-v0"], "env.id", "cannot import module"),
        (["env=pendulum", "env.kwargs={gravity: 1}"], "env.kwargs", "refused"),
        (["env.kwargs={foo: 1}"], "env.kwargs", "unexpected keyword argument 'foo'"),
        (["algo=sac", "env=cartpole"], "env", "algo=sac needs a continuous (Box) action space"),
        (["algo=sac", "env=acrobot"], "env", "env=acrobot (Acrobot-v1) has Discrete(3)"),
        (["env=gymnasium", "env.id=Blackjack-v1"], "env", "Box observations"),
    ],
)
def test_bad_envs_are_one_line_errors_naming_the_key(compose_cfg, overrides, key, words):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == key, str(err.value)
    assert words in str(err.value) and "\n" not in str(err.value)


def test_refusal_names_what_would_work(compose_cfg):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["algo=sac", "env=cartpole"]))
    assert str(err.value).startswith(
        "env: algo=sac needs a continuous (Box) action space; env=cartpole (CartPole-v1) has "
        "Discrete(2)"
    )
    assert "algo=reinforce" in str(err.value) and "algo=ppo" in str(err.value)


def test_sac_trains_on_any_box_env_config(compose_cfg):
    run = validate(compose_cfg(["algo=sac", "env=pendulum"]))
    assert run.env.id == "Pendulum-v1"


def test_return_reference_lines():
    assert return_reference("ContinuousCartPole-v0", 500) == (500.0, "optimum (500 steps)")
    assert return_reference("CartPole-v1", None) == (500.0, "optimum (500 steps)")
    assert return_reference("Acrobot-v1", None) == (-100.0, "reward threshold (-100)")
    assert return_reference("Pendulum-v1", None) is None
    assert return_reference("no_such_module:X-v0", None) is None


# ----------------------------------------------------------------------------- old run dirs
def _old_style(config: dict) -> dict:
    """A config.yaml as the code before env ids wrote it (no env.id, no env.kwargs)."""
    env = {k: v for k, v in config["env"].items() if k not in ("id", "kwargs")}
    return {**config, "env": env}


@pytest.mark.parametrize("preset", ["continuous_cartpole", "cartpole"])
def test_an_old_run_directory_still_loads_and_is_the_same_config(tmp_path, preset):
    run = run_config([f"env={preset}", *TINY])
    config = to_container(run)
    rundir = rd.RunDir(tmp_path / "old")
    rundir.ensure_writable()
    rundir.write_start(_old_style(config), ["python", "-m", "rllab3"])
    rundir.write_summary({"status": "completed"})
    assert "id" not in rundir.read_config()["env"]

    loaded = load_run_config(rundir.path)
    assert (loaded.env.id, loaded.env.kwargs) == (run.env.id, {})
    assert to_container(loaded) == to_container(run)
    # a sweep over the old run with the same config skips it, another config is refused
    assert plan.plan_job(rundir, config).action is plan.Action.skip
    other = to_container(run_config([f"env={preset}", *TINY, "seed=7"]))
    assert plan.plan_job(rundir, other).action is plan.Action.refuse


def test_an_env_without_id_is_refused_unless_its_name_is_an_old_preset():
    from omegaconf import OmegaConf

    with pytest.raises(ConfigError) as err:
        load = {**to_container(run_config(TINY)), "env": {"name": "pendulum"}}
        validate(OmegaConf.create(load))
    assert err.value.key == "env.id" and "continuous_cartpole, cartpole" in str(err.value)


# ----------------------------------------------------------------------------- the policy
def test_vector_policy_samples_scores_and_reloads(tmp_path):
    torch.manual_seed(0)
    policy = Policy(4, None, hidden_size=8, std=0.5, action_shape=(2, 3))
    obs = np.random.default_rng(0).normal(size=(5, 2, 2)).astype(np.float32)
    act = policy.actor(np.random.default_rng(1))
    actions = np.stack([act(o) for o in obs])
    assert actions.shape == (5, 2, 3) and actions.dtype == np.float32
    states = torch.as_tensor(obs.reshape(5, -1))
    log_probs = policy.log_prob(states, torch.as_tensor(actions))
    mean = policy(states)
    by_hand = torch.distributions.Normal(mean, 0.5).log_prob(torch.as_tensor(actions).reshape(5, 6))
    torch.testing.assert_close(log_probs, by_hand.sum(-1))
    assert policy.deterministic_action(obs).shape == (5, 2, 3)

    save_policy(tmp_path / "m.pt", policy, policy.state_dict(), {})
    again = load_policy(tmp_path / "m.pt")
    assert again.action_shape == (2, 3)
    np.testing.assert_array_equal(again.deterministic_action(obs), policy.deterministic_action(obs))


def test_a_model_saved_before_action_shapes_loads_as_one_dim(tmp_path):
    policy = Policy(4, None, hidden_size=8)
    save_policy(tmp_path / "m.pt", policy, policy.state_dict(), {})
    data = torch.load(tmp_path / "m.pt", weights_only=True)
    del data["spec"]["action_shape"]  # the spec the code before vector actions wrote
    torch.save(data, tmp_path / "old.pt")
    old = load_policy(tmp_path / "old.pt")
    assert old.scalar and old.action_shape == (1,)
    assert isinstance(old.actor(np.random.default_rng(0))(np.zeros(4, np.float32)), float)


def test_one_dim_gymnasium_box_gets_arrays_and_the_lab_cartpole_floats():
    policy = Policy(3, None, hidden_size=8)
    obs = np.zeros(3, np.float32)
    assert isinstance(policy.actor(np.random.default_rng(0))(obs), float)
    action = policy.actor(np.random.default_rng(0), scalar=False)(obs)
    assert action.shape == (1,) and action.dtype == np.float32


# ----------------------------------------------------------------------------- training runs
@pytest.mark.parametrize(
    ("args", "negative"),
    [
        (["env=pendulum"], True),
        (["env=mountain_car_continuous", "env.max_episode_steps=60"], True),
        (["env=acrobot", "env.max_episode_steps=60"], True),
        (["env=cartpole"], False),
        (["env=gymnasium", "env.id=Pendulum-v1", "env.kwargs={g: 9.81}"], True),
        (["env=gymnasium", f"env.id={PLANE}", "baseline=value"], True),
    ],
    ids=["pendulum", "mountain_car_continuous", "acrobot", "cartpole", "gymnasium", "module_id"],
)
def test_reinforce_trains_and_tests_on_the_env(tmp_path, monkeypatch, args, negative):
    # in the test process (the CLI's own path is test_cli's): the env, not the start-up
    monkeypatch.syspath_prepend(str(TESTS))
    run = train_run([*args, *TINY], tmp_path / "run")[0].path
    rewards, evals = pd.read_csv(run / "rewards.csv"), pd.read_csv(run / "eval.csv")
    assert len(rewards) == 3 and len(evals) == 2
    assert ((rewards["return"] < 0) == negative).all()  # the env's rewards, not +1 per step
    assert ((evals["return"] < 0) == negative).all()
    config = rd.RunDir(run).read_config()
    assert config["env"]["id"] == load_run_config(run, trust=True).env.id  # PLANE: a module id


def test_a_two_dim_box_action_run_is_re_evaluated_from_its_model(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(TESTS))
    overrides = ["env=gymnasium", f"env.id={PLANE}", *TINY, "eval.episodes=3"]
    rundir, summary = train_run(overrides, tmp_path / "run")
    assert summary["eval_return_mean"] < 0
    original = rundir.file(rd.EVAL).read_bytes()
    rundir.file(rd.EVAL).unlink()
    assert evaluate_main([str(rundir.path), "--write"]) == 2  # the module of env.id: untrusted
    assert evaluate_main([str(rundir.path), "--write", "--trust"]) == 0  # the test's own module
    assert rundir.file(rd.EVAL).read_bytes() == original
    policy = load_policy(rundir.model_path("best", ".pt"))
    assert policy.action_shape == (2,) and policy.obs_dim == 4


def test_evaluation_on_a_gymnasium_env_is_the_sequential_reference(compose_cfg):
    run = validate(compose_cfg(["env=cartpole"]))
    policy = Policy(4, 2, hidden_size=8)
    a = evaluate_policy(policy.deterministic_action, run.env, 3, seed=5)
    b = evaluate_sequential(policy.deterministic_action, run.env, 3, seed=5)
    np.testing.assert_array_equal(a[0], b[0])


@pytest.mark.parametrize(
    "args",
    [
        ["algo=sac", "env=cartpole", "algo.total_timesteps=100"],
        ["env=gymnasium", "env.id=NoSuchEnv-v0", *TINY],
        ["env=pendulum", "env.kwargs={gravity: 1}", *TINY],
    ],
)
def test_refused_envs_exit_2_in_one_line_with_no_run_directory(cli, tmp_path, args):
    res = cli(*args, "eval.episodes=2", "hydra.run.dir=run")
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rllab3: error: env"), res.stderr
    assert not (tmp_path / "run").exists()


def test_gif_uses_the_envs_own_render(tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(TESTS))
    rundir, _ = train_run(["env=gymnasium", f"env.id={PLANE}", *TINY], tmp_path / "run")
    gif = tmp_path / "plane.gif"
    assert evaluate_main([str(rundir.path), "--episodes", "1", "--gif", str(gif), "--trust"]) == 0
    assert gif.stat().st_size > 0


def test_gif_of_an_env_that_cannot_render_is_one_line(tmp_path, capsys):
    if importlib.util.find_spec("pygame") is not None:
        pytest.skip("pygame is installed: gymnasium's classic-control envs render")
    rundir, _ = train_run(["env=pendulum", *TINY], tmp_path / "run")
    gif = tmp_path / "pendulum.gif"
    assert evaluate_main([str(rundir.path), "--episodes", "1", "--gif", str(gif)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--gif: env=pendulum (Pendulum-v1) cannot render" in err[0]
    assert not gif.exists()


# ----------------------------------------------------------------------------- the report
def test_report_figures_show_negative_returns(tmp_path):
    from rllab3.report import figures
    from rllab3.report.build import build_report
    from rllab3.report.runs import group_runs, load_runs

    for seed in (0, 1):
        train_run(["env=pendulum", *TINY, f"seed={seed}"], tmp_path / "runs" / f"s{seed}")
    runs, skipped = load_runs([tmp_path / "runs"], progress=False)
    assert not skipped and len(runs) == 2
    groups, _ = group_runs(runs)
    returns = np.concatenate([r.rewards["return"].to_numpy() for r in runs])
    tests = np.concatenate([r.test_returns.to_numpy() for r in runs])
    assert returns.max() < 0 and tests.max() < 0
    colors = figures.colors_for(groups)
    with figures.paper_style():
        fig1 = figures.figure1(groups, colors)
        low, high = fig1.axes[0].get_ylim()
        assert low <= returns.min() and high >= returns.max() and high < 0
        assert fig1.legends[0].get_title().get_text() == "Pendulum-v1"
        assert not any(ln.get_linestyle() == "--" for ln in fig1.axes[0].lines)  # no threshold
        fig4 = figures.figure4(groups, colors)
        low, high = fig4.axes[0].get_xlim()
        assert low <= tests.min() and high >= tests.max()

    report = build_report([tmp_path / "runs"], tmp_path / "out", progress=False)
    md = report.report_md.read_text()
    assert "on Pendulum-v1" in md and "(steps)" not in md
    assert "rewards_Pendulum-v1_reinforce" in report.figures


def test_runs_of_several_envs_get_one_table_each(tmp_path):
    from rllab3.report.build import build_report

    train_run(["env=pendulum", *TINY], tmp_path / "runs" / "pendulum")
    train_run(["env=cartpole", *TINY], tmp_path / "runs" / "cartpole")
    report = build_report([tmp_path / "runs"], tmp_path / "out", progress=False, figures=False)
    names = {t.name for t in report.tables}
    assert {"results_Pendulum-v1_reinforce", "results_CartPole-v1_reinforce"} <= names
    for env in ("Pendulum-v1", "CartPole-v1"):
        results = pd.read_csv(tmp_path / "out" / f"results_{env}_reinforce.csv")
        assert results["seeds"].tolist() == [1]  # never averaged with the other env's run
    assert "### REINFORCE on Pendulum-v1" in report.report_md.read_text()


def test_results_tables_put_both_models_and_rl_zoos_number_beside_ours(tmp_path):
    from rllab3.report.build import build_report

    for seed in (0, 1):
        train_run(["env=pendulum", *TINY, f"seed={seed}"], tmp_path / "runs" / f"rf{seed}")
    ppo = ["algo=ppo", "env=pendulum", "algo.total_timesteps=256", "algo.n_steps=128"]
    train_run([*ppo, "algo.batch_size=64", "eval.episodes=2"], tmp_path / "runs" / "ppo")
    report = build_report([tmp_path / "runs"], tmp_path / "out", progress=False, figures=False)
    out = tmp_path / "out"
    rf = pd.read_csv(out / "results_Pendulum-v1_reinforce.csv").set_index("algo").loc["reinforce"]
    ppo_row = pd.read_csv(out / "results_Pendulum-v1_ppo.csv").set_index("algo").loc["ppo"]
    runs = [json.loads((tmp_path / "runs" / f"rf{s}" / "summary.json").read_text()) for s in (0, 1)]
    for which in ("best", "final"):
        want = np.mean([r["eval_by_model"][which]["return_mean"] for r in runs])
        assert rf[f"{which}_mean"] == pytest.approx(want)
        assert rf[f"{which}_ci95_low"] <= want <= rf[f"{which}_ci95_high"]
    rewards = [
        pd.read_csv(tmp_path / "runs" / f"rf{s}" / "rewards.csv")["return"].tail(100).mean()
        for s in (0, 1)
    ]
    assert rf["last100_train_mean"] == pytest.approx(np.mean(rewards)) and rf["seeds"] == 2
    assert np.isnan(rf["published_mean"])  # rl-zoo has no REINFORCE
    assert ppo_row["published_mean"] == pytest.approx(-172.225)  # rl-zoo's PPO Pendulum-v1
    assert ppo_row["published_timesteps"] == 100000
    md = report.report_md.read_text()
    assert "-172.22 ± 104.16" in md and "rl-baselines3-zoo" in md
    reinforce = md.split("### REINFORCE on Pendulum-v1", 1)[1].split("\n### ", 1)[0]
    assert "Published (rl-zoo)" not in reinforce  # a column no row has a value for is left out
