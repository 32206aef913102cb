"""A report table and its formats: :class:`Table` keeps the raw numbers (``data``, the CSV) apart
from their display (``cells``, the Markdown and LaTeX), so a CSV reader gets full precision and
the paper two decimals; the number formats every table shares."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd


@dataclass
class Table:
    name: str  # file stem: table1
    caption: str
    header: list[str]
    cells: list[list[str]]  # formatted, one list per row
    data: pd.DataFrame  # raw values, one row per displayed row
    align: str = ""  # LaTeX column spec, e.g. "lrr"
    notes: list[str] = field(default_factory=list)
    env: str = ""  # the env's label when the report has tables of several envs
    heading: str = ""  # the title of a table that is not numbered (default: from the name)

    @property
    def title(self) -> str:
        number = self.name.removeprefix("table").split("_", 1)[0]
        head = f"Table {number}" if number.isdigit() else (self.heading or self.name)
        return head + (f" ({self.env})" if self.env else "")

    @property
    def empty(self) -> bool:
        return not self.cells

    def to_markdown(self) -> str:
        return markdown_table(self.header, self.cells, self.align)

    def to_latex(self) -> str:
        return latex_table(self.header, self.cells, self.align, self.caption, f"tab:{self.name}")

    def write(self, out: Path) -> list[Path]:
        out = Path(out)
        paths = [out / f"{self.name}.{ext}" for ext in ("md", "csv", "tex")]
        md = f"**{self.title}.** {self.caption}\n\n"
        md += self.to_markdown() if not self.empty else "_No completed runs for this table._\n"
        for note in self.notes:
            md += f"\n{note}\n"
        paths[0].write_text(md, encoding="utf-8")
        self.data.to_csv(paths[1], index=False, float_format="%.10g")
        paths[2].write_text(self.to_latex(), encoding="utf-8")
        return paths


def table_section(table: Table, level: str, heading: str | None = None) -> list[str]:
    """report.md's lines of ``table``: a heading (its title, or ``heading``) at ``level``
    (``"##"``), the caption, the table, its notes and links to its files."""
    lines = [f"{level} {heading or table.title}", "", f"{table.caption}", ""]
    lines.append(table.to_markdown() if not table.empty else "_No completed runs._")
    lines += [*table.notes, ""]
    lines.append(
        f"Files: [{table.name}.md]({table.name}.md), [{table.name}.csv]({table.name}.csv), "
        f"[{table.name}.tex]({table.name}.tex)"
    )
    return [*lines, ""]


# ----------------------------------------------------------------------------- formatting
NA = "n/a"


def isnan(x: Any) -> bool:
    return x is None or (isinstance(x, float) and math.isnan(x))


def fmt_num(x: Any, digits: int = 2) -> str:
    if isnan(x):
        return NA
    if isinstance(x, bool):
        return str(x).lower()
    if isinstance(x, int | np.integer):
        return str(int(x))
    return f"{float(x):.{digits}f}"


def fmt_count(x: Any) -> str:
    """Timesteps / episodes: an integer when it is one (the mean of equal budgets is)."""
    if isnan(x):
        return NA
    return str(int(x)) if float(x).is_integer() else f"{float(x):.1f}"


def fmt_ci(low: float, high: float, digits: int = 2) -> str:
    return NA if isnan(low) else f"[{low:.{digits}f}, {high:.{digits}f}]"


def fmt_pm(mean: float, std: float, digits: int = 2) -> str:
    if isnan(mean):
        return NA
    return fmt_num(mean, digits) if isnan(std) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def fmt_value(v: Any) -> str:
    """A config value as it would be typed in YAML."""
    if v is None:
        return "null"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.6g}"
    if isinstance(v, tuple | list):
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    return str(v)


def markdown_table(header: list[str], rows: list[list[str]], align: str = "") -> str:
    def esc(cell: str) -> str:
        return cell.replace("|", "\\|")

    spec = {"l": ":---", "r": "---:", "c": ":---:"}
    marks = [spec.get(a, "---") for a in (align or "l" * len(header))]
    lines = ["| " + " | ".join(esc(h) for h in header) + " |", "| " + " | ".join(marks) + " |"]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


_TEX_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}
_TEX_UNICODE = {
    "±": r"$\pm$",
    "λ": r"$\lambda$",
    "τ": r"$\tau$",
    "γ": r"$\gamma$",
    "ε": r"$\varepsilon$",
    "σ": r"$\sigma$",
    "≠": r"$\neq$",
    "×": r"$\times$",
    "–": "--",
    "—": "---",
}


def tex_escape(text: str) -> str:
    out = []
    for ch in text:
        out.append(_TEX_SPECIAL.get(ch) or _TEX_UNICODE.get(ch) or ch)
    return "".join(out)


def latex_table(
    header: list[str], rows: list[list[str]], align: str, caption: str, label: str
) -> str:
    align = align or "l" * len(header)
    lines = [
        "% booktabs table generated by rllab3.report; needs \\usepackage{booktabs}",
        "\\begin{table}[t]",
        "\\centering",
        "\\small",
        f"\\caption{{{tex_escape(caption)}}}",
        f"\\label{{{label}}}",
        f"\\begin{{tabular}}{{{align}}}",
        "\\toprule",
        " & ".join(tex_escape(h) for h in header) + " \\\\",
        "\\midrule",
    ]
    if rows:
        lines += [" & ".join(tex_escape(c) for c in row) + " \\\\" for row in rows]
    else:
        lines.append(f"\\multicolumn{{{len(header)}}}{{c}}{{No completed runs.}} \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}"]
    return "\n".join(lines) + "\n"


def fmt_p(p: float) -> str:
    """A p-value: three decimals, "< 0.001" below that."""
    if isnan(p):
        return NA
    return "< 0.001" if p < 0.001 else f"{p:.3f}"


def p_text(p: float) -> str:
    """A p-value in a sentence: "p = 0.058", "p < 0.001"."""
    shown = fmt_p(p)
    return f"p {shown}" if shown.startswith("<") else f"p = {shown}"
