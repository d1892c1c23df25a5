"""``stewart-dnn sweep``: a parameter sweep on Dask (:mod:`stewart_dnn.sweep`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import path_arg, positive, print_json


def add_parsers(sub: Any) -> None:
    swp = sub.add_parser("sweep", help="a parameter sweep on Dask (a sweep file or a shipped "
                         "one: feasibility, gains, tolerance)")
    swp.add_argument("spec", help="feasibility | gains | tolerance | path/to/sweep.toml")
    swp.add_argument("--out", type=path_arg, help="output directory (default: sweep-NAME)")
    swp.add_argument("--scheduler", metavar="ADDRESS",
                     help="a running Dask scheduler, e.g. tcp://host:8786 (default: "
                     "$DASK_SCHEDULER_ADDRESS, else a local cluster)")
    swp.add_argument("--workers", type=int, metavar="N",
                     help="worker processes of the local cluster (default: one per core)")
    swp.add_argument("--chunk", type=int, metavar="N", help="cells per task")
    swp.add_argument("--resume", action="store_true",
                     help="continue an interrupted sweep in --out, skipping finished cells")
    swp.add_argument("--budget", type=positive, metavar="SECONDS",
                     help="the estimated cost a sweep may have before it is refused (default: "
                     "the package's TIME_BUDGET_S, an hour on BUDGET_CORES cores)")
    swp.add_argument("--baseline", type=int, default=8, metavar="N",
                     help="cells also run in a plain loop over simulate, for the throughput "
                     "comparison (default 8; 0: none)")
    swp.add_argument("--json", action="store_true",
                     help="print exactly one JSON object with the counts and throughput")
    swp.set_defaults(func=_sweep)


def _sweep(args: argparse.Namespace) -> int:
    import os

    from ..outputs import output_directory
    from ..sweep import ProgressBar, SweepError, load_spec, require_extra, run_sweep
    from ..sweep.run import check_workers

    for opt, v, least in (("--workers", args.workers, 1), ("--chunk", args.chunk, 1),
                          ("--baseline", args.baseline, 0)):
        if v is not None and v < least:
            raise SweepError(f"{opt}: expected an integer ≥ {least}, got {v}")
    check_workers(args.workers, "--workers")
    require_extra()
    # the file, every cell and the cost are checked before any work
    spec = load_spec(args.spec) if args.budget is None else load_spec(args.spec, args.budget)
    if args.workers is not None and (args.scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")):
        raise SweepError("--workers: sizes the local cluster; a running cluster has its own")
    out = args.out or f"sweep-{spec.name}"
    with output_directory(out, "--out", resume=args.resume, command=args.command_line,
                          hint="add --resume to continue the sweep in it"):
        try:
            rep = run_sweep(spec, out, scheduler=args.scheduler, workers=args.workers,
                            chunk=args.chunk, resume=args.resume, baseline=args.baseline,
                            progress=ProgressBar(f"sweep {spec.name}"))
        except KeyboardInterrupt:
            print(f"\ninterrupted: finished cells are saved in {out}/parts; run again with "
                  "--resume to continue", file=sys.stderr)
            return 130
    if args.json:
        print_json(rep)
    else:
        loop = rep["loop_cells_per_s"]
        print(f"{rep['done']}/{rep['cells']} cells ({rep['failed']} not ok, {rep['skipped']} "
              f"skipped, {rep['lost']} lost) in {rep['wall_s']:.1f} s")
        if rep["cells_per_s"]:
            print(f"sweep: {rep['cells_per_s']:.3g} cells/s on {rep['cluster']}"
                  + (f"; plain loop over simulate: {loop:.3g} cells/s "
                     f"(ratio {rep['cells_per_s'] / loop:.2f})" if loop else ""))
        print(f"wrote {out}/results.parquet, results.csv, summary.md")
    for e in rep["lost_errors"]:
        print(f"lost: {e}", file=sys.stderr)
    return 1 if rep["lost"] else 0
