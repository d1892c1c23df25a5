"""stewart_dnn.result: strict JSON, and a run's result: its series as attributes, its label
and summary, and the files it saves."""

import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from stewart_dnn import Geometry
from stewart_dnn.result import Result, dumps, json_safe
from stewart_dnn.run import simulate


def strict_json(text):
    def bad(name):
        raise AssertionError(f"{name} in JSON output")

    return json.loads(text, parse_constant=bad)


def test_json_sanitiser_maps_non_finite_to_null_and_fails_loudly():
    value = {"a": math.nan, "b": [np.inf, -np.inf, 1.5], "c": np.float32("nan"),
             "d": np.array([1.0, np.nan]), "e": (np.int64(3), np.bool_(True))}
    assert json_safe(value) == {"a": None, "b": [None, None, 1.5], "c": None, "d": [1.0, None],
                                "e": [3, True]}
    assert strict_json(dumps(value)) == json_safe(value)


def test_dumps_fails_loudly_on_what_the_sanitiser_misses(monkeypatch):
    import stewart_dnn.result as result_mod

    monkeypatch.setattr(result_mod, "json_safe", lambda v: v)  # a sanitiser that misses all
    with pytest.raises(ValueError, match="not JSON compliant"):
        result_mod.dumps({"a": math.nan})


def test_json_safe_types():
    out = json_safe({1: np.float64(2.5), "n": np.int32(7), "b": np.bool_(False),
                     "m": np.eye(2), "s": "text", "x": None})
    assert out == {"1": 2.5, "n": 7, "b": False, "m": [[1.0, 0.0], [0.0, 1.0]], "s": "text",
                   "x": None}
    assert [type(out[k]) for k in ("1", "n", "b")] == [float, int, bool]
    assert dumps({"k": [1, 2]}, indent=None) == '{"k": [1, 2]}'  # json.dumps' keywords pass


def _scenario(**kw):
    return SimpleNamespace(**{"name": "circle", "mode": "sampled", "solver": "dnn",
                              "gain": 50.0, "eta": 0.25, "eps": 0.01, "rate": 1000.0,
                              "duration": 0.002, "paper_max_error_m": 0.015,
                              "plant": "kinematic", "plant_options": {}, "orientation_gain": 0.0,
                              "solver_options": {}, "tasks": (), "geometry": None, **kw})


def test_series_as_attributes_label_and_summary():
    p = np.arange(6.0).reshape(2, 3)
    res = Result(_scenario(), {"t": np.array([0.0, 1e-3]), "p": p},
                 {"max_error_m": 1e-5, "max_gap_to_exact": math.nan})
    assert res.p is p and res.t[1] == 1e-3
    with pytest.raises(AttributeError, match="lambda3"):
        res.lambda3  # noqa: B018
    assert res.label == "circle-sampled-dnn-K50-eta0.25"
    mujoco = Result(_scenario(plant="mujoco", plant_options={"payload_mass": 10.0}), {}, {})
    assert mujoco.label == "circle-sampled-dnn-K50-eta0.25-mujoco"
    s = res.summary()
    assert (s["scenario"], s["mode"], s["solver"], s["status"], s["plant"]) == \
        ("circle", "sampled", "dnn", "ok", "kinematic")
    assert s["metrics"] == {"max_error_m": 1e-5, "max_gap_to_exact": None}  # strict JSON
    assert s["paper_max_error_m"] == 0.015 and s["orientation_gain"] == 0.0
    assert mujoco.summary()["plant_options"] == {"payload_mass": 10.0}
    failed = Result(_scenario(), {}, {}, status="failed", message="no pose for the legs")
    assert (failed.summary()["status"], failed.summary()["message"]) == \
        ("failed", "no pose for the legs")


def test_result_save(tmp_path):
    res = simulate("circle", mode="sampled", solver="dnn", duration=0.05)
    d = res.save(tmp_path / "run")
    data = np.load(d / "series.npz")
    np.testing.assert_array_equal(data["p"], res.series["p"])
    header = (d / "series.csv").read_text().splitlines()[0].split(",")
    assert header[:4] == ["t", "p_0", "p_1", "p_2"]
    metrics = json.loads((d / "metrics.json").read_text())
    assert metrics["metrics"]["max_error_m"] == res.metrics["max_error_m"]


def test_a_saved_run_says_which_solver_options_it_ran_with(tmp_path):
    # the penalty network's σ, given or left to its default, is in the saved metrics.json
    from stewart_dnn.scenario import Scenario
    from stewart_dnn.solvers.neural import SIGMA

    sc = Scenario.load("circle").with_overrides(duration=0.005, solver="penalty",
                                                solver_options={"sigma": 100.0})
    for options, saved in (({"sigma": 100.0}, {"sigma": 100.0}), ({}, {"sigma": SIGMA})):
        res = simulate(sc.with_overrides(solver_options=options), mode="sampled")
        d = res.save(tmp_path / f"run{len(options)}")
        assert json.loads((d / "metrics.json").read_text())["solver_options"] == saved
    dnn = simulate("circle", mode="sampled", duration=0.005)
    assert dnn.summary()["solver_options"] == {}  # the dual network takes none


def test_save_writes_every_series_column_and_the_geometry(tmp_path):
    res = simulate("circle", mode="sampled", solver="dnn", duration=0.02)
    d = res.save(tmp_path / "a" / "b")  # parents are made
    rows = np.loadtxt(d / "series.csv", delimiter=",", skiprows=1)
    header = (d / "series.csv").read_text().splitlines()[0].split(",")
    assert rows.shape == (len(res.series["t"]), len(header))
    width = sum(int(np.prod(np.shape(v)[1:])) for v in res.series.values())
    assert len(header) == width
    i = header.index("tau_3")
    np.testing.assert_allclose(rows[:, i], res.series["tau"][:, 3], rtol=1e-9, atol=1e-15)
    g, saved = res.scenario.geometry, Geometry.load(d / "geometry.json")
    np.testing.assert_array_equal(saved.base_points, g.base_points)
    np.testing.assert_array_equal(saved.platform_points, g.platform_points)
    strict_json((d / "metrics.json").read_text())  # the 0.1 s transient: a null, not NaN
    assert json.loads((d / "metrics.json").read_text())["metrics"][
        "max_error_after_transient_m"] is None


def test_save_without_a_geometry(tmp_path):
    res = Result(_scenario(), {"t": np.array([0.0, 1.0]), "r": np.ones((2, 6))}, {})
    d = res.save(tmp_path)
    assert not (d / "geometry.json").exists()
    assert (d / "series.csv").read_text().splitlines()[0] == \
        "t," + ",".join(f"r_{j}" for j in range(6))
