"""The report from run directories: ``python -m rllab3.report [RUN_ROOT ...] [--out DIR]``.

Reads every run below the roots through :mod:`rllab3.rundir`, groups them by setting and writes
``report.md`` with its tables (``.md``/``.csv``/``.tex``) and figures (PNG and PDF): for the
lab's study its Tables 1-4 and Figures 1-5, for any other experiment a section per env and
algorithm.

- :mod:`rllab3.report.runs`: discovery, checks (skipped runs and why), grouping by setting
- :mod:`rllab3.report.scope`: which runs are the lab's study, where the report goes
- :mod:`rllab3.report.stats`: bootstrap CI, IQM, moving averages, curve alignment
- :mod:`rllab3.report.tables`, :mod:`rllab3.report.hyperparameters`,
  :mod:`rllab3.report.figures`: the study's tables and figures (:mod:`rllab3.report.format`: a
  table's Markdown, CSV and LaTeX; :mod:`rllab3.report.scores`: the per-seed numbers they share)
- :mod:`rllab3.report.experiment`, :mod:`rllab3.report.experiment_figures`: any other
  experiment's sections
- ``reference.yaml``: the lab report's numbers and names, the only place they live
"""

from rllab3.report.build import Report, build_report

__all__ = ["Report", "build_report"]
