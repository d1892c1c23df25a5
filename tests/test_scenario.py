import re
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from stewart_dnn.scenario import PAPER_SCENARIOS, SHIPPED_SCENARIOS, Scenario, ScenarioError


def shipped(name):
    return resources.files("stewart_dnn.scenarios").joinpath(f"{name}.toml").read_text()


@pytest.mark.parametrize("name", PAPER_SCENARIOS)
def test_shipped_scenarios_load(name):
    sc = Scenario.load(name)
    assert sc.name == name
    assert sc.mode == "continuous" and sc.gain == 0.0 and sc.solver == "dnn"
    # Paper-faithful start (errata 6): on the path's first point with R = I.
    np.testing.assert_allclose(sc.initial_pose.position, sc.trajectory.position(0.0))
    np.testing.assert_array_equal(sc.initial_pose.rotation, np.eye(3))
    assert sc.paper_max_error_m is not None and sc.paper_quote


def test_paper_values():
    c, i, s = (Scenario.load(n) for n in PAPER_SCENARIOS)
    assert (c.eta, c.eps, c.duration) == (0.25, 0.01, 2.0)
    assert (i.eta, i.eps, i.trajectory.period) == (0.25, 0.01, 4.0)
    assert (s.eta, s.eps, s.trajectory.edge_time) == (0.6, 0.001, 0.3)
    assert c.trajectory.radius == 0.08 and i.trajectory.a == 0.15 and s.trajectory.side == 0.08


def test_interpreted_values_quote_the_paper():
    # Every value that contradicts the paper's text keeps the paper's words beside it.
    assert '"at the speed of 2 m/s"' in shipped("circle")
    assert '"at a constant speed 1 m/s"' in shipped("infinity")
    assert '"at the desired speed 1.0 m/s"' in shipped("square")


def mutate(name, old, new):
    text = shipped(name)
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.parametrize("old, new, match", [
    ("radius = 0.08", "radius = 0.08\ncolour = 1", "trajectory.colour: unknown key"),
    ("eta = 0.25", "eta = \"fast\"", "controller.eta: expected a number"),
    ("eta = 0.25", "eta = nan", "controller.eta: expected a finite number"),
    ("eps = 0.01", "eps = inf", "controller.eps: expected a finite number"),
    ("eps = 0.01", "eps = -0.01", "controller.eps: expected a positive"),
    ("duration = 2.0", "duration = 2.0\nspeed = 3", "run.speed: unknown key"),
    ("mode = \"continuous\"", "mode = \"fast\"", "run.mode"),
    ("[run]", "[run]\nsolver = \"magic\"", "run.solver"),
    ("center = [-0.04, 0.06, 1.05]", "center = [-0.04, 0.06]", "trajectory.center"),
    ("type = \"circle\"", "type = \"hexagon\"", "trajectory.type"),
    ("radius = 0.08", "radius = -0.08", "trajectory.radius"),
    ("name = \"circle\"", "name = \"circle\"\nextra = 1", "extra: unknown key"),
    ("max_iter = 5000", "max_iter = 0.5", "sampled.max_iter"),
    ("preset = \"paper\"", "preset = \"mine\"", "geometry.preset"),
    ("[controller]", "[controller]\nL1 = [1, 1, 1, 1, 1, -1]", "controller.L1"),
    ("[controller]", "[controller]\nlength_scale = \"1 m\"",
     "controller.length_scale: expected a number"),
    ("[controller]", "[controller]\nlength_scale = 0.0", "controller.length_scale: expected a pos"),
    ("[controller]", "[controller]\nlength_scale = 1e-7", "controller.length_scale: .*MIN_LENGTH"),
    ("[controller]", "[controller]\nlength_scale = 1e7", "controller.length_scale: .*MAX_MAGNI"),
    ("[controller]", "[controller]\nlength_scal = 1.0", "controller.length_scal: unknown key"),
    # MuJoCo options with the kinematic plant (by default, or said) are not silently unused
    ("[run]", "[plant]\npayload_mass = 5.0\n[run]", "plant.payload_mass: a MuJoCo plant option"),
    ("[run]", "[plant]\nkind = \"kinematic\"\ntimestep = 1e-4\n[run]", "plant.timestep: a MuJoCo"),
])
def test_bad_file_names_the_key(old, new, match):
    with pytest.raises(ScenarioError, match=match):
        Scenario.from_toml(mutate("circle", old, new), source="bad.toml")


