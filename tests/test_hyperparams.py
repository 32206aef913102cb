"""``hyperparams=zoo``: rl-zoo3's tuned settings from the installed package's own files, under
the user's values; and the lab's values named where they run on another env."""

from __future__ import annotations

import dataclasses
import importlib.util
from pathlib import Path

import pandas as pd
import pytest
import yaml
from hydra import initialize_config_dir
from omegaconf import OmegaConf

from conftest import run_cli
from rllab3 import hyperparams as hp
from rllab3.config import ConfigError, EnvConfig, to_container, with_added_keys
from rllab3.evaluate import main as evaluate_main
from rllab3.launch import presets
from rllab3.launch.compose import compose_job, conf_dir, run_config
from rllab3.launch.plan import changed_keys, comparable
from rllab3.launch.preflight import prevalidate
from rllab3.registry import load_run_config, validate

HAS_NORMALIZE = "normalize" in {f.name for f in dataclasses.fields(EnvConfig)}


def _zoo_entry(algo: str, entry: str) -> dict:
    """The entry as rl-zoo3's file has it, read here on its own (rl_zoo3 is not imported: its
    ``__init__`` patches gymnasium)."""
    spec = importlib.util.find_spec("rl_zoo3")
    folder = Path(next(iter(spec.submodule_search_locations))) / "hyperparams"
    return yaml.safe_load((folder / f"{algo}.yml").read_text())[entry]


def _composed(*overrides: str):
    """The composed config (preset applied) and the validated run of ``overrides``."""
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        cfg = compose_job(["progress=off", *overrides])
        return cfg, run_config(cfg)


# ----------------------------------------------------------------------------- the converter
# What the strings of these entries mean (written out, not parsed): the converter must agree.
PARSED = {
    ("dqn", "CartPole-v1"): {"policy_kwargs": {"net_arch": [256, 256]}},
    ("td3", "Pendulum-v1"): {
        "policy_kwargs": {"net_arch": [400, 300]},
        "action_noise": {"kind": "normal", "sigma": 0.1},
    },
    ("ppo", "MountainCarContinuous-v0"): {
        "policy_kwargs": {"log_std_init": -3.29, "ortho_init": False},
    },
}
PAIRS = [
    ("ppo", "CartPole-v1"),
    ("dqn", "CartPole-v1"),
    ("sac", "Pendulum-v1"),
    ("td3", "Pendulum-v1"),
    ("ppo", "MountainCarContinuous-v0"),
    ("ppo", "LunarLander-v3"),
    ("sac", "Hopper-v4"),  # what Hopper-v5 takes with hyperparams.env_id=Hopper-v4
]


@pytest.mark.parametrize(("algo", "entry"), PAIRS)
def test_the_converter_gives_the_zoo_files_values(algo, entry):
    raw = _zoo_entry(algo, entry)
    preset = hp.zoo_preset(algo, entry)
    values = preset.values["algo"]
    assert preset.source == f"rl-zoo3 {hp.zoo_version()}, rl_zoo3/hyperparams/{algo}.yml: {entry}"
    assert values.pop("total_timesteps") == int(float(raw.pop("n_timesteps")))
    for key, expected in PARSED.get((algo, entry), {}).items():
        assert values.pop(key) == expected
        raw.pop(key, None)
    raw.pop("noise_std", None), raw.pop("noise_type", None)
    normalize = raw.pop("normalize", None)
    assert preset.values.get("env", {}) == (
        {"normalize": {"obs": True, "reward": True}} if normalize else {}
    )
    assert values == raw  # every other key as the file has it, lin_ schedules as strings
    if (algo, entry) == ("ppo", "CartPole-v1"):
        assert (values["learning_rate"], values["clip_range"]) == ("lin_0.001", "lin_0.2")


