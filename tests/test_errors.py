"""Every mistake a user can make is one ``rllab3: error:`` line, never a traceback (issue 12, 5).

Validation runs in-process (``validate`` on Hydra's compose API, ``prevalidate`` for what
``main`` does before Hydra starts); only the cases that need the real CLI start a subprocess.
"""

from __future__ import annotations

import copy
import dataclasses
import errno
import json
import os
import re
import shlex
import signal
import subprocess
import sys
import textwrap
import time
import typing
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from conftest import run_cli
from rllab3 import rundir as rd
from rllab3.algorithms.sb3_schedules import SCHEDULE
from rllab3.config import BASELINES, MAX_TEST_EPISODES, ConfigError, RunConfig, to_container
from rllab3.evaluate import main as evaluate_main
from rllab3.launch.compose import SWEPT_KEYS_ENV, conf_dir
from rllab3.launch.preflight import prevalidate
from rllab3.messages import shorten
from rllab3.registry import ALGORITHMS, validate
from rllab3.report.__main__ import main as report_main

NOT_WRITABLE = "/proc/rllab3-test"  # /proc takes no new entries, not even from root
PAYLOAD = "!!python/object/apply:os.system"


def _one_error_line(stderr: str, prefix: str = "rllab3: error: ") -> str:
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(prefix), stderr
    assert "Traceback" not in stderr
    return lines[0]


# ----------------------------------------------------------------------------- validation gaps
@pytest.mark.parametrize(
    ("overrides", "key", "allowed"),
    [
        (["seed=4294967296"], "seed", "2**32 - 1"),
        (["algo.lr=inf"], "algo.lr", "inf and nan are not allowed"),
        (["algo.policy.std=inf"], "algo.policy.std", "inf and nan are not allowed"),
        (["baseline=value", "baseline.lr=inf"], "baseline.lr", "inf and nan are not allowed"),
        (["baseline.value=nan"], "baseline.value", "a finite number"),
        (["baseline.value=inf"], "baseline.value", "a finite number"),
        (["baseline.value=-inf"], "baseline.value", "a finite number"),
        (["algo=ppo", "algo.clip_range=inf"], "algo.clip_range", "inf and nan are not allowed"),
        (["eval.episodes=100000000"], "eval.episodes", f"integer up to {MAX_TEST_EPISODES}"),
        (["env.time_limit_terminal=2"], "env.time_limit_terminal", "true or false"),
        (["overwrite=2"], "overwrite", "true or false"),
        (["overwrite=yes"], "overwrite", "true or false"),
        (["eval=3"], "eval", "a mapping of episodes, model, seed"),
    ],
)
def test_validation_gaps_are_refused(compose_cfg, overrides, key, allowed):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(overrides))
    assert err.value.key == key and allowed in str(err.value)
    assert "\n" not in str(err.value)


def test_largest_seed_and_episode_budget_are_accepted(compose_cfg):
    run = validate(compose_cfg([f"seed={2**32 - 1}", f"eval.episodes={MAX_TEST_EPISODES}"]))
    assert run.seed == 2**32 - 1 and run.eval.episodes == MAX_TEST_EPISODES


def _base_type(tp: typing.Any) -> typing.Any:
    args = [a for a in typing.get_args(tp) if a is not type(None)]
    return args[0] if typing.get_origin(tp) is not None and len(args) == 1 else tp


def _schema_fields(schema: type, prefix: str, kind: type) -> list[tuple[str, dict]]:
    """``(dotted key, metadata)`` of every ``kind`` field of ``schema``, nested ones too."""
    out = []
    hints = typing.get_type_hints(schema)
    for f in dataclasses.fields(schema):
        tp = _base_type(hints[f.name])
        key = f"{prefix}.{f.name}".strip(".")
        if dataclasses.is_dataclass(tp):
            out += _schema_fields(tp, key, kind)
        elif tp is kind or (kind is float and f.metadata.get(SCHEDULE)):  # a number or lin_<x>
            out.append((key, f.metadata))
    return out


