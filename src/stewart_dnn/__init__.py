"""stewart-dnn: kinematic redundancy resolution for Stewart platforms.

Kinematics (eq 10-19), the redundancy-resolution QP (eq 23), the paper's dual dynamic neural
network (eq 33), exact and pseudo-inverse baselines, and the paper's experiments (Sec. VII).
The core is re-exported here; ``plots``, ``report`` and ``cli`` are imported on their own.
"""

from .actuation import Prismatic, Rotary
from .controller import Controller, ControllerOptions, Tick
from .errors import KinematicsError, ScenarioError, SolverError, StewartDnnError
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
from .scenario import Scenario
from .simulate import simulate, simulate_batch
from .solvers import DualNeuralNetwork, minimum_speed_bound, solve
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

__version__ = "0.1.0"

__all__ = [
    "ActuatorRangeLimit", "ActuatorSpeedLimit", "Prismatic", "Rotary", "actuator_coordinates",
    "crank_margins", "Circle", "Controller", "ControllerOptions", "DualNeuralNetwork",
    "FromFunction", "FromSamples", "Geometry",
    "HeightTask", "Infinity", "KinematicPlant", "KinematicsError", "LegSpeedLimit", "Limit",
    "LinearLimit", "LinearTask", "OrientationTask", "Pose", "PoseTask", "PositionTask",
    "RedundancyQP", "Result", "Scenario", "ScenarioError", "Solution", "SolverError",
    "Square", "StewartDnnError", "Task", "Tick", "Trajectory", "forward_kinematics",
    "jacobian", "leg_lengths", "leg_vectors", "minimum_speed_bound", "simulate",
    "simulate_batch", "solve", "stack_limits", "stack_tasks", "__version__",
]
