"""The search space in the grammar of Hydra's sweep overrides (as hydra-optuna-sweeper reads it):

=================================  ==================================================
override                           Optuna distribution
=================================  ==================================================
``key=choice(a, b, c)``, ``a,b,c``  categorical over the values (lists too: ``[64,64]``)
``key=range(1, 5)``                integers 1..4 in steps of 1 (``range(0, 1, 0.25)``:
                                   categorical over the floats it lists)
``key=interval(1e-4, 1e-2)``       uniform float in [a, b]
``key=int(interval(8, 64))``       uniform integer in [a, b]
``key=tag(log, interval(a, b))``   log-uniform float (or integer) in [a, b]
``key=value``                      not searched: every trial's jobs get it
=================================  ==================================================

``log`` is the only tag (:data:`TAGS`); any other is refused, as hydra-optuna-sweeper would
otherwise search the interval as plain uniform.

Optuna names each parameter by its override's key (``algo.lr``, ``baseline``: a config group
is searched by its option's name), so ``best_params`` holds dotted keys.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rllab3.config import ConfigError

_PRIMITIVE = (str, int, float, bool, type(None))
TAGS = ("log",)  # the tags a searched override may carry: tag(log, interval(a, b))


@dataclass
class Param:
    """One searched key: its distribution and, for a choice, each option's override text."""

    key: str  # as Optuna names the parameter: the override's key, without + or ++
    prefix: str  # "", "+" or "++": how the job's override adds the key
    distribution: Any
    choices: dict[Any, str] = field(default_factory=dict)  # categorical value -> override text
    grid: list[Any] | None = None  # the values a grid sampler runs (None: not finite)

    def override(self, value: Any) -> str:
        from hydra.core.override_parser.types import Override

        text = self.choices.get(value) if self.choices else None
        if text is None:
            text = Override._get_value_element_as_str(value)
        return f"{self.prefix}{self.key}={text}"


@dataclass
class SearchSpace:
    params: list[Param]
    fixed: list[str]  # overrides every job gets (the sweep's non-searched ones)

    def distributions(self) -> dict[str, Any]:
        """What ``Study.ask(fixed_distributions=...)`` samples a trial's parameters from."""
        return {p.key: p.distribution for p in self.params}

    def overrides(self, values: Mapping[str, Any]) -> list[str]:
        """A trial's job overrides: the fixed ones, then its parameters."""
        return [*self.fixed, *(p.override(values[p.key]) for p in self.params)]

    def grid(self) -> dict[str, list[Any]]:
        """The grid sampler's search space; every parameter must be finite."""
        infinite = [p.key for p in self.params if p.grid is None]
        if infinite:
            raise ConfigError(
                "hydra.sweeper.sampler",
                f"grid needs choice(...) or range(...) for every parameter; {infinite[0]} is an "
                "interval: use sampler=tpe or sampler=random, or list its values",
            )
        return {p.key: p.grid for p in self.params if p.grid is not None}

    def grid_size(self) -> int:
        size = 1
        for values in self.grid().values():
            size *= len(values)
        return size


def parse_space(lines: Iterable[str]) -> SearchSpace:
    """Hydra override lines (``hydra.sweeper.params`` first, the command line after: a later
    line for the same key replaces an earlier one) as a :class:`SearchSpace`; a line Optuna
    cannot search is a ConfigError naming its key."""
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        parsed = OverridesParser.create().parse_overrides(list(lines))
    except HydraException as err:
        raise ConfigError("hydra.sweeper.params", str(err).splitlines()[0]) from None
    by_key: dict[str, Param | str] = {}
    for override in parsed:
        key = override.get_key_element()
        prefix = "++" if override.is_force_add() else "+" if override.is_add() else ""
        key = key.lstrip("+~")
        if override.is_sweep_override():
            by_key[key] = _param(override, key, prefix)
        else:
            by_key[key] = override.input_line
    params = [p for p in by_key.values() if isinstance(p, Param)]
    fixed = [p for p in by_key.values() if isinstance(p, str)]
    return SearchSpace(params, fixed)


