"""Figures 1-5 in a paper's style: PNG (300 dpi) and PDF, readable at a 3.5 in column width.

Conventions shared by every figure: one colour per method (the same in every figure), the mean
over seeds as a solid line with a band of one sample std across seeds, the raw data faint under
it, a known return dashed and labelled (a CartPole's optimum, its time limit; else the env
spec's ``reward_threshold``; none if neither is known), the env named in the legend's title.
Return axes follow the data (Pendulum's -1500..0 shows); only a CartPole's, whose returns are
known to lie in [0, optimum], keep that range. Curves are computed on arrays (seeds x
episodes), and what is drawn is thinned to what a column can show, so 10000 episodes x seeds
plot in about a second.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")  # files only: no display, no GUI toolkit

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter

from rllab3.report import stats
from rllab3.report.runs import Group

COLUMN_WIDTH = 3.5  # inches: one column of a two-column paper
WINDOW = 100  # the lab's 100-episode moving average (and SB3's ep_rew_mean window)
RAW_POINTS = 1500  # drawn per-episode dots per seed
CURVE_POINTS = 800  # drawn points of a smooth curve
# Okabe-Ito: distinguishable with every common colour-vision deficiency, and in grey.
PALETTE = ("#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442", "#000000")

PAPER_RC = {
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "mathtext.fontset": "dejavuserif",
    "font.size": 7,
    "axes.titlesize": 7,
    "axes.labelsize": 7,
    "xtick.labelsize": 6,
    "ytick.labelsize": 6,
    "legend.fontsize": 6,
    "legend.frameon": False,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.linewidth": 0.6,
    "axes.grid": True,
    "grid.linewidth": 0.3,
    "grid.alpha": 0.4,
    "lines.linewidth": 1.0,
    "xtick.major.width": 0.6,
    "ytick.major.width": 0.6,
    "xtick.major.size": 2.5,
    "ytick.major.size": 2.5,
    "figure.dpi": 100,
    "savefig.dpi": 300,
    "savefig.bbox": "tight",
    "savefig.pad_inches": 0.02,
    "pdf.fonttype": 42,  # TrueType in the PDF: text stays text (searchable, editable)
    "ps.fonttype": 42,
}


@contextlib.contextmanager
def paper_style() -> Iterator[None]:
    """Every figure is drawn inside this: the one place the look is set."""
    with plt.rc_context(PAPER_RC):
        yield


def colors_for(groups: Sequence[Group]) -> dict[str, str]:
    return {g.label: PALETTE[i % len(PALETTE)] for i, g in enumerate(groups)}


def save(fig: Figure, out: Path, stem: str) -> list[Path]:
    paths = [Path(out) / f"{stem}.png", Path(out) / f"{stem}.pdf"]
    fig.savefig(paths[0])
    fig.savefig(paths[1], metadata={"CreationDate": None})  # same runs, same bytes
    plt.close(fig)
    return paths


def _grid(n: int, height: float = 1.55) -> tuple[Figure, np.ndarray]:
    ncols = 1 if n == 1 else 2
    nrows = int(np.ceil(n / ncols))
    fig, axes = plt.subplots(
        nrows, ncols, figsize=(COLUMN_WIDTH, height * nrows + 0.35), squeeze=False
    )
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, axes


def _reference_line(group: Group) -> tuple[float, str] | None:
    """(value, legend label) of the return line to draw for the group's env, if one is known."""
    from rllab3.envs import ENV_ID, return_reference

    # a group without env.id predates ids: the lab's CartPole, the only env then
    return return_reference(group.get("env.id") or ENV_ID, group.get("env.max_episode_steps"))


def _is_cartpole(group: Group) -> bool:
    from rllab3.envs import CARTPOLE_IDS

    return group.get("env.id") is None or group.get("env.id") in CARTPOLE_IDS


