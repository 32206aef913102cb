"""benchmarks/results.md is assembled from sections, one per benchmark script.

Each script writes its own ``benchmarks/sections/<name>.md`` (only from a real, non-smoke run) and
calls :func:`assemble`, which joins the sections in a fixed order into ``results.md``. So
re-running one benchmark replaces its section and keeps the others' last measured numbers.
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent
SECTIONS = HERE / "sections"
RESULTS = HERE / "results.md"
# set-up from nothing, make bench's ratio table, then the SAC backends, the whole study, how
# cost grows, and the earlier figures the README used to quote (written by hand, no script).
ORDER = (
    "setup",
    "ratios",
    "startup",
    "vectorized",
    "sac_backends",
    "zoo",
    "study_time",
    "scaling",
    "earlier",
)


def write_section(name: str, text: str) -> Path:
    """Write section ``name`` and re-assemble results.md; returns the section's path."""
    if name not in ORDER:
        raise ValueError(f"unknown section {name!r}; expected one of {', '.join(ORDER)}")
    SECTIONS.mkdir(exist_ok=True)
    path = SECTIONS / f"{name}.md"
    path.write_text(text.rstrip() + "\n", encoding="utf-8")
    assemble()
    return path


def assemble() -> None:
    parts = [
        (SECTIONS / f"{name}.md").read_text(encoding="utf-8").rstrip()
        for name in ORDER
        if (SECTIONS / f"{name}.md").is_file()
    ]
    head = (
        "# rllab3 benchmarks\n\n"
        "<!-- assembled by benchmarks/sections.py from benchmarks/sections/*.md; "
        "each section names the command that measured it -->"
    )
    RESULTS.write_text("\n\n".join([head, *parts]) + "\n", encoding="utf-8")
