"""Bad input, everywhere outside the per-tick code (issue 8, item 5; docs/robustness.md).

Each test feeds one kind of bad input and checks that it is refused before any work, with a
message naming the key / argument / path, and never with another exception type.
"""

import importlib
import json
import math
import re
import shlex
from importlib import resources
from pathlib import Path

import pytest

from stewart_dnn import cli
from stewart_dnn import report as report_mod
from stewart_dnn import scenario as scenario_mod
from stewart_dnn.errors import ScenarioError
from stewart_dnn.faults import Fault
from stewart_dnn.geometry import Geometry
from stewart_dnn.scenario import Scenario
from stewart_dnn.scenario import tables as scenario_tables

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "robustness"
sim_mod = importlib.import_module("stewart_dnn.run")  # the run package, its engines


class RunReached(AssertionError):
    pass


@pytest.fixture
def no_runs(monkeypatch):
    """Every function that would start a run fails the test (so "before the run" is shown)."""
    def reached(*a, **k):
        raise RunReached("a run was started")

    for engine, name in ((sim_mod.continuous, "run_continuous"),
                         (sim_mod.sampled, "run_sampled"), (sim_mod.compiled, "run_compiled")):
        monkeypatch.setattr(engine, name, reached)
    monkeypatch.setattr(report_mod, "reproduce", reached)


def main(args, capsys):
    """``stewart-dnn ARGS`` in-process: (exit code, stdout, last stderr line)."""
    try:
        code = cli.main(args)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return code, out, (err.strip().splitlines() or [""])[-1]


def circle_text():
    return resources.files("stewart_dnn.scenarios").joinpath("circle.toml").read_text()


def mutate(old, new, text=None):
    text = circle_text() if text is None else text
    assert old in text
    return text.replace(old, new, 1)


def strict_json(text):
    def bad(name):
        raise AssertionError(f"{name} in JSON output")

    return json.loads(text, parse_constant=bad)


STROKE_GEOMETRY = (
    "base_points = [[0.375, 0.6495, 0], [0.375, -0.6495, 0], [-0.75, 0, 0], "
    "[0.375, 0.6495, 0], [0.375, -0.6495, 0], [-0.75, 0, 0]]\n"
    "platform_points = [[0.7386, 0.1302, 0], [0.7386, -0.1302, 0], [-0.4821, 0.5745, 0], "
    "[-0.2565, 0.7048, 0], [-0.2565, -0.7048, 0], [-0.4821, -0.5745, 0]]\n"
    "stroke = [0.8, 1.5]\nhome_height = 1.0")


# ------------------------------------------------------------------ run size
@pytest.mark.parametrize("args, match", [
    (["--duration", "1e9"], r"run\.duration: 1e\+09 s is above the maximum 10000 s"),
    (["--rate", "1e12"], r"run\.rate: 1e\+12 Hz is above the maximum 100000 Hz"),
    (["--rate", "1e308"], r"run\.rate: 1e\+308 Hz is above the maximum"),
    (["--duration", "10000", "--rate", "10000"], r"1e\+08 ticks is above the maximum 1e\+07"),
])
def test_run_size_refused_before_the_run(args, match, capsys, no_runs):
    code, _, err = main(["simulate", "circle", *args], capsys)
    assert code == 2 and re.search(match, err), err


def test_run_size_bounds_hold_for_files_and_overrides():
    sc = Scenario.load("circle")
    with pytest.raises(ScenarioError, match="MAX_DURATION_S"):
        sc.with_overrides(duration=scenario_mod.MAX_DURATION_S * 1.01)
    with pytest.raises(ScenarioError, match="MAX_RATE_HZ"):
        Scenario.from_toml(mutate("rate = 1000.0", "rate = 1e6"))
    with pytest.raises(ScenarioError, match="MAX_TICKS"):
        sc.with_overrides(rate=scenario_mod.MAX_RATE_HZ,
                          duration=1.01 * scenario_mod.MAX_TICKS / scenario_mod.MAX_RATE_HZ)
    # at the bounds themselves the scenario is accepted
    ok = sc.with_overrides(rate=scenario_mod.MAX_RATE_HZ,
                           duration=scenario_mod.MAX_TICKS / scenario_mod.MAX_RATE_HZ)
    assert ok.rate * ok.duration == scenario_mod.MAX_TICKS