def _return_axis(ax: plt.Axes, groups: Sequence[Group], axis: str = "y") -> Line2D | None:
    """The known return line on ``ax`` (and a CartPole's [0, optimum] range); its legend entry."""
    refs = [r for r in (_reference_line(g) for g in groups) if r is not None]
    if not refs:
        return None
    value, label = max(refs)
    line = ax.axhline if axis == "y" else ax.axvline
    line(value, color="0.3", ls="--", lw=0.7)
    if all(_is_cartpole(g) for g in groups) and value > 0:
        (ax.set_ylim if axis == "y" else ax.set_xlim)(0, value * (1.06 if axis == "y" else 1.04))
    return Line2D([], [], color="0.3", ls="--", lw=0.7, label=label)


def _return_label(groups: Sequence[Group], text: str) -> str:
    return f"{text} (steps)" if all(_is_cartpole(g) for g in groups) else text


def env_title(groups: Sequence[Group]) -> str | None:
    """The env the groups ran on, for the legend's title (None: the groups do not say)."""
    from rllab3.report.runs import env_label

    labels = {env_label(g.setting) for g in groups}
    return labels.pop() if len(labels) == 1 else None


def _seeds_text(group: Group) -> str:
    n = len(group.runs)
    return f"{n} seed" + ("s" if n != 1 else "")


def _legend(fig: Figure, handles: list, groups: Sequence[Group], ncol: int = 2) -> None:
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=ncol,
        bbox_to_anchor=(0.5, 1.0),
        title=env_title(groups),
    )


def _history_figure(
    groups: Sequence[Group],
    colors: dict[str, str],
    column: str,
    ylabel: str,
    raw_label: str,
    frame: str,
    mark_optimum: bool,
) -> Figure:
    fig, axes = _grid(len(groups))
    reference = None
    for ax, g in zip(axes.flat, groups, strict=False):
        data = [
            getattr(r, frame)[column].to_numpy(dtype=float)
            for r in g.runs
            if getattr(r, frame) is not None
        ]
        curves = stats.stack_aligned(data)
        x = np.arange(1, curves.shape[1] + 1, dtype=float)
        color = colors[g.label]
        # every seed's per-episode values as faint dots: the within-run variance the lab's
        # plots show stays visible under the mean (an even subsample keeps its density honest,
        # where a line through 10000 noisy points is a solid block)
        for seed_curve in curves:
            raw_x, raw_y = stats.thin(x, seed_curve, max_points=RAW_POINTS)
            ax.scatter(raw_x, raw_y, s=0.6, color=color, alpha=0.18, lw=0, rasterized=True)
        mean, low, high = stats.band(stats.moving_average(curves, WINDOW))
        tx, tm, tl, th = stats.thin(x, mean, low, high, max_points=CURVE_POINTS)
        if tl is not None:
            ax.fill_between(tx, tl, th, color=_darker(color), alpha=0.3, lw=0)
        ax.plot(tx, tm, color=_darker(color), lw=1.1)
        if mark_optimum:
            reference = _return_axis(ax, [g]) or reference
        ax.set_title(f"{g.short_label} ({_seeds_text(g)})")
        ax.set_xlim(0, x[-1])
        ax.xaxis.set_major_formatter(FuncFormatter(_thousands))
    raw = Line2D([], [], marker=".", ls="", color="0.35", alpha=0.5, ms=2, label=raw_label)
    mean = Line2D([], [], color="0.2", lw=1.0, label=f"{WINDOW}-episode moving average")
    return _finish_grid(fig, axes, groups, ("Training episode", ylabel), [raw, mean], reference)


def _finish_grid(
    fig: Figure,
    axes: np.ndarray,
    groups: Sequence[Group],
    labels: tuple[str, str],
    lines: list[Any],
    reference: Any,
) -> Figure:
    """A grid of panels labelled (x on the bottom row, y on the left column), with the legend
    of ``lines``, the band over seeds and the optimum's ``reference`` line."""
    for ax in axes[-1]:
        ax.set_xlabel(labels[0])
    for ax in axes[:, 0]:
        ax.set_ylabel(labels[1])
    handles = list(lines)
    if any(len(g.runs) > 1 for g in groups):  # a band to explain (one seed: none is drawn)
        handles.append(Patch(color="0.2", alpha=0.25, lw=0, label="± 1 std across seeds"))
    if reference is not None:
        handles.append(reference)
    _legend(fig, handles, groups)
    fig.tight_layout(h_pad=0.6, w_pad=0.8)
    return fig


