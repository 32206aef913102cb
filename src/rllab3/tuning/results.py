"""A study's results in its sweep directory: ``optimization_results.yaml`` (the best trial and
one row per trial), ``best.yaml`` (the best trial as an experiment, to re-run with more seeds)
and Optuna's optimisation-history and parameter-importance plots."""

from __future__ import annotations

import math
import sys
import warnings
from collections import Counter
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rllab3 import rundir as rd

RESULTS = "optimization_results.yaml"
BEST = "best.yaml"
HISTORY_PLOT = "optimization_history.png"
IMPORTANCE_PLOT = "param_importances.png"
RUN_DIRS_ATTR = "rllab3_run_dirs"  # user attribute: the trial's run directories (sweep-relative)
SWEEP_DIR_ATTR = "rllab3_sweep_dir"  # user attribute: the sweep directory that runs the trial
HELD_OUT_SEEDS = "range(100,110)"  # best.yaml's seeds: ten never seen while tuning


def _value(value: float | None) -> float | None:
    return None if value is None or math.isnan(value) else float(value)


def trial_rows(study: Any, sweep_dir: Path | None = None) -> list[dict[str, Any]]:
    """One row per trial: number, state, value, params (dotted keys), run directories; a
    trial another sweep directory ran (a worker sharing the storage) says which, as
    ``sweep_dir``: its ``run_dirs`` are relative to that directory, not to ``sweep_dir``."""
    here = None if sweep_dir is None else str(Path(sweep_dir).absolute())
    rows = []
    for t in study.get_trials(deepcopy=False):
        row = {
            "number": t.number,
            "state": t.state.name.lower(),
            "value": _value(t.value),
            "params": dict(t.params),
            "run_dirs": list(t.user_attrs.get(RUN_DIRS_ATTR, [])),
        }
        driver = t.user_attrs.get(SWEEP_DIR_ATTR)
        if here is not None and driver is not None and driver != here:
            row["sweep_dir"] = driver
        rows.append(row)
    return rows


def _best_row(rows: list[dict[str, Any]], direction: str) -> dict[str, Any] | None:
    """The best completed row (the lowest number among equals, as Optuna's ``best_trial``)."""
    done = [r for r in rows if r["state"] == "complete" and r["value"] is not None]
    if not done:
        return None
    sign = 1 if direction == "minimize" else -1
    return min(done, key=lambda r: (sign * r["value"], r["number"]))


def write_results(study: Any, sweep_dir: Path, settings: Mapping[str, Any]) -> dict[str, Any]:
    """``optimization_results.yaml`` (rewritten after every batch: a stopped study still has
    its results so far)."""
    rows = trial_rows(study, sweep_dir)  # one snapshot: a worker sharing the storage goes on
    best = _best_row(rows, study.direction.name.lower())
    results = {
        "study_name": study.study_name,
        "direction": study.direction.name.lower(),
        "objective": settings["objective"],
        "seeds": list(settings["seeds"]),
        "n_trials": len(rows),
        "states": dict(sorted(Counter(r["state"] for r in rows).items())),
        "best_trial": None if best is None else best["number"],
        "best_value": None if best is None else best["value"],
        "best_params": {} if best is None else dict(best["params"]),
        "trials": rows,
    }
    text = rd.dump_yaml(results, sort_keys=False, default_flow_style=None)
    (sweep_dir / RESULTS).write_text(text, encoding="utf-8")
    return results


def read_results(sweep_dir: Path) -> dict[str, Any] | None:
    path = Path(sweep_dir) / RESULTS
    if not path.is_file():
        return None
    try:  # a sweep directory is untrusted input, as a run directory is: bounded, no aliases
        data = rd.read_yaml(path)
    except (OSError, ValueError) as err:
        print(
            f"rllab3: warning: {path}: unreadable ({err}); its study is not shown", file=sys.stderr
        )
        return None
    return data if isinstance(data, dict) else None


def write_best(
    summary: Mapping[str, Any],
    sweep_dir: Path,
    job_config: Mapping[str, Any],
    choices: Mapping[str, Any],
) -> Path | None:
    """``best.yaml``: an experiment that sets the best trial's (``summary``: what
    :func:`write_results` wrote) whole composed config (``job_config``: its
    ``.hydra/config.yaml``; ``choices``: its config-group options) and runs it on ten
    held-out seeds with Hydra's basic sweeper."""
    if summary["best_trial"] is None:
        return None
    from rllab3.config import NOT_COMPARED  # how a run is started, not what it computes

    config = {k: v for k, v in job_config.items() if k != "seed" and k not in NOT_COMPARED}
    config["experiment_name"] = f"{summary['study_name']}_best"
    groups = {
        g: o for g, o in choices.items() if not g.startswith("hydra") and g != "experiment" and o
    }
    defaults = [{f"override /{g}": o} for g, o in groups.items()]
    defaults += [{"override /hydra/sweeper": "basic"}, "_self_"]
    config = {
        "defaults": defaults,
        **config,
        "hydra": {"sweeper": {"params": {"seed": HELD_OUT_SEEDS}}},
    }
    header = (
        "# @package _global_\n"
        f"# The best trial ({summary['best_trial']}, value {summary['best_value']}) of study "
        f"{summary['study_name']!r} in {sweep_dir}\n"
        f"# with its parameters {summary['best_params']}, on the held-out seeds "
        f"{HELD_OUT_SEEDS}.\n"
        "# Run it (docs/guides/tuning.md): cp best.yaml experiments/<name>.yaml, then\n"
        "#   python -m rllab3 -m +experiment=<name> [algo.episodes=... for the full budget]\n"
    )
    path = sweep_dir / BEST
    path.write_text(header + rd.dump_yaml(config, sort_keys=False), encoding="utf-8")
    return path


def write_plots(study: Any, sweep_dir: Path) -> list[str]:
    """Optuna's matplotlib plots; what could not be drawn, as notes (importance needs two
    completed trials whose parameters vary; PedANOVA needs no scikit-learn)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    from optuna.visualization import matplotlib as vis

    notes = []
    plots = {
        HISTORY_PLOT: lambda: vis.plot_optimization_history(study),
        IMPORTANCE_PLOT: lambda: vis.plot_param_importances(
            study, evaluator=optuna.importance.PedAnovaImportanceEvaluator()
        ),
    }
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Optuna's ExperimentalWarning for its matplotlib plots
        for name, draw in plots.items():
            try:
                axes = draw()
                axes.figure.savefig(sweep_dir / name, dpi=100, bbox_inches="tight")
            except Exception as err:  # a plot Optuna cannot draw never costs the results
                notes.append(f"{name} not drawn: {type(err).__name__}: {err}")
            finally:
                plt.close("all")
    return notes