def test_max_iter_has_a_maximum():
    sc = Scenario.load("circle")
    assert sc.with_overrides(max_iter=scenario_mod.MAX_ITER).max_iter == scenario_mod.MAX_ITER
    with pytest.raises(ScenarioError, match=r"sampled\.max_iter: .* above the maximum"):
        sc.with_overrides(max_iter=scenario_mod.MAX_ITER + 1)
    with pytest.raises(ScenarioError, match=r"sampled\.max_iter"):
        Scenario.from_toml(mutate("max_iter = 5000", "max_iter = 100000000"))


def test_small_eps_refused_in_continuous_mode_only(capsys, no_runs):
    code, _, err = main(["simulate", "circle", "--eps", "1e-12"], capsys)
    assert code == 2 and err.startswith("stewart-dnn: error: controller.eps:")
    assert "MAX_TIME_CONSTANTS" in err and "sampled" in err  # the reason, and the way out
    sc = Scenario.load("circle")
    # the bound is duration / ε ≤ MAX_TIME_CONSTANTS
    eps_min = sc.duration / scenario_mod.MAX_TIME_CONSTANTS
    assert sc.with_overrides(eps=eps_min).eps == eps_min
    with pytest.raises(ScenarioError, match="controller.eps"):
        sc.with_overrides(eps=eps_min / 2)
    # sampled mode: ε does not change the discrete network, so it is not bounded
    assert sc.with_overrides(mode="sampled", eps=1e-12, gain=50.0).eps == 1e-12


def test_unstable_sampled_gain_refused(capsys, no_runs):
    code, _, err = main(["simulate", "circle", "--mode", "sampled", "--gain", "5000"], capsys)
    assert code == 2 and "gain: K = 5000 1/s at 1000 Hz" in err
    sc = Scenario.load("circle")
    assert sc.with_overrides(mode="sampled", gain=1999.0).gain == 1999.0
    with pytest.raises(ScenarioError, match="sampled.gain"):
        Scenario.from_toml(mutate("mode = \"continuous\"", "mode = \"sampled\"",
                                  mutate("gain = 50.0", "gain = 2000.0")))


# ------------------------------------------------------------------ TOML types
def test_trajectory_type_list_is_a_scenario_error():
    with pytest.raises(ScenarioError, match=r"trajectory\.type: expected one of .* got \[1\]"):
        Scenario.from_toml(mutate('type = "circle"', "type = [1]"))


WRONG = {"str": "[1]", "bool": '"yes"', "count": "2.5", "pos": '"fast"', "nonneg": "[0]",
         "vec3": "[1, 2]", "num": '"north"', "time": "{a = 1}", "any": "{a = 1}"}
SECTION_OF = {"": None}
KEYS = [(section, key, kind) for section, keys in scenario_tables.SCHEMA.items()
        for key, kind in keys.items()
        if not (section == "geometry" and key not in ("base_points", "home_height"))]
KEYS += [("trajectory", key, kind)
         for key, kind in scenario_tables.TRAJECTORY_KEYS["circle"].items()]


@pytest.mark.parametrize("section, key, kind", KEYS, ids=lambda v: str(v))
def test_every_key_with_a_wrong_type_names_the_key(section, key, kind):
    """Each schema key, given a value of a wrong TOML type, is a ScenarioError naming it."""
    text = circle_text()
    value = WRONG[kind]
    if section == "":
        text = f"{key} = {value}\n" + re.sub(rf"^{key} = .*$", "", text, flags=re.M)
    elif section == "geometry":
        inline = re.sub(rf"^{key} = .*$", f"{key} = {value}", STROKE_GEOMETRY, flags=re.M)
        text = mutate('preset = "paper"', inline, text)
    else:
        lines = [ln for ln in text.splitlines()
                 if not re.match(rf"^{key}\s*=", ln) or not _in_section(text, ln, section)]
        text = "\n".join(lines)
        if f"[{section}]" in text:
            text = text.replace(f"[{section}]\n", f"[{section}]\n{key} = {value}\n", 1)
        else:
            text += f"\n[{section}]\n{key} = {value}\n"
    with pytest.raises(ScenarioError) as info:
        Scenario.from_toml(text, source="t.toml")
    full = key if section == "" else f"{section}.{key}"
    assert f"t.toml: {full}" in str(info.value), str(info.value)


