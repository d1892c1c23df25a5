"""``stewart-dnn bench --part cue``: what the washout adds to a tick.

Measured by turns in one run (:func:`~stewart_dnn.timing.interleaved`), on the car log and
the paper's platform: the **tick** — ``step_arrays`` + ``apply`` of the controller tracking
the washout's pose path (the compiled pose tick, what a ``[cueing]`` scenario and
``stewart-dnn cue`` run) — and the **washout step** a live stream adds to each tick —
one :meth:`ClassicalWashout.step_into` call from Python, what :class:`CueTask` calls
(the compiled step of ``_kernels/washout.py`` and its call) — with their ratio; and the
step alone inside a compiled loop (:meth:`ClassicalWashout.steps` over the log, per step),
the cost when the step is called from compiled code; and the predictive method's plan of
the whole log (:class:`~stewart_dnn.cueing.PredictiveCueing`, done before the run: no cost
per tick) against the log's duration.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from importlib import resources

import numpy as np

from .._kernels import WO_OUT
from ..controller import Controller, ControllerOptions
from ..geometry import Geometry
from ..plants import KinematicPlant
from ..timing import interleaved, tick_stats
from .motion import VehicleMotion
from .presets import predictive_for, rig_limits, washout_for
from .task import CueSettings, cue_task

__all__ = ["cue_ticks", "format_cue_ticks"]


def _car() -> VehicleMotion:
    return VehicleMotion.from_csv(str(resources.files("stewart_dnn.scenarios")
                                      .joinpath("cue_car.csv")))


def _tick_loop(g: Geometry, car: VehicleMotion, dt: float) -> Iterator[float]:
    task = cue_task(g, car, CueSettings(gain=20.0), 1.0 / dt)
    ctrl = Controller(g, [task], rig_limits(g, 1.0 / dt),
                      options=ControllerOptions.of(length_scale=g.size))
    plant = KinematicPlant(g, g.home())
    pose = plant.pose
    k = 0
    while True:
        t0 = time.perf_counter()
        pose = plant.apply(ctrl.step_arrays(k * dt, pose.position, pose.rotation), dt)
        yield time.perf_counter() - t0
        k += 1


def _step_loop(g: Geometry, m: VehicleMotion) -> Iterator[float]:
    washout = washout_for(g, dt=float(m.t[1] - m.t[0]))
    washout.reset(m.f[0], m.omega[0])
    # writable copies (a VehicleMotion's arrays are read-only): a live loop's own buffers
    F, W, out = np.array(m.f), np.array(m.omega), np.empty(WO_OUT)
    k = 0
    while True:
        f, w = F[k % m.t.size], W[k % m.t.size]
        t0 = time.perf_counter()
        washout.step_into(f, w, out)
        yield time.perf_counter() - t0
        k += 1


def cue_ticks(ticks: int = 2000, runs: int = 3) -> dict:
    """The medians (µs) of the tick, the washout step and the step in a compiled loop, and
    the ratios ``ratio`` (step / tick) and ``loop_ratio`` (compiled-loop step / tick)."""
    g, car = Geometry.paper(), _car()
    dt = 1e-3
    m = car.resample(dt)
    times = interleaved({"tick": lambda: _tick_loop(g, car, dt),
                         "step": lambda: _step_loop(g, m)}, ticks, runs=runs, skip=20)
    washout = washout_for(g, dt=dt)
    best = np.inf
    for _ in range(max(runs, 1)):
        washout.reset(m.f[0], m.omega[0])
        t0 = time.perf_counter()
        washout.steps(m.f, m.omega)
        best = min(best, (time.perf_counter() - t0) / m.t.size)
    out: dict = {"ticks": ticks, "runs": runs, "log_steps": int(m.t.size),
                 "tick_us": tick_stats(times["tick"])["median_us"],
                 "step_us": tick_stats(times["step"])["median_us"],
                 "loop_step_us": float(best * 1e6)}
    plan = predictive_for(g, dt=dt)
    planned = np.inf
    for _ in range(min(max(runs, 1), 2)):  # a second of CPU a run: two at most
        t0 = time.perf_counter()
        plan.run(car)
        planned = min(planned, time.perf_counter() - t0)
    out["plan_s"], out["log_s"] = float(planned), float(car.duration)
    out["plan_steps"] = 2 * int(np.ceil(m.t.size / round(plan.parameters.step / dt)))
    out["ratio"] = out["step_us"] / out["tick_us"]
    out["loop_ratio"] = out["loop_step_us"] / out["tick_us"]
    return out


def format_cue_ticks(q: dict) -> str:
    """The part's lines, from :func:`cue_ticks`'s dict."""
    return "\n".join([
        f"(cue) the washout against a tick (car log, paper's platform, {q['ticks']} ticks × "
        f"{q['runs']} runs, medians):",
        f"  tick (step_arrays + apply, the washout's pose path): {q['tick_us']:.2f} µs",
        f"  washout step (one ClassicalWashout.step_into call): {q['step_us']:.2f} µs = "
        f"{100 * q['ratio']:.1f} % of the tick",
        f"  washout step in a compiled loop ({q['log_steps']} steps): {q['loop_step_us']:.3f} "
        f"µs = {100 * q['loop_ratio']:.1f} % of the tick",
        f"  predictive plan of the whole log ({q['plan_steps']} QPs, before the run): "
        f"{q['plan_s']:.2f} s for {q['log_s']:g} s of log = {q['log_s'] / q['plan_s']:.0f}× "
        f"real time"])