def _every_field(kind: type) -> list[tuple[list[str], str, dict]]:
    """(overrides selecting the schema, key, metadata) of every schema of every group."""
    cases = []
    for name, entry in ALGORITHMS.items():
        select = [f"algo={name}"] + ([] if entry.uses_baseline else ["baseline=none"])
        cases += [(select, k, m) for k, m in _schema_fields(entry.schema, "algo", kind)]
    for name, schema in BASELINES.items():
        cases += [([f"baseline={name}"], k, m) for k, m in _schema_fields(schema, "baseline", kind)]
    return cases + [([], k, m) for k, m in _schema_fields(RunConfig, "", kind)]


def _case_id(value: object) -> str:
    return " ".join(value) if isinstance(value, list) else value if isinstance(value, str) else ""


FLOAT_FIELDS = _every_field(float)
BOOL_FIELDS = _every_field(bool)


def test_the_field_lists_cover_the_schemas():
    keys = {k for _, k, _ in FLOAT_FIELDS}
    assert {"algo.lr", "algo.policy.std", "baseline.value", "algo.clip_range"} <= keys
    assert "algo.learning_rate" in keys
    assert {"algo.tau", "algo.target_kl", "algo.max_grad_norm", "baseline.eps"} <= keys
    assert {"env.time_limit_terminal", "overwrite", "algo.use_sde"} <= {
        k for _, k, _ in BOOL_FIELDS
    }


@pytest.fixture(scope="module")
def composed():
    """``composed(select)``: a fresh copy of the config those overrides compose (cached)."""
    from hydra import compose, initialize_config_dir

    cache = {}

    def _get(select: list[str]):
        if tuple(select) not in cache:
            with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
                cache[tuple(select)] = compose("config", overrides=select)
        return copy.deepcopy(cache[tuple(select)])

    return _get


def _set(cfg, key: str, value) -> object:
    # force_add: a key inside a section the YAML leaves null (algo.action_noise.sigma)
    OmegaConf.update(cfg, key, value, merge=False, force_add=True)
    return cfg


@pytest.mark.parametrize(("select", "key", "metadata"), FLOAT_FIELDS, ids=_case_id)
def test_every_float_field_refuses_non_finite_values(composed, select, key, metadata):
    inf = float("inf")
    values = [float("nan"), -inf] + ([] if metadata.get("finite") is False else [inf])
    for value in values:
        with pytest.raises(ConfigError) as err:
            validate(_set(composed(select), key, value))
        assert err.value.key == key, value


@pytest.mark.parametrize("key", ["ent_coef", "target_entropy"])
def test_sac_number_or_auto_fields_refuse_non_finite_values(compose_cfg, key):
    with pytest.raises(ConfigError, match="inf and nan are not allowed") as err:
        validate(compose_cfg(["algo=sac", f"algo.{key}=inf"]))
    assert err.value.key == f"algo.{key}"


def test_nested_policy_kwargs_refuse_non_finite_values(compose_cfg):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["algo=ppo", "+algo.policy_kwargs.log_std_init=nan"]))
    assert err.value.key == "algo.policy_kwargs.log_std_init"


def test_inf_is_allowed_where_a_field_says_so(compose_cfg):
    run = validate(compose_cfg(["algo=ppo", "algo.max_grad_norm=inf"]))  # no clipping
    assert run.algo.max_grad_norm == float("inf")


@pytest.mark.parametrize(("select", "key", "metadata"), BOOL_FIELDS, ids=_case_id)
def test_every_boolean_field_takes_true_or_false_only(composed, select, key, metadata):
    for value in (2, 0, "yes", "off"):
        with pytest.raises(ConfigError, match="expected true or false") as err:
            validate(_set(composed(select), key, value))
        assert err.value.key == key, value


# ----------------------------------------------------------------------------- Hydra's messages
def _options(group: str) -> list[str]:
    return sorted(p.stem for p in (conf_dir() / group).glob("*.yaml"))


