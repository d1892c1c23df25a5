"""Motion cueing: vehicle motion in (a CSV log, a UDP stream), a platform pose path out.

The classical washout of Reid & Nahon (1985) with tilt coordination
(:class:`ClassicalWashout`, its parameters :class:`WashoutParameters`, presets by rig:
:func:`washout_for`) and the predictive cueing that plans ahead around it
(:class:`PredictiveCueing`), the vestibular models and cue measures that judge it
(:mod:`.vestibular`, :mod:`.measures`), and the "scale and clip" baseline the hobby tools use
(:mod:`.baseline`); :mod:`.evaluate` runs them on a rig. Frames, signs and equations: the
module docstrings and ``docs/cueing.md``.
"""

from .baseline import ScaleAndClip, play_clipped, scale_and_clip
from .filters import LinearFilter
from .live import CueTask
from .measures import CueMeasures, cue_measures, head_motion
from .motion import GRAVITY, MotionError, VehicleMotion
from .parameters import RotationChannel, TiltCoordination, TranslationChannel, WashoutParameters
from .predictive import PredictiveCueing, PredictiveParameters
from .presets import PRESETS, rig_limits, washout_for
from .udp import MotionReceiver, MotionSample, encode_datagram, parse_datagram
from .vestibular import THRESHOLDS, Thresholds, perceived
from .washout import ClassicalWashout, WashoutRun

__all__ = ["GRAVITY", "PRESETS", "THRESHOLDS", "ClassicalWashout", "CueMeasures", "CueTask",
           "LinearFilter", "MotionError", "MotionReceiver", "MotionSample", "PredictiveCueing",
           "PredictiveParameters", "RotationChannel",
           "ScaleAndClip", "Thresholds", "TiltCoordination", "TranslationChannel",
           "VehicleMotion", "WashoutParameters", "WashoutRun", "cue_measures",
           "encode_datagram", "head_motion", "parse_datagram", "perceived", "play_clipped",
           "rig_limits", "scale_and_clip", "washout_for"]
