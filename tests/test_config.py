"""Every config group composes (Hydra's compose API) and validates; bad values are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from rllab3.algorithms.reinforce_config import ReinforceConfig
from rllab3.config import ConfigError, ConstantBaselineConfig, EnvConfig
from rllab3.launch.compose import conf_dir
from rllab3.registry import ALGORITHMS, validate

GROUPS = ("algo", "baseline", "env")


def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


def test_defaults_are_the_lab(compose_cfg):
    run = validate(compose_cfg())
    assert isinstance(run.algo, ReinforceConfig)
    assert (run.algo.episodes, run.algo.lr, run.algo.gamma) == (10000, 5e-3, 0.98)
    assert (run.algo.policy.std, run.algo.policy.squash.value) == (5.0, "none")
    assert (run.algo.policy.hidden_size, run.algo.policy.init.value) == (64, "normal")
    assert isinstance(run.baseline, ConstantBaselineConfig) and run.baseline.value == 20.0
    assert run.env.name == "continuous_cartpole" and run.env.time_limit_terminal
    assert (run.seed, run.eval.episodes, run.eval.model.value) == (0, 100, "best")


@pytest.mark.parametrize("group", GROUPS)
def test_every_option_of_every_group_composes_and_validates(compose_cfg, group):
    options = _options(group)
    assert options, f"conf/{group} is empty"
    for option in options:
        overrides = [f"{group}={option}"]
        if group == "algo" and option != "reinforce":
            overrides.append("baseline=none")
        if group == "env" and option == "gymnasium":  # the generic option: any id
            overrides.append("env.id=Acrobot-v1")
        if group == "env" and option == "atari":  # a CnnPolicy on 4 stacked frames: SB3's
            overrides += ["algo=ppo", "baseline=none"]
        if group == "algo" and not ALGORITHMS[option].continuous_actions:
            # DQN: discrete actions only; MaskablePPO: and action masks
            overrides.append("env=masked_choice" if option == "maskable_ppo" else "env=cartpole")
        run = validate(compose_cfg(overrides))
        assert getattr(run, group).name == option


def test_every_env_option_writes_every_env_key(compose_cfg):
    # Hydra refuses an override of a key the option's YAML lacks ("use +env.normalize.obs"),
    # so each env option writes every key of the env schema, the wrappers' among them.
    fields = {f.name for f in dataclasses.fields(EnvConfig)}
    for option in _options("env"):
        extra = ["env.id=Pendulum-v1"] if option == "gymnasium" else []
        composed = compose_cfg([f"env={option}", *extra, "algo=ppo"]).env
        assert fields <= set(composed.keys()), (option, fields - set(composed.keys()))


def test_report_text_std_is_one_override_away(compose_cfg):
    run = validate(compose_cfg(["algo.policy.std=2.23606797749979", "algo.policy.squash=tanh"]))
    assert run.algo.policy.std == pytest.approx(5**0.5)
    assert run.algo.policy.squash.value == "tanh"


@pytest.mark.parametrize(
    ("override", "key", "allowed"),
    [
        ("algo.episodes=-3", "algo.episodes", "positive integer"),
        ("algo.policy.std=0", "algo.policy.std", "positive number"),
        ("seed=abc", "seed", "an integer"),
        ("baseline.value=foo", "baseline.value", "a number"),
        ("algo.policy.squash=sigmoid", "algo.policy.squash", "one of none, tanh"),
        ("algo.gamma=1.5", "algo.gamma", "[0, 1]"),
        ("eval.model=worst", "eval.model", "one of best, final"),
        ("eval.episodes=0", "eval.episodes", "positive integer"),
        ("+algo.bogus=1", "algo.bogus", "unknown key"),
    ],
)
def test_bad_values_name_key_and_allowed(compose_cfg, override, key, allowed):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg([override]))
    assert err.value.key == key
    assert allowed in str(err.value)
    assert "\n" not in str(err.value)


def test_time_limit_terminal_on_a_gymnasium_env_ends_as_terminated(compose_cfg):
    from rllab3.envs import make_env

    for terminal, ending in ((True, (True, False)), (False, (False, True))):
        overrides = ["env=cartpole", "env.max_episode_steps=5"]
        run = validate(compose_cfg([*overrides, f"env.time_limit_terminal={terminal}"]))
        env = make_env(run.env)
        env.reset(seed=0)
        steps = [env.step(t % 2)[2:4] for t in range(5)]  # 5 steps cannot drop the pole
        assert steps[:4] == [(False, False)] * 4 and steps[4] == ending


def test_experiment_configs_travel_with_conf():
    # conf/experiment links to the top-level experiments/ folder (the wheel copies it).
    assert (conf_dir() / "experiment").resolve() == (
        Path(conf_dir()).parent / "experiments"
    ).resolve()
