"""Parameter sweeps: many runs of one scene over dotted config keys, on dask.distributed.

A sweep file names a base scene and the settings to vary, as a cartesian
``grid`` or a list of ``points``::

    name: sod_resolution_cfl
    base: ../validation/sod.yaml        # relative to the sweep file
    grid:
      particles.spacing: [0.005, 0.0025, 0.00125]
      time.cfl: [0.1, 0.25, 0.5]
    set: {output.frames: 2}              # fixed overrides for every run
    metric: sod                          # a validation case, or "package.module:function"
    repeat: 1                            # runs of each point (timing statistics)
    max_steps: null                      # cap on steps per run

:func:`load_sweep` validates the file and every run's resolved config before
anything runs; :func:`run_sweep` runs them (a ``distributed.LocalCluster``, an
existing cluster, or serially in-process), one folder per run
(``RESULTS/NAME/<point-slug>/rep<k>/``), and keeps ``RESULTS/NAME/sweep.csv``
(one row per run, rewritten as rows arrive) and a ``row.json`` per run folder.
A run that raises is a row with status ``failed``, never dropped; a restarted
sweep reuses the rows of runs that completed or went unstable.

A point may also set the special key ``base`` (a scene file relative to the
sweep file), e.g. to sweep a 2D and a 3D scene in one table.

The package, by job: :mod:`~sphrun.sweep.schema` (the sweep file's schema
and :func:`load_sweep`), :mod:`~sphrun.sweep.points` (the grid or list of
points, folder names, labels, each point's config), :mod:`~sphrun.sweep.metrics`
(the metric a sweep measures), :mod:`~sphrun.sweep.worker` (one run, as a
worker runs it), :mod:`~sphrun.sweep.executors` (:func:`run_sweep`, serial or
on dask) and :mod:`~sphrun.sweep.table` (``sweep.csv`` and ``row.json``).
"""

from .executors import DEFAULT_RESULTS, DONE, SweepOutcome, default_workers, run_sweep
from .metrics import check_metric, resolve_metric
from .points import label, slug
from .schema import Sweep, SweepFile, SweepRun, load_sweep
from .table import COLUMNS, TIMING_COLUMNS, csv_columns, read_csv, write_csv
from .worker import PeakRSS, run_one

__all__ = [
    "COLUMNS", "DEFAULT_RESULTS", "DONE", "PeakRSS", "Sweep", "SweepFile", "SweepOutcome", "SweepRun",
    "TIMING_COLUMNS", "check_metric", "csv_columns", "default_workers", "label", "load_sweep", "read_csv",
    "resolve_metric", "run_one", "run_sweep", "slug", "write_csv",
]
