"""The figures of any experiment (:mod:`rllab3.report.experiment`), in the study's figures'
style (:mod:`rllab3.report.figures`): per env and algorithm its learning curves (REINFORCE: the
reward history and the loss history against episodes; the others: the training return against
timesteps with the evaluations during training beside it), per env the test returns of every
method and, with 2 seeds or more, their performance profiles.

Files: ``rewards_<env>_reinforce``, ``losses_<env>_reinforce``, ``curves_<env>_<algo>``,
``test_returns_<env>``, ``profiles_<env>`` (``.png`` and ``.pdf``).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

from rllab3.report.experiment import EnvPart
from rllab3.report.figures import (
    colors_for,
    draw_figures,
    figure1,
    figure2,
    figure3,
    figure4,
    figure5,
    has_loss,
    has_rows,
    profiled,
)


def env_figures(part: EnvPart, out: Path, notes: list[str]) -> None:
    """Draw the part's figures into ``out`` (each keyed by its file stem): each algorithm's
    into its ``figures``, the comparison's into the part's, and the ones left out, with why,
    into the part's ``not_drawn``."""
    colors = colors_for(part.groups)  # one colour per setting in every figure of the env
    for algo in part.algos:
        stem = f"{part.slug}_{algo.algo}"
        drawable = [g for g in algo.groups if has_rows(g, "rewards")]
        if algo.algo == "reinforce":
            plan = [
                (f"rewards_{stem}", figure1, drawable),
                (f"losses_{stem}", figure2, [g for g in drawable if has_loss(g)]),
            ]
        else:
            plan = [(f"curves_{stem}", partial(figure3, evaluations=True), drawable)]
        algo.figures = draw_figures(
            [(n, n, f, m) for n, f, m in plan], colors, out, notes, part.env
        )
    profiles = f"profiles_{part.slug}"
    plan = [
        (f"test_returns_{part.slug}", figure4, part.groups),
        (profiles, figure5, profiled(part.groups, part.not_drawn, profiles)),
    ]
    part.figures = draw_figures([(n, n, f, m) for n, f, m in plan], colors, out, notes, part.env)