@pytest.mark.parametrize(
    ("argv", "key", "expected"),
    [
        (
            ["algo.foo=1"],
            "algo.foo",
            "algo takes: name, episodes, lr, gamma, policy, update, log_every",
        ),
        (["algo=ppo", "algo.foo=1"], "algo.foo", "algo takes: name, total_timesteps,"),
        (["foo=1"], "foo", "the config takes: algo, baseline, env, seed"),
        (["-m", "seed=0,1", "algo.foo=1"], "algo.foo", "algo takes: name, episodes"),
        (
            ["algo=ppo", "algo.policy_kwargs.ortho_init=false"],
            "algo.policy_kwargs.ortho_init",
            "add it with +algo.policy_kwargs.ortho_init=false",
        ),
    ],
)
def test_unknown_key_without_plus_names_the_section_keys(argv, key, expected, monkeypatch):
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")  # a sweep's prevalidate sets it; undone after
    with pytest.raises(ConfigError) as err:
        prevalidate(argv)
    assert err.value.key == key and expected in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("override", "group"),
    [("algo=reinforc", "algo"), ("baseline=constnt", "baseline"), ("env=pendulm", "env")],
)
def test_misspelt_option_lists_the_groups_options(override, group):
    with pytest.raises(ConfigError) as err:
        prevalidate([override])
    assert err.value.key == group
    assert str(err.value).endswith("choose one of: " + ", ".join(_options(group)))


def test_other_composition_errors_are_one_line():
    for argv in (["seed=[1,"], ["env=3"], ["baseline@foo=none"]):
        with pytest.raises(ConfigError) as err:
            prevalidate(argv)
        assert str(err.value) and "\n" not in str(err.value), argv
        assert "Config search path" not in str(err.value)


def test_a_group_given_a_number_names_the_group_and_its_options():
    with pytest.raises(ConfigError) as err:
        prevalidate(["env=3"])
    assert err.value.key == "env"
    assert str(err.value) == "env: got 3; choose one of: " + ", ".join(_options("env"))


def test_unwritable_run_dir_is_refused_before_hydra(tmp_path):
    with pytest.raises(ConfigError, match=r"cannot create /proc/rllab3-test/run") as err:
        prevalidate([f"hydra.run.dir={NOT_WRITABLE}/run"])
    assert err.value.key == "hydra.run.dir"


# ----------------------------------------------------------------------------- run directories
@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    """A small completed REINFORCE run, trained in-process (no CLI start-up)."""
    from hydra import compose, initialize_config_dir

    from rllab3.algorithms.reinforce import Reinforce
    from rllab3.runner import Runner

    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="test"):
        cfg = compose("config", overrides=["algo.episodes=10", "eval.episodes=2", "progress=off"])
    run = validate(cfg)
    rundir = rd.RunDir(tmp_path_factory.mktemp("saved") / "run")
    rundir.ensure_writable()
    config = to_container(run)
    config.pop("resume")
    rundir.write_start(config, ["test"])
    rundir.write_summary(Runner(run, rundir, Reinforce(run)).train())
    return rundir.path


@pytest.fixture
def run_copy(saved_run, tmp_path):
    import shutil

    return Path(shutil.copytree(saved_run, tmp_path / "run"))


