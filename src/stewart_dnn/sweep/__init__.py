"""Parameter sweeps on Dask: sweep files, cells, execution, the results table.

A sweep file (TOML, reference in ``docs/sweeps.md``) names a base scenario, fixed overrides
(``[set]``) and axes (``[axes]``); the axes are combined (``product`` or ``zip``) into cells.
Every cell is checked before any work starts (:func:`load_spec`, :meth:`SweepSpec.cells`),
gets a stable id from its parameters (a hash of the base scenario's text, ``[set]`` and the
cell's axis values) and, for Monte Carlo axes, a seed derived from the sweep's seed and the
sample index. :func:`run_sweep` sends chunks of cells to a ``dask.distributed`` cluster (a
``LocalCluster`` unless given a scheduler address), writes one parquet file per finished
chunk to ``OUT/parts/`` as results arrive, and at the end one table, ``results.parquet`` and
``results.csv``, plus ``summary.md`` and figures. ``--resume`` reads the parts and skips the
cells they hold; a task on a lost worker is recomputed by Dask and rows are de-duplicated by
``cell_id``, so no cell is lost or counted twice. :func:`load` reads the table back.

Modules, one concern each: :mod:`.spec` (sweep files, axes, cells), :mod:`.run` (Dask
fan-out, chunks, resume, lost tasks, progress), :mod:`.table` (the results table),
:mod:`.summary` (``summary.md`` and figures).

Needs the ``sweep`` extra (``dask[distributed]``, ``pandas``, ``pyarrow``); parsing and
validating sweep files does not (the extra's packages are imported where they are used).
"""

# ``X as X``: a name of the module before its split into a package, kept reachable as
# ``stewart_dnn.sweep.X`` but not in ``__all__`` (the tests drive the fan-out directly).
from .run import LP_CHECKS as LP_CHECKS
from .run import SERIES_BUDGET as SERIES_BUDGET
from .run import ProgressBar, run_chunk, run_sweep
from .spec import FEASIBLE_ERROR_M as FEASIBLE_ERROR_M
from .spec import PERTURB as PERTURB
from .spec import SAMPLE_COLUMN as SAMPLE_COLUMN
from .spec import (
    SHIPPED,
    Axis,
    Cell,
    SweepError,
    SweepSpec,
    lap_time,
    load_spec,
    parse_spec,
    path_speed,
)
from .summary import frontier, path_bound, write_summary
from .table import EXTRA as EXTRA
from .table import feasible, load, read_parts, require_extra

__all__ = ["SweepError", "SweepSpec", "Cell", "Axis", "SHIPPED", "load_spec", "parse_spec",
           "run_sweep", "load", "run_chunk", "require_extra", "ProgressBar", "feasible",
           "frontier", "path_bound", "path_speed", "lap_time", "write_summary", "read_parts"]
