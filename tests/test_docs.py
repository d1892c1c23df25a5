"""The README's Python examples run, and the example script prints what the README shows."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BLOCKS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(), re.S)


@pytest.mark.parametrize("i", range(len(BLOCKS)))
def test_readme_python_blocks_run(i):
    exec(compile(BLOCKS[i], f"README.md block {i}", "exec"), {})


def test_three_solvers_example_output_is_in_readme():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "three_solvers.py")],
                         capture_output=True, text=True, check=True).stdout
    readme = (ROOT / "README.md").read_text()
    for line in out.strip().splitlines():
        assert line in readme, line


def test_example_scenario_runs():
    from stewart_dnn.simulate import simulate

    res = simulate(str(ROOT / "examples" / "my_hexapod.toml"), duration=0.3)
    m = res.metrics
    assert res.scenario.geometry.stroke == (0.45, 0.75)
    assert m["max_bound_violation"] == 0.0 and m["max_gap_to_exact"] < 1e-6
    assert m["max_error_after_transient_m"] < 1e-4
