"""``stewart-dnn bench``: per-tick, whole-run and batch speed (:mod:`stewart_dnn.bench`)."""

from __future__ import annotations

import argparse
from typing import Any

from .common import count, log_to_stderr


def add_parsers(sub: Any) -> None:
    ben = sub.add_parser("bench", help="per-tick, whole-run and batch speed, as ratios to a "
                         "plain numpy + daqp tick, measured in one process")
    ben.add_argument("--ticks", type=count(100, 1_000_000), default=2000,
                     help="ticks per per-tick measurement (default 2000)")
    ben.add_argument("--batch", type=count(1, 65536), nargs="+", default=[1, 64, 1024, 8192],
                     metavar="N", help="batch sizes for simulate_batch (default 1 64 1024 8192)")
    ben.add_argument("--runs", type=count(1, 100), default=5,
                     help="fresh runs of each per-tick loop (default 5; the 'work p99' is "
                     "over each tick's fastest run)")
    ben.add_argument("--no-cold", action="store_true",
                     help="skip the cold-start (empty numba cache) measurement")
    ben.add_argument("--json", action="store_true", help="print one JSON object")
    ben.add_argument("--part", choices=["all", "rotary", "solvers", "cue"], default="all",
                     help="all parts (default), or only (i): a rotary tick against a "
                     "prismatic one, or only (k): every solver's tick against the network's, "
                     "or only (cue): the washout's step against a tick")
    ben.set_defaults(func=_bench)


def _bench(args: argparse.Namespace) -> int:
    from ..bench import format_bench, format_rotary, main_json, rotary_ticks, run_bench

    if args.part == "rotary":
        q = rotary_ticks(ticks=args.ticks, runs=min(args.runs, 3))
        print(main_json({"rotary": q}) if args.json else "\n".join(format_rotary(q)[1:]))
        return 0
    if args.part == "solvers":
        from ..compare import format_neural_ticks, neural_ticks

        q = neural_ticks(ticks=min(args.ticks, 300), runs=min(args.runs, 3))
        print(main_json({"solvers": q}) if args.json else format_neural_ticks(q))
        return 0
    if args.part == "cue":
        from ..cueing.bench import cue_ticks, format_cue_ticks

        c = cue_ticks(ticks=args.ticks, runs=min(args.runs, 3))
        print(main_json({"cue": c}) if args.json else format_cue_ticks(c))
        return 0
    r = run_bench(ticks=args.ticks, batch=tuple(args.batch), cold=not args.no_cold,
                  runs=args.runs, log=log_to_stderr(args.json))
    print(main_json(r) if args.json else format_bench(r))
    return 0
