"""Predictive cueing (stewart_dnn.cueing.predictive): the plan's bounds, the sustained cue,
the preview, its settings through the scenario table and the CLI."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_dnn import Geometry
from stewart_dnn.cueing import GRAVITY, THRESHOLDS, VehicleMotion, head_motion, washout_for
from stewart_dnn.cueing.predictive import PredictiveCueing, PredictiveParameters
from stewart_dnn.cueing.presets import PLANS, predictive_for

DT = 1e-3


def _motion(t: np.ndarray, fx: np.ndarray, fy: np.ndarray | None = None) -> VehicleMotion:
    f = np.column_stack([fx, np.zeros_like(t) if fy is None else fy, np.full(t.size, GRAVITY)])
    return VehicleMotion(t, f, np.zeros((t.size, 3)))


def _sustained(start: float = 2.0, end: float = 32.0) -> VehicleMotion:
    t = np.arange(0.0, end + 1e-9, 0.01)
    return _motion(t, np.where(t >= start, 1.0, 0.0))


@pytest.fixture(scope="module")
def sustained_runs():
    g = Geometry.paper()
    motion = _sustained()
    return motion, {p: predictive_for(g, preview=p).run(motion) for p in (True, False)}


def test_a_sustained_cue_tilts_within_the_rate_and_washes_the_translation_out(sustained_runs):
    """1 m/s² held 30 s: the platform pitches to asin(1/g) = 5.85° (nose up: θ < 0), at no
    more than the canals' pitch threshold (3.6°/s), the translation back to neutral, and the
    specific force at the head (gravity included, through the exact rotation) 1 m/s² to 1 %."""
    motion, runs = sustained_runs
    run = runs[False]
    pitch = run.angles[:, 1]
    assert abs(abs(pitch[-1]) - math.asin(1.0 / GRAVITY)) < math.radians(0.05)
    assert pitch[-1] < 0
    rate = np.abs(np.diff(run.tilt[:, 1])) / DT
    assert rate.max() <= math.radians(THRESHOLDS.angular_velocity_deg[1]) * (1 + 1e-9)
    assert rate.max() > math.radians(3.0)  # the plan uses the pitch threshold, not 3°/s
    assert np.abs(run.translation[-1000:, :2]).max() < 1e-3  # m: the last second at neutral
    head = head_motion(run.t[::10], run.translation[::10], run.rotations[::10])
    assert head.f[-1, 0] == pytest.approx(1.0, rel=0.01)
    # without preview nothing moves before the cue begins; with it the tilt starts ahead
    before = run.t < 2.0
    assert np.abs(run.tilt[before]).max() == 0.0
    ahead = runs[True]
    assert np.abs(ahead.tilt[before, 1]).max() > math.radians(1.0)


def test_the_preview_lowers_the_error_of_a_sustained_cue(sustained_runs):
    motion, runs = sustained_runs
    err = {}
    for p, run in runs.items():
        head = head_motion(run.t[::10], run.translation[::10], run.rotations[::10])
        err[p] = np.sqrt(np.mean((head.f[:, 0] - np.interp(head.t, motion.t, motion.f[:, 0]))
                                 ** 2))
    assert err[True] < 0.8 * err[False]


@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_plan_keeps_its_bounds_on_a_cue_beyond_the_rig(rig):
    """8 m/s² of braking and a 0.5 Hz ±4 m/s² slalom (what no rig's reach can give): the
    head within the plan's reach and speed at every plan step, the tilt within its angle
    and rate at every sample."""
    g = Geometry.preset(rig)
    t = np.arange(0.0, 12.0 + 1e-9, 0.01)
    brake = np.where((t > 1.0) & (t < 4.0), -8.0, 0.0)
    slalom = np.where(t > 6.0, 4.0 * np.sin(np.pi * (t - 6.0)), 0.0)
    plan = predictive_for(g)
    run = plan.run(_motion(t, brake, slalom))
    p = plan.parameters
    steps = slice(None, None, int(round(p.step / DT)))
    x = run.translation[steps, :2]
    v = np.diff(run.translation[:, :2], axis=0)[steps] / DT
    assert np.abs(x).max() <= p.translation_limit * (1 + 1e-6)
    assert np.abs(x).max() > 0.5 * p.translation_limit  # the cue asks for all of it
    assert np.abs(v).max() <= p.speed_limit * 1.01  # one-sided difference over 1 ms
    assert np.abs(run.tilt).max() <= plan.tilt_max * (1 + 1e-9)
    rate = np.abs(np.diff(run.tilt, axis=0)).max(axis=0) / DT  # (roll, pitch)
    assert np.all(rate <= np.array(plan.tilt_rates) * (1 + 1e-9))
    # the plan's rates are the canals' thresholds of each axis (below perception)
    np.testing.assert_allclose(plan.tilt_rates, THRESHOLDS.angular_velocity[:2], rtol=1e-12)


def test_the_tilt_limits_default_to_the_washout_s_and_can_be_set():
    washout = washout_for(Geometry.paper())
    tilt = washout.parameters.tilt
    plan = PredictiveCueing(washout)
    assert plan.tilt_max == pytest.approx(math.radians(tilt.max_deg), rel=1e-15)
    assert plan.tilt_rates == pytest.approx((math.radians(tilt.rate_limit_deg),) * 2)
    own = PredictiveCueing(washout, PredictiveParameters(tilt_max_deg=5.0,
                                                         tilt_rate_deg=(1.0, 2.0)))
    assert own.tilt_rates == pytest.approx((math.radians(1.0), math.radians(2.0)))
    run = own.run(_sustained(1.0, 6.0))
    assert np.abs(run.tilt).max() <= math.radians(5.0) * (1 + 1e-9)
    rates = np.abs(np.diff(run.tilt, axis=0)).max(axis=0) / DT
    assert rates[1] == pytest.approx(math.radians(2.0), rel=1e-9)  # the pitch at its rate


@pytest.mark.parametrize("kwargs, match", [
    ({"horizon": 0}, r"horizon: expected an integer from 1 to 400"),
    ({"tilt_max_deg": 95.0}, r"tilt_max_deg: expected less than 90"),
    ({"tilt_rate_deg": (3.0,)}, r"tilt_rate_deg: expected 2 values"),
    ({"tilt_rate_deg": (0.0, 3.0)}, r"tilt_rate_deg: expected two positive rates"),
    ({"horizon": 2.5}, r"horizon: "),
    ({"step": 0.0}, r"step: "),
    ({"translation_limit": -1.0}, r"translation_limit: "),
    ({"w_force": float("nan")}, r"w_force: "),
    ({"preview": "yes"}, r"preview: expected true or false"),
])
def test_bad_plan_parameters_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PredictiveParameters(**kwargs)


def test_the_plan_step_is_a_multiple_of_the_washout_interval():
    with pytest.raises(ValueError, match=r"parameters\.step: expected a multiple of the "
                                         r"washout's dt"):
        PredictiveCueing(washout_for(Geometry.paper()), PredictiveParameters(step=0.0105))
    with pytest.raises(ValueError, match=r"washout: expected a ClassicalWashout"):
        PredictiveCueing(object())  # type: ignore[arg-type]


def test_the_shipped_rigs_have_plans_and_another_rig_one_of_its_size():
    from stewart_dnn.cueing.task import plan_of

    assert set(PLANS) == {"paper", "hobby"}
    assert PLANS["hobby"].translation_limit < PLANS["paper"].translation_limit
    assert plan_of(None, Geometry.hobby()) == PLANS["hobby"]
    small = Geometry.symmetric(0.2, 0.1, 20, 30)  # a rig of its own, 0.2 m across
    plan, base = plan_of({"horizon": 10}, small), PredictiveParameters()
    assert plan.horizon == 10
    assert plan.translation_limit == pytest.approx(base.translation_limit * small.size)
    assert plan.speed_limit == pytest.approx(base.speed_limit * small.size)
    with pytest.raises(ValueError, match=r"plan: .*look"):
        plan_of({"look": 2}, small)


def test_a_scenario_runs_the_predictive_method_with_its_plan_table(tmp_path):
    from stewart_dnn.cueing.task import CueSettings, cue_task, plan_of
    from stewart_dnn.scenario import Scenario, ScenarioError

    t = np.arange(0.0, 3.0 + 1e-9, 0.01)
    rows = np.column_stack([t, np.where(t >= 1.0, 1.0, 0.0), *(0 * t,) * 5])
    np.savetxt(tmp_path / "surge.csv", rows, delimiter=",", header="t,ax,ay,az,p,q,r",
               comments="")

    def load(cueing: str) -> Scenario:
        (tmp_path / "s.toml").write_text(
            f'name = "s"\n[geometry]\npreset = "paper"\n[cueing]\nlog = "surge.csv"\n'
            f'{cueing}\n[controller]\neta = 0.25\n[run]\nmode = "sampled"\n')
        return Scenario.load(tmp_path / "s.toml")

    sc = load('[cueing.plan]\nhorizon = 20')  # predictive: a log's default
    motion = VehicleMotion.from_csv(tmp_path / "surge.csv")
    ref = cue_task(Geometry.paper(), motion,
                   CueSettings(plan=plan_of({"horizon": 20}, Geometry.paper())))
    times = np.linspace(0.0, 3.0, 301)
    np.testing.assert_array_equal(sc.tasks[0].path.pose(times)[0], ref.path.pose(times)[0])
    classical = load('method = "classical"')
    # the preview: the predictive path tilts before the surge begins at 1 s; the classical not
    before = times < 1.0
    assert np.abs(sc.tasks[0].path.pose(times)[0][before, 0]).max() > 1e-4
    assert np.abs(classical.tasks[0].path.pose(times)[0][before, 0]).max() < 1e-12
    for cueing, match in (('method = "mpc"', r"cueing\.method: expected one of classical, "
                                             r"predictive"),
                          ('method = "classical"\n[cueing.plan]\nhorizon = 20',
                           r"cueing\.plan: a plan is the predictive method's"),
                          ('method = "predictive"\n[cueing.plan]\nlook = 2',
                           r"cueing\.plan\.look: unknown key \(allowed: step, horizon"),
                          ('method = "predictive"\n[cueing.plan]\nhorizon = 0',
                           r"cueing\.plan: horizon: expected an integer")):
        with pytest.raises(ScenarioError, match=match):
            load(cueing)


def test_the_cli_runs_the_predictive_method_and_refuses_it_on_a_stream(capsys):
    import json

    from stewart_dnn.cli import cue as cue_cli
    from stewart_dnn.cli import main
    from stewart_dnn.cueing.task import METHODS

    assert cue_cli.METHODS == METHODS  # written out so that --help imports nothing
    assert main(["cue", "car", "--method", "predictive", "--seconds", "0.5", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["method"] == "predictive + QP" and rep["max_bound_violation"] <= 0.0
    assert main(["cue", "udp://127.0.0.1:9", "--seconds", "1", "--method", "predictive"]) == 2
    assert "--method predictive: plans a log's cue ahead" in capsys.readouterr().err