def test_normalize_wrappers_and_frame_stack_become_the_env_keys_agreed():
    converted = hp.convert(
        {
            "n_timesteps": 1e4,
            "normalize": "{'norm_obs': False, 'norm_reward': True}",
            "frame_stack": 4,
            "env_wrapper": [
                "stable_baselines3.common.atari_wrappers.AtariWrapper",
                {"rl_zoo3.wrappers.FrameSkip": {"skip": 2}},
                {"sb3_contrib.common.wrappers.TimeFeatureWrapper": None},
            ],
            "env_kwargs": "dict(continuous=True)",
        },
        "ppo X-v0",
    )
    assert converted["env"] == {
        "normalize": {"obs": False, "reward": True},
        "frame_stack": 4,
        "wrappers": [
            {"name": "stable_baselines3.common.atari_wrappers.AtariWrapper", "kwargs": {}},
            {"name": "rl_zoo3.wrappers.FrameSkip", "kwargs": {"skip": 2}},
            {"name": "sb3_contrib.common.wrappers.TimeFeatureWrapper", "kwargs": {}},
        ],
        "kwargs": {"continuous": True},
    }
    assert hp.convert({"normalize": "dict(norm_obs=True, norm_reward=False)"}, "x")["env"] == {
        "normalize": {"obs": True, "reward": False}
    }
    assert hp.zoo_preset("ppo", "ALE/Pong-v5", atari=lambda: True).values["env"]["frame_stack"] == 4


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        (
            "dict(net_arch=[64, 64], activation_fn=nn.ReLU, ortho_init=False)",
            {"net_arch": [64, 64], "activation_fn": "ReLU", "ortho_init": False},
        ),
        (
            "dict(log_std_init=-2, net_arch=dict(pi=[256, 256], vf=[256, 256]), )",
            {"log_std_init": -2, "net_arch": {"pi": [256, 256], "vf": [256, 256]}},
        ),
        ("{'norm_obs': True}", {"norm_obs": True}),
        ("dict(activation_fn=th.nn.GELU)", {"activation_fn": "GELU"}),
    ],
)
def test_policy_kwargs_strings_are_parsed_not_run(text, expected):
    assert hp.parse_kwargs(text, "x") == expected


@pytest.mark.parametrize(
    "text",
    [
        "dict(optimizer_class=RMSpropTFLike)",
        "__import__('os').system('true')",
        "dict(**other)",
        "dict(net_arch=[64] * 2)",
        "dict(net_arch=[64",
    ],
)
def test_anything_else_in_a_string_is_refused_in_one_line(text):
    with pytest.raises(ConfigError) as err:
        hp.parse_kwargs(text, "a2c atari policy_kwargs")
    assert err.value.key == "hyperparams" and "\n" not in str(err.value)
    assert "a2c atari policy_kwargs" in str(err.value)


def test_every_entry_of_every_zoo_file_converts_or_is_refused_in_one_line():
    refused = {}
    for algo in hp.zoo_algos():
        for entry in hp.zoo_file(algo):
            try:
                hp.zoo_preset(algo, "-", entry)
            except ConfigError as err:
                assert "\n" not in str(err)
                refused[algo, entry] = str(err)
    # only HER (goal envs: its buffer and model classes) and A2C's TF-like RMSprop on Atari
    reasons = {
        m.split(" sets ")[-1].split(" ")[0] if " sets " in m else m for m in refused.values()
    }
    assert {r for r in reasons if "RMSpropTFLike" not in r} == {
        "model_class",
        "replay_buffer_class",
    }
    assert "RMSpropTFLike" in refused["a2c", "atari"]


@pytest.mark.parametrize(
    ("hyperparams", "key", "words"),
    [
        ({"callback": ["rl_zoo3.callbacks.ParallelTrainCallback"]}, "callback", "training"),
        ({"vec_env_wrapper": ["x.Y"]}, "vec_env_wrapper", "VecEnv wrappers"),
        ({"policy": "my_pkg.Policy"}, "policy", "policy class"),
        ({"noise_type": "uniform", "noise_std": 0.1}, "noise_type", "normal or ornstein"),
    ],
)
def test_keys_with_no_equivalent_are_named_in_one_line(hyperparams, key, words):
    with pytest.raises(ConfigError) as err:
        hp.convert(hyperparams, "sac Pendulum-v1")
    assert "sac Pendulum-v1" in str(err.value) and key in str(err.value)
    assert words in str(err.value) and "\n" not in str(err.value)


