"""The washout's pose task: a vehicle log on a rig, as the task a run tracks.

One mapping, used by a scenario's ``[cueing]`` table (:mod:`stewart_dnn.scenario.tables`)
and by ``stewart-dnn cue``: the log (a CSV file, or a shipped one by name:
:data:`SHIPPED_LOGS`) through the rig's :class:`~stewart_dnn.cueing.ClassicalWashout`
(its parameters: a preset of :data:`~stewart_dnn.cueing.PRESETS`, channels overridden one
by one), neutral at the rig's home pose with the head ``h`` above its home position, at the
run's rate; the washout's :class:`~stewart_dnn.paths.PoseSamples` (its clock starting at the
log's first sample) tracked by ``PoseTask(path, gain=K, offset=h)`` in the compiled tick.
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._validate import as_number, as_vector
from ..geometry import Geometry
from ..tasks import PoseTask
from .motion import VehicleMotion
from .parameters import RotationChannel, TiltCoordination, TranslationChannel, WashoutParameters
from .predictive import PredictiveCueing, PredictiveParameters
from .presets import PLANS, PRESETS
from .washout import ClassicalWashout

__all__ = ["SHIPPED_LOGS", "METHODS", "PLANNED_KEEPS", "CHANNELS",
           "CueSettings", "log_path", "channel_keys",
           "washout_parameters_of", "plan_of", "cue_task"]

#: The vehicle logs shipped in :mod:`stewart_dnn.scenarios` (``cue_<name>.csv``), by name.
SHIPPED_LOGS = ("car", "aircraft")

#: The cueing methods: ``"classical"`` (:class:`~stewart_dnn.cueing.ClassicalWashout`) and
#: ``"predictive"`` (:class:`~stewart_dnn.cueing.predictive.PredictiveCueing` around it).
METHODS = ("classical", "predictive")

#: Of each channel the fields the predictive method uses (it plans surge, sway and the tilt
#: coordination, keeping of the latter its largest angle and rate): the rest of the washout.
PLANNED_KEEPS: dict[str, tuple[str, ...]] = {
    "heave": ("gain", "frequency", "damping", "third"),
    "roll": ("gain", "frequency", "damping"), "pitch": ("gain", "frequency", "damping"),
    "yaw": ("gain", "frequency", "damping"), "tilt": ("max_deg", "rate_limit_deg")}

#: Each channel of :class:`WashoutParameters` and its record.
CHANNELS: dict[str, type] = {"surge": TranslationChannel, "sway": TranslationChannel,
                             "heave": TranslationChannel, "roll": RotationChannel,
                             "pitch": RotationChannel, "yaw": RotationChannel,
                             "tilt": TiltCoordination}


def channel_keys(name: str) -> tuple[str, ...]:
    """The keys of channel ``name``'s record (its fields)."""
    return tuple(f.name for f in fields(CHANNELS[name]))


def log_path(name: str, base: Path | None = None) -> Path:
    """A vehicle log: a shipped one by name (:data:`SHIPPED_LOGS`, unless a file of that
    name exists relative to ``base``), else the file ``name`` (relative to ``base``)."""
    path = Path(name)
    if not path.is_absolute() and base is not None:
        path = base / path
    if name in SHIPPED_LOGS and not path.exists():
        return Path(str(resources.files("stewart_dnn.scenarios").joinpath(f"cue_{name}.csv")))
    return path


def washout_parameters_of(preset: str, channels: dict[str, dict[str, float]] | None = None
                          ) -> WashoutParameters:
    """The preset ``preset`` with some channels' fields replaced (``{"surge": {"gain":
    0.2}}``); each record checks its own values (a ``ValueError`` naming the field)."""
    if preset not in PRESETS:
        raise ValueError(f"preset: expected one of {', '.join(PRESETS)}, got {preset!r}")
    params = PRESETS[preset]
    for name, values in (channels or {}).items():
        if name not in CHANNELS:
            raise ValueError(f"{name}: not a channel (channels: {', '.join(CHANNELS)})")
        try:
            params = replace(params, **{name: replace(getattr(params, name), **values)})
        except (TypeError, ValueError) as exc:  # an unknown field, a value out of range
            raise ValueError(f"{name}: {exc}") from None
    return params


