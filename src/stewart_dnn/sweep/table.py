"""The results table: one row per cell, saved as parquet parts while a sweep runs, then as
``results.parquet`` and ``results.csv``; :func:`feasible` decides a row, :func:`load` reads a
sweep directory back. Needs the ``sweep`` extra (pandas, pyarrow), imported when used.
"""

from __future__ import annotations

import math
import os
import stat
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._validate import is_number
from .spec import FEASIBLE_ERROR_M, SweepError, SweepSpec, path_speed

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["EXTRA", "require_extra", "feasible", "load", "parts_dir", "write_part",
           "read_parts", "results_table"]

EXTRA = "pip install 'stewart-dnn[sweep]'"


def require_extra() -> None:
    """Raise :class:`SweepError` naming the ``sweep`` extra when its packages are missing."""
    missing = []
    for mod in ("distributed", "pandas", "pyarrow"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise SweepError(f"stewart-dnn sweep needs the 'sweep' extra ({EXTRA}); "
                         f"missing: {', '.join(missing)}")


def parts_dir(out: Path) -> Path:
    """Where a sweep directory keeps its parts (one parquet file per finished chunk)."""
    return out / "parts"


def write_part(out: Path, name: str, rows: list[dict]) -> None:
    """Save one chunk's rows as ``parts/NAME.parquet``, whole or not at all."""
    import pandas as pd

    d = parts_dir(out)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / f".{name}.tmp"
    pd.DataFrame(rows).to_parquet(tmp, engine="pyarrow", index=False)
    os.replace(tmp, d / f"{name}.parquet")  # a part is either whole or absent


def read_parts(out: Path, damaged: list[str] | None = None) -> list[dict]:
    """The rows of every part in ``out/parts``. A part that is not a readable table of rows
    (truncated, garbage, empty, no ``cell_id`` column) or not a regular file (a link, a
    FIFO: never opened) is passed over: with ``damaged`` given, it is removed and its name
    appended there, so that its cells count as not done and are run again; without, it is
    an error naming it."""
    import pandas as pd

    rows = []
    for p in sorted(parts_dir(out).glob("*.parquet")):
        try:
            if not stat.S_ISREG(os.lstat(p).st_mode):
                raise ValueError("not a regular file")
            part = pd.read_parquet(p, engine="pyarrow")
            if "cell_id" not in part.columns:
                raise ValueError("no cell_id column")
        except Exception as exc:  # pyarrow's errors have no common base but Exception
            if damaged is None:
                raise SweepError(f"{p}: a damaged part ({type(exc).__name__}: {exc}); run "
                                 "the sweep again with --resume to redo its cells") from None
            damaged.append(p.name)
            p.unlink(missing_ok=True)
            continue
        rows += part.to_dict("records")
    return rows


def feasible(row: dict, max_error_m: float = FEASIBLE_ERROR_M) -> bool:
    """Whether a cell's run followed its path within its bounds.

    Feasible: the run finished (``status == "ok"``); no tick was relaxed (where the engine
    reports ``relaxed_ticks``); no clipped tick's QP was infeasible (``first_infeasible_t``
    is nan: :func:`_lp_check` found none — when η is below the smallest achievable max
    ``|τ|`` of a tick's QP, the network's answer leaves the box and is clipped, while a clip
    can also come from a network that ran out of its iteration budget next to an active
    bound, which the LP tells apart); and the tracking error after the transient stayed
    within ``max_error_m``.
    """
    if row.get("status") != "ok":
        return False
    relaxed = row.get("relaxed_ticks")
    if is_number(relaxed) and math.isfinite(relaxed) and relaxed > 0:
        return False
    first = row.get("first_infeasible_t")
    if is_number(first) and math.isfinite(first):
        return False
    err = row.get("max_error_after_transient_m")
    if not (is_number(err) and math.isfinite(err)):
        err = row.get("max_error_m")
    return bool(is_number(err) and math.isfinite(err) and err <= max_error_m)



def results_table(spec: SweepSpec, rows: list[dict]) -> pd.DataFrame:
    """One row per cell of ``spec`` in cell order; rows de-duplicated by ``cell_id``."""
    import pandas as pd

    by_id: dict[str, dict] = {}
    for row in rows:
        by_id.setdefault(row["cell_id"], row)
    cols = spec.columns
    has_seed = any(ax.monte_carlo for ax in spec.axes)
    records = []
    metric_cols: dict[str, None] = {}  # the metric columns, in order of first appearance
    for c in spec.cells():
        r = by_id.get(c.cell_id)
        if r is None:
            continue
        rec = {**c.params, "cell_id": c.cell_id}
        if has_seed:
            rec["seed"] = c.seed
        rec["status"], rec["message"] = r["status"], r.get("message") or ""
        traj = c.scenario.trajectory if c.scenario is not None else spec.base_scenario.trajectory
        rec["path_speed_mps"] = path_speed(traj)
        rec["feasible"] = feasible(r, spec.feasible_error_m)
        for k, v in r.items():
            if k in ("cell_id", "status", "message"):
                continue
            if k in rec:  # a metric that repeats a setting (eta): keep one column if equal
                if _same(rec[k], v):
                    continue
                k = f"metric.{k}"
            metric_cols.setdefault(k, None)
            rec[k] = v
        records.append(rec)
    order = [*cols, "cell_id", *(["seed"] if has_seed else []), "status", "message",
             "path_speed_mps", "feasible", *metric_cols]
    df = pd.DataFrame.from_records(records, columns=order)
    for k in metric_cols:  # all-missing or mixed columns read back as object; make them numeric
        if df[k].dtype == object:
            conv = pd.to_numeric(df[k], errors="coerce")
            if conv.notna().sum() == df[k].notna().sum():
                df[k] = conv
    return df


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b or (math.isnan(a) and math.isnan(b)))
    except TypeError:
        return False


def load(directory: str | Path) -> pd.DataFrame:
    """The results table of a sweep directory as a pandas DataFrame.

    ``results.parquet`` if the sweep finished; otherwise the rows saved so far in
    ``parts/`` (de-duplicated by ``cell_id``).
    """
    require_extra()
    import pandas as pd

    d = Path(directory)
    if (d / "results.parquet").exists():
        return pd.read_parquet(d / "results.parquet", engine="pyarrow")
    if parts_dir(d).is_dir():
        df = pd.DataFrame.from_records(read_parts(d))
        return df.drop_duplicates("cell_id", ignore_index=True) if len(df) else df
    raise SweepError(f"{d}: no results.parquet and no parts/ (not a sweep directory)")