def _in_section(text, line, section):
    current = ""
    for ln in text.splitlines():
        m = re.match(r"^\[([^\]]+)\]", ln)
        if m:
            current = m.group(1)
        if ln == line:
            return current == section
    return False


def test_huge_integers_and_deep_nesting_are_scenario_errors():
    with pytest.raises(ScenarioError, match="controller.eta: expected a finite number"):
        Scenario.from_toml(mutate("eta = 0.25", "eta = 1" + "0" * 400))
    with pytest.raises(ScenarioError, match="not valid TOML"):
        Scenario.from_toml(mutate("eta = 0.25", "eta = 1" + "0" * 5000))
    with pytest.raises(ScenarioError, match="not valid TOML"):
        Scenario.from_toml("x = " + "[" * 5000 + "]" * 5000)
    with pytest.raises(ScenarioError, match="MAX_MAGNITUDE"):
        Scenario.from_toml(mutate("radius = 0.08", "radius = 1e300"))
    with pytest.raises(ScenarioError, match="trajectory.period: .* shorter than"):
        Scenario.from_toml(mutate("period = 2.0", "period = 1e-300"))


def test_wrong_override_types_are_scenario_errors():
    sc = Scenario.load("circle")
    for field, value, key in [("duration", "2", "run.duration"), ("polish", "yes", "polish"),
                              ("max_iter", True, "max_iter"), ("faults", 3, "faults"),
                              ("L1", "x", "controller.L1"), ("geometry", 1, "geometry"),
                              ("trajectory", None, None), ("stroke", 1, "controller.stroke"),
                              ("initial_pose", [0, 0, 1], "initial")]:
        if value is None:
            continue
        with pytest.raises(ScenarioError, match=key):
            sc.with_overrides(**{field: value})


def test_scenario_file_that_is_not_a_regular_file(tmp_path, capsys, no_runs):
    for path in ("/dev/zero", str(tmp_path)):
        code, _, err = main(["simulate", path], capsys)
        assert code == 2 and "not a regular file" in err and path in err
    bad = tmp_path / "latin1.toml"
    bad.write_bytes(b"name = \"caf\xe9\"\n")
    with pytest.raises(ScenarioError, match="not UTF-8"):
        Scenario.load(bad)


# ------------------------------------------------------------------ paths before the run
def test_out_checked_before_the_run(tmp_path, capsys, no_runs):
    code, _, err = main(["simulate", "circle", "--out", "/proc/x"], capsys)
    assert code == 2 and err.startswith("stewart-dnn: error: --out /proc/x: cannot write")
    f = tmp_path / "file"
    f.write_text("x")
    code, _, err = main(["simulate", "circle", "--out", str(f)], capsys)
    assert code == 2 and "exists and is not a directory" in err
    code, _, err = main(["reproduce", "--out", str(f / "sub")], capsys)
    assert code == 2 and "--out" in err


def test_out_created_by_a_failed_run_is_removed(tmp_path, capsys, no_runs):
    out = tmp_path / "new"
    with pytest.raises(RunReached):
        cli.main(["simulate", "circle", "--out", str(out)])
    assert not out.exists()


def test_readme_checked_before_the_run(tmp_path, capsys, no_runs):
    code, _, err = main(["reproduce", "--readme", "/missing/README.md"], capsys)
    assert code == 2 and err == "stewart-dnn: error: readme /missing/README.md: no such file"
    plain = tmp_path / "R.md"
    plain.write_text("no markers here\n")
    code, _, err = main(["reproduce", "--readme", str(plain), "--out", str(tmp_path / "o")],
                        capsys)
    assert code == 2 and "no reproduce markers" in err
    good = tmp_path / "G.md"
    good.write_text(f"a\n{report_mod.README_BEGIN}\n{report_mod.README_END}\nb\n")
    assert report_mod.check_readme(good) == good
    with pytest.raises(RunReached):  # a good README gets as far as the runs
        cli.main(["reproduce", "--readme", str(good), "--out", str(tmp_path / "o")])


# ------------------------------------------------------------------ JSON
def test_ik_at_a_singular_pose_prints_strict_json(capsys):
    code, out, _ = main(["ik", "--position", "0", "0", "0"], capsys)
    assert code == 0
    obj = strict_json(out)
    assert obj["jacobian_condition"] is None and obj["singular"] is True
    code, out, _ = main(["ik"], capsys)
    obj = strict_json(out)
    assert obj["singular"] is False and obj["jacobian_condition"] > 1


