"""``navfusion sweep``: many missions x methods x seeds, one table (docs/results.md).

``spec`` builds the run list, ``worker`` runs one (the ``sim`` code path), ``results`` keeps the
append-only results.csv, ``run`` drives a local pool or a Dask cluster, ``report`` writes
results.md and the failures contact sheet.
"""

from navfusion.sweep.results import COLUMNS, ResultsFile, read_rows
from navfusion.sweep.run import SweepStats, default_jobs, run_sweep
from navfusion.sweep.spec import RunSpec, expand
from navfusion.sweep.worker import execute

__all__ = ["COLUMNS", "ResultsFile", "RunSpec", "SweepStats", "default_jobs", "execute",
           "expand", "read_rows", "run_sweep"]
