"""``stewart-dnn reproduce``: the paper's experiments, baselines and a table
(:mod:`stewart_dnn.report`)."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from .common import out_dir, path_arg


def add_parsers(sub: Any) -> None:
    rep = sub.add_parser("reproduce", help="the paper's experiments, baselines and a table")
    rep.add_argument("--out", type=path_arg, default="reproduce-out",
                     help="output directory (a new or empty one, unless --overwrite)")
    rep.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out")
    rep.add_argument("--readme", type=path_arg,
                     help="also rewrite the table between the markers in this file")
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.set_defaults(func=_reproduce)


def _reproduce(args: argparse.Namespace) -> int:
    from ..errors import Interrupted
    from ..report import check_readme, reproduce, update_readme

    # Both paths are checked before the runs (minutes of work) so no result is lost.
    if args.readme is not None:
        check_readme(args.readme)
    with out_dir(args) as out:
        try:
            rows = reproduce(out, figures=not args.no_figures)
        except Interrupted as exc:  # the finished runs and a summary are written
            print((out / "summary.md").read_text(), end="")
            print(f"stewart-dnn: {exc}; the README was not updated" if args.readme is not None
                  else f"stewart-dnn: {exc}", file=sys.stderr)
            return 130
        if args.readme is not None:
            update_readme(args.readme, rows)
            print(f"updated the table in {args.readme}", file=sys.stderr)
        print((out / "summary.md").read_text(), end="")
    return 0
