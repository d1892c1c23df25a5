"""Running a sweep on Dask: cells in chunks fanned out to a cluster, rows saved as they
arrive, resume, lost tasks, progress, and the in-process baseline loop.

:func:`run_sweep` sends chunks of cells to a ``dask.distributed`` cluster (a ``LocalCluster``
unless given a scheduler address), writes one parquet file per finished chunk to
``OUT/parts/`` as results arrive, and at the end the results table, ``summary.md`` and
figures. ``--resume`` reads the parts and skips the cells they hold; a task on a lost worker
is recomputed by Dask and rows are de-duplicated by ``cell_id``, so no cell is lost or
counted twice. Needs the ``sweep`` extra (``dask[distributed]``), imported when used.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import math
import os
import signal
import sys
import time
import uuid
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import toml_loads
from ..outputs import lock_directory, staged, write_text
from ..pose import Pose
from ..scenario import MAX_WORKERS_PER_CORE, Scenario
from ..solvers import NEURAL
from .spec import Cell, SweepError, SweepSpec, load_spec
from .summary import write_summary
from .table import parts_dir, read_parts, require_extra, results_table, write_part

__all__ = ["run_sweep", "run_chunk", "check_workers", "ProgressBar", "SERIES_BUDGET",
           "LP_CHECKS"]

# Cell-ticks of a chunk up to which the batch engine keeps series (about 0.5 kB per
# cell-tick), so clipped ticks can be checked without running the cell again.
SERIES_BUDGET = 200_000
LP_CHECKS = 200  # clipped ticks checked by an LP per cell at most (largest clips first)


def _batch_engine() -> Callable | None:
    try:
        from ..run import simulate_batch
    except ImportError:  # an engine without the batch runner: cells run one by one
        return None
    return simulate_batch


def _batchable(sc: Scenario, compare_exact: bool) -> bool:
    """Cells the batch engine runs: sampled, a network solver (eq 33's or a neural one of
    ``docs/neural-solvers.md``: one compiled tick), kinematic plant, no exact check."""
    return (sc.mode == "sampled" and sc.solver in ("dnn", *NEURAL) and not compare_exact
            and sc.plant == "kinematic")


def _batch_key(cell: Cell) -> tuple:
    sc = cell.scenario
    assert sc is not None, "only pending cells (which have their scenario) are run"
    return (_batchable(sc, cell.compare_exact), sc.mode, sc.solver, sc.rate, sc.duration,
            cell.compare_exact)


def _row(cell_id: str, metrics: dict | None, status: str = "ok", message: str = "") -> dict:
    return {"cell_id": cell_id, "status": status, "message": message or "", **(metrics or {})}


def _lp_check(res, limit: int = LP_CHECKS) -> dict:
    """Check the QPs of a run's clipped ticks for feasibility with an LP (largest clip first).

    Only a tick whose command was clipped can have had an infeasible QP (elsewhere the
    network's answer met the bound). Each checked tick's QP is rebuilt from the recorded
    time and measured pose exactly as the controller built it, and
    :func:`~stewart_dnn.solvers.is_feasible` decides; the first infeasible one ends the
    check. Adds ``lp_checked_ticks`` and ``first_infeasible_t`` (s; nan if none found).
    """
    from ..controller import Controller, ControllerOptions
    from ..metrics import clip_floor
    from ..solvers import is_feasible

    s, sc = res.series, res.scenario
    clip = np.asarray(s["clip"])
    idx = np.flatnonzero(clip > clip_floor(sc))
    order = idx[np.argsort(-clip[idx], kind="stable")][:limit]
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, "pinv", gain=sc.gain,
                      options=ControllerOptions.of(L1=sc.L1, L2=sc.L2))
    first, checked = float("nan"), 0
    for i in order:
        checked += 1
        pose = Pose.from_euler(s["theta"][i], position=s["p"][i])
        if not is_feasible(ctrl.build_qp(float(s["t"][i]), pose)):
            first = float(s["t"][i])
            break
    return {"lp_checked_ticks": checked, "first_infeasible_t": first}


def _no_lp_check() -> dict:
    return {"lp_checked_ticks": 0, "first_infeasible_t": float("nan")}


@contextlib.contextmanager
def _numba_threads(n: int):
    """Numba's thread count for this thread, restored afterwards: one Dask worker thread
    runs one cell at a time, so its compiled loops take one core, not all of them."""
    try:
        import numba
    except ImportError:  # pragma: no cover - an engine without numba
        yield
        return
    before = numba.get_num_threads()
    # numba.config sets its settings at import, so its module has no static attributes
    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    try:
        yield
    finally:
        numba.set_num_threads(before)


def run_chunk(items: Sequence[tuple[str, Scenario, bool]]) -> list[dict]:
    """Run a chunk of ``(cell_id, scenario, compare_exact)``: one row dict per cell.

    Pure and idempotent (Dask may run it twice when a worker is lost). A cell that fails
    at run time is a row with ``status = "failed"`` and the reason as ``message``. Sampled
    runs with clipped ticks get their clipped ticks checked by :func:`_lp_check`; a chunk
    of more than ``SERIES_BUDGET`` cell-ticks keeps no series in the batch engine, so its
    clipped cells are run once more with one.
    """
    with _numba_threads(1):
        return _run_chunk(items)


def _run_chunk(items: Sequence[tuple[str, Scenario, bool]]) -> list[dict]:
    from ..run import simulate

    batch = _batch_engine()
    if batch is not None and items and all(_batchable(sc, ce) for _, sc, ce in items):
        ticks = sum(int(round(sc.duration * sc.rate)) + 1 for _, sc, _ in items)
        record = "series" if ticks <= SERIES_BUDGET else "metrics"
        try:
            results = batch([sc for _, sc, _ in items], threads=1, record=record)
        except Exception:  # noqa: BLE001 - the cells one by one say which one failed and why
            pass
        else:
            rows = []
            for (cid, sc, ce), r in zip(items, results, strict=True):
                extra = _no_lp_check()
                if r.status == "ok" and r.metrics.get("clipped_ticks", 0) > 0:
                    extra = _lp_check(r if r.series else simulate(sc, compare_exact=ce))
                rows.append(_row(cid, {**r.metrics, **extra}, r.status, r.message))
            return rows
    return [_run_single(cid, sc, ce) for cid, sc, ce in items]


def _run_single(cell_id: str, sc: Scenario, compare_exact: bool) -> dict:
    """One cell with :func:`simulate` (and the LP check of its clipped ticks): its row."""
    from ..run import simulate

    try:
        res = simulate(sc, compare_exact=compare_exact)
        extra = _no_lp_check()
        if res.scenario.mode == "sampled" and res.metrics.get("clipped_ticks", 0) > 0:
            extra = _lp_check(res)
    except Exception as exc:  # noqa: BLE001 - any failure of one cell is that cell's row
        return _row(cell_id, None, "failed", f"{type(exc).__name__}: {exc}")
    return _row(cell_id, {**res.metrics, **extra})


def _warm() -> bool:
    """Compile (or load from numba's cache) everything a cell can run: every stage of
    :mod:`stewart_dnn.warmup` (what ``stewart-dnn compile`` does), so that no two workers
    compile the same kernel at once."""
    from ..warmup import warm

    warm()
    return True


def _warm_workers(cl) -> None:
    """Warm every worker before any cell runs. One worker per host first, host after host,
    so each host's numba cache is written once; then the rest at once, loading it (several
    processes compiling into one cache at the same time is a known crash)."""
    try:
        workers = cl.scheduler_info(n_workers=-1)["workers"]  # all, not the first five
    except TypeError:  # distributed before 2025 lists all and has no n_workers
        workers = cl.scheduler_info()["workers"]
    hosts: dict[str, list[str]] = {}
    for addr, info in workers.items():
        hosts.setdefault(info.get("host", addr), []).append(addr)
    for addrs in hosts.values():
        cl.run(_warm, workers=addrs[:1])
    rest = [a for addrs in hosts.values() for a in addrs[1:]]
    if rest:
        cl.run(_warm, workers=rest)


def _metric_names(plants: Iterable[str] = frozenset(),
                  stacks: Iterable[Scenario] = ()) -> set[str]:
    """Every metric key a run can report (one tiny run in each mode and on each plant, and
    of each kind of task stack among ``stacks``: its orientation or axis errors)."""
    from ..run import simulate

    sc = Scenario.load("circle").with_overrides(duration=0.01)
    names = set(simulate(sc, mode="sampled", compare_exact=True).metrics)
    names |= set(simulate(sc, mode="continuous").metrics)
    for plant in sorted(set(plants) - {"kinematic"}):
        names |= set(simulate(sc.with_overrides(plant=plant), mode="sampled",
                              compare_exact=False).metrics)
    kinds: set[tuple] = set()
    for stack in stacks:
        kind = tuple(getattr(t, "kind", type(t).__name__) for t in stack.tasks)
        if kind not in kinds:
            kinds.add(kind)
            names |= set(simulate(stack.with_overrides(duration=0.01),
                                  compare_exact=False).metrics)
    return names | {"path_speed_mps", "feasible", "lp_checked_ticks", "first_infeasible_t"}


def _chunks(cells: Sequence[Cell], size: int) -> list[list[Cell]]:
    """Chunks of at most ``size`` cells that the batch engine can run together."""
    groups: dict[tuple, list[Cell]] = {}
    for c in cells:
        groups.setdefault(_batch_key(c), []).append(c)
    return [g[i:i + size] for g in groups.values() for i in range(0, len(g), size)]



# ====================================================================== progress
class ProgressBar:
    """``done / total`` cells, rate and time left, redrawn in place on a terminal (else one
    line per tenth)."""

    def __init__(self, label: str, stream: Any = None, width: int = 28) -> None:
        self.label, self.stream, self.width = label, stream or sys.stderr, width
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last_tenth = -1

    def __call__(self, done: int, total: int, elapsed: float) -> None:
        frac = done / total if total else 1.0
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("nan")
        fill = int(round(self.width * frac))
        eta = f"{left:4.0f} s left" if math.isfinite(left) else "    ? s left"
        text = (f"{self.label}: [{'#' * fill}{'.' * (self.width - fill)}] {done}/{total} cells"
                f"  {rate:6.2f} cells/s  {eta}")
        if self.tty:
            end = "\n" if done >= total else ""
            print(f"\r{text}", end=end, file=self.stream, flush=True)
        elif int(10 * frac) > self._last_tenth:
            self._last_tenth = int(10 * frac)
            print(text, file=self.stream, flush=True)


# ====================================================================== driving a sweep
def _baseline(cells: Sequence[Cell], n: int) -> tuple[float | None, int]:
    """Cells per second of a plain in-process loop over ``simulate`` (plus the same LP check
    of clipped ticks that every cell gets) on ``n`` of ``cells``, spread evenly across the
    sweep so that cheap and costly corners are both in the sample."""
    if n <= 0 or not cells:
        return None, 0
    idx = np.unique(np.linspace(0, len(cells) - 1, min(n, len(cells))).round().astype(int))
    # a cell whose sample made no scenario runs nothing: it would not time a run
    sample = [(c.cell_id, c.scenario, c.compare_exact) for c in (cells[i] for i in idx)
              if c.scenario is not None]
    if not sample:
        return None, 0
    t0 = time.perf_counter()
    for cell_id, sc, compare_exact in sample:
        _run_single(cell_id, sc, compare_exact)
    return len(sample) / (time.perf_counter() - t0), len(sample)


@contextlib.contextmanager
def _client(client, scheduler: str | None, workers: int | None):
    """The given client, one connected to ``scheduler``, or a fresh LocalCluster's."""
    from distributed import Client, LocalCluster

    if client is not None:
        yield client, "given client"
        return
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        with Client(address) as c:
            yield c, address
        return
    n = workers or os.cpu_count() or 1
    # One thread per worker process: cells are CPU-bound Python (the GIL); no dashboard, so
    # several sweeps (or test runs) on one machine never clash over its port.
    with _workers_ignore_ctrl_c():
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, silence_logs=logging.ERROR)
    with cluster, Client(cluster) as c:
        c.run(_ignore_ctrl_c)  # also in a worker the nanny starts again later
        yield c, f"LocalCluster({n} workers)"


