"""Budgets of memory and time, each ceiling refused before any work (issue 17, item 3;
docs/robustness.md, "Budgets").

"Before any work" is shown by making every function that would start a run (or a Dask
cluster) fail the test when it is called, and by checking that no output was written.
"""

import importlib
import re
from importlib import resources

import pytest

from stewart_dnn import cli
from stewart_dnn import scenario as scenario_mod
from stewart_dnn.errors import ScenarioError
from stewart_dnn.run import check_series_size, simulate, simulate_batch
from stewart_dnn.scenario import Scenario
from stewart_dnn.sweep import SweepError, load_spec
from stewart_dnn.sweep import run as sweep_run
from stewart_dnn.sweep import spec as spec_mod

sim_mod = importlib.import_module("stewart_dnn.run")  # the run package, its engines


class RunReached(AssertionError):
    pass


def _reached(*a, **k):
    raise RunReached("work was started")


@pytest.fixture
def no_runs(monkeypatch):
    for engine, name in ((sim_mod.continuous, "run_continuous"),
                         (sim_mod.sampled, "run_sampled"), (sim_mod.compiled, "run_compiled")):
        monkeypatch.setattr(engine, name, _reached)
    for name in ("_client", "_warm", "require_extra"):
        monkeypatch.setattr(sweep_run, name, _reached)


def main(args, capsys):
    """``stewart-dnn ARGS`` in-process: (exit code, last stderr line)."""
    try:
        code = cli.main(args)
    except SystemExit as exc:
        code = exc.code
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return code, (err.strip().splitlines() or [""])[-1]


def test_budgets_and_their_ceilings_are_consistent():
    s = scenario_mod
    assert s.MAX_SERIES_TICKS == s.MEMORY_BUDGET_BYTES // s.SERIES_BYTES_PER_TICK
    assert s.MAX_PHYSICS_STEPS == int(s.TIME_BUDGET_S / s.PHYSICS_STEP_COST_S)
    assert s.MAX_SWEEP_TICKS == int(s.BUDGET_CORES * s.TIME_BUDGET_S / s.TICK_COST_S)
    # the 10⁷-tick run exceeds the series budget, so it needs record="metrics"
    assert s.MAX_SERIES_TICKS < s.MAX_TICKS


# ------------------------------------------------------------------ recorded series
def test_long_series_refused_on_the_cli_before_the_run(tmp_path, capsys, no_runs):
    out = tmp_path / "run"
    code, err = main(["simulate", "circle", "--mode", "sampled", "--rate", "100000",
                      "--duration", "100", "--out", str(out)], capsys)
    assert code == 2
    assert "run.duration × run.rate" in err and "MAX_SERIES_TICKS" in err
    assert "--record metrics" in err and "2 GB" in err
    assert not out.exists() or not any(out.iterdir())


def test_long_continuous_run_refused_too(no_runs):
    n = scenario_mod.MAX_SERIES_TICKS
    with pytest.raises(ScenarioError, match="MAX_SERIES_TICKS"):
        simulate("circle", mode="continuous", rate=10_000.0, duration=1.01 * n / 10_000.0,
                 eps=1.0)


def test_series_bound_is_the_budget():
    check_series_size(scenario_mod.MAX_SERIES_TICKS)  # at the bound: accepted
    with pytest.raises(ScenarioError, match="MEMORY_BUDGET|memory budget"):
        check_series_size(scenario_mod.MAX_SERIES_TICKS + 1)


def test_a_max_ticks_metrics_run_passes_the_checks(monkeypatch):
    """10⁷ ticks (MAX_TICKS) with record="metrics" reaches the compiled loop, asked to keep
    no series (the loop itself is replaced: the suite does not run it)."""
    seen = {}

    def fake(scs, ctrls, record, progress, stride=0, tasks=(), limits=()):
        seen.update(ticks=round(scs[0].duration * scs[0].rate), record=record, stride=stride)
        raise RunReached

    monkeypatch.setattr(sim_mod.compiled, "run_compiled", fake)
    with pytest.raises(RunReached):
        simulate("circle", mode="sampled", rate=1e5, duration=100.0, record="metrics")
    assert seen == {"ticks": scenario_mod.MAX_TICKS, "record": "metrics", "stride": 0}


