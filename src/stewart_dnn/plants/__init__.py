"""Plants: the truth model that the controller's leg commands drive.

Every plant knows only a :class:`~stewart_dnn.geometry.Geometry` and leg commands; it has
``pose``, ``lengths`` and ``apply(tau, dt) -> Pose``. :class:`KinematicPlant` obeys every
command exactly; :class:`~stewart_dnn.plants.mujoco.MujocoPlant` is a physics model on
MuJoCo (imported only when asked for). :func:`make_plant` builds either by name.
"""

from typing import Any

from ..geometry import Geometry
from ..pose import Pose
from .kinematic import KinematicPlant

__all__ = ["KinematicPlant", "PLANTS", "make_plant", "plant_probes"]

PLANTS = ("kinematic", "mujoco")


def make_plant(kind: str, geometry: Geometry, pose0: Pose, **options: Any):
    """A plant by name: ``"kinematic"`` (no options) or ``"mujoco"`` (options of
    :class:`~stewart_dnn.plants.mujoco.MujocoPlant`)."""
    if kind == "kinematic":
        if options:
            raise ValueError(f"{sorted(options)[0]}: the kinematic plant takes no options")
        return KinematicPlant(geometry, pose0)
    if kind == "mujoco":
        from .mujoco import MujocoPlant

        return MujocoPlant(geometry, pose0, **options)
    raise ValueError(f"plant: expected one of {', '.join(PLANTS)}, got {kind!r}")


def plant_probes(plant) -> dict:
    """The per-tick readings a plant offers beyond pose and lengths, as ``{series name:
    callable}``: ``constraint_error`` (m) and ``leg_force`` (6,), N, when it has them."""
    probes = {}
    if hasattr(plant, "constraint_error"):
        probes["constraint_error"] = plant.constraint_error
    if hasattr(plant, "leg_forces"):
        probes["leg_force"] = plant.leg_forces
    return probes