def _param(override: Any, key: str, prefix: str) -> Param:
    from hydra.core.override_parser.types import (
        ChoiceSweep,
        IntervalSweep,
        RangeSweep,
        Transformer,
    )
    from optuna.distributions import FloatDistribution, IntDistribution

    sweep = override.value()
    unknown = sorted(set(sweep.tags) - set(TAGS))
    if unknown:
        raise ConfigError(
            key,
            f"unknown tag {unknown[0]!r} in {override.get_value_string()}; the tags are: "
            f"{', '.join(TAGS)} (tag(log, interval(a, b)): log-uniform)",
        )
    log = "log" in sweep.tags
    if isinstance(sweep, IntervalSweep):
        start, end = sweep.start, sweep.end
        if start >= end:
            raise ConfigError(key, f"interval({start}, {end}): the low end must be below the high")
        if log and start <= 0:
            raise ConfigError(key, f"tag(log, interval({start}, {end})): needs a low end > 0")
        if isinstance(start, int) and isinstance(end, int):
            return Param(key, prefix, IntDistribution(start, end, log=log))
        return Param(key, prefix, FloatDistribution(float(start), float(end), log=log))
    if log:
        raise ConfigError(key, "tag(log, ...) is for interval(a, b) only")
    if isinstance(sweep, RangeSweep):
        values = list(sweep.range())
        if not values:
            raise ConfigError(key, f"{override.get_value_string()} is empty")
        if all(isinstance(v, int) for v in values) and sweep.step > 0:
            distribution = IntDistribution(values[0], values[-1], step=int(sweep.step))
            return Param(key, prefix, distribution, grid=values)
        # Hydra steps floats in Decimal(float) arithmetic (0.9 + 0.05 -> 0.9500000000000001)
        values = [float(f"{v:.12g}") for v in values]
        return _categorical(key, prefix, values, [repr(v) for v in values])
    assert isinstance(sweep, ChoiceSweep)
    texts = list(override.sweep_string_iterator())
    values = list(override.sweep_iterator(transformer=Transformer.identity))
    return _categorical(key, prefix, values, texts)


def _categorical(key: str, prefix: str, values: list[Any], texts: list[str]) -> Param:
    """Categorical over ``values``: Optuna keeps primitives; a list or dict option is kept as
    its override text (what the job is given either way)."""
    from optuna.distributions import CategoricalDistribution

    options = [v if isinstance(v, _PRIMITIVE) else t for v, t in zip(values, texts, strict=True)]
    if len(set(map(repr, options))) < len(options):
        raise ConfigError(key, f"the options {texts} repeat a value")
    choices = dict(zip(options, texts, strict=True))
    return Param(key, prefix, CategoricalDistribution(options), choices, grid=options)


def probe_values(param: Param) -> list[Any]:
    """The values a sweep's configs are checked with before it starts: every option of a
    choice or range (each may select a different config), an interval's two ends."""
    if param.grid is not None:
        return list(param.grid)
    d = param.distribution
    return [d.low, d.high]


def probe_jobs(space: SearchSpace, seed: int) -> list[list[str]]:
    """Job overrides that between them give every parameter each of its probe values (the
    others at their first): what pre-flight composes and validates before the study."""
    first = {p.key: probe_values(p)[0] for p in space.params}
    jobs = [[*space.overrides(first), f"seed={seed}"]]
    for p in space.params:
        for value in probe_values(p)[1:]:
            jobs.append([*space.overrides({**first, p.key: value}), f"seed={seed}"])
    return jobs


# ----------------------------------------------------------------------------- a continued study
def space_record(space: SearchSpace) -> dict[str, str]:
    """The searched parameters as the study records them: key -> Optuna's distribution JSON."""
    from optuna.distributions import distribution_to_json

    return {p.key: distribution_to_json(p.distribution) for p in space.params}


def describe(distribution: Any) -> str:
    """An Optuna distribution in the sweep grammar (how a message shows it)."""
    from optuna.distributions import CategoricalDistribution, IntDistribution

    if isinstance(distribution, CategoricalDistribution):
        return f"choice({', '.join(map(str, distribution.choices))})"
    low, high = distribution.low, distribution.high
    if isinstance(distribution, IntDistribution) and distribution.step > 1:
        return f"range({low}, {high + distribution.step}, {distribution.step})"
    text = f"interval({low}, {high})"
    if isinstance(distribution, IntDistribution):
        text = f"int({text})"
    return f"tag(log, {text})" if distribution.log else text


def space_changes(recorded: Mapping[str, str], space: SearchSpace) -> list[str]:
    """What ``space`` changes of the ``recorded`` one (:func:`space_record`), one phrase each."""
    from optuna.distributions import json_to_distribution

    now = space_record(space)
    changes = []
    for key in sorted(set(recorded) | set(now)):
        if key not in now:
            changes.append(f"{key} is no longer searched (was {_shown(recorded[key])})")
        elif key not in recorded:
            changes.append(f"{key} is new ({_shown(now[key])})")
        elif json_to_distribution(recorded[key]) != json_to_distribution(now[key]):
            changes.append(f"{key} was {_shown(recorded[key])}, now {_shown(now[key])}")
    return changes


def _shown(distribution_json: str) -> str:
    from optuna.distributions import json_to_distribution

    return describe(json_to_distribution(distribution_json))