def test_initial_pose_outside_stroke(tmp_path):
    text = mutate("circle", "preset = \"paper\"", (
        "base_points = [[0.375, 0.6495, 0], [0.375, -0.6495, 0], [-0.75, 0, 0], "
        "[0.375, 0.6495, 0], [0.375, -0.6495, 0], [-0.75, 0, 0]]\n"
        "platform_points = [[0.7386, 0.1302, 0], [0.7386, -0.1302, 0], [-0.4821, 0.5745, 0], "
        "[-0.2565, 0.7048, 0], [-0.2565, -0.7048, 0], [-0.4821, -0.5745, 0]]\n"
        "stroke = [0.9, 1.1]\nhome_height = 0.95"))
    with pytest.raises(ScenarioError, match="initial: .*outside the stroke"):
        Scenario.from_toml(text)


def test_load_file_and_geometry_file(tmp_path):
    from stewart_dnn import Geometry

    Geometry.paper().save(tmp_path / "g.toml")
    text = mutate("circle", "preset = \"paper\"", "file = \"g.toml\"")
    (tmp_path / "s.toml").write_text(text)
    sc = Scenario.load(tmp_path / "s.toml")
    np.testing.assert_array_equal(sc.geometry.base_points, Geometry.paper().base_points)
    with pytest.raises(ScenarioError, match="no such scenario"):
        Scenario.load(tmp_path / "missing.toml")
    (tmp_path / "bad.toml").write_text("this is = = not toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        Scenario.load(tmp_path / "bad.toml")


def test_overrides():
    sc = Scenario.load("circle").with_overrides(eta=0.22, gain=None)
    assert sc.eta == 0.22 and sc.gain == 0.0
    with pytest.raises(ScenarioError, match="speed: not a scenario setting"):
        Scenario.load("circle").with_overrides(speed=1)
    with pytest.raises(ScenarioError, match="eta"):
        Scenario.load("circle").with_overrides(eta=-1.0)


def test_length_scale_is_a_scenario_setting():
    sc = Scenario.from_toml(mutate("circle", "[controller]", "[controller]\nlength_scale = 0.75"))
    assert sc.length_scale == 0.75 and Scenario.load("circle").length_scale is None
    assert sc.with_overrides(length_scale=2.0).length_scale == 2.0
    with pytest.raises(ScenarioError, match="controller.length_scale"):
        sc.with_overrides(length_scale=-1.0)
    # the MuJoCo options stay with a MuJoCo scenario run on the kinematic plant
    mj = Scenario.from_toml(mutate("circle", "[run]", "[plant]\nkind = \"mujoco\"\n"
                                   "payload_mass = 5.0\n[run]\nmode = \"sampled\""
                                   ).replace('mode = "continuous"', ""))
    assert mj.with_overrides(plant="kinematic").plant_options == {"payload_mass": 5.0}


def test_a_bad_length_scale_exits_2_naming_the_key(tmp_path, capsys):
    from stewart_dnn.cli import main

    path = tmp_path / "s.toml"
    path.write_text(mutate("circle", "[controller]", "[controller]\nlength_scale = -3"))
    assert main(["simulate", str(path), "--mode", "sampled", "--duration", "0.01"]) == 2
    assert "controller.length_scale" in capsys.readouterr().err


def test_files_may_start_with_a_byte_order_mark(tmp_path):
    # Windows editors write one; it is no statement of the file
    from stewart_dnn import Geometry
    from stewart_dnn.sweep.spec import load_spec

    bom = "\ufeff"
    Geometry.paper().save(tmp_path / "g.toml")
    (tmp_path / "g.toml").write_text(bom + (tmp_path / "g.toml").read_text(), encoding="utf-8")
    Geometry.paper().save(tmp_path / "g.json")
    (tmp_path / "g.json").write_text(bom + (tmp_path / "g.json").read_text(), encoding="utf-8")
    scenario = bom + mutate("circle", "preset = \"paper\"", "file = \"g.toml\"")
    (tmp_path / "s.toml").write_text(scenario, encoding="utf-8")
    (tmp_path / "sweep.toml").write_text(bom + 'base = "s.toml"\n[axes]\neta = [0.2, 0.25]\n',
                                         encoding="utf-8")
    assert (tmp_path / "s.toml").read_bytes().startswith(b"\xef\xbb\xbf")
    for name in ("g.toml", "g.json"):
        np.testing.assert_array_equal(Geometry.load(tmp_path / name).base_points,
                                      Geometry.paper().base_points)
    assert Scenario.load(tmp_path / "s.toml").name == "circle"
    assert len(load_spec(tmp_path / "sweep.toml").cells()) == 2
    with pytest.raises(ScenarioError, match="not valid TOML"):  # only at the start
        Scenario.from_toml(bom + scenario)


PENALTY = {"[run]": '[solver]\nsigma = SIGMA\n[run]\nsolver = "penalty"',
           'mode = "continuous"': 'mode = "sampled"', "duration = 2.0": "duration = 0.03"}


def penalty_scenario(sigma: str, **extra: str) -> str:
    text = shipped("circle")
    for old, new in {**PENALTY, **extra}.items():
        assert old in text
        text = text.replace(old, new.replace("SIGMA", sigma), 1)
    return text


@pytest.mark.parametrize("mode", ["sampled", "continuous"])
def test_a_solver_table_sets_the_penalty_networks_sigma(tmp_path, mode):
    from stewart_dnn.run import simulate

    extra = {} if mode == "sampled" else {'mode = "sampled"': 'mode = "continuous"'}
    runs = []
    for sigma in ("100.0", "10000.0"):
        path = tmp_path / f"s{sigma}.toml"
        path.write_text(penalty_scenario(sigma, **extra))
        sc = Scenario.load(path)
        assert sc.solver_options == {"sigma": float(sigma)} and sc.mode == mode
        runs.append(simulate(sc, compare_exact=mode == "sampled"))
    assert all(r.status == "ok" for r in runs)
    # the penalty law: the network's rest point misses the optimum by ∝ 1/σ: τ misses daqp's
    # τ* (sampled), and the task (23c), penalized, is violated: the tracking error (continuous)
    key = "max_gap_to_exact" if mode == "sampled" else "max_error_m"
    ratio = runs[0].metrics[key] / runs[1].metrics[key]
    assert 30 < ratio < 300, ratio


@pytest.mark.parametrize("sigma, solver, match", [
    ("-1.0", "penalty", "solver.sigma: expected a positive number"),
    ("inf", "penalty", "solver.sigma"),
    ("100.0", "dnn", "solver.sigma: an option of run.solver = 'penalty' | 'kennedy_chua' only"),
])
def test_a_bad_sigma_exits_2_naming_the_key(tmp_path, capsys, sigma, solver, match):
    from stewart_dnn.cli import main

    path = tmp_path / "s.toml"
    path.write_text(penalty_scenario(sigma).replace('solver = "penalty"', f'solver = "{solver}"'))
    with pytest.raises(ScenarioError, match=re.escape(match)):
        Scenario.load(path)
    assert main(["simulate", str(path), "--duration", "0.01"]) == 2
    assert match in capsys.readouterr().err


def test_an_unknown_solver_option_is_an_error_naming_it():
    with pytest.raises(ScenarioError, match=r"solver\.rho: unknown key \(allowed: sigma\)"):
        Scenario.from_toml(penalty_scenario("100.0").replace("sigma = 100.0", "rho = 1.0"))
    with pytest.raises(ScenarioError, match="solver: expected a table"):
        Scenario.from_toml("solver = 3\n" + penalty_scenario("100.0").replace(
            "[solver]\nsigma = 100.0\n", ""))


def test_simulate_batch_passes_each_scenarios_sigma():
    from stewart_dnn.run import simulate, simulate_batch

    sc = Scenario.from_toml(penalty_scenario("100.0"))
    scs = [sc, sc.with_overrides(solver_options={"sigma": 1e4})]
    batch = simulate_batch(scs)
    alone = [simulate(s, compare_exact=False) for s in scs]
    errors = [r.metrics["max_error_m"] for r in batch]
    assert errors == [r.metrics["max_error_m"] for r in alone]
    assert errors[0] > 10 * errors[1]  # σ = 100 tracks far worse than σ = 1e4


def test_the_controller_of_a_scenario_is_its_sampled_run_s():
    from stewart_dnn.limits import LegSpeedLimit, StrokeLimit
    from stewart_dnn.qp import RHO

    sc = Scenario.load("circle").with_overrides(mode="sampled", gain=50.0, cond_threshold=1e5)
    ctrl = sc.controller()
    assert ctrl.solver == "dnn" and ctrl.gain == 50.0 and ctrl.compiled
    assert [type(lim) for lim in ctrl.limits] == [LegSpeedLimit]
    opts = ctrl.options
    assert (opts.safety.rho, opts.safety.cond_threshold, opts.compare_exact) == (RHO, 1e5, False)
    assert sc.controller(compare_exact=True).options.compare_exact
    # the stroke at velocity level over one period, then the extra limits
    root = Path(__file__).resolve().parent
    stroked = Scenario.load(root / "data" / "runtime" / "stroke.toml")
    assert stroked.stroke
    extra = LegSpeedLimit(0.2)
    assert [type(lim) for lim in stroked.controller(limits=[extra]).limits] == \
        [LegSpeedLimit, StrokeLimit, LegSpeedLimit]
    # polish = false: the paper's network alone, no relaxation either
    assert sc.with_overrides(polish=False).controller().options.safety.rho == 0.0
    # the exact comparison's reference: daqp, relaxed whatever polish says, no cond monitor
    ref = sc.with_overrides(polish=False).controller(exact=True)
    assert (ref.solver, ref.options.safety.rho, ref.options.safety.cond_threshold) == (
        "exact", RHO, 0.0)


# ---------------------------------------------------------------- the first hour (issue 30)
def _rotary_text(run_table: str = "") -> str:
    """A scenario of a rotary rig given inline ([geometry] and [geometry.actuation], as
    ``stewart-dnn geometry`` writes a file), without a [run] table unless given."""
    from stewart_dnn import Geometry

    geometry = Geometry.hobby().to_text(".toml").replace("[actuation]", "[geometry.actuation]")
    return (f'name = "mine"\n[geometry]\n{geometry}\n[trajectory]\ntype = "circle"\n'
            "center = [0.0, 0.0, 0.115]\nradius = 0.015\nperiod = 1.0\n"
            "[controller]\neta = 10.471975511965976\nlength_scale = 0.075\n" + run_table)


def test_a_rotary_rig_inline_without_run_runs_the_sampled_controller_and_tracks():
    from stewart_dnn import simulate

    sc = Scenario.from_toml(_rotary_text())
    assert sc.geometry.is_rotary and sc.mode == "sampled"
    res = simulate(sc, duration=0.5)
    assert res.scenario.mode == "sampled" and res.scenario.gain == sc.sampled_gain
    assert res.metrics["max_error_m"] < 1e-4
    asked = Scenario.from_toml(_rotary_text('[run]\nmode = "continuous"\n'))
    assert asked.mode == "continuous"  # the paper's mode when asked


def test_every_shipped_and_test_scenario_names_its_mode():
    # the default mode changed (sampled): no shipped or reference answer may change with it
    root = Path(__file__).parent / "data" / "runtime"
    files = [resources.files("stewart_dnn.scenarios").joinpath(f"{n}.toml")
             for n in SHIPPED_SCENARIOS] + sorted(root.glob("*.toml"))
    for f in files:
        assert re.search(r'^mode = "(sampled|continuous)"', f.read_text(), re.M), f


def _seat(tmp_path, old: str = "", new: str = "", csv: str | None = None):
    from stewart_dnn import Scenario

    root = resources.files("stewart_dnn.scenarios")
    text = root.joinpath("motion_seat.toml").read_text().replace(old, new)
    (tmp_path / "s.toml").write_text(text)
    if csv is None:
        (tmp_path / "motion_seat.csv").write_text(root.joinpath("motion_seat.csv").read_text())
    elif csv != "fifo":
        (tmp_path / "motion_seat.csv").write_text(csv)
    return lambda: Scenario.load(tmp_path / "s.toml")


def test_a_task_gain_at_or_beyond_twice_the_rate_is_refused(tmp_path):
    from stewart_dnn.errors import ScenarioError

    _seat(tmp_path, "gain = 20.0 ", "gain = 1999.0 ")()  # below 2·rate: fine
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.gain: K = 2000 1/s at 1000 Hz .*"
                       r"need K < 2·rate = 2000 1/s"):
        _seat(tmp_path, "gain = 20.0 ", "gain = 2000.0 ")()
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.rotation_gain: K = 5000"):
        _seat(tmp_path, "rotation_gain = 20.0", "rotation_gain = 5000.0")()


