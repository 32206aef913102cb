"""Shared fixtures: compose configs with Hydra's compose API, run the CLI in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from rllab3.launch.compose import conf_dir

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def compose_cfg():
    """``compose_cfg(overrides) -> DictConfig`` of ``conf/config.yaml``."""

    def _compose(overrides: list[str] | None = None, return_hydra_config: bool = False):
        with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
            return compose(
                "config", overrides=overrides or [], return_hydra_config=return_hydra_config
            )

    return _compose


def run_cli(
    args: list[str], cwd: Path, timeout: float = 600, env: dict | None = None
) -> subprocess.CompletedProcess:
    """``python -m rllab3 *args`` in ``cwd`` (progress as lines, so logs stay short)."""
    full_env = {**os.environ, "MPLBACKEND": "Agg", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "rllab3", *args],
        cwd=cwd,
        env=full_env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def cli(tmp_path):
    """Run the CLI in a temporary working directory; returns (result, tmp_path)."""

    def _run(*args: str, timeout: float = 600, env: dict | None = None):
        return run_cli(list(args), tmp_path, timeout=timeout, env=env)

    return _run


# The longest end-to-end tests (measured with `make test ARGS=--durations=90`: 15-65 s each on
# 2 cores) are marked slow here, in one list, so that `make test` stays under ten minutes;
# `make test-slow` runs them, and CI runs both.
LONG_FILES = {"tests/test_sbx.py"}  # the JAX backend: its module fixture alone trains 65 s
LONG_TESTS = {
    "tests/test_tracking.py::test_reinforce_with_mlflow_and_wandb_and_its_video",
    "tests/test_tracking.py::test_ppo_logs_the_same_keys_through_the_same_path",
    "tests/test_reliability.py::test_sigterm_in_the_test_phase_stops_and_resume_tests_again",
    "tests/test_overrides.py::test_sbx_overrides_reach_the_model",
    "tests/test_algorithms.py::test_tiny_cli_run_of_every_new_algorithm",
    "tests/test_algorithms.py::test_report_has_a_section_per_env_and_algorithm",
    "tests/test_reliability.py::test_sigkill_three_times_then_resume_is_identical_to_uninterrupted",
    "tests/test_reliability.py::test_completed_run_is_not_overwritten_unless_asked",
    "tests/test_reliability.py::test_sigterm_stops_cleanly_and_resumes",
    "tests/test_reliability.py::test_corrupt_checkpoint_is_a_clear_error",
    "tests/test_group.py::test_a_mixed_sweep_groups_reinforce_and_runs_ppo_alone",
    "tests/test_optuna_sweeper.py::test_an_rdb_storage_holds_the_study_and_the_same_command_continues_it",
    "tests/test_experiments.py::test_envs_is_seventeen_cells_times_five_seeds_on_their_envs",
    "tests/test_experiments.py::test_reinforce_cells_of_study_and_quick_compose_with_their_budgets",
    "tests/test_experiments.py::test_every_job_of_every_experiment_validates",
    "tests/test_experiments.py::test_table1_is_reinforce_baselines_times_twenty_seeds",
    "tests/test_experiments.py::test_each_ablation_differs_from_the_study_in_exactly_its_factor",
    "tests/test_cli.py::test_same_seed_same_csvs_other_seed_differs",
    "tests/test_cli.py::test_tensorboard_uses_the_same_tags_for_reinforce_and_ppo",
    "tests/test_rundir_safety.py::test_resume_checks_the_csvs_and_the_budget_against_the_checkpoint",
    "tests/test_sb3.py::test_interrupt_checkpoints_and_resume_completes",
    "tests/test_sb3.py::test_training_is_exactly_plain_sb3",
    "tests/test_sweeps.py::test_rerunning_a_sweep_runs_only_what_is_missing",
    "tests/test_sweeps.py::test_submitit_local_runs_a_two_job_sweep",
    "tests/test_sweeps.py::test_a_failed_job_is_recorded_and_the_others_finish",
    "tests/test_sweeps.py::test_an_experiment_file_selects_the_launcher",
    "tests/test_sweeps.py::test_completed_run_of_another_config_is_not_replaced",
    "tests/test_sweeps.py::test_unfinished_job_resumes_from_its_checkpoint",
    "tests/test_sweeps.py::test_joblib_runs_a_four_job_sweep_two_at_a_time",
    "tests/test_tracking.py::test_a_sweeps_jobs_share_a_group",
    "tests/test_tracking.py::test_jobs_starting_together_on_a_new_store_all_get_their_runs",
    "tests/test_sb3.py::test_a_fresh_ppo_run_builds_one_model_and_validates_once",
    "tests/test_experiments.py::test_study_is_the_union_of_table1_and_table2",
    "tests/test_wrappers.py::test_ppo_with_a_cnn_policy_trains_on_pong_and_reevaluates",
    "tests/test_hyperparams.py::test_dqn_on_acrobot_learns_with_zoos_settings",
    # sb3-contrib: one module fixture trains and resumes each of the seven through the CLI
    "tests/test_contrib.py::test_tiny_cli_run_of_each_algorithm",
    "tests/test_contrib.py::test_evaluate_reproduces_the_runs_test",
    "tests/test_contrib.py::test_resume_continues_from_the_checkpoint",
    "tests/test_contrib.py::test_report_over_the_runs",
}


def _uses_a_module_fixture(item: pytest.Item) -> bool:
    defs = getattr(item, "_fixtureinfo", None)
    if defs is None:
        return False
    return any(d.scope == "module" for ds in defs.name2fixturedefs.values() for d in ds)


@pytest.hookimpl(tryfirst=True)  # before `-m "not slow"` deselects
def pytest_collection_modifyitems(config, items):
    for item in items:
        name = item.nodeid.split("[")[0]
        if {item.nodeid, name} & LONG_TESTS or name.split("::")[0] in LONG_FILES:
            item.add_marker(pytest.mark.slow)
        # `make test` distributes with --dist loadgroup: the tests that share a module
        # fixture (a few CLI runs each) go to one worker, which runs the fixture once; with
        # plain load balancing each worker ran it again (test_sb3's tiny runs: 36 s twice).
        if _uses_a_module_fixture(item):
            item.add_marker(pytest.mark.xdist_group(name.split("::")[0]))