@contextlib.contextmanager
def _workers_ignore_ctrl_c():
    """SIGINT ignored while the local cluster starts its worker processes, which inherit
    that. A terminal's Ctrl-C reaches the whole process group: this process (the client)
    handles it and closes the cluster, and each worker would only print its tracebacks.
    (A Ctrl-C during those seconds of start-up is ignored too.)"""
    try:
        before = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: no Ctrl-C comes here anyway
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before)


def _ignore_ctrl_c() -> None:
    """In a worker process (its main thread): ignore SIGINT from now on."""
    with contextlib.suppress(ValueError):
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_workers(workers: int | None, option: str = "workers") -> None:
    """Refuse, before any Dask work, a local cluster of more than
    :data:`~stewart_dnn.scenario.MAX_WORKERS_PER_CORE` workers per core (or fewer than one)."""
    if workers is None:
        return
    cores = os.cpu_count() or 1
    most = MAX_WORKERS_PER_CORE * cores
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= most:
        raise SweepError(f"{option}: expected an integer 1..{most} ({MAX_WORKERS_PER_CORE} × "
                         f"{cores} cores, MAX_WORKERS_PER_CORE), got {workers!r}")


def run_sweep(
    spec: SweepSpec | str | Path,
    out: str | Path,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    chunk: int | None = None,
    resume: bool = False,
    baseline: int = 8,
    progress: Callable[[int, int, float], None] | None = None,
    figures: bool = True,
) -> dict:
    """Run every cell of ``spec`` on Dask and write the results table to ``out``.

    ``client``: an existing ``distributed.Client`` (left open); else ``scheduler`` (or
    ``DASK_SCHEDULER_ADDRESS``) is a running cluster's address; else a ``LocalCluster``
    with ``workers`` processes (default: one per core) is started and closed. ``chunk``:
    cells per task (default: about eight tasks per worker thread, at most 64). ``resume``:
    skip cells already saved in ``out/parts``. ``baseline``: how many cells to also run
    in a plain loop over ``simulate`` in this process, for the throughput comparison (0:
    none). ``progress(done, total, elapsed_s)`` is called as chunks finish.

    Returns the report also printed by ``stewart-dnn sweep --json``: ``cells``, ``done``
    (cells with a row), ``failed`` (rows whose status is not ``ok``), ``skipped`` (found
    done on resume), ``ran`` (cells run by this call), ``wall_s``, ``cells_per_s`` (cells
    run / time from the first submission to the last result), ``loop_cells_per_s``,
    ``lost`` (cells whose task failed; run again with resume), ``lost_errors`` (why, one
    line per failed task), ``out``.
    """
    check_workers(workers)
    require_extra()
    t_start = time.perf_counter()
    if not isinstance(spec, SweepSpec):
        spec = load_spec(spec)
    cells = spec.cells()
    known = _metric_names({getattr(c.scenario, "plant", "kinematic") for c in cells
                           if c.scenario is not None},
                          [c.scenario for c in cells if c.scenario is not None
                           and c.scenario.tasks])
    for m in spec.metrics:
        if m not in known:
            raise SweepError(f"{spec.source}: metrics: {m!r} is not a metric "
                             f"(available: {', '.join(sorted(known))})")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    with lock_directory(out, "--out"):  # one sweep at a time writes out (a second: refused)
        return _sweep_into(out, spec, cells, client, scheduler, workers, chunk, resume,
                           baseline, progress, figures, t_start)


