"""What `stewart-dnn` costs before it does anything: CPU seconds (user + system, the median of
`--runs` fresh processes) of the bare interpreter, `--version`, `--help`, a command's
`--help`, and commands whose own work is tiny (`ik`, `fk`, `analyze`, `geometry`, a 10 ms
`simulate`: its imports and the compiled loop loaded from numba's cache), with the heavy
packages each one imported; and the floor any command that runs a compiled kernel stands on,
numba's alone: a bare process importing numba and loading one cached function that calls
``np.linalg.solve`` (numba's code generator started, scipy's BLAS bindings it checks for).
CPU seconds, not wall seconds: they hold on a shared machine.

Run: python scripts/startup.py [--runs 7]   (PYTHONPATH=src for a worktree)
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile

HEAVY = ("numpy", "scipy", "numba", "matplotlib")
_OUT = os.path.join(tempfile.mkdtemp(prefix="startup-"), "rig.toml")
CASES = ([], ["--version"], ["--help"], ["simulate", "--help"], ["workspace", "--help"],
         ["ik"], ["ik", "--geometry", "hobby"], ["fk", "--geometry", "hobby", "--servo-deg",
                                                 "0", "0", "0", "0", "0", "0"],
         ["analyze"], ["analyze", "--geometry", "hobby"],
         ["geometry", "hobby", "-o", _OUT, "--overwrite"],
         ["simulate", "circle", "--mode", "sampled", "--duration", "0.01"])
# the one-pose commands again with their kernels loaded compiled (stewart_dnn.cli.first_run)
COMPILED = (["ik"], ["fk", "--geometry", "hobby", "--servo-deg", "0", "0", "0", "0", "0", "0"],
            ["analyze"])
# numba's own start-up, nothing of the package: one cached kernel using np.linalg, loaded
FLOOR = ("import sys\n\nimport numpy as np\nfrom numba import njit\n\n\n@njit(cache=True)\n"
         "def solve(a, b):\n    return np.linalg.solve(a, b)\n\n\n"
         "solve(np.eye(2), np.ones(2))\n"
         f"print(*sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r}), "
         "file=sys.stderr)\n")
# the package's entry point as `python -m stewart_dnn` runs it; prints the heavy packages
PROBE = ("import contextlib, io, runpy, sys\n"
         "sys.argv = ['stewart-dnn', *sys.argv[1:]]\n"
         "try:\n"
         "    with contextlib.redirect_stdout(io.StringIO()):\n"
         "        runpy.run_module('stewart_dnn', run_name='__main__')\n"
         "except SystemExit:\n"
         "    pass\n"
         f"print('heavy:', *sorted({{m.split('.')[0] for m in sys.modules}} & {set(HEAVY)!r}), "
         "file=sys.stderr)\n")


def cpu_seconds(cmd: list[str], env: dict[str, str] | None = None) -> float:
    """User + system CPU seconds of one run of ``cmd`` (its output discarded)."""
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                         env=None if env is None else {**os.environ, **env})
    _, status, usage = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    return usage.ru_utime + usage.ru_stime


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="fresh processes per case (7)")
    args = ap.parse_args()
    print(f"{'stewart-dnn ...':32s} {'CPU s':>6}  heavy packages imported")
    compiled = {"STEWART_DNN_KERNELS": "compiled"}
    for argv, env in [(a, None) for a in CASES] + [(a, compiled) for a in COMPILED]:
        if argv:
            cmd = [sys.executable, "-m", "stewart_dnn", *argv]
            heavy = subprocess.run([sys.executable, "-c", PROBE, *argv], capture_output=True,
                                   text=True, timeout=300,
                                   env=None if env is None else {**os.environ, **env}
                                   ).stderr.splitlines()
            heavy = next((h.split()[1:] for h in heavy if h.startswith("heavy:")), ["?"])
        else:
            cmd, heavy = [sys.executable, "-c", "pass"], []
        s = statistics.median(cpu_seconds(cmd, env) for _ in range(args.runs))
        label = (" ".join(argv) if argv else "(python -c pass)") + (" [compiled]" if env else "")
        print(f"{label:32s} {s:6.2f}  {' '.join(heavy) or '-'}")
    floor = os.path.join(os.path.dirname(_OUT), "numba_floor.py")
    with open(floor, "w") as fh:
        fh.write(FLOOR)
    probe = subprocess.run([sys.executable, floor], capture_output=True, text=True,
                           timeout=300)  # compiles it into its cache; says what it imported
    s = statistics.median(cpu_seconds([sys.executable, floor]) for _ in range(args.runs))
    said = probe.stderr.strip().splitlines()
    print(f"{'(numba: import + a cached kernel)':32s} {s:6.2f}  {said[-1] if said else '?'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
