"""The vocabulary of config validation: the error every check raises, field metadata (a range
check with the words that say what is allowed; a key's role), and a type in words. Every schema
(core's, each algorithm's) says what it allows in these terms, so messages read alike."""

from __future__ import annotations

import enum
import re
import types
import typing
from collections.abc import Callable
from typing import Any


class ConfigError(ValueError):
    """A bad config value: ``key`` and a human sentence saying what is allowed."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}" if key else message)
        self.key = key


# numpy's legacy global seeding (np.random.seed, SB3's set_random_seed) takes 32-bit seeds only.
MAX_SEED = 2**32 - 1
# The test holds every episode in memory at once (the batched CartPole) or runs them one by one
# (other envs): 1000 times the study's 100 takes seconds to minutes, more is a typo.
MAX_TEST_EPISODES = 100_000

# Field metadata ROLE: what a key is to a run's numbers, when it is not part of what they are.
ROLE, HOW_STARTED, RECORDING, SEEDING = "role", "how started", "recording", "seeding"

_WORDS = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}


def in_words(tp: Any) -> str:
    """A type as an error message says what is allowed: ``an integer``, ``one of a, b``."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return " or ".join(in_words(a) for a in args) + " (or null)"
    if isinstance(tp, type) and issubclass(tp, enum.Enum):
        return "one of " + ", ".join(m.value for m in tp)
    return _WORDS.get(tp, getattr(tp, "__name__", str(tp)))


def check(predicate: Callable[[Any], bool], allowed: str, finite: bool = True) -> dict[str, Any]:
    """Field metadata: ``predicate(value)`` must hold; ``allowed`` says what is allowed.

    Every number in a field (nested ones too) must be finite unless ``finite=False``; the
    predicate then sees inf and nan itself.
    """
    return {"check": (predicate, allowed), "finite": finite}


def positive(kind: str = "number") -> dict[str, Any]:
    return check(lambda v: v > 0, f"a positive {kind}")


def optional_positive() -> dict[str, Any]:
    return check(lambda v: v > 0, "a positive number (or null)")


def positive_above_one() -> dict[str, Any]:
    return check(lambda v: v > 1, "an integer > 1")


def minus_one_or_positive() -> dict[str, Any]:
    return check(lambda v: v == -1 or v > 0, "-1 or a positive integer")


def non_negative(kind: str = "integer") -> dict[str, Any]:
    return check(lambda v: v >= 0, f"a non-negative {kind}")


def seed_range() -> dict[str, Any]:
    return check(lambda v: 0 <= v <= MAX_SEED, "an integer in [0, 2**32 - 1] (numpy's seeds)")


def episode_count() -> dict[str, Any]:
    return check(
        lambda v: 0 < v <= MAX_TEST_EPISODES, f"a positive integer up to {MAX_TEST_EPISODES}"
    )


def in_unit_interval(closed_right: bool = True) -> dict[str, Any]:
    if closed_right:
        return check(lambda v: 0.0 <= v <= 1.0, "a number in [0, 1]")
    return check(lambda v: 0.0 <= v < 1.0, "a number in [0, 1)")


def is_auto_or_non_negative(v: Any) -> bool:
    """SB3's ``ent_coef``: ``auto``, ``auto_<initial value>``, or a number >= 0."""
    if isinstance(v, str):
        return re.fullmatch(r"auto(_\d+(\.\d*)?([eE][-+]?\d+)?)?", v) is not None
    return isinstance(v, int | float) and not isinstance(v, bool) and v >= 0


def is_auto_or_number(v: Any) -> bool:
    return v == "auto" or (isinstance(v, int | float) and not isinstance(v, bool))


def is_train_freq(v: Any) -> bool:
    """SB3's ``train_freq``: a positive integer, or ``[n, step|episode]``."""
    if isinstance(v, int) and not isinstance(v, bool):
        return v > 0
    return (
        isinstance(v, list | tuple)
        and len(v) == 2
        and isinstance(v[0], int)
        and not isinstance(v[0], bool)
        and v[0] > 0
        and v[1] in ("step", "episode")
    )
