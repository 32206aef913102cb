"""Values quoted in messages for people: named and cut, never echoed whole.

Imports nothing of rllab3, so every module (the run directory's too) can use it.
"""

from __future__ import annotations

from typing import Any

# A value quoted in an error is cut here: a 100k-character override is named, not echoed.
SHOWN_CHARS = 80


def shorten(text: str, limit: int = SHOWN_CHARS) -> str:
    """``text``, or its first ``limit`` characters and ``... (N characters)``."""
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def shorten_words(text: str) -> str:
    """``text`` with each run of more than ``2 * SHOWN_CHARS`` characters without a space
    :func:`shorten`-ed: for messages from elsewhere that quote a value (Hydra's, an env's),
    and the last guard before a message is printed."""
    return " ".join(w if len(w) <= 2 * SHOWN_CHARS else shorten(w) for w in text.split(" "))


def shown(value: Any) -> str:
    """``repr(value)`` as an error message quotes it (:func:`shorten`)."""
    try:
        return shorten(repr(value))
    except ValueError:  # an int past Python's 4300-digit limit of int -> str
        return f"an integer of {value.bit_length()} bits"


def first_line(what: object, limit: int | None = 200) -> str:
    """The first line of a message (``what``: a text or an exception, whose type names it when
    it says nothing), cut at ``limit`` characters (None: whole): to quote another's error."""
    text = str(what).strip()
    if not text:
        return type(what).__name__ if isinstance(what, BaseException) else ""
    line = text.splitlines()[0]
    return line if limit is None or len(line) <= limit else line[: limit - 3] + "..."


EXIT_FAILED = 1  # a run failed
EXIT_BAD_CONFIG = 2  # refused before anything started: a bad value, a refused directory


def error_exit(message: str, status: int = EXIT_BAD_CONFIG) -> None:
    """One line on stderr, ``rllab3: error: ...``, and exit with ``status``."""
    import sys

    print(f"rllab3: error: {shorten_words(message)}", file=sys.stderr, flush=True)
    sys.exit(status)