def _sweep_into(out: Path, spec: SweepSpec, cells: list[Cell], client, scheduler: str | None,
                workers: int | None, chunk: int | None, resume: bool, baseline: int,
                progress: Callable[[int, int, float], None] | None, figures: bool,
                t_start: float) -> dict:
    have_parts = parts_dir(out).is_dir() and any(parts_dir(out).glob("*.parquet"))
    if have_parts and not resume:
        raise SweepError(f"{out}: holds results of an earlier run; pass --resume to continue "
                         "it, or choose another --out")
    if have_parts:
        _check_same_sweep(out, spec)
    write_text(out / "sweep.toml", spec.text or "")
    damaged: list[str] = []
    done_ids = {r["cell_id"] for r in read_parts(out, damaged)} if have_parts else set()
    valid_ids = {c.cell_id for c in cells}
    skipped = len(done_ids & valid_ids)
    invalid = [c for c in cells if c.status == "invalid" and c.cell_id not in done_ids]
    if invalid:
        write_part(out, f"invalid-{_digest([c.cell_id for c in invalid])}",
                    [_row(c.cell_id, None, "invalid", c.message) for c in invalid])
    pending = [c for c in cells if c.status == "pending" and c.cell_id not in done_ids]
    report: dict[str, Any] = {"sweep": spec.name, "cells": len(cells), "skipped": skipped,
                              "cells_per_s": None, "loop_cells_per_s": None,
                              "loop_cells": 0, "ran": 0, "lost": 0, "lost_errors": [],
                              "cluster": None,
                              "chunk": None, "damaged_parts": damaged}
    if pending:
        _warm()  # numba compiles (or loads its cache) here once, before workers do
        report["loop_cells_per_s"], report["loop_cells"] = _baseline(pending, baseline)
        with _client(client, scheduler, workers) as (cl, where):
            report["cluster"] = where
            _warm_workers(cl)
            threads = max(1, sum(cl.nthreads().values()))
            size = chunk or max(1, min(64, math.ceil(len(pending) / (8 * threads))))
            report["chunk"] = size
            report.update(fan_out(cl, out, pending, size, progress))
    rows = read_parts(out, damaged)
    df = results_table(spec, rows)
    with staged() as stage:  # both tables or neither
        df.to_parquet(stage.path(out / "results.parquet"), engine="pyarrow", index=False)
        df.to_csv(stage.path(out / "results.csv"), index=False)
    report.update({
        "done": int(len(df)), "failed": int((df["status"] != "ok").sum()),
        "wall_s": time.perf_counter() - t_start, "out": str(out),
    })
    if report["cells_per_s"] and report["loop_cells_per_s"]:
        report["speedup"] = report["cells_per_s"] / report["loop_cells_per_s"]
    write_summary(spec, df, report, out, figures=figures)
    write_text(out / "report.json", json.dumps(report, indent=2) + "\n")
    return report