def test_record_metrics_refusals(no_runs):
    with pytest.raises(ScenarioError, match="record: expected one of series, metrics"):
        simulate("circle", record="all")
    with pytest.raises(ScenarioError, match="record: 'metrics' runs the compiled sampled"):
        simulate("circle", mode="continuous", record="metrics")
    with pytest.raises(ScenarioError, match="compare_exact"):
        simulate("circle", mode="sampled", record="metrics", compare_exact="all")


def test_batch_series_bounded_by_scenarios_times_ticks(no_runs):
    sc = Scenario.load("circle").with_overrides(mode="sampled", rate=1e5, duration=10.0)
    with pytest.raises(ScenarioError, match=r"scenarios × run\.duration × run\.rate"):
        simulate_batch([sc, sc, sc], record="series")  # 3·10⁶ ticks


def test_record_metrics_run_writes_only_metrics_with_progress(tmp_path, capsys):
    out = tmp_path / "run"
    code = cli.main(["simulate", "circle", "--mode", "sampled", "--duration", "0.05",
                     "--record", "metrics", "--progress", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 0
    assert sorted(p.name for p in out.iterdir()) == ["geometry.json", "metrics.json"]
    assert "circle: 100.0 %" in err  # the compiled loop reports its chunks


def test_record_metrics_refuses_animate(tmp_path, capsys, no_runs):
    code, err = main(["simulate", "circle", "--mode", "sampled", "--record", "metrics",
                      "--animate", str(tmp_path / "a.gif")], capsys)
    assert code == 2 and "--animate" in err and "--record metrics" in err


# ------------------------------------------------------------------ MuJoCo physics steps
def _mujoco_toml(timestep: str) -> str:
    text = resources.files("stewart_dnn.scenarios").joinpath("circle.toml").read_text()
    text = text.replace('mode = "continuous"', 'mode = "sampled"', 1)
    return text + f'\n[plant]\nkind = "mujoco"\ntimestep = {timestep}\n'


def test_tiny_physics_timestep_refused_naming_the_key(tmp_path, capsys, no_runs):
    with pytest.raises(ScenarioError, match=r"plant\.timestep: 1e-09 s .*MAX_PHYSICS_STEPS"):
        Scenario.from_toml(_mujoco_toml("1e-9"))
    f = tmp_path / "s.toml"
    f.write_text(_mujoco_toml("1e-9"))
    code, err = main(["simulate", str(f), "--out", str(tmp_path / "run")], capsys)
    assert code == 2 and "plant.timestep" in err and "1 h" in err
    assert not (tmp_path / "run").exists()


def test_physics_bound_is_the_budget():
    sc = Scenario.from_toml(_mujoco_toml("1e-6"))
    # at the ceiling: accepted; above: refused (the same check for overrides)
    h = sc.duration / scenario_mod.MAX_PHYSICS_STEPS
    assert Scenario.from_toml(_mujoco_toml(repr(h * 1.001))).plant == "mujoco"
    with pytest.raises(ScenarioError, match="plant.timestep"):
        sc.with_overrides(duration=1.01 * scenario_mod.MAX_PHYSICS_STEPS * 1e-6)
    # the kinematic plant has no physics steps to bound
    text = _mujoco_toml("1e-9").replace('kind = "mujoco"', 'kind = "kinematic"')
    text = text.replace("timestep = 1e-9\n", "")
    assert Scenario.from_toml(text).plant == "kinematic"


# ------------------------------------------------------------------ sweeps
def test_workers_bounded_by_cores(tmp_path, capsys, no_runs, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sweep_run.os, "cpu_count", lambda: 2)
    code, err = main(["sweep", "feasibility", "--workers", "100000"], capsys)
    assert code == 2 and "--workers" in err and "MAX_WORKERS_PER_CORE" in err
    assert "1..8" in err
    assert list(tmp_path.iterdir()) == []  # no output directory
    sweep_run.check_workers(8)
    with pytest.raises(SweepError, match="workers: expected an integer 1..8"):
        sweep_run.run_sweep("feasibility", tmp_path / "out", workers=9)
    assert not (tmp_path / "out").exists()


def test_sweep_cells_times_ticks_bounded(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "circle"\n[set]\nmode = "sampled"\nrate = 100000.0\n'
                 'duration = 100.0\n[axes]\neta = {from = 0.1, to = 0.3, num = 35}\n')
    # 35 cells × (0.02 s + 10⁷ ticks × 21 µs) / 2 cores = 3675 s > 1 h
    with pytest.raises(SweepError, match=re.escape("35 cells would take about 1.02 h")) as info:
        load_spec(f).cells()
    assert "--budget" in str(info.value)
    assert len(load_spec(f, budget_s=4000).cells()) == 35  # a larger budget, asked for
    f.write_text(f.read_text().replace("num = 35", "num = 30"))
    assert len(load_spec(f).cells()) == 30  # 3150 s: within the budget


def test_a_sweep_of_many_short_cells_is_costed_per_cell(tmp_path, monkeypatch):
    # 1000 × 1000 cells of 0.01 s: few ticks, but a million cells of scheduling and rows
    f = tmp_path / "s.toml"
    f.write_text('base = "circle"\n[set]\nmode = "sampled"\nduration = 0.01\n[axes]\n'
                 'eta = {from = 0.1, to = 0.3, num = 1000}\n'
                 'sampled_gain = {from = 10, to = 60, num = 1000}\n')
    built = []
    monkeypatch.setattr(spec_mod, "_build", lambda *a: built.append(a))
    with pytest.raises(SweepError, match="1000000 cells, above MAX_SWEEP_CELLS"):
        load_spec(f)
    f.write_text(f.read_text().replace("num = 1000}", "num = 300}"))  # 90 000 cells
    # 90 000 × (0.02 s + 11 ticks × 21 µs) / 2 cores ≈ 910 s: the cells' cost, not their ticks
    with pytest.raises(SweepError, match=r"90000 cells would take about .*910 s: 0.02 s a cell"):
        load_spec(f, budget_s=600)
    assert built == []  # refused before a single cell was built


@pytest.mark.parametrize("axis, what", [
    ("eta = {from = 0.1, to = 0.3, num = 1e11}", "num: 100000000000 values, above"),
    ('"geometry.perturb" = {normal = 0.001, n = 1000000}', "n: 1000000 samples"),
])
def test_an_axis_too_long_is_refused_before_its_values_are_made(tmp_path, axis, what):
    f = tmp_path / "s.toml"
    f.write_text(f'base = "circle"\n[set]\nmode = "sampled"\n[axes]\n{axis}\n')
    with pytest.raises(SweepError, match=re.escape(what)):
        load_spec(f)


@pytest.mark.parametrize("name", ["x/../../../../../escape", "..", "a\\b", "", "/abs",
                                  "tab\there"])
def test_a_sweep_name_is_a_plain_name(tmp_path, name):
    f = tmp_path / "s.toml"
    f.write_text(f'name = {name!r}\nbase = "circle"\n[set]\nmode = "sampled"\n'
                 '[axes]\neta = [0.2, 0.3]\n'.replace("'", '"'))
    if name == "":  # an empty name is no name: the file's stem
        assert load_spec(f).name == "s"
        return
    with pytest.raises(SweepError, match="name: expected a plain name"):
        load_spec(f)


def test_a_sweep_file_nested_too_deeply_is_a_clean_error(tmp_path):
    f = tmp_path / "deep.toml"
    f.write_text('base = "circle"\nx = ' + "[" * 50_000 + "]" * 50_000 + "\n")
    with pytest.raises(SweepError, match="not valid TOML .*nested too deeply"):
        load_spec(f)


def test_a_runs_worst_case_is_bounded_by_its_own_budget():
    from stewart_dnn.run import compiled

    # tol = 1e-300: every tick may spend its max_iter steps; 10⁶ steps × 2001 ticks
    sc = Scenario.load("circle").with_overrides(mode="sampled", tol=1e-300, max_iter=1_000_000)
    ctrl = sc.controller()
    worst = compiled.n_ticks(sc) * compiled.worst_tick_s(ctrl.packed)
    with pytest.raises(ScenarioError, match=r"sampled.max_iter: .*\(run.budget_s = "):
        compiled.check_step_budget([sc.with_overrides(budget_s=worst / 2)], [ctrl.packed])
    compiled.check_step_budget([sc.with_overrides(budget_s=worst * 2)], [ctrl.packed])
    with pytest.raises(ScenarioError, match="run.budget_s: expected a positive number"):
        sc.with_overrides(budget_s=-1.0)


def test_simulate_takes_a_budget_from_the_command_line(capsys):
    code, err = main(["simulate", "circle", "--mode", "sampled", "--duration", "100",
                      "--rate", "100000", "--record", "metrics", "--budget", "10"], capsys)
    assert code == 2 and "run.budget_s" in err and "--budget" in err
