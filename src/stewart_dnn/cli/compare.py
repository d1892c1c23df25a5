"""``stewart-dnn compare``: every solver of eq (23) on the paper's experiments
(:mod:`stewart_dnn.compare`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .common import log_to_stderr, out_dir, output_file, path_arg


def add_parsers(sub: Any) -> None:
    cmp_ = sub.add_parser("compare", help="every solver of eq (23) on the paper's experiments: "
                          "a measured Table I (eq (33) pure and polished, each network's "
                          "share of ticks at rest), the σ and stability studies, the paper's "
                          "claims judged")
    cmp_.add_argument("--scenarios", nargs="+", choices=["circle", "infinity", "square"],
                      default=["circle", "infinity", "square"], help="default: all three")
    cmp_.add_argument("--out", type=path_arg, help="also write compare.md, compare.json and "
                      "kkt.png into this directory (a new or empty one, unless --overwrite)")
    cmp_.add_argument("--overwrite", action="store_true",
                      help="write into an existing, non-empty --out, and over an existing "
                      "--doc and its figure")
    cmp_.add_argument("--doc", type=path_arg, help="write the document (e.g. docs/compare.md) "
                      "and its figure (NAME-kkt.png) beside it (new files, unless --overwrite)")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    cmp_.add_argument("--quick", action="store_true",
                      help="0.1-s runs, σ up to 1e4, 10⁴ steps of convergence, smaller "
                      "budgets (a check: every field of the full run kept)")
    cmp_.set_defaults(func=_compare)


def _compare(args: argparse.Namespace) -> int:
    from ..compare import markdown, plot_convergence, run_compare
    from ..outputs import write_text

    if args.doc is not None:
        output_file(args.doc, "--doc", args.overwrite)
        doc = Path(args.doc)
        output_file(str(doc.with_name(doc.stem + "-kkt.png")), "--doc", args.overwrite)
    with out_dir(args) as out:
        r = run_compare(args.scenarios, quick=args.quick, log=log_to_stderr(args.json))
        figure = None
        if args.doc is not None:
            doc = Path(args.doc)
            figure = doc.with_name(doc.stem + "-kkt.png")
            plot_convergence(r["convergence"], figure)
            write_text(doc, markdown(r, figure.name))
            print(f"wrote {doc} and {figure}", file=sys.stderr)
        if out is not None:
            from ..result import dumps

            plot_convergence(r["convergence"], out / "kkt.png")
            write_text(out / "compare.md", markdown(r, "kkt.png"))
            write_text(out / "compare.json", dumps(r))
        if args.json:
            from ..result import dumps

            print(dumps(r))
        else:
            print(markdown(r, figure.name if figure else None))
    return 0
