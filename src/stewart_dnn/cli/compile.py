"""``stewart-dnn compile``: the kernels into numba's cache (:mod:`stewart_dnn.warmup`), and
the notice a command prints before it compiles them on first use."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from .common import LazyChoices, count


def add_parsers(sub: Any) -> None:
    com = sub.add_parser("compile", help="compile the kernels into numba's cache now, with "
                         "progress (a fresh machine's first run does it otherwise)")
    stage = com.add_argument("--stage", action="append", metavar="STAGE",
                             help="only this stage (repeatable; default: all): "
                             "%(choices)s (or its full name, as the progress lines print it)")
    stage.choices = _StageChoices(_stage_names)  # warmup imports numpy: read when used
    com.add_argument("--profile", type=count(1, 1000), nargs="?", const=25, default=0,
                     metavar="N", help="print the N kernels that took longest to compile "
                     "(default 25; meaningful with an empty cache, e.g. a fresh "
                     "NUMBA_CACHE_DIR)")
    com.set_defaults(func=_compile)


def _stage_names() -> list[str]:
    from ..warmup import STAGES

    return [s.slug for s in STAGES]


class _StageChoices(LazyChoices):
    """The slugs (what help lists and error messages show), and the full names accepted."""

    def __contains__(self, value: object) -> bool:
        from ..warmup import STAGES

        return super().__contains__(value) or any(s.name == value for s in STAGES)


#: numba's optimisation level for the stages of a ``stewart-dnn compile`` process other
#: than the run loops (unless NUMBA_OPT is set): LLVM's level 1 instead of numba's default 3
#: — less compile CPU, the tick called from Python within the bench's noise, the answers
#: bitwise the same; the loops, which inline the tick chain for a whole run, are slower at
#: level 1 and stay at 3 (docs/performance.md, "NUMBA_OPT"). Only in a process of its own:
#: numba's level is process-wide, and a user's functions are not ours to change.
COMPILE_OPT = 1


def _compile(args: argparse.Namespace) -> int:
    own_process = "numba" not in sys.modules and "NUMBA_OPT" not in os.environ
    low = COMPILE_OPT if own_process else None
    from ..warmup import STAGES, warm

    names = None if args.stage is None else args.stage
    print(f"compiling kernels for this machine into numba's cache ({len(names or STAGES)} "
          "stages; each is compiled once per machine and loaded afterwards)", file=sys.stderr)

    def report(i: int, n: int, name: str, seconds: float, cold: bool) -> None:
        what = "compiled" if cold else "cached"
        print(f"[{i}/{n}] {name}: {what} in {seconds:.1f} s", file=sys.stderr, flush=True)

    if args.profile:
        from ..warmup import CompileProfile

        with CompileProfile() as prof:
            done = warm(names, report, low)
        print(f"{'exclusive s':>11} {'inclusive s':>11} {'count':>5}  kernel "
              "(process CPU time; exclusive includes re-optimising linked callees)")
        for name, excl, incl, n in prof.rows()[:args.profile]:
            print(f"{excl:11.2f} {incl:11.2f} {n:5d}  {name}")
    else:
        from ..warmup import CompileLines

        with CompileLines():
            done = warm(names, report, low)
    total = sum(s for _, s, _ in done)
    print(f"done: {sum(c for *_, c in done)} of {len(done)} stages compiled, {total:.1f} s",
          file=sys.stderr)
    return 0


# The stages of stewart_dnn.warmup that each command compiles on first use, for the notice.
STAGES_OF = {
    "ik": ("inverse kinematics",), "fk": ("forward kinematics",),
    "analyze": ("inverse kinematics", "analysis"), "workspace": ("inverse kinematics",
                                                                 "analysis"),
    "simulate": ("controller tick (network)", "kinematic plant", "sampled run"),
    "reproduce": ("controller tick (network)", "controller tick (exact, pinv)",
                  "kinematic plant", "sampled run", "continuous run"),
    "sweep": ("batch of runs",), "bench": ("controller tick (network)", "kinematic plant",
                                           "sampled run", "batch of runs"),
    "view": ("inverse kinematics",), "live": ("controller tick (network)", "kinematic plant"),
    "compare": ("controller tick (network)", "controller tick (exact, pinv)", "kinematic plant",
                "sampled run", "continuous run", "controller tick (neural solvers)",
                "neural solvers' runs"),
    "cue": ("controller tick (network)", "kinematic plant", "sampled run", "motion cueing"),
}


def notice_if_cold(command: str) -> None:
    """One stderr line when the command is about to compile kernels (an empty numba cache:
    a new machine or a new version), so that a first run never sits silent."""
    stages = STAGES_OF.get(command)
    if not stages:
        return
    from ..warmup import cold_stages

    cold = cold_stages(stages)
    if cold:
        print("stewart-dnn: compiling kernels for this machine, once: "
              f"{', '.join(s.name for s in cold)} (later runs load them from numba's cache; "
              "`stewart-dnn compile` does this ahead)", file=sys.stderr, flush=True)
        from ..warmup import CompileLines

        CompileLines().start()  # for the rest of the command: a line a kernel