def test_a_scenarios_csv_that_is_a_fifo_or_swings_is_refused_with_its_line(tmp_path):
    import os

    from stewart_dnn.errors import ScenarioError

    load = _seat(tmp_path, csv="fifo")
    os.mkfifo(tmp_path / "motion_seat.csv")
    with pytest.raises(ScenarioError, match="tasks.*file: .* is not a regular file"):
        load()
    (tmp_path / "motion_seat.csv").unlink()
    load = _seat(tmp_path, csv="t,x,y,z,roll_deg,pitch_deg,yaw_deg\n0,0,0,1,0,0,0\n"
                 "1e-12,0.01,0,1,0,0,0\n2,0.02,0,1,0,0,0\n")
    with pytest.raises(ScenarioError, match=r"motion_seat.csv, line 3: the spline"):
        load()


def test_a_sampled_path_beyond_ten_times_the_rigs_reach_is_refused_with_its_line(tmp_path):
    from stewart_dnn.errors import ScenarioError

    far = ("t,x,y,z,roll_deg,pitch_deg,yaw_deg\n0,0,0,1,0,0,0\n1,0,0,1,0,0,0\n"
           "2,30,0,1,0,0,0\n")  # 30 m: beyond 10 × (0.75 m + the home height)
    with pytest.raises(ScenarioError, match=r"tasks\[0\]\.path: .*motion_seat.csv, line 3: "
                       r"the path from it to the next sample goes .* beyond 10 × the rig's "
                       r"reach"):
        _seat(tmp_path, csv=far)()
    _seat(tmp_path, csv=far.replace("2,30,", "2,3,"))()  # 3 m: within it
