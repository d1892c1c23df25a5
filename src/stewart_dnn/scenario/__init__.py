"""Scenario: everything one run needs, loaded from a TOML file and checked before any computation.

The paper's three experiments ship as ``circle.toml``, ``infinity.toml`` and ``square.toml``
in :mod:`stewart_dnn.scenarios`, with the paper's wording beside every value that had to be
interpreted. ``Scenario.load("circle")`` loads a shipped one; ``Scenario.load("my.toml")`` a
file. File layout (every key optional unless marked)::

    name = "circle"
    description = "..."
    [geometry]    preset = "paper" | file = "g.toml" | base_points = [...], platform_points = [...]
    [trajectory]  type = "circle" | "infinity" | "square"  (required), and its parameters
    [controller]  eta, eps, gain, L1, L2 (6 numbers: a diagonal, or 6×6), length_scale,
                  stroke, stroke_margin, cond_threshold, orientation_gain
    [run]         mode = "sampled" (default) | "continuous" (the paper's), solver, duration,
                  rate
    [sampled]     gain, tol, max_iter, polish  (used when the run is sampled)
    [solver]      sigma: the penalty gain σ of run.solver = "penalty" | "kennedy_chua"
                  (docs/neural-solvers.md; sampled and continuous runs)
    [initial]     position (default: p_d(0)), euler_deg (paper convention, default 0)
    [plant]       kind = "kinematic" | "mujoco", and the MuJoCo plant's options (payload_mass,
                  leg_mass, timestep, servo_gain, ...; only with kind = "mujoco")
    [paper]       max_error_m, quote            (the paper's reported result, for the report)
    [[faults]]    leg, at, kind = "locked" | "slow", eta   (see :mod:`stewart_dnn.faults`)
    [[tasks]]     kind = "position" | "orientation" | "pose" | "pointing" | "height", path,
                  rotation, target, axis, offset, gain, rotation_gain, axis_gain: a task
                  stack in place of the position task on [trajectory] (docs/tasks.md)

Bounds (checked in :meth:`Scenario.__post_init__`, so files, overrides and the command line
all get them; each error is a :class:`ScenarioError` naming the key): see the ``MAX_*`` and
``MIN_*`` constants (:mod:`.budgets`) and ``docs/scenarios.md``.

The package by concern: :mod:`.budgets` (the shipped scenarios, bounds and budgets),
:mod:`.values` (one value checked), :mod:`.tables` (a file's tables read), :mod:`.model`
(:class:`Scenario`, its checks and its controller, :meth:`Scenario.controller`).
"""

from __future__ import annotations

from ..errors import ScenarioError
from .budgets import (
    BUDGET_CORES,
    MAX_DURATION_S,
    MAX_ITER,
    MAX_MAGNITUDE,
    MAX_PHYSICS_STEPS,
    MAX_RATE_HZ,
    MAX_SERIES_TICKS,
    MAX_SWEEP_TICKS,
    MAX_TICKS,
    MAX_TIME_CONSTANTS,
    MAX_WORKERS_PER_CORE,
    MEMORY_BUDGET_BYTES,
    MIN_LENGTH_SCALE,
    MIN_TIME_S,
    MODES,
    PAPER_SCENARIOS,
    PHYSICS_STEP_COST_S,
    SERIES_BYTES_PER_TICK,
    SHIPPED_SCENARIOS,
    TICK_COST_S,
    TIME_BUDGET_S,
)
from .model import DEFAULT_COND_THRESHOLD, Scenario
from .tables import SOLVER_OPTION_KINDS

__all__ = ["Scenario", "ScenarioError", "PAPER_SCENARIOS", "SHIPPED_SCENARIOS", "MODES",
           "SOLVER_OPTION_KINDS",
           "MAX_TICKS", "MAX_RATE_HZ", "MAX_DURATION_S", "MAX_ITER", "MAX_TIME_CONSTANTS",
           "MAX_MAGNITUDE", "MIN_TIME_S",
           "MIN_LENGTH_SCALE", "DEFAULT_COND_THRESHOLD", "MEMORY_BUDGET_BYTES", "TIME_BUDGET_S",
           "BUDGET_CORES", "SERIES_BYTES_PER_TICK", "MAX_SERIES_TICKS", "PHYSICS_STEP_COST_S",
           "MAX_PHYSICS_STEPS", "TICK_COST_S", "MAX_SWEEP_TICKS", "MAX_WORKERS_PER_CORE"]
