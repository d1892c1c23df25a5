"""Washout presets by rig and vehicle, and the limits each rig's cueing runs within.

Two shipped rigs (``docs/cueing.md``, "Presets"):

- ``"paper"``: ``Geometry.paper()``, the 1 m platform of Sec. VII-A (base radius 0.75 m,
  home 1.0 m above the base) as a motion seat; legs at most ``η = 0.25 m/s`` (the paper's
  bound). The paper gives no stroke; the cueing keeps the legs within ±0.15 m of their home
  length (:data:`EXCURSION`, a 0.3 m stroke actuator, ours).
- ``"hobby"``: ``Geometry.hobby()``, the 6-RSS rig of six hobby servos (75 mm base radius,
  25 mm horns), servos at most 10.47 rad/s ("0.1 s / 60°") within their ±60° range.

Two presets per rig (:data:`PRESETS`): ``"<rig>"``, tuned on the car log (a ground vehicle:
its body's roll and pitch on its springs reproduced, the default of the rig), and
``"<rig>-aircraft"``, tuned on the aircraft log (a coordinated turn: the bank not reproduced,
since a coordinated turn has no side force, and a larger share of the sustained force as
tilt). One preset per rig cannot serve both: the car's roll channel makes a side force
of the aircraft's 25° bank (false cues), and the aircraft's stronger tilt lingers after the
car's launch and braking (``docs/cueing.md``). :func:`preset_name` picks one by vehicle.

Each was tuned on its log by a random search, every candidate run as the
``washout + QP`` run of ``scripts/cue_measures.py`` (``evaluate.run_qp``), to lower the
perceived specific-force error (the otolith model) with fewer false cues and a smaller
perceived angular-velocity error than the "scale and clip" baseline's, every
actuator inside :data:`EXCURSION` for the whole log, the tilt's rate kept at 3°/s (the
canals' threshold), and each channel bounded on a log it was not tuned on: a sustained
6, 4, 3 m/s² moves the head at most 0.2 m (paper) or 30 mm (hobby) and washes out
(``ω_b > 0``), a sustained 10, 10, 15 °/s turns it at most 6°. What the measures asked for:
no surge translation (a high-pass onset cue washed out within the braking is felt backwards
as much as forwards; the tilt gives the sustained part), no tilt low-pass to speak of (the
rate limit is the slower filter), the car's body roll and pitch reproduced, the aircraft's
bank not. The aircraft presets meet the baseline's perceived specific-force error on both
rigs; the car presets do not (``docs/cueing.md``, "Presets", says where and why), the
predictive cueing around them (:data:`PLANS`, :func:`predictive_for`) does.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ..geometry import Geometry
from ..limits import ActuatorRangeLimit, ActuatorSpeedLimit, LegSpeedLimit, Limit
from .parameters import RotationChannel, TiltCoordination, TranslationChannel, WashoutParameters
from .predictive import PredictiveCueing, PredictiveParameters
from .vestibular import THRESHOLDS
from .washout import ClassicalWashout

__all__ = ["PRESETS", "PLANS", "VEHICLES", "EXCURSION", "preset_name", "washout_parameters",
           "washout_for", "predictive_for", "rig_limits", "actuator_bound"]

_T, _R, _TILT = TranslationChannel, RotationChannel, TiltCoordination
_OFF = _T(0.0, 2.5, 1.0, 0.5)  # a translation switched off (its cue given by the tilt)
_ROT_OFF = _R(0.0, 1.0, 1.0)
_CANALS = (THRESHOLDS.angular_velocity_deg[0], THRESHOLDS.angular_velocity_deg[1])

#: The washout parameters of each shipped rig, by name: ``"<rig>"`` (tuned on the car
#: log) and ``"<rig>-aircraft"`` (on the aircraft log); the tilt's rate 3°/s in all four.
PRESETS = {
    "paper": WashoutParameters(
        surge=_OFF, sway=_T(0.3, 2.2, 1.0, 0.2), heave=_T(0.5, 4.0, 1.0, 0.5),
        roll=_R(1.0, 0.8, 1.0), pitch=_R(1.0, 0.65, 1.0), yaw=_R(0.1, 1.0, 1.0),
        tilt=_TILT(0.5, 20.0, 0.5, 3.0, 10.0)),
    "hobby": WashoutParameters(
        surge=_OFF, sway=_T(0.033, 2.0, 1.0, 0.15), heave=_T(0.075, 4.0, 1.0, 0.5),
        roll=_R(1.0, 0.7, 1.0), pitch=_R(1.0, 0.65, 1.0), yaw=_R(0.57, 1.1, 1.0),
        tilt=_TILT(0.55, 20.0, 0.5, 3.0, 11.0)),
    "paper-aircraft": WashoutParameters(
        surge=_OFF, sway=_T(1.0, 3.5, 1.0, 1.5), heave=_OFF,
        roll=_ROT_OFF, pitch=_R(0.8, 1.0, 1.0), yaw=_R(0.35, 1.5, 1.0),
        tilt=_TILT(0.8, 20.0, 0.85, 3.0, 11.0)),
    "hobby-aircraft": WashoutParameters(
        surge=_OFF, sway=_T(0.3, 6.0, 1.0, 0.5), heave=_OFF,
        roll=_ROT_OFF, pitch=_R(0.7, 1.2, 1.0), yaw=_ROT_OFF,
        tilt=_TILT(0.88, 14.0, 0.95, 3.0, 13.0)),
}

#: The predictive cueing's plan of each shipped rig (``docs/cueing.md``, "Predictive
#: cueing"): the head's horizontal reach (the "scale and clip" baseline's translation limits)
#: and speed within the rig's excursion, 4 s looked ahead at 10 Hz, the tilt's rate at the
#: canals' threshold of each axis (roll 3.0, pitch 3.6 °/s: :data:`~.vestibular.THRESHOLDS`)
#: and, on the hobby rig, a tilt of up to 16° (inside its servos' excursion); with either
#: vehicle's washout preset (heave, yaw and the vehicle's own roll and pitch).
PLANS = {"paper": PredictiveParameters(translation_limit=0.1, speed_limit=0.15,
                                       tilt_rate_deg=_CANALS),
         "hobby": PredictiveParameters(translation_limit=0.015, speed_limit=0.1,
                                       tilt_max_deg=16.0, tilt_rate_deg=_CANALS)}

#: The vehicles the presets are tuned for: ``"car"`` (the rig's own preset) and
#: ``"aircraft"``.
VEHICLES = ("car", "aircraft")

#: The largest actuator excursion from home each rig's cueing is tuned to stay within (m
#: of leg length for ``"paper"``, rad of servo angle for ``"hobby"``: its ±60° range less 10°).
EXCURSION = {"paper": 0.15, "hobby": math.radians(50.0)}

# the actuator speed bound of each rig (m/s of leg, rad/s of servo)
_SPEED = {"paper": 0.25, "hobby": math.radians(60.0) / 0.1}


def _rig(geometry: object) -> str:
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    if geometry.name not in _SPEED:
        raise ValueError(f"geometry: no cueing preset for {geometry.name!r} (presets: "
                         f"{', '.join(PRESETS)}); build ClassicalWashout(WashoutParameters("
                         "...), neutral=...) for your rig (docs/cueing.md)")
    return geometry.name


def preset_name(geometry: Geometry, vehicle: str = "car") -> str:
    """The name in :data:`PRESETS` of a shipped rig's preset for ``vehicle`` (one of
    :data:`VEHICLES`): ``"paper"``, ``"paper-aircraft"``, …"""
    rig = _rig(geometry)
    if vehicle not in VEHICLES:
        raise ValueError(f"vehicle: expected one of {', '.join(VEHICLES)}, got {vehicle!r}")
    return rig if vehicle == "car" else f"{rig}-{vehicle}"


def washout_parameters(geometry: Geometry, vehicle: str = "car") -> WashoutParameters:
    """The preset of a shipped rig (by ``geometry.name``) for ``vehicle``."""
    return PRESETS[preset_name(geometry, vehicle)]


def washout_for(geometry: Geometry, *, vehicle: str = "car", head: object = None,
                dt: float = 1e-3, knot_every: int = 10) -> ClassicalWashout:
    """:class:`ClassicalWashout` with the rig's preset for ``vehicle`` (:data:`VEHICLES`),
    neutral at its home pose (the head ``head`` in the platform frame above its home
    position)."""
    h = np.zeros(3) if head is None else np.asarray(head, dtype=np.float64)
    return ClassicalWashout(washout_parameters(geometry, vehicle),
                            neutral=geometry.home().position + h, head=h, dt=dt,
                            knot_every=knot_every)


def predictive_for(geometry: Geometry, *, vehicle: str = "car", head: object = None,
                   dt: float = 1e-3, knot_every: int = 10, preview: bool = True
                   ) -> PredictiveCueing:
    """:class:`~stewart_dnn.cueing.predictive.PredictiveCueing` on a shipped rig: its plan
    (:data:`PLANS`, ``preview`` as given) around :func:`washout_for`'s washout."""
    washout = washout_for(geometry, vehicle=vehicle, head=head, dt=dt, knot_every=knot_every)
    return PredictiveCueing(washout, replace(PLANS[_rig(geometry)], preview=preview))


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
