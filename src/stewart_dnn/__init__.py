"""stewart-dnn: kinematic redundancy resolution for Stewart platforms.

Kinematics (eq 10-19), the redundancy-resolution QP (eq 23), the paper's dual dynamic neural
network (eq 33), exact and pseudo-inverse baselines, and the paper's experiments (Sec. VII).
"""

from .geometry import Geometry
from .kinematics import (
    KinematicsError,
    forward_kinematics,
    jacobian,
    leg_lengths,
    leg_vectors,
)
from .pose import Pose

__version__ = "0.1.0"

__all__ = [
    "Geometry",
    "KinematicsError",
    "Pose",
    "forward_kinematics",
    "jacobian",
    "leg_lengths",
    "leg_vectors",
    "__version__",
]
