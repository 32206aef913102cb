"""Finding, checking and grouping run directories (all reading goes through ``rllab3.rundir``).

A run is used only if it is completed and every file the report reads is whole; anything else
becomes a :class:`Skipped` with a reason a person can act on. Runs are grouped by their
*setting*: every leaf of the resolved config except the keys that cannot change a result (the
seed, which is what a group averages over, and bookkeeping such as threads or progress). So two
budgets, two policy stds or two eval sizes are never averaged together; they become separate,
labelled rows.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from rllab3 import rundir as rd
from rllab3.config import NOT_A_SETTING, with_added_keys


@dataclass
class Run:
    """A completed run whose files all read cleanly."""

    rundir: rd.RunDir
    config: dict[str, Any]
    summary: dict[str, Any]
    meta: dict[str, Any] | None
    rewards: pd.DataFrame
    losses: pd.DataFrame | None
    eval: pd.DataFrame
    # SB3's model-selection evaluations during training (None: the run has none, REINFORCE)
    evaluations: pd.DataFrame | None = None

    @property
    def path(self) -> Path:
        return self.rundir.path

    @property
    def algo(self) -> str:
        return str(self.config.get("algo", {}).get("name", self.summary.get("algo")))

    @property
    def baseline(self) -> str:
        return str(self.config.get("baseline", {}).get("name", self.summary.get("baseline")))

    @property
    def seed(self) -> int:
        return int(self.config.get("seed", self.summary.get("seed", 0)))

    @property
    def setting(self) -> tuple[tuple[str, Any], ...]:
        return setting_key(self.config)

    @property
    def test_returns(self) -> pd.Series:
        return self.eval["return"]

    @property
    def finished_at(self) -> str:
        return str(self.summary.get("finished_at", ""))


@dataclass
class Skipped:
    path: Path
    reason: str


@dataclass
class Group:
    """Runs of one setting (one per seed). ``label`` is filled in by :func:`label_groups`."""

    setting: dict[str, Any]
    runs: list[Run] = field(default_factory=list)
    label: str = ""
    short_label: str = ""

    @property
    def algo(self) -> str:
        return str(self.setting.get("algo.name"))

    @property
    def baseline(self) -> str:
        return str(self.setting.get("baseline.name"))

    @property
    def seeds(self) -> list[int]:
        return [r.seed for r in self.runs]

    def get(self, key: str, default: Any = None) -> Any:
        return self.setting.get(key, default)


# ----------------------------------------------------------------------------- config helpers
def flatten(node: Any, prefix: str = "") -> dict[str, Any]:
    """``{"algo": {"policy": {"std": 5}}}`` -> ``{"algo.policy.std": 5}`` (lists kept whole)."""
    if isinstance(node, Mapping):
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flatten(value, f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(node, list):  # hashable, so a setting can key a dict
        return {prefix: tuple(_hashable(v) for v in node)}
    return {prefix: node}


def _hashable(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_hashable(v) for v in value)
    if isinstance(value, dict):
        return json.dumps(value, sort_keys=True, default=str)
    return value


def is_setting_key(key: str) -> bool:
    return not any(key == p or key.startswith(p + ".") for p in NOT_A_SETTING)


def setting_key(config: Mapping[str, Any]) -> tuple[tuple[str, Any], ...]:
    """What a run measures: its config with the keys added since filled in as it ran
    (:func:`rllab3.config.with_added_keys`), without :data:`rllab3.config.NOT_A_SETTING`."""
    items = flatten(with_added_keys(dict(config))).items()
    return tuple(sorted(((k, v) for k, v in items if is_setting_key(k)), key=lambda kv: kv[0]))


def same_value(a: Any, b: Any) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b or a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def matches(setting: Mapping[str, Any], wanted: Mapping[str, Any]) -> bool:
    """Every dotted key of ``wanted`` is in ``setting`` with an equal value."""
    return all(k in setting and same_value(setting[k], v) for k, v in wanted.items())


# ----------------------------------------------------------------------------- loading
def load_run(rundir: rd.RunDir) -> Run | Skipped:
    """Read and check one run directory; a :class:`Skipped` says what is wrong with it."""
    path = rundir.path
    try:
        summary = rundir.read_summary()
    except (OSError, ValueError) as err:  # json.JSONDecodeError is a ValueError
        return Skipped(path, f"{rd.SUMMARY} unreadable ({_short(err)})")
    if summary is None:
        return Skipped(path, f"incomplete: no {rd.SUMMARY} (still running, or killed)")
    if not isinstance(summary, dict):
        return Skipped(path, f"{rd.SUMMARY} is not a JSON object")
    status = summary.get("status")
    if status != "completed":
        if status == "failed":
            return Skipped(path, f"failed: {summary.get('error', 'no error recorded')}")
        if status == "pruned":  # a tuning trial the pruner stopped: never averaged
            done = summary.get("train_episodes", summary.get("train_timesteps", "?"))
            return Skipped(path, f"pruned by the tuning study after {done} episodes")
        if status == "interrupted":
            done = summary.get("train_episodes", summary.get("train_timesteps", "?"))
            return Skipped(path, f"interrupted after {done} episodes (resume it to finish)")
        return Skipped(path, f"status {status!r} (only completed runs are reported)")
    try:
        config = with_added_keys(rundir.read_config())  # an old run's env.id from its name
    except FileNotFoundError:
        return Skipped(path, f"no {rd.CONFIG}")
    except (OSError, ValueError, yaml.YAMLError) as err:
        return Skipped(path, f"{rd.CONFIG} unreadable ({_short(err)})")
    if not isinstance(config.get("algo"), dict) or "name" not in config["algo"]:
        return Skipped(path, f"{rd.CONFIG} has no algo.name")

    frames: dict[str, pd.DataFrame | None] = {}
    for name in (rd.REWARDS, rd.EVAL, rd.LOSSES):
        if not rundir.file(name).exists():
            if name == rd.LOSSES:
                frames[name] = None
                continue
            return Skipped(path, f"no {name}")
        try:
            frames[name] = rundir.read_frame(name, csv_size_cap(config, summary, name))
        except (OSError, ValueError) as err:
            return Skipped(path, f"{name} unreadable ({_short(err, drop=str(rundir.file(name)))})")

    rewards, evals = frames[rd.REWARDS], frames[rd.EVAL]
    assert rewards is not None and evals is not None
    problem = _contradiction(config, summary, rewards, evals, frames[rd.LOSSES])
    if problem:
        return Skipped(path, problem)
    try:
        evaluations = read_evaluations(rundir, csv_size_cap(config, summary, rd.EVALUATIONS))
    except (OSError, ValueError) as err:
        drop = str(rundir.file(rd.EVALUATIONS))
        return Skipped(path, f"{rd.EVALUATIONS} unreadable ({_short(err, drop=drop)})")
    try:
        meta = rundir.read_meta()
    except (OSError, ValueError):
        meta = None  # only used for the setup section; a run without it still counts
    return Run(rundir, config, summary, meta, rewards, frames[rd.LOSSES], evals, evaluations)


EVALUATION_COLUMNS = ("timesteps", "return_mean")  # what the evaluation curves draw


def read_evaluations(rundir: rd.RunDir, max_bytes: int) -> pd.DataFrame | None:
    """``evaluations.csv`` (None: the run wrote none, or only its header)."""
    if not rundir.file(rd.EVALUATIONS).exists():
        return None
    frame = rd.read_csv_frame(rundir.file(rd.EVALUATIONS), EVALUATION_COLUMNS, max_bytes)
    return frame if len(frame) else None


# A run directory is untrusted input: a CSV is read only up to what its rows can take (the
# summary's counts of them; every row rllab3 writes is well under MAX_ROW_BYTES), and never
# past MAX_CSV_BYTES, so one forged or corrupt file cannot take the report's memory.
MAX_ROW_BYTES = 1024
MAX_CSV_BYTES = 256 * 2**20
_ROWS_COUNTED_BY = {
    rd.REWARDS: "train_episodes",
    rd.EVAL: "eval_episodes",
    rd.EVALUATIONS: "selection_evaluations",
}


def csv_size_cap(config: Mapping[str, Any], summary: Mapping[str, Any], name: str) -> int:
    """The most bytes run CSV ``name`` can hold: a header and the rows the summary counts
    (losses.csv: a row per REINFORCE episode, per SB3 update at most one per env step)."""
    key = _ROWS_COUNTED_BY.get(name)
    if name == rd.LOSSES:
        key = "train_episodes" if _at(config, "algo.name") == "reinforce" else "train_timesteps"
    rows = summary.get(key) if key else None
    if not isinstance(rows, int) or isinstance(rows, bool) or rows < 0:
        return MAX_CSV_BYTES  # the summary's own check names what is missing
    return min(MAX_CSV_BYTES, (rows + 1) * MAX_ROW_BYTES)


# Keys the CLI copies from config.yaml into summary.json: the two must agree.
_IDENTITY = {
    "algo": "algo.name",
    "baseline": "baseline.name",
    "env": "env.name",
    "env_id": "env.id",
    "seed": "seed",
}


def _contradiction(
    config: dict[str, Any],
    summary: dict[str, Any],
    rewards: pd.DataFrame,
    evals: pd.DataFrame,
    losses: pd.DataFrame | None,
) -> str | None:
    """Why summary.json, config.yaml and the CSVs do not describe the same run (None: they do).

    A summary is only a claim: a forged or copied ``{"status": "completed"}`` must not let
    missing, short or renumbered CSVs, or another run's config, into a table.
    """
    for key, dotted in _IDENTITY.items():
        if key in summary and not same_value(summary[key], _at(config, dotted)):
            return (
                f"{rd.SUMMARY} says {key} {summary[key]!r}, {rd.CONFIG} {dotted} "
                f"{_at(config, dotted)!r}"
            )
    counts = [
        (rd.REWARDS, rewards, "episode", "train_episodes"),
        (rd.EVAL, evals, "episode", "eval_episodes"),
    ]
    if losses is not None and config["algo"]["name"] == "reinforce":  # one update per episode
        counts.append((rd.LOSSES, losses, "update", "train_episodes"))
    for name, frame, column, key in counts:
        expected = summary.get(key)
        if not isinstance(expected, int) or isinstance(expected, bool):
            return f"{rd.SUMMARY} has no {key} (a count of {name}'s rows)"
        if len(frame) != expected:
            what = "truncated" if len(frame) < expected else "does not match the summary"
            return f"{name} {what}: {len(frame)} rows, the summary says {expected}"
        gap = _first_gap(frame, column)
        if gap is not None:
            return f"{name}: line {gap + 2}: {column} is not {gap} (rows missing or repeated)"
    budget = _budget_contradiction(config, summary)
    if budget:
        return budget
    if len(evals) == 0:
        return f"{rd.EVAL} holds no test episodes"
    mean = summary.get("eval_return_mean")
    if not isinstance(mean, int | float) or not math.isclose(
        float(mean), float(evals["return"].mean()), rel_tol=1e-9, abs_tol=1e-9
    ):
        return f"{rd.SUMMARY}'s eval_return_mean {mean!r} is not the mean of {rd.EVAL}"
    return None


def _budget_contradiction(config: dict[str, Any], summary: dict[str, Any]) -> str | None:
    """A completed run trained and tested what its config.yaml asks: REINFORCE exactly
    ``algo.episodes`` episodes, SB3 at least ``algo.total_timesteps`` steps (PPO's last rollout
    may run past it), and ``eval.episodes`` test episodes."""
    algo = config["algo"]
    checks = [("eval_episodes", _at(config, "eval.episodes"), "eval.episodes", False)]
    if algo["name"] == "reinforce":
        checks.append(("train_episodes", algo.get("episodes"), "algo.episodes", False))
    elif "total_timesteps" in algo:
        checks.append(("train_timesteps", algo["total_timesteps"], "algo.total_timesteps", True))
    for key, wanted, dotted, at_least in checks:
        got = summary.get(key)
        if wanted is None or not isinstance(got, int | float):
            continue
        if (got < wanted) if at_least else (got != wanted):
            return f"{rd.SUMMARY} says {key} {got!r}, but {rd.CONFIG} asks {dotted}={wanted!r}"
    return None


def _first_gap(frame: pd.DataFrame, column: str) -> int | None:
    """The first row whose ``column`` is not its row number (None: the column is 0..n-1)."""
    if column not in frame.columns:
        return 0
    values = pd.to_numeric(frame[column], errors="coerce").to_numpy()
    wrong = (values != np.arange(len(values))).nonzero()[0]
    return int(wrong[0]) if len(wrong) else None


def _at(config: Mapping[str, Any], dotted: str) -> Any:
    node: Any = config
    for part in dotted.split("."):
        node = node.get(part) if isinstance(node, Mapping) else None
    return node


def _short(err: Exception, drop: str = "") -> str:
    text = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
    if drop and text.startswith(drop):
        text = text[len(drop) :].lstrip(": ")
    return text


def load_runs(
    roots: Iterable[Path], progress: bool | None = None, stop: Any = None
) -> tuple[list[Run], list[Skipped]]:
    """Every run below ``roots``: the usable ones and the skipped ones with their reasons
    (``stop``: a :class:`rllab3.runner.StopFlag`, checked before each run)."""
    from tqdm import tqdm

    found = rd.find_runs(*roots)
    runs: list[Run] = []
    skipped: list[Skipped] = []
    bar = tqdm(
        found, desc="reading runs", unit="run", disable=None if progress is None else not progress
    )
    for rundir in bar:
        if stop is not None:
            stop.check()
        result = load_run(rundir)
        (runs if isinstance(result, Run) else skipped).append(result)  # type: ignore[arg-type]
    return runs, skipped


# ----------------------------------------------------------------------------- grouping
def group_runs(runs: list[Run]) -> tuple[list[Group], list[Skipped]]:
    """One group per setting; a seed run twice in one setting counts once (the newest run)."""
    by_setting: dict[tuple, list[Run]] = {}
    for run in runs:
        by_setting.setdefault(run.setting, []).append(run)
    groups: list[Group] = []
    duplicates: list[Skipped] = []
    for key, members in by_setting.items():
        by_seed: dict[int, list[Run]] = {}
        for run in members:
            by_seed.setdefault(run.seed, []).append(run)
        kept = []
        for seed, same in sorted(by_seed.items()):
            same.sort(key=lambda r: (_timestamp(r.finished_at), str(r.path)))
            kept.append(same[-1])
            for older in same[:-1]:
                duplicates.append(
                    Skipped(
                        older.path,
                        f"duplicate: seed {seed} of the same setting again in {same[-1].path}"
                        " (the newer run is used)",
                    )
                )
        groups.append(Group(dict(key), kept))
    label_groups(groups)
    return groups, duplicates


def _timestamp(text: str) -> float:
    try:
        return datetime.fromisoformat(text).timestamp()
    except ValueError:
        return float("-inf")


def method_label(setting: Mapping[str, Any], labels: Mapping[str, Any]) -> str:
    """``REINFORCE, baseline b = 20`` / ``PPO`` from the reference file's label templates."""
    algo = str(setting.get("algo.name"))
    name = labels.get("algos", {}).get(algo, algo.upper())  # an SB3 class by name
    backend = setting.get("algo.backend")
    if backend not in (None, "sb3"):  # SB3 is the default: only another backend is named
        name = f"{name} ({backend})"
    if algo != "reinforce":
        return name
    return f"{name}, {baseline_label(setting, labels)}"