def _check_same_sweep(out: Path, spec: SweepSpec) -> None:
    """``--resume`` continues the sweep ``out`` holds, and no other: its stored
    ``sweep.toml`` must name the same base, fixed settings, combination and axes as this
    spec (an axis may have gained values: its new cells are run); another sweep's rows
    would otherwise be mixed with these."""
    stored = out / "sweep.toml"
    try:
        old = toml_loads(stored.read_text(encoding="utf-8")) if stored.is_file() else None
        new = toml_loads(spec.text) if spec.text else None
    except (OSError, ValueError):
        old = new = None
    if old is None or new is None:
        raise SweepError(f"--resume: {out} has parts but no readable sweep.toml, so which "
                         "sweep they belong to is unknown; choose another --out")

    def identity(d: dict) -> tuple:
        axes = d.get("axes", {})
        return (d.get("name"), d.get("base"), d.get("combine", "product"),
                json.dumps(d.get("set", {}), sort_keys=True, default=str),
                sorted(axes) if isinstance(axes, dict) else axes)

    if identity(old) != identity(new):
        raise SweepError(f"--resume: {out} holds another sweep (its sweep.toml names another "
                         f"base, settings or axes than {spec.source}); resume it with its own "
                         "file, or choose another --out")


def _digest(ids: Sequence[str]) -> str:
    return hashlib.sha256(",".join(ids).encode()).hexdigest()[:16]


