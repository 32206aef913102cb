"""Build the whole report: read runs, write their tables, figures and ``report.md``.

The runs of the lab's study (:mod:`rllab3.report.scope`) get the study's Tables 1-4, Figures
1-5, the lab report's numbers and "What drives the lab's numbers"; every other run a section per
env and algorithm (:mod:`rllab3.report.experiment`). Runs of different envs are never in one
table or figure panel, and a table or figure is written only when it has runs to show.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

from rllab3.envs import ENV_ID, LAB_IDS
from rllab3.report.ablations import Cell, ablation_table, match_cells
from rllab3.report.experiment import EnvPart, env_parts, part_markdown, slug
from rllab3.report.findings import findings_section
from rllab3.report.format import Table, fmt_value, table_section
from rllab3.report.reference import load_reference
from rllab3.report.runs import Group, Run, Skipped, group_runs, load_runs, split_by_env
from rllab3.report.scope import default_out, split_study
from rllab3.report.tables import build_tables
from rllab3.report.tuning import tuning_tables

FIGURE_CAPTIONS = {
    "figure1": (
        "REINFORCE reward history per baseline: per-episode training return of each seed "
        "(faint dots, an even subsample), its 100-episode moving average (mean over seeds, "
        "band: ± 1 std across seeds) and the 500-step optimum (dashed)."
    ),
    "figure2": (
        "REINFORCE loss history per baseline (loss of each episode's update; same conventions "
        "as Figure 1, each panel on its own scale)."
    ),
    "figure3": (
        "PPO and SAC learning curves: 100-episode moving average of the training episode "
        "return against environment timesteps; faint: each seed, solid: mean over seeds on a "
        "common timestep grid, band: ± 1 std across seeds."
    ),
    "figure4": (
        "Distribution of test returns per method (not in the lab report): box over every test "
        "episode of every seed (whiskers 1.5 IQR), diamonds: each seed's mean test return."
    ),
    "figure5": (
        "Performance profiles (not in the lab report): the fraction of seeds whose test return "
        "(the selected model's mean over its test episodes) exceeds τ, per method; band: 95% "
        "percentile-bootstrap CI over seeds (rliable's score distributions). A curve above "
        "another over every τ dominates it."
    ),
}


@dataclass
class EnvSection:
    """The tables and figures of one env's runs (``suffix``: of their files, "" if one env)."""

    env: str
    groups: list[Group]
    suffix: str = ""
    tables: list[Table] = field(default_factory=list)
    figures: dict[str, list[Path]] = field(default_factory=dict)
    not_drawn: dict[str, str] = field(default_factory=dict)  # figure name -> why not


@dataclass
class Report:
    out: Path
    roots: list[Path]
    runs: list[Run]
    groups: list[Group]
    skipped: list[Skipped]
    sections: list[EnvSection] = field(default_factory=list)  # the lab's study, per env
    experiment: list[EnvPart] = field(default_factory=list)  # every other run, per env
    notes: list[str] = field(default_factory=list)
    no_figures: bool = False
    ablation_roots: list[Path] = field(default_factory=list)
    ablations: Table | None = None  # the ablations table (with ablation runs)
    cells: list[Cell] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)  # "What drives the lab's numbers"
    tuning: list[Table] = field(default_factory=list)  # a trials table per tuning study

    @property
    def report_md(self) -> Path:
        return self.out / "report.md"

    @property
    def lab_groups(self) -> list[Group]:
        return [g for section in self.sections for g in section.groups]

    @property
    def tables(self) -> list[Table]:
        lab = [t for section in self.sections for t in section.tables]
        return lab + [t for part in self.experiment for t in part.all_tables]

    @property
    def figures(self) -> dict[str, list[Path]]:
        found = {k: v for section in self.sections for k, v in section.figures.items()}
        for part in self.experiment:
            found |= part.figures
            for algo in part.algos:
                found |= algo.figures
        return found


def order_groups(groups: list[Group], reference: Mapping[str, Any]) -> list[Group]:
    """Table order: REINFORCE by the study's baseline order, then the others by algo order."""
    algos = list(reference["labels"]["algos"])
    baselines = list(reference["labels"]["baselines"])

    def rank(g: Group) -> tuple:
        a = algos.index(g.algo) if g.algo in algos else len(algos)
        b = baselines.index(g.baseline) if g.baseline in baselines else len(baselines)
        return (a, b if g.algo == "reinforce" else 0, g.label)

    return sorted(groups, key=rank)