def baseline_label(setting: Mapping[str, Any], labels: Mapping[str, Any]) -> str:
    baseline = str(setting.get("baseline.name"))
    template = labels.get("baselines", {}).get(baseline, baseline)
    fields = {k.split(".", 1)[1]: v for k, v in setting.items() if k.startswith("baseline.")}
    try:
        return template.format(**fields)
    except (KeyError, ValueError, IndexError):
        return baseline


def label_groups(groups: list[Group], labels: Mapping[str, Any] | None = None) -> None:
    """Label each group by its method; where methods repeat, add the keys that tell them apart."""
    if labels is None:
        from rllab3.report.reference import load_reference

        labels = load_reference()["labels"]
    by_method: dict[tuple[str, str], list[Group]] = {}
    for g in groups:
        method = (method_label(g.setting, labels), baseline_label(g.setting, labels))
        by_method.setdefault(method, []).append(g)
    for (method, base), members in by_method.items():
        differing = differing_keys([g.setting for g in members])
        for g in members:
            extra = ", ".join(f"{k}={_fmt(g.setting.get(k))}" for k in differing)
            g.label = f"{method} ({extra})" if extra else method
            short = base if g.algo == "reinforce" else method
            g.short_label = f"{short} ({extra})" if extra else short


def env_label(setting: Mapping[str, Any]) -> str:
    """The env of a setting as its gymnasium id, with its kwargs: ``Pendulum-v1 (g=9.81)``."""
    env_id = setting.get("env.id") or setting.get("env.name") or "ContinuousCartPole-v0"
    kwargs = [
        f"{k.removeprefix('env.kwargs.')}={_fmt(v)}"
        for k, v in sorted(setting.items())
        if k.startswith("env.kwargs.")
    ]
    return f"{env_id} ({', '.join(kwargs)})" if kwargs else str(env_id)