# ----------------------------------------------------------------------------- precedence
def test_the_command_line_wins_over_the_preset_and_the_preset_over_the_yaml():
    _, run = _composed(
        "algo=ppo",
        "env=cartpole",
        "hyperparams=zoo",
        "algo.learning_rate=5e-4",
        "algo.total_timesteps=300",
        "algo.policy_kwargs.net_arch=[32]",
    )
    algo = run.algo
    assert (algo.learning_rate, algo.total_timesteps) == (5e-4, 300)  # the command line's
    assert (algo.n_envs, algo.n_steps, algo.clip_range) == (8, 32, "lin_0.2")  # rl-zoo's
    assert algo.policy_kwargs == {"net_arch": [32]}  # no Tanh of conf/algo: SB3's default
    record = run.hyperparams
    assert record.overridden == ["algo.learning_rate", "algo.total_timesteps"]
    assert "learning_rate" not in record.applied["algo"]
    assert record.applied["algo"]["batch_size"] == 256
    assert (algo.eval_freq, algo.log_interval) == (10000, 1)  # rllab3's own keys: the yaml's


def test_what_the_preset_leaves_is_sb3s_default_not_the_labs():
    _, zoo = _composed("algo=sac", "env=pendulum", "hyperparams=zoo")
    _, lab = _composed("algo=sac", "env=pendulum")
    assert (zoo.algo.batch_size, zoo.algo.gradient_steps, zoo.algo.learning_rate) == (256, 1, 1e-3)
    assert (lab.algo.batch_size, lab.algo.gradient_steps, lab.algo.learning_rate) == (64, -1, 3e-4)
    assert zoo.algo.total_timesteps == 20000 and lab.algo.total_timesteps == 100000
    _, td3 = _composed(
        "algo=td3", "env=pendulum", "hyperparams=zoo", "+algo.policy_kwargs.n_critics=1"
    )
    # a key of its own inside the preset's policy_kwargs is merged, not replacing them
    assert td3.algo.policy_kwargs == {"net_arch": [400, 300], "n_critics": 1}


def test_hopper_v5_names_hopper_v4_and_takes_it_when_asked():
    with pytest.raises(ConfigError) as err:
        _composed("algo=sac", "env=gymnasium", "env.id=Hopper-v5", "hyperparams=zoo")
    assert str(err.value).startswith("hyperparams: rl-zoo3 ")
    assert "has no sac hyperparameters for Hopper-v5; its sac.yml has Hopper-v4," in str(err.value)
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        cfg = compose_job(
            [
                "algo=sac",
                "env=gymnasium",
                "env.id=Hopper-v5",
                "hyperparams=zoo",
                "hyperparams.env_id=Hopper-v4",
            ]
        )
    assert (cfg.algo.total_timesteps, cfg.algo.learning_starts, cfg.env.id) == (
        1_000_000,
        10000,
        "Hopper-v5",
    )
    assert cfg.hyperparams.source.endswith("sac.yml: Hopper-v4")


# ----------------------------------------------------------------------------- refusals
@pytest.mark.parametrize(
    ("overrides", "key", "words"),
    [
        (["hyperparams=zoo"], "hyperparams", "no hyperparameters for algo=reinforce (it has"),
        (["algo=ppo", "hyperparams=zoo"], "hyperparams", "for ContinuousCartPole-v0; its ppo.yml"),
        (["algo=ppo", "hyperparams.env_id=CartPole-v1"], "hyperparams.env_id", "hyperparams=zoo"),
        (
            ["algo=ppo", "env=pendulum", "hyperparams=zoo", "+hyperparams.source=me"],
            "hyperparams.source",
            "written by rllab3",
        ),
        (["hyperparams=zo"], "hyperparams", "choose one of: none, zoo"),
    ],
)
def test_refusals_are_one_line_before_anything_runs(overrides, key, words, tmp_path):
    with pytest.raises(ConfigError) as err:
        prevalidate([*overrides, f"hydra.run.dir={tmp_path / 'run'}"])
    assert err.value.key == key and words in str(err.value) and "\n" not in str(err.value)
    assert not (tmp_path / "run").exists()


