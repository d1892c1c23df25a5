"""stewart-dnn: kinematic redundancy resolution for Stewart platforms.

Kinematics (eq 10-19), the redundancy-resolution QP (eq 23), the paper's dual dynamic neural
network (eq 33), exact and pseudo-inverse baselines, and the paper's experiments (Sec. VII).
The core is re-exported here; ``plots``, ``report`` and ``cli`` are imported on their own.

The re-exports are loaded on first use (PEP 562), so that ``import stewart_dnn`` — and with
it ``stewart-dnn --version`` or ``--help`` — costs no numpy, scipy or numba.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# name -> the submodule that defines it
_EXPORTS = {
    **dict.fromkeys(("Prismatic", "Rotary"), "actuation"),
    **dict.fromkeys(("Controller", "ControllerOptions", "Tick"), "controller"),
    **dict.fromkeys(("KinematicsError", "ScenarioError", "SolverError", "StewartDnnError",
                     "SupervisorError"), "errors"),
    "Geometry": "geometry",
    **dict.fromkeys(("actuator_coordinates", "crank_margins", "forward_kinematics", "jacobian",
                     "leg_lengths", "leg_vectors"), "kinematics"),
    **dict.fromkeys(("ActuatorAccelerationLimit", "ActuatorRangeLimit", "ActuatorSpeedLimit",
                     "LegSpeedLimit", "Limit", "LinearLimit", "stack_limits"), "limits"),
    "KinematicPlant": "plants",
    "Pose": "pose",
    **dict.fromkeys(("RedundancyQP", "Solution"), "qp"),
    "Result": "result",
    "Scenario": "scenario",
    **dict.fromkeys(("Supervised", "Supervisor", "SupervisorOptions"), "supervisor"),
    **dict.fromkeys(("simulate", "simulate_batch"), "run"),
    **dict.fromkeys(("DualNeuralNetwork", "minimum_speed_bound", "solve"), "solvers"),
    **dict.fromkeys(("HeightTask", "LinearTask", "OrientationTask", "PoseTask", "PositionTask",
                     "Task", "stack_tasks"), "tasks"),
    **dict.fromkeys(("Circle", "FromFunction", "FromSamples", "Infinity", "Square",
                     "Trajectory"), "trajectories"),
}

if TYPE_CHECKING:
    from .actuation import Prismatic, Rotary
    from .controller import Controller, ControllerOptions, Tick
    from .errors import (
        KinematicsError,
        ScenarioError,
        SolverError,
        StewartDnnError,
        SupervisorError,
    )
    from .geometry import Geometry
    from .kinematics import (
        actuator_coordinates,
        crank_margins,
        forward_kinematics,
        jacobian,
        leg_lengths,
        leg_vectors,
    )
    from .limits import (
        ActuatorAccelerationLimit,
        ActuatorRangeLimit,
        ActuatorSpeedLimit,
        LegSpeedLimit,
        Limit,
        LinearLimit,
        stack_limits,
    )
    from .plants import KinematicPlant
    from .pose import Pose
    from .qp import RedundancyQP, Solution
    from .result import Result
    from .run import simulate, simulate_batch
    from .scenario import Scenario
    from .solvers import DualNeuralNetwork, minimum_speed_bound, solve
    from .supervisor import Supervised, Supervisor, SupervisorOptions
    from .tasks import (
        HeightTask,
        LinearTask,
        OrientationTask,
        PoseTask,
        PositionTask,
        Task,
        stack_tasks,
    )
    from .trajectories import Circle, FromFunction, FromSamples, Infinity, Square, Trajectory

__all__ = [
    "ActuatorAccelerationLimit", "ActuatorRangeLimit", "ActuatorSpeedLimit", "Prismatic",
    "Rotary", "actuator_coordinates",
    "crank_margins", "Circle", "Controller", "ControllerOptions", "DualNeuralNetwork",
    "FromFunction", "FromSamples", "Geometry",
    "HeightTask", "Infinity", "KinematicPlant", "KinematicsError", "LegSpeedLimit", "Limit",
    "LinearLimit", "LinearTask", "OrientationTask", "Pose", "PoseTask", "PositionTask",
    "RedundancyQP", "Result", "Scenario", "ScenarioError", "Solution", "SolverError",
    "Square", "StewartDnnError", "Supervised", "Supervisor", "SupervisorError",
    "SupervisorOptions", "Task", "Tick", "Trajectory", "forward_kinematics",
    "jacobian", "leg_lengths", "leg_vectors", "minimum_speed_bound", "simulate",
    "simulate_batch", "solve", "stack_limits", "stack_tasks", "__version__",
]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value  # once loaded, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
