"""The classical washout's parameters as frozen records: one per channel, checked once.

``WashoutParameters(surge, sway, heave, roll, pitch, yaw, tilt)``: three
:class:`TranslationChannel` (the specific force's high-pass, integrated twice to a
translation), three :class:`RotationChannel` (the angular velocity's high-pass, integrated
once to an angle) and one :class:`TiltCoordination` (the sustained specific force turned
into a tilt). Frequencies in rad/s, rates in °/s (names ending ``_deg``), gains
dimensionless (the scale of the vehicle's cue the platform reproduces). The equations:
:mod:`stewart_dnn.cueing.filters` and :mod:`stewart_dnn.cueing.washout`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

from .._validate import as_number

__all__ = ["TranslationChannel", "RotationChannel", "TiltCoordination", "WashoutParameters",
           "scaled"]

# kind of each number field (as_number's): gains and the third-order break may be 0
_KINDS = {"gain": "nonneg", "frequency": "pos", "damping": "pos", "third": "nonneg",
          "rate_limit_deg": "pos", "max_deg": "pos"}


def _check(record: object, name: str) -> None:
    for f in fields(record):  # type: ignore[arg-type]
        value = as_number(getattr(record, f.name), f"{name}.{f.name}", _KINDS[f.name])
        object.__setattr__(record, f.name, value)


@dataclass(frozen=True)
class TranslationChannel:
    """One axis of the translational channel: ``x/f = K s/((s² + 2ζω_n s + ω_n²)(s + ω_b))``
    (Reid & Nahon 1985, the high-pass ``s²/(s² + 2ζω_n s + ω_n²) · s/(s + ω_b)`` of the scaled
    specific force, integrated twice). ``gain`` ``K``; ``frequency`` ``ω_n`` (rad/s): below
    it the cue is washed out; ``damping`` ``ζ``; ``third`` ``ω_b`` (rad/s, 0: second order,
    which leaves a sustained specific force a sustained offset ``K f/ω_n²``)."""

    gain: float = 0.5
    frequency: float = 2.5
    damping: float = 1.0
    third: float = 0.5

    def __post_init__(self) -> None:
        _check(self, "translation")


@dataclass(frozen=True)
class RotationChannel:
    """One axis of the rotational channel: ``β/ω = K s/(s² + 2ζω_n s + ω_n²)`` (the
    high-pass of the scaled angular velocity integrated once; a sustained rate leaves no
    sustained angle)."""

    gain: float = 0.5
    frequency: float = 1.0
    damping: float = 1.0

    def __post_init__(self) -> None:
        _check(self, "rotation")


@dataclass(frozen=True)
class TiltCoordination:
    """The sustained specific force as a tilt (Reid & Nahon 1985): the low-pass
    ``ω_n²/(s² + 2ζω_n s + ω_n²)`` of ``gain · (f_x, f_y)``, the tilt that makes gravity
    read it (``θ = −asin(f_x/g)``, ``φ = asin(f_y/(g cos θ))``), at most ``max_deg``, its
    rate limited to ``rate_limit_deg`` (°/s; 3°/s: below the semicircular canals'
    threshold, so the tilt itself is not felt as a rotation)."""

    gain: float = 1.0
    frequency: float = 5.0
    damping: float = 1.0
    rate_limit_deg: float = 3.0
    max_deg: float = 15.0

    def __post_init__(self) -> None:
        _check(self, "tilt")
        if self.max_deg >= 90.0:
            raise ValueError(f"tilt.max_deg: expected an angle below 90°, got {self.max_deg}")


@dataclass(frozen=True)
class WashoutParameters:
    """Every parameter of :class:`~stewart_dnn.cueing.ClassicalWashout`, by channel."""

    surge: TranslationChannel = field(default_factory=TranslationChannel)
    sway: TranslationChannel = field(default_factory=TranslationChannel)
    heave: TranslationChannel = field(default_factory=TranslationChannel)
    roll: RotationChannel = field(default_factory=RotationChannel)
    pitch: RotationChannel = field(default_factory=RotationChannel)
    yaw: RotationChannel = field(default_factory=RotationChannel)
    tilt: TiltCoordination = field(default_factory=TiltCoordination)

    def __post_init__(self) -> None:
        for name, cls in (("surge", TranslationChannel), ("sway", TranslationChannel),
                          ("heave", TranslationChannel), ("roll", RotationChannel),
                          ("pitch", RotationChannel), ("yaw", RotationChannel),
                          ("tilt", TiltCoordination)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name}: expected a {cls.__name__}, got "
                                 f"{type(getattr(self, name)).__name__}")

    @property
    def translation(self) -> tuple[TranslationChannel, TranslationChannel, TranslationChannel]:
        return self.surge, self.sway, self.heave

    @property
    def rotation(self) -> tuple[RotationChannel, RotationChannel, RotationChannel]:
        return self.roll, self.pitch, self.yaw


def scaled(parameters: WashoutParameters, factor: float) -> WashoutParameters:
    """``parameters`` with every channel's gain (translations, rotations, tilt) times
    ``factor``; frequencies and the tilt's rate and angle limits unchanged: the same washout
    asking ``factor`` times the motion."""
    k = as_number(factor, "factor", "nonneg")
    return replace(parameters, **{name: replace(getattr(parameters, name),
                                                gain=k * getattr(parameters, name).gain)
                                  for name in ("surge", "sway", "heave", "roll", "pitch", "yaw",
                                               "tilt")})