def test_a_preset_that_normalises_needs_env_normalize():
    if HAS_NORMALIZE:  # the wrappers are in: rl-zoo's normalize reaches env.normalize
        _, run = _composed("algo=ppo", "env=mountain_car_continuous", "hyperparams=zoo")
        assert (run.env.normalize.obs, run.env.normalize.reward) == (True, True)
        return
    with pytest.raises(ConfigError) as err:
        _composed("algo=ppo", "env=mountain_car_continuous", "hyperparams=zoo")
    assert "rl-zoo3's ppo MountainCarContinuous-v0 sets env.normalize" in str(err.value)


def test_a_config_composed_without_applying_zoo_is_refused(compose_cfg):
    cfg = compose_cfg(["algo=ppo", "env=cartpole", "hyperparams=zoo"])  # Hydra's compose API
    assert cfg.hyperparams.name == "zoo" and cfg.algo.n_steps == 2048  # not applied yet
    with pytest.raises(ConfigError, match="zoo is applied as rllab3 composes a run"):
        validate(cfg)


# ----------------------------------------------------------------------------- schedules
def test_a_schedule_reaches_sb3_as_a_schedule():
    from rllab3.algorithms.sb3 import build_model, make_train_env

    _, run = _composed("algo=ppo", "env=cartpole", "hyperparams=zoo", "algo.n_envs=1")
    env = make_train_env(run.env, 1)
    model = build_model(run, env, seed=0)
    assert model.lr_schedule(1.0) == pytest.approx(1e-3)
    assert model.lr_schedule(0.25) == pytest.approx(2.5e-4)  # linear to 0, as rl-zoo3's
    assert model.clip_range(0.5) == pytest.approx(0.1)
    env.close()


@pytest.mark.parametrize(
    ("value", "words"),
    [("lin_x", "a positive number, or lin_<positive number>"), ("lin_-1", "lin_<positive")],
)
def test_a_bad_schedule_is_one_line(value, words):
    with pytest.raises(ConfigError) as err:
        _composed("algo=ppo", "env=cartpole", f"algo.learning_rate={value}")
    assert err.value.key == "algo.learning_rate" and words in str(err.value)


def test_sbx_refuses_a_schedule():
    from rllab3.algorithms.sb3_schedules import to_sb3

    assert to_sb3("lin_1e-3", "algo.learning_rate", sbx=False)(0.5) == pytest.approx(5e-4)
    with pytest.raises(ConfigError, match=r"schedules run with algo\.backend=sb3 only"):
        to_sb3("lin_1e-3", "algo.learning_rate", sbx=True)  # sbx's SAC would run it constant


# ----------------------------------------------------------------------------- the lab's values
@pytest.mark.parametrize(
    ("overrides", "named"),
    [
        (["env=cartpole"], ["baseline.value=20.0 (the constant baseline b = 20)"]),
        (  # a user's own env (the corridor): nothing learned with b = 20
            ["env=gymnasium", "env.id=rllab3_test_envs:PlaneReach-v0"],
            ["reinforce on rllab3_test_envs:PlaneReach-v0 ", "baseline.value=20.0"],
        ),
        (["env=cartpole", "baseline.value=20"], []),  # said on the command line: the user's
        (["env=cartpole", "baseline.value=3"], []),
        ([], []),  # the lab's CartPole: the lab's values are the point
        (["env=cartpole", "baseline=normalized"], []),
        (
            ["algo=sac", "env=pendulum"],
            ["algo.batch_size=64 (Table 4; SB3's default: 256)", "gradient_steps=-1"],
        ),
        (["algo=sac", "env=pendulum", "algo.batch_size=32"], ["gradient_steps=-1"]),
        (["algo=sac", "env=pendulum", "hyperparams=zoo"], []),
        (["algo=ppo", "env=pendulum"], []),  # Table 3 is SB3's defaults
    ],
)
def test_the_labs_values_on_another_env_are_named_in_one_notice(overrides, named):
    cfg, run = _composed(*overrides)
    notices = presets.lab_notices(cfg, run, conf_dir())
    assert len(notices) == (1 if named else 0)
    for words in named:
        assert words in notices[0]
    if named and "batch_size=32" in overrides:
        assert "batch_size" not in notices[0]