def build_report(
    roots: Iterable[Path | str],
    out: Path | str | None = None,
    progress: bool | None = None,
    figures: bool = True,
    ablations: Iterable[Path | str] = (),
    stop: Any = None,
) -> Report:
    """Read every run below ``roots`` and write the report into ``out``.

    ``stop`` (a :class:`rllab3.runner.StopFlag`) is checked between runs read and files
    written: a stop request raises ``Stopped`` there, every file written so far whole and
    ``report.md`` (written last) not written.

    ``out``: None writes into ``outputs/report/<experiment>/``, the experiment the runs share
    (:func:`rllab3.report.scope.default_out`). ``progress``: a bar over the runs (None: only
    on a terminal). ``figures=False`` writes the tables and report.md only (much faster:
    drawing is most of the time). ``ablations``: roots of ablation runs (``make ablations``),
    each compared with the study setting it differs from in one factor
    (``ablations.{md,csv,tex}``); they never enter the study's tables.
    """
    roots = [Path(r) for r in roots]
    reference = load_reference()
    check = stop.check if stop is not None else lambda: None
    runs, skipped = load_runs(roots, progress=progress, stop=stop)
    out = default_out(runs) if out is None else Path(out)
    out.mkdir(parents=True, exist_ok=True)
    parts = []
    for members in split_study(runs, reference):  # the lab's study, then the others
        groups, duplicates = group_runs(members)
        skipped += duplicates
        parts.append(order_groups(groups, reference))
    lab, others = parts
    used = {id(r) for g in lab + others for r in g.runs}
    runs = [r for r in runs if id(r) in used]
    report = Report(out, roots, runs, lab + others, sorted(skipped, key=lambda s: str(s.path)))
    report.no_figures = not figures
    report.notes += consistency_notes(runs)
    report.sections = env_sections(lab)
    for section in report.sections:
        write_lab_section(report, section, reference, check)
    report.experiment = env_parts(others, reference)
    for part in report.experiment:
        write_part(report, part, check)
    report.ablation_roots = [Path(r) for r in ablations]
    if report.ablation_roots:
        add_ablations(report, progress)
    report.tuning = tuning_tables(roots)
    for table in report.tuning:
        check()
        table.write(out)
    lab = [section for section in report.sections if section.env in LAB_IDS]  # its own env
    if lab:
        report.findings = findings_section(lab[0].groups, report.cells, reference)
    check()
    report.report_md.write_text(render_markdown(report), encoding="utf-8")
    return report


def write_lab_section(
    report: Report, section: EnvSection, reference: Mapping[str, Any], check: Any
) -> None:
    """The study's tables of one env that have runs, and its figures."""
    tables = build_tables(section.groups, reference, section.env, section.suffix)
    section.tables = [t for t in tables if not t.empty]
    for table in section.tables:
        check()
        table.write(report.out)
    if not report.no_figures:
        check()
        from rllab3.report.figures import build_figures  # matplotlib only when drawing

        section.figures = build_figures(
            section.groups,
            report.out,
            report.notes,
            section.suffix,
            section.env,
            not_drawn=section.not_drawn,
        )


def write_part(report: Report, part: EnvPart, check: Any) -> None:
    """The tables and figures of one env's runs outside the lab's study."""
    for table in part.all_tables:
        check()
        table.write(report.out)
    if not report.no_figures:
        check()
        from rllab3.report.experiment_figures import env_figures  # matplotlib: when drawing

        env_figures(part, report.out, report.notes)


def add_ablations(report: Report, progress: bool | None) -> None:
    """Read the ablation runs, pair each setting with its study setting, write the table."""
    runs, skipped = load_runs(report.ablation_roots, progress=progress)
    groups, duplicates = group_runs(runs)
    report.skipped = sorted([*report.skipped, *skipped, *duplicates], key=lambda s: str(s.path))
    report.cells, notes = match_cells(report.lab_groups, groups)
    report.notes += notes
    report.ablations = ablation_table(report.cells)
    report.ablations.write(report.out)


def env_sections(groups: list[Group]) -> list[EnvSection]:
    """One section per env of the lab's study (none without its runs)."""
    parts = split_by_env(groups)
    if len(parts) == 1:
        return [EnvSection(parts[0][0], parts[0][1])]
    return [EnvSection(env, members, "_" + slug(env)) for env, members in parts]