def _darker(color: str, factor: float = 0.7) -> tuple[float, float, float]:
    r, g, b = matplotlib.colors.to_rgb(color)
    return (r * factor, g * factor, b * factor)


def _thousands(x: float, _pos: int) -> str:
    return f"{x / 1000:g}k" if x >= 1000 else f"{x:g}"


def figure1(groups: Sequence[Group], colors: dict[str, str]) -> Figure:
    """REINFORCE reward history, one panel per baseline."""
    return _history_figure(
        groups,
        colors,
        "return",
        _return_label(groups, "Episode return"),
        "per-episode return (each seed)",
        "rewards",
        mark_optimum=True,
    )


def figure2(groups: Sequence[Group], colors: dict[str, str]) -> Figure:
    """REINFORCE loss history, one panel per baseline (each with its own scale)."""
    return _history_figure(
        groups,
        colors,
        "loss",
        "Policy loss (per update)",
        "per-update loss (each seed)",
        "losses",
        mark_optimum=False,
    )


def figure3(groups: Sequence[Group], colors: dict[str, str], evaluations: bool = False) -> Figure:
    """PPO / SAC learning curves against environment timesteps, one panel per method
    (``evaluations``: with each panel's evaluation curve, :func:`evaluation_curve`)."""
    fig, axes = _grid(len(groups))
    reference = None
    for ax, g in zip(axes.flat, groups, strict=False):
        xs = [r.rewards["timesteps"].to_numpy(dtype=float) for r in g.runs]
        ys = [
            stats.moving_average(r.rewards["return"].to_numpy(dtype=float), WINDOW) for r in g.runs
        ]
        grid, curves = stats.on_common_grid(xs, ys)
        color = colors[g.label]
        for x, y in zip(xs, ys, strict=True):
            tx, ty = stats.thin(x, y, max_points=CURVE_POINTS)
            ax.plot(tx, ty, color=color, alpha=0.3, lw=0.4)
        mean, low, high = stats.band(curves)
        if low is not None:
            ax.fill_between(grid, low, high, color=color, alpha=0.25, lw=0)
        ax.plot(grid, mean, color=color, lw=1.0)
        drawn = evaluations and evaluation_curve(ax, g, _darker(color))
        reference = _return_axis(ax, [g]) or reference
        ax.set_title(f"{g.short_label} ({_seeds_text(g)})")
        ax.set_xlim(0, max(float(x[-1]) for x in [*xs, *_evaluation_steps(g, drawn)]))
        ax.xaxis.set_major_formatter(FuncFormatter(_thousands))
    lines = [
        Line2D([], [], color="0.35", alpha=0.5, lw=0.6, label="one seed"),
        Line2D([], [], color="0.2", lw=1.0, label=f"mean over seeds ({WINDOW}-ep. avg.)"),
    ]
    if evaluations:  # two curves per panel: say which is which
        lines[1].set_label(f"training return, mean over seeds ({WINDOW}-ep. avg.)")
    if evaluations and any(_evaluation_steps(g, True) for g in groups):
        lines.append(EVALUATION_LINE)
    labels = ("Environment timesteps", _return_label(groups, "Episode return"))
    return _finish_grid(fig, axes, groups, labels, lines, reference)


EVALUATION_LINE = Line2D(
    [], [], color="0.2", lw=0.9, ls="--", marker="o", ms=2, label="evaluation during training"
)


def _evaluation_steps(group: Group, drawn: bool) -> list[np.ndarray]:
    """The timesteps of each run's evaluations (none unless ``drawn``)."""
    runs = [r for r in group.runs if r.evaluations is not None] if drawn else []
    return [r.evaluations["timesteps"].to_numpy(dtype=float) for r in runs]


