"""Every answer the package gives on its reference runs, written to one ``.npz`` — and two such
files compared array by array, bit for bit.

A restructuring or a speed-up must leave the answers as they were: run this script on the
tree before the change and on the tree after it, then compare::

    git worktree add ../before HEAD          # the tree you start from
    PYTHONPATH=../before/src python scripts/answers.py write before.npz
    python scripts/answers.py write after.npz
    python scripts/answers.py compare before.npz after.npz     # exit 1 if any differ

What is run (public API only, so that the script runs on either tree): the 20 runs of
``stewart-dnn reproduce``; every shipped scenario sampled with every solver (the compiled loop
and, for the network, the Python loop) and continuous with the network; the neural solvers'
continuous runs; the runtime scenarios of ``tests/data/runtime`` (faults, strokes, a
near-singular path, an unreachable target); a batch mixing the network and the neural
solvers. Each run contributes every series and every numeric metric, except the wall times.
``--only PATTERN`` runs the runs whose name contains PATTERN.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
# numbers that measure the machine, not the answer
_WALL = ("wall", "_s_per", "us_per", "ticks_per_s", "gap_to_exact_s", "seconds")


def _runs():
    """(name, thunk) pairs; each thunk returns a Result or a list of them."""
    from stewart_dnn import Scenario, simulate, simulate_batch
    from stewart_dnn.report import RUNS

    runs = []
    for i, r in enumerate(RUNS):
        def rep(r=r):
            return simulate(Scenario.load(r.scenario), mode=r.mode, solver=r.solver,
                            plant=r.plant,
                            compare_exact=r.solver == "dnn" and r.mode == "sampled",
                            **r.overrides)
        runs.append((f"reproduce{i:02d}-{r.scenario}-{r.mode}-{r.solver}-{r.plant}"
                     f"{''.join(f'-{k}{v}' for k, v in r.overrides.items())}", rep))
    shipped = ("circle", "infinity", "square", "motion_seat", "pointing", "rotary",
               "rotary_seat", "cue_car")
    for name in shipped:
        for solver in ("dnn", "exact", "pinv", "penalty", "kennedy_chua", "lvi", "sdnn"):
            dur = {} if solver == "dnn" else {"duration": 0.5}
            runs.append((f"shipped-{name}-sampled-{solver}",
                         lambda n=name, s=solver, d=dur: simulate(n, mode="sampled", solver=s,
                                                                  **d)))
        runs.append((f"shipped-{name}-sampled-dnn-python",
                     lambda n=name: simulate(n, mode="sampled", loop="python",
                                             duration=0.5)))
        runs.append((f"shipped-{name}-continuous-dnn",
                     lambda n=name: simulate(n, mode="continuous", solver="dnn",
                                             duration=0.5)))
    for solver in ("penalty", "kennedy_chua", "lvi", "sdnn"):
        runs.append((f"continuous-circle-{solver}",
                     lambda s=solver: simulate("circle", mode="continuous", solver=s,
                                               duration=0.2)))
    for f in sorted((ROOT / "tests" / "data" / "runtime").glob("*.toml")):
        for loop in ("auto", "python"):
            runs.append((f"runtime-{f.stem}-{loop}",
                         lambda f=f, lp=loop: simulate(Scenario.load(f), mode="sampled",
                                                       loop=lp)))

    def batch():
        scs = []
        for name in ("circle", "infinity", "square"):
            sc = Scenario.load(name).with_overrides(duration=1.0)
            scs += [sc, sc.with_overrides(solver="sdnn"), sc.with_overrides(eta=0.22)]
        return simulate_batch(scs)

    runs.append(("batch", batch))
    return runs


def _arrays(prefix: str, res) -> dict[str, np.ndarray]:
    out = {}
    for key, arr in res.series.items():
        out[f"{prefix}/series/{key}"] = np.asarray(arr)
    for key, val in res.metrics.items():
        if any(w in key for w in _WALL):
            continue
        if isinstance(val, (bool, int, float, np.integer, np.floating)):
            out[f"{prefix}/metrics/{key}"] = np.asarray(val)
        elif isinstance(val, str):
            out[f"{prefix}/metrics/{key}"] = np.asarray(val)
    out[f"{prefix}/status"] = np.asarray(res.status)
    return out


def write(path: Path, only: str | None) -> int:
    from stewart_dnn.errors import StewartDnnError

    arrays: dict[str, np.ndarray] = {}
    for name, thunk in _runs():
        if only and only not in name:
            continue
        print(name, file=sys.stderr, flush=True)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                res = thunk()
            except StewartDnnError as exc:  # a refusal is an answer too: its text is kept
                arrays[f"{name}/refused"] = np.asarray(f"{type(exc).__name__}: {exc}")
                continue
        if isinstance(res, list):
            for j, r in enumerate(res):
                arrays.update(_arrays(f"{name}{j}", r))
        else:
            arrays.update(_arrays(name, res))
    np.savez_compressed(path, **arrays)
    print(f"{len(arrays)} arrays written to {path}")
    return 0


def compare(a: Path, b: Path) -> int:
    A, B = np.load(a), np.load(b)
    ka, kb = set(A.files), set(B.files)
    differ = []
    for key in sorted(ka & kb):
        x, y = A[key], B[key]
        same = (x.shape == y.shape and x.dtype == y.dtype
                and (np.array_equal(x, y, equal_nan=x.dtype.kind in "fc")
                     if x.dtype.kind != "U" else bool(np.all(x == y))))
        if not same:
            detail = ""
            if x.shape == y.shape and x.dtype.kind in "fc" and y.dtype.kind in "fc":
                detail = f" max|diff| {np.nanmax(np.abs(x - y)) if x.size else 0:.3g}"
            differ.append(f"{key}{detail}")
    for key in sorted(ka - kb):
        print(f"only in {a}: {key}")
    for key in sorted(kb - ka):
        print(f"only in {b}: {key}")
    for line in differ:
        print(f"differs: {line}")
    print(f"{len(ka & kb)} arrays compared, {len(differ)} differ, "
          f"{len(ka - kb)} only in the first, {len(kb - ka)} only in the second")
    return 1 if differ or ka != kb else 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    w = sub.add_parser("write", help="run the reference runs, write their answers")
    w.add_argument("path", type=Path)
    w.add_argument("--only", default=None, help="only the runs whose name contains this")
    c = sub.add_parser("compare", help="compare two files bit for bit (exit 1 if any differ)")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = p.parse_args(argv)
    return write(args.path, args.only) if args.cmd == "write" else compare(args.a, args.b)


if __name__ == "__main__":
    raise SystemExit(main())
