"""The ``[cueing]`` scenario table (scenario.tables.cueing_stack): the washout's pose task of
a vehicle log, checked as the other tables are, and what ``stewart-dnn cue`` runs."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest

from stewart_dnn import Geometry, PoseTask
from stewart_dnn.cueing import VehicleMotion
from stewart_dnn.cueing.task import CueSettings, cue_task, washout_parameters_of
from stewart_dnn.scenario import SHIPPED_SCENARIOS, Scenario, ScenarioError

SCENARIOS = resources.files("stewart_dnn") / "scenarios"


def _short_log(path):
    t = np.arange(101) * 0.01  # 1 s: a 1 m/s² surge from 0.2 s, a yaw rate from 0.5 s
    rows = np.column_stack([t, np.where(t >= 0.2, 1.0, 0.0), 0 * t, 0 * t, 0 * t, 0 * t,
                            np.where(t >= 0.5, 0.1, 0.0)])
    np.savetxt(path, rows, delimiter=",", header="t,ax,ay,az,p,q,r", comments="")
    return path


def _scenario(tmp_path, cueing: str, extra: str = "") -> Scenario:
    _short_log(tmp_path / "surge.csv")
    g = Geometry.paper()
    text = (f'name = "s"\n[geometry]\npreset = "paper"\n[cueing]\n{cueing}\n'
            f'[controller]\neta = 0.25\nlength_scale = {g.size!r}\n'
            f'[run]\nmode = "sampled"\n{extra}')
    (tmp_path / "s.toml").write_text(text)
    return Scenario.load(tmp_path / "s.toml")


def test_the_shipped_cueing_scenario_is_the_washouts_pose_task():
    assert "cue_car" in SHIPPED_SCENARIOS
    sc = Scenario.load("cue_car")
    car = VehicleMotion.from_csv(SCENARIOS / "cue_car.csv")
    assert sc.duration == car.duration and sc.mode == "sampled"
    (task,) = sc.tasks
    assert isinstance(task, PoseTask) and task.gains["gain"] == 20.0
    ref = cue_task(Geometry.paper(), car, CueSettings(gain=20.0), sc.rate)
    t = np.linspace(0.0, car.duration, 997)
    for a, b in zip(task.path.pose(t), ref.path.pose(t), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(sc.initial_pose.position, Geometry.paper().home().position,
                               atol=1e-12)


def test_a_cueing_scenario_runs_within_the_bound(tmp_path):
    from stewart_dnn import simulate

    sc = _scenario(tmp_path, 'log = "surge.csv"\ngain = 20.0')
    assert sc.duration == 1.0  # the log's, as no run.duration is given
    res = simulate(sc)
    assert res.status == "ok" and res.metrics["max_bound_violation"] == 0.0
    assert np.abs(res.series["tau"]).max() <= 0.25
    # the platform pitches nose up for the sustained surge (tilt coordination)
    assert res.series["theta"][-1, 1] != 0.0


def test_the_cue_command_runs_the_same_scenario(tmp_path, capsys):
    """`stewart-dnn cue LOG` and a scenario file with the same [cueing] and settings: the
    same run, to the bit."""
    from stewart_dnn import cli, simulate

    sc = _scenario(tmp_path, f'log = "{tmp_path / "surge.csv"}"\ngain = 20.0')
    res = simulate(sc)
    assert cli.main(["cue", str(tmp_path / "surge.csv"), "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["metrics"]["max_error_m"] == res.metrics["max_error_m"]
    assert rep["metrics"]["max_bound_violation"] == res.metrics["max_bound_violation"]
    assert rep["ticks"] == res.series["t"].size == 1001


def test_channel_tables_override_the_preset(tmp_path):
    # the paper preset's surge is off (docs/cueing.md, "Presets"): one table switches it on
    base = _scenario(tmp_path, 'log = "surge.csv"\nmethod = "classical"\n'
                     '[cueing.surge]\ngain = 0.3')
    loud = _scenario(tmp_path, 'log = "surge.csv"\nmethod = "classical"\n'
                     '[cueing.surge]\ngain = 0.6\n[cueing.tilt]\nrate_limit_deg = 2.0')
    assert washout_parameters_of("paper").surge.gain == 0.0
    assert washout_parameters_of("paper", {"surge": {"gain": 0.3}}).surge.frequency == 2.5
    t = np.linspace(0, 1, 50)
    x0, x1 = (sc.tasks[0].path.pose(t)[0][:, 0] for sc in (base, loud))
    assert np.abs(x0).max() > 1e-4
    # a linear channel: twice the gain, twice the translation (to the discretisation's
    # round-off: cont2discrete's coefficients for K and 2K differ in their last bits)
    np.testing.assert_allclose(x1, 2 * x0, rtol=0, atol=1e-5 * np.abs(x0).max())


@pytest.mark.parametrize("cueing, match", [
    ('log = "surge.csv"\nspeed = 1', r"cueing\.speed: unknown key \(allowed: log, preset"),
    ('log = 3', r"cueing\.log: expected"),
    ('gain = 20.0', r"cueing\.log: missing"),
    ('log = "none.csv"', r"cueing\.log: no such file .*none\.csv"),
    ('log = "surge.csv"\npreset = "big"', r"cueing\.preset: 'big' \(presets: paper, hobby"),
    ('log = "surge.csv"\ngain = -1.0', r"cueing\.gain: "),
    ('log = "surge.csv"\nhead = [0, 0]', r"cueing\.head: "),
    ('log = "surge.csv"\nsurge = 1', r"cueing\.surge: expected a table"),
    ('log = "surge.csv"\n[cueing.surge]\nfreq = 1.0', r"cueing\.surge\.freq: unknown key "
     r"\(allowed: gain, frequency, damping, third\)"),
    ('log = "surge.csv"\n[cueing.surge]\nfrequency = "fast"', r"cueing\.surge\.frequency: "),
    ('log = "surge.csv"\n[cueing.tilt]\nmax_deg = 95.0', r"cueing\.tilt: .*max_deg"),
    ('log = "surge.csv"\n[cueing.yaw]\ndamping = 0.0', r"cueing\.yaw: .*damping"),
    # the predictive method (a log's default) plans surge, sway and the tilt's low-pass
    ('log = "surge.csv"\n[cueing.surge]\ngain = 0.3', r"cueing\.surge\.gain: the predictive "
     r"method plans surge, sway and the tilt itself"),
    ('log = "surge.csv"\n[cueing.tilt]\nfrequency = 5.0', r"cueing\.tilt\.frequency: the "
     r"predictive method"),
])
def test_cueing_table_errors_name_the_key(tmp_path, cueing, match):
    with pytest.raises(ScenarioError, match=match):
        _scenario(tmp_path, cueing)


def test_a_bad_log_names_the_scenario_the_file_and_the_line(tmp_path):
    (tmp_path / "bad.csv").write_text("t,ax,ay,az,p,q,r\n0,0,0,0,0,0,0\n0.01,nan,0,0,0,0,0\n")
    with pytest.raises(ScenarioError, match=r"s\.toml: cueing\.log: .*bad\.csv.*line 3"):
        _scenario(tmp_path, 'log = "bad.csv"')


def test_cueing_is_the_whole_stack(tmp_path):
    with pytest.raises(ScenarioError, match=r"cueing: .*remove \[tasks\]"):
        _scenario(tmp_path, 'log = "surge.csv"',
                  '[[tasks]]\nkind = "height"\n[tasks.path]\ntype = "point"\n'
                  'position = [0, 0, 1]\n')
    with pytest.raises(ScenarioError, match=r"cueing: expected a table"):
        Scenario.from_dict({"cueing": 3, "controller": {"eta": 0.25}})
    with pytest.raises(ScenarioError, match=r"cueing\.preset: missing, and none for the rig"):
        Scenario.from_dict({"geometry": {"base_points": Geometry.paper().base_points.tolist(),
                                         "platform_points":
                                             Geometry.paper().platform_points.tolist()},
                            "cueing": {"log": "car"}, "controller": {"eta": 0.25}})
