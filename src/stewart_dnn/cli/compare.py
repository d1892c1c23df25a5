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
    cmp_.add_argument("--equal-steps", action="store_true",
                      help="also run every network sampled at the same share of its own "
                      "measured Euler stability limit (the stability study's), Python-"
                      "ticked; the default rows keep each network's own step")
    cmp_.add_argument("--solvers-doc", type=path_arg, metavar="PAGE",
                      help="rewrite the measured section of PAGE (docs/neural-solvers.md) "
                      "from the run, and write the data it is made from beside it "
                      "(PAGE's name with .json)")
    cmp_.add_argument("--from", dest="source", type=path_arg, metavar="JSON",
                      help="no run: the documents from a saved run (compare.json of --out, "
                      "or what --json printed; --solvers-doc also reads its own .json)")
    cmp_.add_argument("--json", action="store_true", help="print one JSON object")
    cmp_.add_argument("--quick", action="store_true",
                      help="0.1-s runs, σ up to 1e4, 10⁴ steps of convergence, smaller "
                      "budgets (a check: every field of the full run kept)")
    cmp_.set_defaults(func=_compare)


def _saved(path: str, need_run: bool) -> dict:
    """A saved compare run (``--from``), checked for what the documents read; its verdicts
    judged again from its rows (by this version's rules)."""
    import json

    from .._validate import read_text_file

    try:
        r = json.loads(read_text_file(path, "--from"))
    except json.JSONDecodeError as exc:
        raise ValueError(f"--from: {path}: not JSON ({exc})") from None
    keys = ["rows", "sigma", "stability", "convergence", "quick"]
    if need_run:
        keys += ["learned", "wall_s"]
    missing = [k for k in keys if not isinstance(r, dict) or k not in r]
    if missing:
        raise ValueError(f"--from: {path}: not a saved compare run (no {missing[0]!r}"
                            + ("; --doc and --out need a whole run: compare.json" if need_run
                               else "") + ")")
    if need_run:
        from ..compare import verdicts

        r["verdicts"] = verdicts(r)
    return r


def _solvers_doc(page: str, r: dict) -> None:
    """Rewrite ``page``'s measured section from the run ``r``, its data beside it."""
    from .._validate import read_text_file
    from ..compare.solvers_doc import rewrite_solvers_doc, solvers_data
    from ..outputs import write_text
    from ..result import dumps

    data = solvers_data(r)
    text = rewrite_solvers_doc(read_text_file(page, "--solvers-doc"), data,
                               f"--solvers-doc: {page}")
    write_text(Path(page).with_suffix(".json"), dumps(data) + "\n")
    write_text(page, text)
    print(f"wrote the measured section of {page} and {Path(page).with_suffix('.json')}",
          file=sys.stderr)


def _compare(args: argparse.Namespace) -> int:
    from ..compare import markdown, plot_convergence, run_compare
    from ..outputs import write_text

    if args.doc is not None:
        output_file(args.doc, "--doc", args.overwrite)
        doc = Path(args.doc)
        output_file(str(doc.with_name(doc.stem + "-kkt.png")), "--doc", args.overwrite)
    if args.solvers_doc is not None:  # a page rewritten in place: it must exist
        output_file(args.solvers_doc, "--solvers-doc", overwrite=True)
        output_file(str(Path(args.solvers_doc).with_suffix(".json")), "--solvers-doc",
                    overwrite=True)
    saved = None
    if args.source is not None:
        saved = _saved(args.source, args.doc is not None or args.out is not None
                       or not args.json and args.solvers_doc is None)
    with out_dir(args) as out:
        r = saved if saved is not None else run_compare(
            args.scenarios, quick=args.quick, log=log_to_stderr(args.json),
            equal_steps=args.equal_steps)
        if args.solvers_doc is not None:
            _solvers_doc(args.solvers_doc, r)
        if saved is not None and args.doc is None and out is None:
            if args.json:
                from ..result import dumps

                print(dumps(r))
            elif args.solvers_doc is None:
                print(markdown(r))
            return 0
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
