"""Motion cueing: vehicle motion in (a CSV log, a UDP stream), a platform pose path out.

The classical washout of Reid & Nahon (1985) with tilt coordination
(:class:`ClassicalWashout`, its parameters :class:`WashoutParameters`, presets by rig), the
vestibular models and cue measures that judge it (:mod:`.vestibular`, :mod:`.measures`), and
the "scale and clip" baseline the hobby tools use (:mod:`.baseline`). Frames, signs and
equations: the module docstrings and ``docs/cueing.md``.
"""

from .filters import LinearFilter
from .motion import GRAVITY, MotionError, VehicleMotion
from .parameters import RotationChannel, TiltCoordination, TranslationChannel, WashoutParameters
from .washout import ClassicalWashout, WashoutRun

__all__ = ["GRAVITY", "ClassicalWashout", "LinearFilter", "MotionError", "RotationChannel",
           "TiltCoordination", "TranslationChannel", "VehicleMotion", "WashoutParameters",
           "WashoutRun"]