def consistency_notes(runs: list[Run]) -> list[str]:
    """Warnings that do not stop a run from counting (the tables use eval.csv)."""
    notes = []
    for run in runs:
        expected = run.summary.get("eval_return_mean")
        got = float(run.test_returns.mean())
        if isinstance(expected, int | float) and abs(got - expected) > 1e-6 * max(1, abs(got)):
            notes.append(
                f"`{run.path}`: eval.csv mean {got:.4f} differs from summary.json's "
                f"eval_return_mean {expected:.4f}; the tables use eval.csv."
            )
    return notes


# ----------------------------------------------------------------------------- report.md
def _distinct(values: Iterable[Any]) -> list[Any]:
    out: list[Any] = []
    for v in values:
        if v not in out:
            out.append(v)
    return out


def _machine_line(machine: Mapping[str, Any]) -> str:
    parts = [
        str(machine.get("processor") or machine.get("machine") or "?"),
        f"{machine.get('cpu_count', '?')} logical CPUs",
        str(machine.get("platform", "?")),
        f"Python {machine.get('python', '?')}",
    ]
    host = machine.get("hostname")
    return ", ".join(parts) + (f" (host `{host}`)" if host else "")


def _timespan(runs: list[Run]) -> str | None:
    starts, ends = [], []
    for r in runs:
        for text, bucket in (
            ((r.meta or {}).get("started_at"), starts),
            (r.summary.get("finished_at"), ends),
        ):
            try:
                bucket.append(datetime.fromisoformat(str(text)))
            except ValueError:
                continue
    if not starts or not ends:
        return None
    first, last = min(starts), max(ends)
    hours = (last - first).total_seconds() / 3600
    return (
        f"first run started {first.isoformat(timespec='seconds')}, last finished "
        f"{last.isoformat(timespec='seconds')} ({hours:.2f} h wall clock)"
    )


def setup_section(report: Report) -> list[str]:
    runs, groups = report.runs, report.groups
    lines = ["## Setup", ""]
    lines.append(
        f"Read {len(runs) + len(report.skipped)} run directories under "
        + ", ".join(f"`{r}`" for r in report.roots)
        + f": {len(runs)} used in {len(groups)} settings, {len(report.skipped)} skipped"
        + (" (listed at the end)." if report.skipped else ".")
    )
    lines.append("")
    env_of = {id(g): s.env for s in [*report.sections, *report.experiment] for g in s.groups}
    several = len(set(env_of.values())) > 1 or bool(report.experiment)
    if groups:
        lines += [
            "| Setting | " + ("Env | " if several else "") + "Seeds | Budget | Test episodes"
            " | Found in |",
            "| :--- | " + (":--- | " if several else "") + ":--- | ---: | ---: | :--- |",
        ]
        for g in groups:
            budget = (
                f"{g.get('algo.episodes')} episodes"
                if g.get("algo.episodes") is not None
                else _budget_text(g)
            )
            dirs = _distinct(str(r.path.parent) for r in g.runs)
            env = f"{env_of.get(id(g), '?')} | " if several else ""
            lines.append(
                f"| {g.label} | {env}{' '.join(map(str, g.seeds))} | {budget} | "
                f"{g.get('eval.episodes')} | {', '.join(f'`{d}`' for d in dirs)} |"
            )
        lines.append("")
        total = sum(float(r.summary.get("train_time_s") or 0.0) for r in runs)
        lines.append(f"- Training time, summed over runs: {total / 3600:.2f} h ({total:.0f} s).")
        span = _timespan(runs)
        if span:
            lines.append(f"- Time span: {span}.")
    lines += _provenance_lines(runs)
    lines.append(
        "- Statistics: one score per seed (its mean test return); std across seeds is the "
        "sample std; 95% CIs are percentile bootstraps over seeds (10000 resamples, fixed "
        "seed); IQM is scipy's 25% trimmed mean over seeds. Runs whose configs differ in "
        "anything but the seed and bookkeeping are never averaged together."
    )
    return lines


