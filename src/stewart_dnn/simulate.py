"""Run a scenario: ``simulate(scenario, mode, solver, **overrides) -> Result``.

Two modes (design notes, "Two ways to run the network"):

* ``"continuous"`` (paper-faithful): the network ODE (eq 33) and the legs ``ṙ = τ`` are one
  ODE system, integrated by ``scipy.integrate.solve_ivp`` with LSODA (it switches to a stiff
  method when ``ε`` makes the network stiff). The pose at each evaluation is the forward
  kinematics of the integrated legs; ``A1`` is recomputed from it (eq 19, "computed in real
  time"). Samples are recorded at ``rate`` Hz. Only ``solver="dnn"`` exists in this mode.
* ``"sampled"`` (a real controller): a :class:`~stewart_dnn.controller.Controller` ticks at
  ``rate`` Hz against a plant (:func:`~stewart_dnn.plants.make_plant`: the ideal
  ``"kinematic"`` one, or ``"mujoco"``, a physics model); each command is held for one
  period. Any solver.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from .controller import Controller
from .kinematics import KinematicsError, forward_kinematics_kernel, jacobian_kernel
from .limits import stack_limits
from .metrics import compute_metrics
from .plants import PLANTS, KinematicPlant, make_plant, plant_probes
from .pose import paper_euler_angles
from .result import Result
from .scenario import MODES, Scenario, ScenarioError
from .solvers import METHODS
from .solvers.dnn import network_derivative_kernel, network_matrices
from .tasks import PositionTask, stack_tasks

__all__ = ["simulate"]

Progress = Callable[[float], None]


def simulate(
    scenario: Scenario | str,
    mode: str | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    compare_exact: bool | None = None,
    plant: str | None = None,
    **overrides: Any,
) -> Result:
    """Run ``scenario`` (a :class:`Scenario` or a name/path for :meth:`Scenario.load`).

    ``mode`` and ``solver`` default to the scenario's. ``overrides`` replace scenario fields
    (``gain``, ``eta``, ``eps``, ``duration``, ``rate``, ``tol``, ``max_iter``, ...). In
    sampled mode the gain is ``overrides["gain"]`` if given, else the scenario's
    ``sampled_gain``. ``compare_exact`` (default: on for sampled ``dnn`` runs) solves every
    tick's QP exactly too and reports ``max_gap_to_exact``. ``progress(fraction)`` is called
    now and then. ``plant`` (``"kinematic"`` or ``"mujoco"``, default the scenario's) is
    what the commands drive; the MuJoCo plant runs sampled only (the default mode with it).
    """
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    if plant is not None and plant not in PLANTS:
        raise ScenarioError(f"plant: expected one of {', '.join(PLANTS)}, got {plant!r}")
    plant = plant or scenario.plant
    if plant == "mujoco" and mode == "continuous":
        raise ScenarioError("plant: the MuJoCo plant runs only in sampled mode "
                            "(the network ODE needs the plant inside the ODE; use --mode sampled)")
    mode = mode or ("sampled" if plant == "mujoco" else scenario.mode)
    if mode not in MODES:
        raise ScenarioError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    solver = solver or scenario.solver
    if solver not in METHODS:
        raise ScenarioError(f"solver: expected one of {', '.join(METHODS)}, got {solver!r}")
    if mode == "sampled" and overrides.get("gain") is None:
        overrides["gain"] = scenario.sampled_gain
    sc = scenario.with_overrides(mode=mode, solver=solver, plant=plant, **overrides)
    if mode == "continuous":
        if solver != "dnn":
            raise ScenarioError(
                f"solver: continuous mode integrates the network ODE; {solver!r} has no "
                "dynamics (use --mode sampled)")
        return _continuous(sc, progress)
    if compare_exact is None:
        compare_exact = solver == "dnn"
    return _sampled(sc, progress, compare_exact)


def _record(sc: Scenario, ts, ps, Rs, rs, taus, xs, m: int, extra: dict) -> dict[str, np.ndarray]:
    pd, vd = sc.trajectory(ts)
    series = {
        "t": ts,
        "p": ps,
        "p_d": pd,
        "v_d": vd,
        "error": pd - ps,
        "theta": np.array([paper_euler_angles(R) for R in Rs]),
        "tau": taus,
        "r": rs,
        "lambda1": xs[:, :6],
        "lambda2": xs[:, 6:6 + m],
        "mu": xs[:, 6 + m:],
    }
    series.update(extra)
    return series


def _continuous(sc: Scenario, progress: Progress | None) -> Result:
    g = sc.geometry
    a, bp = g.base_points, g.platform_points
    traj = sc.trajectory
    pose0 = sc.initial_pose
    plant = KinematicPlant(g, pose0)  # checks the stroke at the start
    A2, _ = stack_tasks([PositionTask(np.zeros(3))], pose0)
    B, b = stack_limits(sc.limits, g, pose0)
    L1 = np.eye(6) if sc.L1 is None else sc.L1
    L2 = np.eye(6) if sc.L2 is None else sc.L2
    m, k = A2.shape[0], B.shape[0]
    n = 6 + m + k
    last = [np.array(pose0.position), np.array(pose0.rotation)]
    gain, eps = sc.gain, sc.eps
    t_report = [0.0]

    def network_at(t: float, r: np.ndarray, x: np.ndarray):
        p, R, res, _, status = forward_kinematics_kernel(a, bp, r, last[0], last[1], 1e-12, 50)
        if status != 0:
            raise KinematicsError(f"t = {t:.4f} s: the legs reached lengths with no pose "
                                  f"(residual {res:.3g} m)")
        last[0], last[1] = p, R
        A1 = jacobian_kernel(a, bp, p, R)
        pd, vd = traj(t)
        alpha = vd + gain * (pd - p)
        M, c, G = network_matrices(A1, A2, alpha, B, b, L1, L2)
        return p, R, A1, M, c, G

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        x, r = y[:n], y[n:]
        _, _, A1, M, c, G = network_at(t, r, x)
        if progress is not None and t - t_report[0] > 0.05 * sc.duration:
            t_report[0] = t
            progress(t / sc.duration)
        return np.concatenate([network_derivative_kernel(x, M, c, 6 + m, eps), A1 @ (G @ x)])

    n_samples = int(round(sc.duration * sc.rate)) + 1
    ts = np.linspace(0.0, sc.duration, n_samples)
    y0 = np.concatenate([np.zeros(n), plant.lengths])
    wall0 = time.perf_counter()
    # max_step = ε: the network's time constant; it keeps LSODA from stepping over the
    # square's corners, where the reference velocity jumps. rtol/atol: leg lengths ~1 m to
    # 1e-9 m, far below the millimetre errors being measured.
    sol = solve_ivp(rhs, (0.0, sc.duration), y0, method="LSODA", t_eval=ts, rtol=1e-8,
                    atol=1e-10, max_step=eps)
    wall = time.perf_counter() - wall0
    if sol.status != 0:
        raise ScenarioError(f"the ODE solver failed: {sol.message}")
    # Reconstruct the recorded quantities at the samples.
    last[0], last[1] = np.array(pose0.position), np.array(pose0.rotation)
    ps, Rs, taus, objs = [], [], [], []
    for t, y in zip(sol.t, sol.y.T, strict=True):
        x, r = y[:n], y[n:]
        p, R, A1, _, _, G = network_at(t, r, x)
        pr = G @ x
        tau = A1 @ pr
        ps.append(p)
        Rs.append(R)
        taus.append(tau)
        objs.append(0.5 * pr @ L1 @ pr + 0.5 * tau @ L2 @ tau)
    xs = sol.y[:n].T
    series = _record(sc, sol.t, np.array(ps), Rs, sol.y[n:].T, np.array(taus), xs, m,
                     {"tau_solver": np.array(taus), "objective": np.array(objs)})
    extra = {"ode_evaluations": int(sol.nfev), "ode_method": "LSODA"}
    return Result(sc, series, compute_metrics(sc, series, wall, extra))


def _sampled(sc: Scenario, progress: Progress | None, compare_exact: bool) -> Result:
    g = sc.geometry
    plant = make_plant(sc.plant, g, sc.initial_pose,
                       **(sc.plant_options if sc.plant == "mujoco" else {}))
    probes = plant_probes(plant)
    ctrl = Controller(g, sc.trajectory, sc.limits, solver=sc.solver, gain=sc.gain,
                      L1=sc.L1, L2=sc.L2, eps=sc.eps, tol=sc.tol, max_iter=sc.max_iter,
                      compare_exact=compare_exact, polish=sc.polish)
    dt = 1.0 / sc.rate
    n_ticks = int(round(sc.duration * sc.rate)) + 1
    ts = np.arange(n_ticks) * dt
    cols: dict[str, list] = {k: [] for k in (
        "p", "R", "r", "tau", "tau_solver", "x", "objective", "kkt", "iterations", "clip",
        "gap", *probes)}
    L1 = np.eye(6) if sc.L1 is None else sc.L1
    L2 = np.eye(6) if sc.L2 is None else sc.L2
    wall0 = time.perf_counter()
    pose = plant.pose
    for i, t in enumerate(ts):
        tau = ctrl.step(t, pose)
        tick = ctrl.last
        s = tick.solution
        cols["p"].append(pose.position)
        cols["R"].append(pose.rotation)
        cols["r"].append(plant.lengths)
        cols["tau"].append(tau)
        cols["tau_solver"].append(s.tau)
        cols["x"].append(np.concatenate([s.lambda1, s.lambda2, s.mu]))
        pr = s.pose_rate
        cols["objective"].append(0.5 * pr @ L1 @ pr + 0.5 * s.tau @ L2 @ s.tau)
        cols["kkt"].append(s.kkt_residual)
        cols["iterations"].append(s.iterations)
        cols["clip"].append(tick.clip)
        cols["gap"].append(tick.gap_to_exact)
        for name, probe in probes.items():
            cols[name].append(probe())
        if i < n_ticks - 1:
            pose = plant.apply(tau, dt)
        if progress is not None and i % max(1, n_ticks // 20) == 0:
            progress(i / n_ticks)
    wall = time.perf_counter() - wall0
    xs = np.array(cols["x"])
    m = ctrl.build_qp(0.0, sc.initial_pose).m
    series = _record(sc, ts, np.array(cols["p"]), cols["R"], np.array(cols["r"]),
                     np.array(cols["tau"]), xs, m, {
                         "tau_solver": np.array(cols["tau_solver"]),
                         "objective": np.array(cols["objective"]),
                         "kkt_residual": np.array(cols["kkt"]),
                         "iterations": np.array(cols["iterations"], dtype=float),
                         "clip": np.array(cols["clip"]),
                         "gap_to_exact": np.array(cols["gap"]),
                         **{name: np.array(cols[name]) for name in probes},
                     })
    extra = plant.metrics() if hasattr(plant, "metrics") else {}
    return Result(sc, series, compute_metrics(sc, series, wall, extra))
