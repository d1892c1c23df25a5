"""The fuzz suite (scripts/fuzz.py) with a small n: no traceback, NaN or slow input.

The full run is ``python scripts/fuzz.py --n 10000`` (docs/robustness.md). Each group of
targets runs in its own process (the script replaces the functions that would start a
simulate / reproduce run) so one group's failure does not hide another's.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "fuzz.py"
SUMMARY = re.compile(r"^(\d+) inputs: (\d+) ok, (\d+) rejected with a message, (\d+) tracebacks, "
                     r"(\d+) NaN, (\d+) over 5 s$", re.M)


@pytest.mark.parametrize("targets, n", [("scenario,geometry,cli", 300), ("solve", 300)])
def test_fuzz(targets, n):
    p = subprocess.run([sys.executable, str(SCRIPT), "--n", str(n), "--targets", targets,
                        "--seed", "8"], capture_output=True, text=True, timeout=600)
    m = SUMMARY.search(p.stdout)
    assert m, p.stdout + p.stderr
    total, ok, rejected, tracebacks, nan, slow = map(int, m.groups())
    assert (tracebacks, nan, slow) == (0, 0, 0), p.stdout[-6000:]
    assert p.returncode == 0
    assert total >= n and ok + rejected == total
    assert ok > 0 and rejected > 0  # both outcomes are exercised