def _provenance_lines(runs: list[Run]) -> list[str]:
    """Where the runs ran: machines, package versions and code commits, each with its count."""
    lines = []
    metas = [r.meta for r in runs if r.meta]
    machines = Counter(_machine_line(m.get("machine", {})) for m in metas)
    for machine, n in machines.items():
        lines.append(f"- Machine ({n} runs): {machine}.")
    packages = Counter(
        ", ".join(f"{k} {v}" for k, v in sorted((m.get("packages") or {}).items())) for m in metas
    )
    for pkgs, n in packages.items():
        lines.append(f"- Packages ({n} runs): {pkgs}.")
    commits = Counter(
        f"{(m.get('git') or {}).get('commit') or 'not a git checkout'}"
        + (" (uncommitted changes)" if (m.get("git") or {}).get("dirty") else "")
        for m in metas
    )
    for commit, n in commits.items():
        lines.append(f"- Code ({n} runs): `{commit}`.")
    if len(metas) < len(runs):
        lines.append(f"- {len(runs) - len(metas)} runs have no readable meta.json.")
    return lines


def _budget_text(g: Group) -> str:
    for key, value in g.setting.items():
        if key.startswith("algo.") and key.endswith("total_timesteps"):
            return f"{fmt_value(value)} timesteps"
    return "?"


def _algorithms(report: Report) -> str:
    """The algorithms of the report's runs, as the title names them."""
    names = list(
        dict.fromkeys(
            g.algo.upper() if g.algo != "reinforce" else "REINFORCE" for g in report.groups
        )
    )
    if len(names) < 2:
        return "".join(names) or "no runs"
    return ", ".join(names[:-1]) + " and " + names[-1]


def render_markdown(report: Report) -> str:
    envs = [part.env for part in [*report.sections, *report.experiment]]
    on = "the continuous CartPole" if envs == [ENV_ID] else ", ".join(envs) or "no env"
    beside = (
        "; the lab report's numbers (`rllab3/report/reference.yaml`) are shown beside ours"
        if report.sections
        else ""
    )
    lines = [
        f"# rllab3 report: {_algorithms(report)} on {on}",
        "",
        "Generated by `python -m rllab3.report "
        + " ".join(str(r) for r in [*report.roots, *_ablations_option(report)])
        + f" --out {report.out}` from the run directories alone{beside}.",
        "",
    ]
    lines += setup_section(report)
    lines.append("")
    if not report.groups:
        lines += ["_No completed runs: no tables or figures._", ""]
    lines += lab_markdown(report)
    for part in report.experiment:
        lines += part_markdown(part, report.no_figures)
    for table in report.tuning:
        lines += table_section(table, "##")
    return "\n".join(lines + skipped_section(report)).rstrip() + "\n"


def lab_markdown(report: Report) -> list[str]:
    """The lab's study: its sections, findings and ablations (under a heading of their own
    when other runs share the report)."""
    lines = []
    level = "##"
    if report.sections and report.experiment:
        lines += ["## The lab's study", ""]
        level = "###"
    several = len(report.sections) > 1
    for section in report.sections:
        if several:
            lines += [f"{level} {section.env}", ""]
        lines += section_markdown(report, section, level + "#" if several else level)
    lines += report.findings
    if report.ablations is not None:
        lines += table_section(report.ablations, "##")
    return lines


def _ablations_option(report: Report) -> list[str]:
    return ["--ablations", *map(str, report.ablation_roots)] if report.ablation_roots else []


def section_markdown(report: Report, section: EnvSection, level: str) -> list[str]:
    """One env's tables and figures (``level``: their headings' Markdown level)."""
    lines: list[str] = []
    for table in section.tables:
        lines += table_section(table, level)
    for name, caption in FIGURE_CAPTIONS.items():
        number = name.removeprefix("figure")
        title = f"Figure {number}" + (f" ({section.env})" if section.suffix else "")
        paths = section.figures.get(name + section.suffix)
        why = "--no-figures" if report.no_figures else section.not_drawn.get(name)
        if not paths and why:
            lines += [f"{level} {title}", "", f"_Not drawn: {why}._", ""]
        if not paths:  # nothing to draw: no runs of the figure's kind
            continue
        png, pdf = paths
        lines += [
            f"{level} {title}",
            "",
            f"![{title}]({png.name})",
            "",
            f"**{title}.** {caption} ([PDF]({pdf.name}))",
            "",
        ]
    return lines


def skipped_section(report: Report) -> list[str]:
    lines: list[str] = []
    lines += ["## Skipped runs", ""]
    if report.skipped:
        lines += ["| Run directory | Reason |", "| :--- | :--- |"]
        for s in report.skipped:
            reason = s.reason.replace("|", "\\|").replace("\n", " ")
            lines.append(f"| `{s.path}` | {reason} |")
    else:
        lines.append("None: every run directory found was complete and readable.")
    if report.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in report.notes]
    return lines