def evaluation_curve(ax: plt.Axes, group: Group, color: Any) -> bool:
    """The group's evaluations during training (``evaluations.csv``: the mean return of the
    current model over deterministic episodes) on ``ax``: each seed's points faint, their mean
    over seeds dashed; False if no run of the group has any."""
    xs = _evaluation_steps(group, True)
    if not xs:
        return False
    runs = [r for r in group.runs if r.evaluations is not None]
    ys = [r.evaluations["return_mean"].to_numpy(dtype=float) for r in runs]
    for x, y in zip(xs, ys, strict=True):
        ax.plot(x, y, color=color, alpha=0.35, ls="none", marker="o", ms=1.5)
    if len(xs) == 1:
        ax.plot(xs[0], ys[0], color=color, lw=0.9, ls="--", marker="o", ms=2)
        return True
    grid, curves = stats.on_common_grid(xs, ys, points=min(300, max(len(x) for x in xs)))
    ax.plot(grid, curves.mean(axis=0), color=color, lw=0.9, ls="--", marker="o", ms=2)
    return True


def figure4(groups: Sequence[Group], colors: dict[str, str]) -> Figure:
    """Distribution of test returns per method: box over all test episodes, dots per seed."""
    n = len(groups)
    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH, 0.36 * n + 0.75))
    pos = np.arange(n)[::-1]  # first method on top
    data = [np.concatenate([r.test_returns.to_numpy(dtype=float) for r in g.runs]) for g in groups]
    box = ax.boxplot(
        data,
        positions=pos,
        orientation="horizontal",
        widths=0.55,
        patch_artist=True,
        showfliers=True,
        flierprops={"marker": ".", "markersize": 2, "alpha": 0.4},
        medianprops={"color": "0.1", "lw": 0.9},
        whiskerprops={"lw": 0.6},
        capprops={"lw": 0.6},
        boxprops={"lw": 0.6},
    )
    for patch, g in zip(box["boxes"], groups, strict=True):
        patch.set_facecolor(colors[g.label])
        patch.set_alpha(0.45)
    rng = np.random.default_rng(0)  # fixed jitter: the same runs give the same picture
    for p, g in zip(pos, groups, strict=True):
        means = np.array([float(r.test_returns.mean()) for r in g.runs])
        jitter = rng.uniform(-0.12, 0.12, size=len(means))
        ax.scatter(
            means, p + jitter, s=9, marker="D", color=colors[g.label], ec="0.1", lw=0.4, zorder=3
        )
    ax.set_yticks(pos, [g.label.replace(", ", ",\n", 1) for g in groups])
    reference = _return_axis(ax, groups, axis="x")
    ax.set_xlabel(_return_label(groups, "Test episode return"))
    ax.grid(axis="y", visible=False)
    handles = [
        Patch(facecolor="0.6", alpha=0.6, label="all test episodes (box: quartiles)"),
        Line2D([], [], marker="D", ls="", color="0.6", mec="0.1", ms=3, label="one seed's mean"),
    ]
    if reference is not None:
        handles.append(reference)
    _legend(fig, handles, groups)
    fig.tight_layout()
    return fig


def figure5(groups: Sequence[Group], colors: dict[str, str]) -> Figure:
    """Performance profiles: the fraction of seeds whose test return exceeds tau, per method,
    with a 95% bootstrap band over seeds (rliable's score distributions)."""
    scores = [np.array([float(r.test_returns.mean()) for r in g.runs]) for g in groups]
    refs = [r for r in (_reference_line(g) for g in groups) if r is not None]
    top = max([max(refs)[0]] if refs else [float(max(x.max() for x in scores))])
    bottom = min(0.0, float(min(x.min() for x in scores)))
    if top <= bottom:  # every score equal, none above 0 and no known return: a range around it
        bottom, top = bottom - max(1.0, abs(bottom) * 0.05), top + max(1.0, abs(top) * 0.05)
    taus = np.linspace(bottom, top, 401)
    fig, ax = plt.subplots(figsize=(COLUMN_WIDTH, 2.4))
    handles = []
    for g, x in zip(groups, scores, strict=True):
        profile, low, high = stats.profile_band(x, taus, stats.Resampling(reps=2000))
        color = colors[g.label]
        if low is not None:
            ax.fill_between(taus, low, high, color=color, alpha=0.15, lw=0, step="post")
        ax.step(taus, profile, where="post", color=color, lw=1.1)
        handles.append(Line2D([], [], color=color, lw=1.1, label=f"{g.label} ({_seeds_text(g)})"))
    ax.set_xlim(bottom, top)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(_return_label(groups, "Test return of the selected model τ"))
    ax.set_ylabel("Fraction of seeds > τ")
    _legend(fig, handles, groups, ncol=1)
    fig.tight_layout()
    return fig


