"""Washout presets by rig, and the limits each rig's cueing runs within.

Two shipped rigs (``docs/cueing.md``, "Presets"):

- ``"paper"``: ``Geometry.paper()``, the 1 m platform of Sec. VII-A (base radius 0.75 m,
  home 1.0 m above the base) as a motion seat; legs at most ``η = 0.25 m/s`` (the paper's
  bound). The paper gives no stroke; the cueing keeps the legs within ±0.15 m of their home
  length (:data:`EXCURSION`, a 0.3 m stroke actuator, ours) most of the time.
- ``"hobby"``: ``Geometry.hobby()``, the 6-RSS rig of six hobby servos (75 mm base radius,
  25 mm horns), servos at most 10.47 rad/s ("0.1 s / 60°") within their ±60° range.

Both presets were tuned on the shipped logs (``cue_car.csv``, ``cue_aircraft.csv``) so the
washout's pose stays inside :data:`EXCURSION` of every actuator on both, with a margin for
the controller's feedback: the hobby rig's translations are the paper rig's scaled by its
size (0.15 of the cue, against 0.3), its tilts and rotations alike or larger (a small
rig tilts as far as a large one for the same servo travel).
"""

from __future__ import annotations

import math

import numpy as np

from ..geometry import Geometry
from ..limits import ActuatorRangeLimit, ActuatorSpeedLimit, LegSpeedLimit, Limit
from .parameters import RotationChannel, TiltCoordination, TranslationChannel, WashoutParameters
from .washout import ClassicalWashout

__all__ = ["PRESETS", "EXCURSION", "washout_parameters", "washout_for", "rig_limits",
           "actuator_bound"]


def _preset(translation: float, heave: float, rotation: float, tilt_max_deg: float
            ) -> WashoutParameters:
    """The shipped shape: surge and sway ``ω_n = 2.5 rad/s``, heave 4 rad/s, all ``ζ = 1``,
    third-order break ``ω_b = 0.5 rad/s``; rotations ``ω_n = 1 rad/s``; tilt: half the
    sustained specific force, low-pass at 5 rad/s, 3°/s."""
    surge = TranslationChannel(translation, 2.5, 1.0, 0.5)
    rot = RotationChannel(rotation, 1.0, 1.0)
    return WashoutParameters(surge=surge, sway=surge,
                             heave=TranslationChannel(heave, 4.0, 1.0, 0.5),
                             roll=rot, pitch=rot, yaw=rot,
                             tilt=TiltCoordination(0.5, 5.0, 1.0, 3.0, tilt_max_deg))


#: The washout parameters of each shipped rig, by the geometry's name.
PRESETS = {"paper": _preset(0.3, 0.5, 0.5, 8.0), "hobby": _preset(0.045, 0.075, 0.6, 12.0)}

#: The largest actuator excursion from home each rig's cueing is tuned to stay within (m
#: of leg length for ``"paper"``, rad of servo angle for ``"hobby"``: its ±60° range less 10°).
EXCURSION = {"paper": 0.15, "hobby": math.radians(50.0)}

# the actuator speed bound of each rig (m/s of leg, rad/s of servo)
_SPEED = {"paper": 0.25, "hobby": math.radians(60.0) / 0.1}


def _rig(geometry: object) -> str:
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    if geometry.name not in PRESETS:
        raise ValueError(f"geometry: no cueing preset for {geometry.name!r} (presets: "
                         f"{', '.join(PRESETS)}); build ClassicalWashout(WashoutParameters("
                         "...), neutral=...) for your rig (docs/cueing.md)")
    return geometry.name


def washout_parameters(geometry: Geometry) -> WashoutParameters:
    """The preset of a shipped rig (by ``geometry.name``)."""
    return PRESETS[_rig(geometry)]


def washout_for(geometry: Geometry, *, head: object = None, dt: float = 1e-3,
                knot_every: int = 10) -> ClassicalWashout:
    """:class:`ClassicalWashout` with the rig's preset, neutral at its home pose (the head
    ``head`` in the platform frame above its home position)."""
    h = np.zeros(3) if head is None else np.asarray(head, dtype=np.float64)
    return ClassicalWashout(washout_parameters(geometry), neutral=geometry.home().position + h,
                            head=h, dt=dt, knot_every=knot_every)


def actuator_bound(geometry: Geometry) -> float:
    """The rig's actuator speed bound (m/s or rad/s)."""
    return _SPEED[_rig(geometry)]


def rig_limits(geometry: Geometry, rate: float = 1000.0) -> list[Limit]:
    """The limits the rig's cueing runs within: the actuator speed bound, and on a rig with
    an actuator range (the hobby servos) that range one control period ahead."""
    name = _rig(geometry)
    limits: list[Limit] = [ActuatorSpeedLimit(_SPEED[name]) if geometry.is_rotary
                           else LegSpeedLimit(_SPEED[name])]
    if geometry.actuator_range is not None:
        limits.append(ActuatorRangeLimit(horizon=1.0 / rate))
    return limits