def split_by_env(groups: list[Group]) -> list[tuple[str, list[Group]]]:
    """Groups of one env each (every ``env.*`` key equal), labelled; each part's groups are
    relabelled among themselves (the env is the part's, not each method's)."""
    parts: dict[tuple, list[Group]] = {}
    for g in groups:
        key = tuple((k, v) for k, v in sorted(g.setting.items()) if k.startswith("env."))
        parts.setdefault(key, []).append(g)
    labels = {key: env_label(dict(key)) for key in parts}
    for label in set(labels.values()):
        same = [key for key in parts if labels[key] == label]
        if len(same) > 1:  # one id, other env keys (a time limit): name what differs
            differing = differing_keys([dict(key) for key in same])
            for key in same:
                extra = ", ".join(f"{k}={_fmt(dict(key).get(k))}" for k in differing)
                labels[key] = f"{label}, {extra}"
    if len(parts) > 1:
        for members in parts.values():
            label_groups(members)
    return [(labels[key], members) for key, members in parts.items()]


def differing_keys(settings: list[Mapping[str, Any]]) -> list[str]:
    keys: list[str] = []
    for key in sorted(set().union(*settings)) if settings else []:
        values = [s.get(key, "<absent>") for s in settings]
        if any(not same_value(values[0], v) for v in values[1:]):
            keys.append(key)
    return keys


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return json.dumps(value) if value is None else str(value)