@dataclass(frozen=True)
class CueSettings:
    """How a log is cued on a rig: the washout ``parameters`` (default: the rig's preset,
    by the geometry's name), the ``method`` (:data:`METHODS`; default ``"predictive"``, the
    lower cue errors on every shipped log and rig: ``docs/cueing.md``) and, for it, its
    ``plan`` (default: the rig's, :func:`plan_of`), the head
    ``head`` (3,) in the platform frame (default its origin), the pose task's ``gain`` ``K``
    and ``rotation_gain`` ``K_R`` (1/s; default ``K``)."""

    parameters: WashoutParameters | None = None
    head: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gain: float = 20.0
    rotation_gain: float | None = None
    method: str = "predictive"
    plan: PredictiveParameters | None = None

    def __post_init__(self) -> None:
        if self.parameters is not None and not isinstance(self.parameters, WashoutParameters):
            raise ValueError(f"parameters: expected a WashoutParameters, got "
                             f"{type(self.parameters).__name__}")
        object.__setattr__(self, "head", tuple(as_vector(self.head, 3, "head").tolist()))
        object.__setattr__(self, "gain", as_number(self.gain, "gain", "nonneg"))
        if self.rotation_gain is not None:
            object.__setattr__(self, "rotation_gain",
                               as_number(self.rotation_gain, "rotation_gain", "nonneg"))
        if self.method not in METHODS:
            raise ValueError(f"method: expected one of {', '.join(METHODS)}, got "
                             f"{self.method!r}")
        if self.plan is not None and not isinstance(self.plan, PredictiveParameters):
            raise ValueError(f"plan: expected a PredictiveParameters, got "
                             f"{type(self.plan).__name__}")
        if self.plan is not None and self.method != "predictive":
            raise ValueError("plan: given for the classical washout; it is the predictive "
                             "method's (method = \"predictive\")")


def plan_of(values: dict[str, Any] | None, geometry: Geometry) -> PredictiveParameters:
    """The rig's plan — a shipped rig's :data:`~stewart_dnn.cueing.presets.PLANS` entry,
    for another rig the default plan's reach and speed scaled by its size (``geometry.size``,
    1 for the paper's platform) — with some fields replaced (``{"horizon": 20}``); a
    ``ValueError`` naming the field."""
    plan = PLANS.get(geometry.name)
    if plan is None:
        base = PredictiveParameters()
        plan = replace(base, translation_limit=base.translation_limit * geometry.size,
                       speed_limit=base.speed_limit * geometry.size)
    try:
        return replace(plan, **(values or {}))
    except (TypeError, ValueError) as exc:  # an unknown field, a value out of range
        raise ValueError(f"plan: {exc}") from None


def cue_task(geometry: Geometry, motion: VehicleMotion, settings: CueSettings | None = None,
             rate: float = 1000.0) -> PoseTask:
    """The pose task of ``motion`` cued on ``geometry`` (module docstring): the washout (or
    the predictive cueing around it) at ``dt = 1/rate``, its path's clock starting at the
    log's first sample."""
    s = settings if settings is not None else CueSettings()
    if not isinstance(geometry, Geometry):
        raise ValueError(f"geometry: expected a Geometry, got {type(geometry).__name__}")
    if not isinstance(motion, VehicleMotion):
        raise ValueError(f"motion: expected a VehicleMotion, got {type(motion).__name__}")
    params = s.parameters
    if params is None:
        params = washout_parameters_of(geometry.name) if geometry.name in PRESETS else None
        if params is None:
            raise ValueError(f"geometry: no washout preset for {geometry.name!r} (presets: "
                             f"{', '.join(PRESETS)}); name one (cueing.preset) or give the "
                             "parameters (docs/cueing.md)")
    h = np.asarray(s.head, dtype=np.float64)
    dt = 1.0 / as_number(rate, "rate", "pos")
    washout = ClassicalWashout(params, neutral=geometry.home().position + h, head=h, dt=dt)
    start = VehicleMotion(motion.t - motion.t[0], motion.f, motion.omega, motion.name)
    if s.method == "predictive":
        plan = s.plan if s.plan is not None else plan_of(None, geometry)
        path = PredictiveCueing(washout, plan).path(start)
    else:
        path = washout.path(start)
    return PoseTask(path, gain=s.gain, rotation_gain=s.rotation_gain, offset=h)