def fan_out(cl, out: Path, pending: list[Cell], size: int,
            progress: Callable[[int, int, float], None] | None) -> dict:
    """Submit ``pending`` in chunks of ``size`` cells to the cluster ``cl`` and save each
    chunk's rows as a part as it finishes; a chunk whose task failed is counted lost."""
    from distributed import as_completed

    chunks = _chunks(pending, size)
    token = uuid.uuid4().hex[:8]  # a fresh key per run: never reuse another run's futures
    futures, names = [], {}
    t0 = time.perf_counter()
    for ch in chunks:
        name = f"chunk-{_digest([c.cell_id for c in ch])}"
        payload = [(c.cell_id, c.scenario, c.compare_exact) for c in ch]
        fut = cl.submit(run_chunk, payload, key=f"stewart-dnn-{name}-{token}", pure=False)
        futures.append(fut)
        names[fut.key] = (name, ch)
    total, done, lost, errors = len(pending), 0, 0, []
    seen: set[str] = set()
    try:
        for fut in as_completed(futures):
            name, ch = names[fut.key]
            # Not fut.status: a chunk can finish, be queued here, and then lose its worker;
            # its status is back to pending while the scheduler recomputes it, and result()
            # waits for that. Only a task that really failed (KilledWorker after repeated
            # losses, cancelled) raises; run_chunk turns a cell's own failure into a row.
            try:
                result = fut.result()
            except Exception as exc:
                errors.append(f"{name} ({len(ch)} cells): {type(exc).__name__}: {exc}")
                lost += len(ch)
                continue
            rows = [r for r in result if r["cell_id"] not in seen]
            seen.update(r["cell_id"] for r in rows)
            write_part(out, name, rows)
            done += len(ch)
            if progress is not None:
                progress(done, total, time.perf_counter() - t0)
    finally:
        if done + lost < total:
            cl.cancel(futures)
    elapsed = time.perf_counter() - t0
    return {"cells_per_s": done / elapsed if elapsed > 0 else None, "ran": done, "lost": lost,
            "lost_errors": errors, "run_s": elapsed}

