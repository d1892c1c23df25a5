"""Plants: the truth model that the controller's leg commands drive.

Every plant knows only a :class:`~stewart_dnn.geometry.Geometry` and leg commands; it has
``pose``, ``lengths`` and ``apply(tau, dt) -> Pose``.
"""

from .kinematic import KinematicPlant

__all__ = ["KinematicPlant"]
