"""The sampled controller: :class:`Controller` and the records around it.

* ``options``: the settings as frozen records (:class:`ControllerOptions` and its parts).
* ``program``: (geometry, tasks, limits, solver) → the packed program, or why not compiled.
* ``tick``: what a tick did (:class:`Tick`), its statuses, the packed buffers.
* ``controller``: :class:`Controller` (step; the Python path shares the compiled solve).
"""

from ..qp import COND_THRESHOLD, METRE_SCALE, RHO, length_scaled_weight, warn_if_unit_dependent
from ..solvers.dnn import DETECT_ITER, PROBE_ITER
from .controller import Controller
from .options import ControllerOptions, NetworkOptions, OrientationHold, SafetyOptions, Weights
from .program import REACH_FACTOR, compiled_reason, reach_bound
from .tick import TICK_STATUS, PackedController, Tick, status_code

__all__ = ["Controller", "ControllerOptions", "NetworkOptions", "SafetyOptions", "Weights",
           "OrientationHold", "Tick", "PackedController", "TICK_STATUS", "status_code",
           "compiled_reason", "reach_bound", "REACH_FACTOR", "RHO", "DETECT_ITER",
           "PROBE_ITER", "COND_THRESHOLD", "METRE_SCALE", "length_scaled_weight",
           "warn_if_unit_dependent"]