@pytest.mark.parametrize(
    ("text", "problem"),
    [("algo: [unclosed\n", "not plain YAML"), (f'algo: {PAYLOAD} ["touch PWNED"]\n', "tag")],
)
def test_bad_config_yaml_is_one_line_for_evaluate(run_copy, capsys, text, problem):
    (run_copy / "config.yaml").write_text(text)
    assert evaluate_main([str(run_copy)]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")
    assert str(run_copy / "config.yaml") in line and problem in line and "(line " in line
    assert not (Path.cwd() / "PWNED").exists()


def test_bad_config_yaml_is_one_line_for_resume(run_copy, tmp_path):
    (run_copy / "config.yaml").write_text(f'algo: {PAYLOAD} ["touch PWNED"]\n')
    (run_copy / "summary.json").write_text('{"status": "interrupted"}')
    res = run_cli(["resume=true", f"hydra.run.dir={run_copy}"], tmp_path)
    assert res.returncode == 2
    line = _one_error_line(res.stderr)
    assert "resume=true: cannot read" in line and "python/object/apply:os.system" in line
    assert not (tmp_path / "PWNED").exists()


def test_summary_that_is_not_an_object_is_a_value_error(run_copy):
    (run_copy / "summary.json").write_text("[]")
    run = rd.RunDir(run_copy)
    with pytest.raises(ValueError, match=r"summary.json: not a JSON object \(list\)"):
        run.read_summary()
    assert run.is_completed() is False  # what cli.run and the sweep planner ask


def test_read_config_refuses_non_mappings(run_copy):
    (run_copy / "config.yaml").write_text("[1, 2]\n")
    with pytest.raises(ValueError, match=r"not a mapping \(list\)"):
        rd.RunDir(run_copy).read_config()


def _rewrite_model(path: Path, edit) -> None:
    import torch

    data = torch.load(path, weights_only=True)
    edit(data)
    torch.save(data, path)


def test_model_without_spec_is_one_line(run_copy, capsys):
    _rewrite_model(run_copy / "best_model.pt", lambda d: d.pop("spec"))
    assert evaluate_main([str(run_copy)]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")
    assert "best_model.pt: holds no policy spec" in line


def test_model_with_another_obs_dim_is_one_line(run_copy, capsys):
    from rllab3.algorithms.reinforce import Policy, save_policy

    _rewrite_model(run_copy / "final_model.pt", lambda d: d["spec"].update(obs_dim=5))
    assert evaluate_main([str(run_copy), "--model", "final"]) == 2  # spec and weights disagree
    assert "do not make a policy" in _one_error_line(capsys.readouterr().err, "rllab3.evaluate")
    other_env = Policy(5, None, 64)  # consistent in itself, but not for a 4-dim observation
    save_policy(run_copy / "best_model.pt", other_env, other_env.state_dict(), {})
    assert evaluate_main([str(run_copy)]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")
    assert "does not take env=continuous_cartpole's observations of shape (4,)" in line


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["--seed", "-5"], "argument --seed: got -5, expected an integer >= 0"),
        (["--episodes", "100000000"], f"expected an integer from 1 to {MAX_TEST_EPISODES}"),
        (["--episodes", "0"], "argument --episodes: got 0"),
    ],
)
def test_evaluate_arguments_are_one_line(saved_run, capsys, args, expected):
    with pytest.raises(SystemExit) as exit_:
        evaluate_main([str(saved_run), *args])
    assert exit_.value.code == 2
    assert expected in _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")