@pytest.mark.slow
def test_simulate_json_and_metrics_file_are_strict(tmp_path):
    import subprocess
    import sys

    # a 0.05 s sampled run: the error after the 0.1 s transient is not measured (NaN inside)
    p = subprocess.run([sys.executable, "-m", "stewart_dnn", "simulate", "circle", "--mode",
                        "sampled", "--duration", "0.05", "--json", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    obj = strict_json(p.stdout.splitlines()[0] if p.stdout.startswith("{") else p.stdout)
    assert obj["metrics"]["max_error_after_transient_m"] is None
    strict_json((tmp_path / "o" / "metrics.json").read_text())


def test_report_summary_json_is_strict(tmp_path, monkeypatch):
    from stewart_dnn.report import Run, reproduce

    rows = reproduce(tmp_path, runs=[Run("circle", "sampled", "pinv", {"duration": 0.02})],
                     figures=False, log=lambda m: None)
    assert rows[0]["metrics"]["max_error_after_transient_m"] is None
    strict_json((tmp_path / "summary.json").read_text())


# ------------------------------------------------------------------ Geometry.load
GOOD = Geometry.paper().to_dict()


@pytest.mark.parametrize("name, content, match", [
    ("a.toml", "base_points = [[1, 2", "not valid TOML"),
    ("a.json", '{"base_points": [[1, 2', "not valid JSON"),
    ("a.json", "[1, 2, 3]", "expected a table of keys"),
    ("a.json", json.dumps({**GOOD, "home_height": [1]}), "home_height: expected a number"),
    ("a.json", json.dumps({**GOOD, "home_height": "high"}), "home_height: expected a number"),
    ("a.json", json.dumps({**GOOD, "stroke": "long"}), r"stroke: expected \[r_min, r_max\]"),
    ("a.json", json.dumps({**GOOD, "stroke": [1, 2, 3]}), r"stroke: expected \[r_min, r_max\]"),
    ("a.json", json.dumps({**GOOD, "name": 7}), "name: expected a string"),
    ("a.json", json.dumps({**GOOD, "base_points": "six"}), "base_points: expected numbers"),
    ("a.json", json.dumps({**GOOD, "base_points": [[1, 2, 3]] * 5}), "base_points: expected shape"),
    ("a.json", json.dumps({**GOOD, "base_points": [[1, 2]] * 6}), "base_points: expected shape"),
    ("a.json", json.dumps({**GOOD, "platform_points": [[1, {}, 3]] * 6}), "platform_points"),
    ("a.json", json.dumps({**GOOD, "base_points": [[math.nan, 0, 0], *GOOD["base_points"][1:]]}),
     "base_points: contains NaN"),
    ("a.toml", "base_points = [[1" + "0" * 400 + ", 0, 0]]\nplatform_points = 1", "base_points"),
    ("a.json", "[" * 5000 + "]" * 5000, "nested too deeply"),
    ("a.toml", "x = " + "[" * 5000 + "]" * 5000, "nested too deeply"),
    ("a.json", b"\xff\xfe{}", "not UTF-8"),
    ("a.json", "", "not valid JSON"),
    ("a.yaml", "{}", r"expected a \.toml or \.json file"),
])
def test_geometry_load_garbage_is_a_value_error_naming_the_key(tmp_path, name, content, match):
    p = tmp_path / name
    (p.write_bytes if isinstance(content, bytes) else p.write_text)(content)
    with pytest.raises(ValueError, match=match) as info:
        Geometry.load(p)
    assert str(p) in str(info.value)


def test_geometry_load_of_special_paths(tmp_path):
    for path in (tmp_path / "none.toml", "/dev/null.json"):
        with pytest.raises(ValueError, match="no such file"):
            Geometry.load(path)
    d = tmp_path / "dir.json"
    d.mkdir()
    with pytest.raises(ValueError, match="not a regular file"):
        Geometry.load(d)
    big = tmp_path / "big.json"
    big.write_text(" " * (2 << 20))
    with pytest.raises(ValueError, match="larger than"):
        Geometry.load(big)


# ------------------------------------------------------------------ CLI numbers
@pytest.mark.parametrize("args, flag", [
    (["ik", "--position", "nan", "0", "1"], "--position"),
    (["ik", "--position", "0", "0", "inf"], "--position"),
    (["ik", "--euler-deg", "0", "-inf", "0"], "--euler-deg"),
    (["ik", "--position", "0", "0", "1e300"], "--position"),
    (["fk", "1", "1", "1", "1", "1", "nan"], "R"),
    (["fk", "1", "1", "1", "1", "1", "1e300"], "R"),
    (["fk", "1", "1", "1", "1", "1", "-1"], "R"),
    (["simulate", "circle", "--rate", "inf"], "--rate"),
    (["simulate", "circle", "--eps", "nan"], "--eps"),
    (["simulate", "circle", "--eta", "0"], "--eta"),
    (["simulate", "circle", "--duration", "-1"], "--duration"),
    (["simulate", "circle", "--gain", "inf"], "--gain"),
])
def test_every_numeric_argument_finite_and_in_range(args, flag, capsys, no_runs):
    code, _, err = main(args, capsys)
    assert code == 2 and f"argument {flag}" in err, err


# ------------------------------------------------------------------ new scenario keys
def with_controller(extra, geometry=None):
    text = circle_text()
    if geometry:
        text = mutate('preset = "paper"', geometry, text)
    return mutate("[controller]\n", "[controller]\n" + extra + "\n", text)


def test_stroke_keys():
    sc = Scenario.from_toml(with_controller("stroke = true\nstroke_margin = 0.02",
                                            STROKE_GEOMETRY))
    assert sc.stroke is True and sc.stroke_margin == 0.02
    assert Scenario.load("circle").stroke is False
    for extra, geometry, match in [
        ("stroke = true", None, "controller.stroke: the geometry has no stroke"),
        ("stroke = 1", STROKE_GEOMETRY, "controller.stroke: expected true or false"),
        ("stroke = true\nstroke_margin = -0.1", STROKE_GEOMETRY,
         "controller.stroke_margin: expected a non-negative"),
        ("stroke_margin = 0.01", STROKE_GEOMETRY, "controller.stroke_margin: only used with"),
        ("stroke = true\nstroke_margin = 0.35", STROKE_GEOMETRY, "leaves no room"),
        ("stroke = true\nstroke_margin = 0.3", STROKE_GEOMETRY, "within stroke_margin"),
    ]:
        with pytest.raises(ScenarioError, match=match):
            Scenario.from_toml(with_controller(extra, geometry))


def test_cond_threshold_key():
    assert Scenario.load("circle").cond_threshold == scenario_mod.DEFAULT_COND_THRESHOLD == 1e6
    assert Scenario.from_toml(with_controller("cond_threshold = 1e4")).cond_threshold == 1e4
    for value, match in [("0", "expected a positive"), ("-5", "expected a positive"),
                         ("0.5", "below 1"), ('"big"', "expected a number"),
                         ("inf", "expected a finite")]:
        with pytest.raises(ScenarioError, match=f"controller.cond_threshold: .*{match}"):
            Scenario.from_toml(with_controller(f"cond_threshold = {value}"))


FAULTS = """
[[faults]]
leg = 2
at = 0.5
kind = "locked"

[[faults]]
leg = 4
at = 1.0
kind = "slow"
eta = 0.05
"""


def test_faults_parse_into_fault_objects():
    sc = Scenario.from_toml(circle_text() + FAULTS)
    assert sc.faults == (Fault(2, 0.5, "locked"), Fault(4, 1.0, "slow", 0.05))
    assert Scenario.load("circle").faults == ()
    assert sc.with_overrides(faults=[Fault(0, 0.0, "locked")]).faults == (
        Fault(0, 0.0, "locked"),)


@pytest.mark.parametrize("table, match", [
    ('leg = 6\nat = 0.5\nkind = "locked"', r"faults\[0\]\.leg: expected an integer 0\.\.5"),
    ('leg = -1\nat = 0.5\nkind = "locked"', r"faults\[0\]\.leg"),
    ('leg = 1.0\nat = 0.5\nkind = "locked"', r"faults\[0\]\.leg"),
    ('leg = true\nat = 0.5\nkind = "locked"', r"faults\[0\]\.leg"),
    ('leg = 1\nat = -0.5\nkind = "locked"', r"faults\[0\]\.at: expected a time ≥ 0"),
    ('leg = 1\nat = nan\nkind = "locked"', r"faults\[0\]\.at: expected a finite"),
    ('leg = 1\nat = "soon"\nkind = "locked"', r"faults\[0\]\.at: expected a number"),
    ('leg = 1\nat = 0.5\nkind = "broken"', r"faults\[0\]\.kind: expected one of locked, slow"),
    ('leg = 1\nat = 0.5\nkind = "slow"', r"faults\[0\]\.eta: required"),
    ('leg = 1\nat = 0.5\nkind = "slow"\neta = 0', r"faults\[0\]\.eta: expected a positive"),
    ('leg = 1\nat = 0.5\nkind = "slow"\neta = inf', r"faults\[0\]\.eta: expected a finite"),
    ('leg = 1\nat = 0.5\nkind = "locked"\neta = 0.1', r"faults\[0\]\.eta: not allowed"),
    ('leg = 1\nat = 0.5', r"faults\[0\]\.kind: missing"),
    ('leg = 1\nat = 0.5\nkind = "locked"\ncolour = 1', r"faults\[0\]\.colour: unknown key"),
])
def test_bad_fault_names_the_field(table, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_toml(circle_text() + f"\n[[faults]]\n{table}\n")


def test_faults_not_an_array_of_tables():
    with pytest.raises(ScenarioError, match=r"faults: expected an array of tables"):
        Scenario.from_toml("faults = 3\n" + circle_text())
    with pytest.raises(ScenarioError, match=r"faults\[0\]: expected a table"):
        Scenario.from_toml("faults = [3]\n" + circle_text())


# ------------------------------------------------------------------ initial pose
@pytest.mark.parametrize("old, new, match", [
    ("center = [-0.04, 0.06, 1.05]", "center = [-0.04, 0.06, -1.05]",
     "initial.position: z = -1.05 m is at or below the base"),
    ("center = [-0.04, 0.06, 1.05]", "center = [-0.04, 0.06, 0.0]",
     "initial.position: z = 0 m is at or below the base"),
    ("[paper]", "[initial]\nposition = [0.0, 0.0, 0.3]\neuler_deg = [60.0, 0.0, 0.0]\n[paper]",
     "initial: platform point .* at or below the base"),
])
def test_initial_pose_below_or_in_the_base_plane(old, new, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_toml(mutate(old, new))


def test_initial_pose_at_a_singular_configuration():
    # the platform 1 nm above the base plane: the legs are horizontal to 1e-9, and no leg
    # rate can move the platform up (Jacobian condition ~1e9)
    text = mutate("[paper]", "[initial]\nposition = [0.0, 0.0, 1e-9]\n[paper]")
    with pytest.raises(ScenarioError, match="initial: the pose is singular"):
        Scenario.from_toml(text)


# ------------------------------------------------------------------ the doc's table
# the first table: bad input, refused before any work (the runs are not run); the table
# of hard tasks at run time is checked by tests/test_safety.py
_DOC = (ROOT / "docs" / "robustness.md").read_text().split("## Hard tasks at run time")[0]
TABLE = [line for line in _DOC.splitlines() if line.startswith("| ") and "`stewart-dnn" in line]
CELL = re.compile(r"`([^`]*)`")


def _row(line):
    cells = [c.strip() for c in line.strip().strip("|").split("|")]
    return cells[0], CELL.search(cells[1]).group(1), cells[2], cells[3]


@pytest.mark.parametrize("line", TABLE, ids=[_row(t)[0] for t in TABLE])
def test_doc_table(line, capsys, no_runs, monkeypatch):
    name, command, exit_cell, message_cell = _row(line)
    if exit_cell.startswith("TODO"):
        pytest.skip("row left for the lead's runtime work")
    monkeypatch.chdir(ROOT)
    argv = shlex.split(command)
    assert argv[0] == "stewart-dnn"
    code, out, err = main(argv[1:], capsys)
    want = CELL.search(message_cell).group(1)
    assert code == int(exit_cell), (command, code, err)
    if code == 0:
        assert want in out, out
    else:
        assert err.startswith(want), err


def test_every_scenario_key_is_documented():
    doc = (ROOT / "docs" / "scenarios.md").read_text()
    keys = [k for keys in scenario_tables.SCHEMA.values() for k in keys]
    keys += ["faults", *scenario_tables.TRAJECTORY_KEYS["circle"], "leg", "at", "kind"]
    missing = [k for k in keys if f"`{k}" not in doc and f"[[{k}]]" not in doc]
    assert not missing, missing