def build_figures(
    groups: Sequence[Group],
    out: Path,
    notes: list[str] | None = None,
    suffix: str = "",
    env: str | None = None,
    not_drawn: dict[str, str] | None = None,
) -> dict[str, list[Path]]:
    """Write every figure that has runs to draw; returns {figure name: [png, pdf]}
    (``not_drawn``: filled with the figures left out though they had runs, and why).

    ``groups`` are of one env (the report splits runs of several envs, one ``suffix`` each:
    ``figure1_Pendulum-v1``, ``fig1_reward_history_Pendulum-v1.png``; ``env``: the section's
    label, the legends' title, where the id alone does not tell two sections apart). A figure
    that cannot be drawn is left out with a line in ``notes``: the tables and the other figures
    are still written.
    """
    colors = colors_for(list(groups))  # before filtering: one colour per method everywhere
    reinforce = [g for g in groups if g.algo == "reinforce" and has_rows(g, "rewards")]
    losses = [g for g in reinforce if has_rows(g, "losses") and has_loss(g)]
    others = [g for g in groups if g.algo != "reinforce" and has_rows(g, "rewards")]
    plan = (
        ("figure1", "fig1_reward_history", figure1, reinforce),
        ("figure2", "fig2_loss_history", figure2, losses),
        ("figure3", "fig3_learning_curves", figure3, others),
        ("figure4", "fig4_test_returns", figure4, list(groups)),
        ("figure5", "fig5_performance_profiles", figure5, profiled(groups, not_drawn, "figure5")),
    )
    return draw_figures(
        [(n + suffix, s + suffix, d, m) for n, s, d, m in plan], colors, out, notes, env
    )


def profiled(groups: Sequence[Group], not_drawn: dict[str, str] | None, name: str) -> list[Group]:
    """The groups a performance profile is drawn for: all of them if a method has 2 seeds or
    more (with one seed each it is a step per method, with no band: the test-return figure
    says the same), else none (and why, in ``not_drawn``)."""
    if any(len(g.runs) > 1 for g in groups):
        return list(groups)
    if groups and not_drawn is not None:
        not_drawn[name] = "a performance profile needs a method with 2 seeds or more (here: 1)"
    return []


def draw_figures(
    plan: Sequence[tuple[str, str, Any, Sequence[Group]]],
    colors: dict[str, str],
    out: Path,
    notes: list[str] | None,
    env: str | None,
) -> dict[str, list[Path]]:
    """Draw and save each (name, file stem, function, groups) with groups to draw; a figure
    that fails is a line in ``notes`` (None: raise), the others are still written."""
    written: dict[str, list[Path]] = {}
    with paper_style():
        for name, stem, draw, members in plan:
            if not members:
                continue
            try:
                fig = draw(members, colors)
                if env and fig.legends:
                    fig.legends[0].set_title(env)
                written[name] = save(fig, out, stem)
            except Exception as err:  # one broken figure must not cost the whole report
                plt.close("all")
                if notes is None:
                    raise
                notes.append(f"{name} could not be drawn: {type(err).__name__}: {err}")
    return written


def has_rows(g: Group, frame: str) -> bool:
    """Every run of the group has rows in ``frame`` (``rewards``, ``losses``)."""
    return all(getattr(r, frame) is not None and len(getattr(r, frame)) > 0 for r in g.runs)


def has_loss(g: Group) -> bool:
    return all(r.losses is not None and "loss" in r.losses.columns for r in g.runs)