def test_the_notice_is_printed_by_pre_flight(tmp_path, capsys):
    prevalidate(["env=cartpole", f"hydra.run.dir={tmp_path / 'run'}"])
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rllab3: notice: reinforce on CartPole-v1 ")


def test_an_old_config_yaml_reads_as_no_preset():
    _, run = _composed()
    config = to_container(run)
    old = {k: v for k, v in config.items() if k != "hyperparams"}
    assert with_added_keys(old)["hyperparams"] == config["hyperparams"]
    assert changed_keys(comparable(old), comparable(config)) == []


# ----------------------------------------------------------------------------- the CLI
@pytest.fixture(scope="module")
def zoo_run(tmp_path_factory):
    """One tiny CLI run of PPO on CartPole-v1 with rl-zoo3's preset (a few hundred steps)."""
    out = tmp_path_factory.mktemp("zoo") / "run"
    args = ["algo=ppo", "env=cartpole", "hyperparams=zoo", "algo.total_timesteps=256"]
    result = run_cli([*args, "eval.episodes=2", f"hydra.run.dir={out}"], out.parent)
    assert result.returncode == 0, result.stderr
    return out, result


def test_a_zoo_run_records_the_preset_and_reloads_it_as_it_ran(zoo_run):
    out, result = zoo_run
    assert "rllab3: ppo on CartPole-v1 seed 0: test return" in result.stdout
    config = OmegaConf.to_container(OmegaConf.load(out / "config.yaml"))
    assert (config["algo"]["learning_rate"], config["algo"]["n_envs"]) == ("lin_0.001", 8)
    record = config["hyperparams"]
    assert (
        record["source"] == f"rl-zoo3 {hp.zoo_version()}, rl_zoo3/hyperparams/ppo.yml: CartPole-v1"
    )
    assert record["overridden"] == ["algo.total_timesteps"]
    assert record["applied"]["algo"]["clip_range"] == "lin_0.2"
    assert to_container(load_run_config(out)) == {**config, "resume": False, "trust_pickles": False}
    rewards = pd.read_csv(out / "rewards.csv")
    assert rewards["timesteps"].max() <= 256 + 8 * 32  # whole rollouts of 8 envs x 32 steps


def test_the_zoo_run_evaluates_from_its_zip(zoo_run, capsys):
    out, _ = zoo_run
    evaluate_main([str(out), "--episodes", "1"])  # the schedule rebuilt from the config
    assert "ppo best model, 1 episodes" in capsys.readouterr().out


def test_a_missing_pair_is_one_line_and_writes_nothing(tmp_path):
    out = tmp_path / "run"
    result = run_cli(
        ["algo=dqn", "env=pendulum", "hyperparams=zoo", f"hydra.run.dir={out}"], tmp_path
    )
    assert result.returncode == 2 and not out.exists()
    (line,) = result.stderr.strip().splitlines()
    assert (
        line.startswith("rllab3: error: hyperparams: rl-zoo3 ") and "no dqn hyperparameters" in line
    )


# ----------------------------------------------------------------------------- it learns (slow)
def test_dqn_on_acrobot_learns_with_zoos_settings(tmp_path):
    """The issue's finding: DQN with SB3's defaults stays at -500 on Acrobot. rl-zoo3's
    settings at a fifth of their budget (20k steps, ~2-5 min): the training returns climb."""
    out = tmp_path / "run"
    args = ["algo=dqn", "env=acrobot", "hyperparams=zoo", "algo.total_timesteps=20000"]
    result = run_cli([*args, "eval.episodes=5", f"hydra.run.dir={out}"], tmp_path, timeout=1800)
    assert result.returncode == 0, result.stderr
    returns = pd.read_csv(out / "rewards.csv")["return"]
    assert returns.iloc[:3].mean() < -300 and returns.iloc[-10:].mean() > -250
