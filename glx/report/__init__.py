"""A sweep's runs as the paper's figures and tables.

    python -m glx.report SWEEP_DIR [--out DIR] [--mark ITERATION:TEXT]
                         [--format png,pdf,svg] [--dpi N] [--band iqr|std|sem] [--no-plots]

Reads every job under ``SWEEP_DIR`` through ``glx.outputs`` (never rebuilding a
system) and writes, per system, under ``--out`` (default ``SWEEP_DIR``; in
``<out>/<system>/`` when the sweep holds several systems):

* ``report.md``: the jobs, the final-iteration tables (mean ± std over seeds) and
  the running times per run (the paper's Table 2);
* ``final.csv`` (one row per group, metric and dimension), ``curves.csv`` (the
  same per iteration), ``times.csv``;
* figures like the paper's Figs. 2-15: ``onestep_rmse``, ``onestep_mape``,
  ``longterm_rmse``, ``longterm_mape`` (a panel per state dimension, in state
  order), ``exploration_ratio`` and ``entropy_sum``, in each ``--format``.

``summary.json`` holds every system's groups. The package's parts: ``sweep``
(loading and grouping), ``tables`` (tables and CSVs), ``figures`` (one function per
kind of figure, ``FIGURES`` the list the report draws), ``document`` (``report.md``,
``write_report``). The notebook ``notebooks/reproduce_figures.ipynb`` uses the same
functions (``load_sweep``, ``write_report``).
"""

from glx.report.document import system_dir, write_report
from glx.report.figures import FIGURES, FigureOptions
from glx.report.sweep import Group, Job, Sweep, job, load_sweep
from glx.report.tables import TITLES, in_loop_seconds

__all__ = ["FIGURES", "TITLES", "FigureOptions", "Group", "Job", "Sweep", "in_loop_seconds",
           "job", "load_sweep", "system_dir", "write_report"]
