"""The study's report from run directories: ``python -m rllab3.report [RUN_ROOT ...] [--out DIR]``.

Reads every run below the roots through :mod:`rllab3.rundir`, groups them by setting and writes
Tables 1-4 (``tableN.md``/``.csv``/``.tex``), Figures 1-5 (PNG and PDF) and ``report.md``.

- :mod:`rllab3.report.runs`: discovery, checks (skipped runs and why), grouping by setting
- :mod:`rllab3.report.stats`: bootstrap CI, IQM, moving averages, curve alignment
- :mod:`rllab3.report.tables`, :mod:`rllab3.report.hyperparameters`,
  :mod:`rllab3.report.figures`: the tables and figures (:mod:`rllab3.report.format`: a table's
  Markdown, CSV and LaTeX; :mod:`rllab3.report.scores`: the per-seed numbers they share)
- ``reference.yaml``: the lab report's numbers and names, the only place they live
"""

from rllab3.report.build import Report, build_report

__all__ = ["Report", "build_report"]
