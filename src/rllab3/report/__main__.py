"""``python -m rllab3.report [RUN_ROOT ...] [--ablations DIR ...] [--out DIR]``: build the report
from run directories."""

from __future__ import annotations

import argparse
import signal
import sys
from pathlib import Path

from rllab3 import rundir as rd
from rllab3.messages import shorten_words

DEFAULT_ROOT = Path("outputs")
DEFAULT_OUT = "outputs/report/<experiment>"  # rllab3.report.scope.default_out


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        prog="python -m rllab3.report",
        description=(
            "Tables, figures and report.md from rllab3 run directories (single runs and "
            "multirun sweeps alike): the lab's study gets its Tables 1-4 and Figures 1-5, any "
            "other experiment a section per env and algorithm. Incomplete, failed or corrupt "
            "runs are listed as skipped."
        ),
    )
    parser.add_argument(
        "roots",
        nargs="*",
        type=Path,
        metavar="RUN_ROOT",
        help=f"directories searched for runs (default: {DEFAULT_ROOT}/)",
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help=(
            f"output directory (default: {DEFAULT_OUT}/, the experiment_name the runs share: "
            "adhoc for runs of none, all for runs of several)"
        ),
    )
    parser.add_argument(
        "--ablations",
        nargs="+",
        type=Path,
        default=[],
        metavar="DIR",
        help=(
            "directories of ablation runs (make ablations): each setting is compared with the "
            "study setting it differs from in one factor -> ablations.{md,csv,tex}"
        ),
    )
    parser.add_argument(
        "--no-figures", action="store_true", help="tables and report.md only (fast)"
    )
    bar = parser.add_mutually_exclusive_group()
    bar.add_argument("--progress", action="store_true", default=None, help="always show a bar")
    bar.add_argument("--quiet", action="store_true", help="no progress bar, only the result line")
    return parser.parse_args(argv)


def _error(message: str, status: int = 2) -> int:
    print(f"rllab3.report: error: {shorten_words(message)}", file=sys.stderr)
    return status


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    roots = args.roots or [DEFAULT_ROOT]
    missing = [r for r in [*roots, *args.ablations] if not r.is_dir()]
    if missing:
        return _error(
            "no such directory: "
            + ", ".join(str(m) for m in missing)
            + " (train first, e.g. `make reproduce QUICK=1`, or name the run directories)"
        )
    try:  # before reading every run: an output place that cannot be written is a typo
        rd.probe_writable(args.out or Path(DEFAULT_OUT).parent)
    except OSError as err:
        where = f"--out {args.out}" if args.out else f"{DEFAULT_OUT}/"
        return _error(f"{where}: cannot write the report there ({err.strerror or err})")
    from rllab3.report.build import build_report
    from rllab3.runner import StopFlag, Stopped

    progress = False if args.quiet else args.progress
    try:
        with StopFlag(announce=False).installed([signal.SIGINT, signal.SIGTERM]) as stop:
            report = build_report(
                roots,
                args.out,
                progress=progress,
                figures=not args.no_figures,
                ablations=args.ablations,
                stop=stop,
            )
    except Stopped as stopped:  # between two files: each file written is whole
        return _error(
            f"interrupted by {stopped}: stopped before {args.out or DEFAULT_OUT}/report.md was "
            "written (the files written are whole); run the report again",
            status=128 + stopped.signum,
        )
    except OSError as err:  # e.g. the disk filled up while writing
        name = err.filename or args.out or DEFAULT_OUT
        return _error(f"cannot write {name}: {err.strerror or err}", status=1)
    if not report.runs:
        print(
            f"rllab3.report: warning: no completed runs under {', '.join(map(str, roots))}",
            file=sys.stderr,
        )
    ablations = f", {len(report.cells)} ablation cells" if report.ablation_roots else ""
    print(
        f"rllab3.report: {len(report.runs)} runs in {len(report.groups)} settings{ablations}, "
        f"{len(report.skipped)} skipped -> {report.report_md}"
    )
    for s in report.skipped:
        print(f"  skipped {s.path}: {shorten_words(s.reason)}", file=sys.stderr)
    for note in report.notes:
        print(f"rllab3.report: note: {note}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
