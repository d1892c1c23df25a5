"""The Python examples of the README and of the docs run, and the example script prints what
docs/library.md shows."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# the pages whose Python blocks are whole programs (the others hold fragments or long runs)
PAGES = ["README.md", "docs/library.md", "docs/mujoco.md", "docs/analysis.md"]
BLOCKS = [(page, i, block) for page in PAGES for i, block in enumerate(
    re.findall(r"```python\n(.*?)```", (ROOT / page).read_text(), re.S))]


def test_every_page_has_its_blocks():
    counts = {page: sum(p == page for p, _, _ in BLOCKS) for page in PAGES}
    assert counts["README.md"] == 4, counts  # kinematics, your own loop, MuJoCo, rotary
    assert all(counts.values()), counts


@pytest.mark.parametrize("page, i, block", BLOCKS, ids=[f"{p}-{i}" for p, i, _ in BLOCKS])
def test_python_blocks_run(page, i, block, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a block may write a file (docs/mujoco.md's plant.xml)
    exec(compile(block, f"{page} block {i}", "exec"), {})


@pytest.mark.slow
def test_three_solvers_example_output_is_in_the_docs():
    out = subprocess.run([sys.executable, str(ROOT / "examples" / "three_solvers.py")],
                         capture_output=True, text=True, check=True).stdout
    page = (ROOT / "docs" / "library.md").read_text()
    for line in out.strip().splitlines():
        assert line in page, line


def test_readme_is_a_front_door():
    readme = (ROOT / "README.md").read_text()
    assert len(readme.encode()) <= 10_000
    for command in ('python -m pip install --no-compile -e . && stewart-dnn reproduce',
                    'python -m pip install -e ".[test]" && python -m pytest'):
        assert command in readme
    # every page of docs/ is on the map, and every link of the map leads to a file
    for page in (ROOT / "docs").glob("*.md"):
        assert f"(docs/{page.name})" in readme, page.name
    for link in re.findall(r"\]\(((?:docs/)?[\w./-]+\.md)\)", readme):
        assert (ROOT / link).exists(), link


def test_doc_links_lead_somewhere():
    for page in (ROOT / "docs").glob("*.md"):
        for link in re.findall(r"\]\(([\w./-]+\.md)(?:#[\w-]+)?\)", page.read_text()):
            target = (page.parent / link).resolve()
            assert target.exists(), (page.name, link)


def test_example_scenario_runs():
    from stewart_dnn.run import simulate

    res = simulate(str(ROOT / "examples" / "my_hexapod.toml"), duration=0.3)
    m = res.metrics
    assert res.scenario.geometry.stroke == (0.45, 0.75)
    assert m["max_bound_violation"] == 0.0 and m["max_gap_to_exact"] < 1e-6
    assert m["max_error_after_transient_m"] < 1e-4