@pytest.mark.parametrize("where", ["proc", "file"])
def test_gif_onto_an_unwritable_place_is_one_line(saved_run, tmp_path, capsys, where):
    (tmp_path / "a_file").write_text("x")
    gif = {"proc": f"{NOT_WRITABLE}/x.gif", "file": str(tmp_path / "a_file" / "x.gif")}[where]
    assert evaluate_main([str(saved_run), "--episodes", "1", "--gif", gif]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")
    assert line.startswith(f"rllab3.evaluate: error: --gif: cannot write {gif}: ")


def test_gif_on_a_read_only_filesystem_reports_the_write_error(
    saved_run, tmp_path, capsys, monkeypatch
):
    """A read-only mount: the probe, the write and the clean-up of the temporary file all fail
    with EROFS (simulated: tests run as root, and no such mount is at hand)."""
    from PIL import Image

    def read_only(*_args, **_kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(tmp_path / ".x.tmp.gif"))

    def cleanup_fails(path, *args, **kwargs):
        raise OSError(errno.EROFS, "clean-up error", str(path))

    monkeypatch.setattr(rd, "probe_writable", lambda path: None)  # e.g. a racing remount
    monkeypatch.setattr(Image.Image, "save", read_only)
    monkeypatch.setattr(os, "unlink", cleanup_fails)
    gif = tmp_path / "x.gif"
    assert evaluate_main([str(saved_run), "--episodes", "1", "--gif", str(gif)]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.evaluate: error: ")
    assert line.endswith(f"--gif: cannot write {gif}: {os.strerror(errno.EROFS)}")


def test_atomic_path_clean_up_error_does_not_hide_the_real_one(tmp_path, monkeypatch):
    def cleanup_fails(path, *args, **kwargs):
        raise PermissionError(errno.EACCES, "clean-up error", str(path))

    monkeypatch.setattr(os, "unlink", cleanup_fails)
    with pytest.raises(OSError, match="the real error"), rd.atomic_path(tmp_path / "m.pt"):
        raise OSError(errno.EROFS, "the real error")


@pytest.mark.parametrize("where", ["file", "proc"])
def test_report_out_that_cannot_be_written_is_one_line(saved_run, tmp_path, capsys, where):
    out = {"file": tmp_path / "report.md", "proc": Path(NOT_WRITABLE)}[where]
    if where == "file":
        out.write_text("an existing file")
    assert report_main([str(saved_run.parent), "--out", str(out), "--no-figures"]) == 2
    line = _one_error_line(capsys.readouterr().err, "rllab3.report: error: ")
    assert line.startswith(f"rllab3.report: error: --out {out}: cannot write the report there")
    if where == "file":
        assert out.read_text() == "an existing file"


# ----------------------------------------------------------------------------- a full disk
# The disk fills during training: the kernel's ENOSPC comes from the CSV writer (the file that
# grows), and from then on every write fails (error.log, summary.json) unless FULL=csv.
_FULL_DISK = textwrap.dedent(
    """
    import errno, os, pathlib, sys
    from rllab3 import cli, rundir as rd  # noqa: F401

    full = False
    def enospc(path):
        return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))

    real_write, real_bytes = rd.CsvLog.write, rd.files.atomic_write_bytes
    real_text = pathlib.Path.write_text
    def write(self, row):
        global full
        full = full or (self.path.name == "rewards.csv" and row["episode"] == 5)
        if full:
            raise enospc(self.path)
        real_write(self, row)
    def atomic(path, data):
        if full:
            raise enospc(path)
        real_bytes(path, data)
    def text(self, *args, **kwargs):
        if full:
            raise enospc(self)
        return real_text(self, *args, **kwargs)

    rd.CsvLog.write = write
    if os.environ["FULL"] == "all":
        rd.files.atomic_write_bytes, pathlib.Path.write_text = atomic, text
    sys.argv = ["rllab3", *sys.argv[1:]]
    cli.main()
    """
)


@pytest.mark.parametrize("full", ["csv", "all"])
def test_full_disk_fails_the_run_with_one_line(tmp_path, full):
    res = subprocess.run(
        [sys.executable, "-c", _FULL_DISK, "algo.episodes=20", "progress=off", "hydra.run.dir=run"],
        cwd=tmp_path,
        env={**os.environ, "FULL": full},
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 1
    line = _one_error_line(res.stderr)
    assert "run failed: OSError: [Errno 28] No space left on device" in line
    run = tmp_path / "run"
    if full == "csv":
        summary = json.loads((run / "summary.json").read_text())
        assert summary["status"] == "failed" and "No space left on device" in summary["error"]
        assert "Traceback" in (run / "error.log").read_text() and "error.log" in line
    else:
        assert "no error.log written: No space left on device" in line
        assert "no summary.json written" in line and not (run / "summary.json").exists()
    assert len(rd.read_csv_rows(run / "rewards.csv")) == 5  # what was written stays


# ----------------------------------------------------------------------------- the resume hint
def test_resume_hint_is_shell_quoted(tmp_path):
    run = tmp_path / "my runs" / "run 1"
    proc = subprocess.Popen(
        [
            *(sys.executable, "-m", "rllab3", "algo.episodes=1000000", "progress=off"),
            *("checkpoint.every_episodes=1000000", f"hydra.run.dir={run}"),
        ],
        cwd=tmp_path,
        env={**os.environ, "MPLBACKEND": "Agg"},
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not (run / "rewards.csv").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=60) == 143
    hint = proc.stderr.read().split("resume with: ")[1].strip()
    assert shlex.split(hint) == ["python", "-m", "rllab3", "resume=true", f"hydra.run.dir={run}"]


@pytest.mark.parametrize(
    ("overrides", "missing", "chosen"),
    [
        (["hydra/launcher=slurm"], "hydra/launcher/submitit_slurm", "hydra/launcher=slurm"),
        (["hydra/launcher=joblib"], "hydra/launcher/joblib", "hydra/launcher=joblib"),
    ],
)
def test_a_plugin_option_without_its_extra_names_the_extra(overrides, missing, chosen):
    """Without the cluster extra Hydra finds no launcher YAML: the error says which extra."""
    from hydra.errors import MissingConfigException

    from rllab3.launch.compose import composition_error as _composition_error

    err = _composition_error(MissingConfigException("missing", missing), overrides)
    assert err.key == "hydra/launcher"
    assert str(err).startswith(f"hydra/launcher: {chosen} needs the cluster extra: make setup")


# ----------------------------------------------------------------------------- issue 28
LOOP = os.strerror(errno.ELOOP)  # "Too many levels of symbolic links"


@pytest.fixture
def symlink_loop(tmp_path):
    (tmp_path / "a").symlink_to(tmp_path / "b")
    (tmp_path / "b").symlink_to(tmp_path / "a")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    return tmp_path


@pytest.mark.parametrize(
    ("args", "key", "problem"),
    [
        (["hydra.run.dir={}/a"], "hydra.run.dir", "cannot use {}/a: " + LOOP),
        (["hydra.run.dir={}/a/x"], "hydra.run.dir", "cannot use {}/a/x: " + LOOP),
        (["resume=true", "hydra.run.dir={}/a"], "hydra.run.dir", "cannot use {}/a: " + LOOP),
        (
            ["hydra.run.dir={}/dangling/x"],
            "hydra.run.dir",
            "cannot use {0}/dangling: a symbolic link to {0}/nowhere, which does not exist",
        ),
        (
            ["-m", "seed=0,1", "hydra.sweep.dir={}/a"],
            "hydra.sweep.dir",
            "cannot create {}/a: " + LOOP,
        ),
    ],
)
def test_a_run_dir_through_a_bad_symlink_is_refused_before_hydra(symlink_loop, args, key, problem):
    with pytest.raises(ConfigError) as err:
        prevalidate([a.format(symlink_loop) for a in args])
    # each path as the message quotes it: cut past 80 characters (a long tmp path is)
    paths = re.sub(r"\{0?\}((?:/\w+)*)", lambda m: shorten(f"{symlink_loop}{m[1]}"), problem)
    assert err.value.key == key and str(err.value) == f"{key}: {paths}"


def test_a_symlink_loop_as_run_dir_is_one_line_exit_2(symlink_loop):
    res = run_cli(["algo.episodes=1", f"hydra.run.dir={symlink_loop}/a"], symlink_loop)
    assert res.returncode == 2
    line = _one_error_line(res.stderr)
    assert line == (
        f"rllab3: error: hydra.run.dir: cannot use {symlink_loop}/a: Too many levels of symbolic "
        "links"
    )


LONG = "x" * 100_000


@pytest.mark.parametrize(
    ("override", "key"),
    [
        (f"env.id={LONG}", "env.id"),
        (f"seed={LONG}", "seed"),
        (f"progress={LONG}", "progress"),
        (f"env.kwargs.foo={LONG}", "env.kwargs"),
        (f"hydra.run.dir=/proc/{LONG}", "hydra.run.dir"),
        (f"seed={'9' * 100_000}", "seed"),
        (f"env.id={LONG}:Env-v0", "env.id"),
    ],
)
def test_a_long_value_is_shortened_in_the_error(override, key, monkeypatch):
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")
    with pytest.raises(ConfigError) as err:
        prevalidate([override])
    assert err.value.key == key
    assert len(str(err.value)) < 400 and "\n" not in str(err.value), str(err.value)[:400]
    if not override.startswith("seed=9"):
        assert "... (1000" in str(err.value)  # 100002 characters with the quotes, ...


def test_shorten_and_shown():
    from rllab3.messages import shorten, shown

    assert shorten("abc") == "abc" and shown("abc") == "'abc'"
    assert shorten("y" * 81) == "y" * 80 + "... (81 characters)"
    assert shown("y" * 100) == "'" + "y" * 79 + "... (102 characters)"
    assert shown(10**5000) == f"an integer of {(10**5000).bit_length()} bits"  # no str() of it


def test_experiment_name_is_in_the_config(monkeypatch):
    from hydra import initialize_config_dir
    from hydra.core.utils import setup_globals

    from rllab3.launch.compose import compose_job

    setup_globals()
    with initialize_config_dir(str(conf_dir()), version_base="1.3", job_name="rllab3"):
        for overrides, experiment in (
            (["experiment_name=foo"], "foo"),
            (["+experiment_name=foo"], "foo"),  # as the old message advised: still works
            ([], "adhoc"),
            (["+experiment=quick"], "quick"),
            (["+experiment=quick", "experiment_name=bar"], "bar"),
        ):
            cfg = compose_job(overrides)
            assert str(cfg.hydra.sweep.dir).startswith(f"outputs/multirun/{experiment}/")
            assert cfg.experiment_name == (None if experiment == "adhoc" else experiment)
    monkeypatch.setenv(SWEPT_KEYS_ENV, "")
    assert prevalidate(["experiment_name=foo", "algo.episodes=1"]) is not None
