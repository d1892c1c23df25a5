"""What a controller tick did (:class:`Tick`), its statuses, and the packed buffers a compiled
loop copies (:class:`PackedController`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _kernels as K
from ..qp import Solution

__all__ = ["Tick", "PackedController", "TICK_STATUS", "status_code"]

# A tick's status by its code (``_kernels.TICK_*``): solved, relaxed (note 8), out of steps;
# refused, its inputs no pose or no time; failed, its state or answer not finite (these two
# send a zero command and discard the warm state, docs/robustness.md); a penalty network at
# its own rest point, O(1/σ) from the optimum (docs/neural-solvers.md); a relaxed tick whose
# KKT residual is above ``_kernels.RELAXED_TOL_FACTOR`` × the tick's tolerance (docs/robustness.md).
TICK_STATUS = ("optimal", "relaxed", "max_iter", "invalid_input", "failed", "approximate",
               "inaccurate")


def status_code(status: str) -> int:
    """The ``_kernels.TICK_*`` code of a tick's ``status`` (a registered solver's own
    status counts as ``"max_iter"``: not solved)."""
    return TICK_STATUS.index(status) if status in TICK_STATUS else K.TICK_MAX_ITER


@dataclass(frozen=True)
class Tick:
    """What one controller tick did."""

    t: float
    tau: np.ndarray  # command sent (after clipping)
    solution: Solution  # the solver's answer (before clipping)
    clip: float  # max amount by which the solver's τ left the box (0 if inside)
    gap_to_exact: float  # max |τ − τ_exact| of this tick's QP (nan unless compare_exact)
    # "optimal", "relaxed" (task not met: see task_residual), "max_iter"; "invalid_input"
    # (the inputs are no pose or time) and "failed" (non-finite state): τ = 0, state reset
    status: str = "optimal"
    task_residual: float = 0.0  # ‖A2 π̇ − α‖ (m/s) of the command's QP solution
    cond: float = float("nan")  # condition number of the Jacobian at the measured pose
    # a rotary rig's smallest crank margin |n̂ᵀw'| at the measured pose (docs/rotary.md;
    # 0: a crank singular), NaN for prismatic legs and ticks that solved nothing
    crank_margin: float = float("nan")
    # whether this tick found its warm state beyond what any answer of its QP can be and
    # reset it (the next tick starts afresh; the metrics' state_resets)
    state_reset: bool = False


@dataclass(frozen=True)
class PackedController:
    """A controller's packed buffers, read-only views of the live ones: what a compiled loop
    copies to run the controller's ticks itself (``simulate``, ``simulate_batch``).

    ``ws`` is the float buffer (segments ``_kernels.SEGMENTS``), ``iw`` its layout, integer
    options and fault rows (``_kernels.IW_*``); ``compiled`` says whether
    :func:`~stewart_dnn._kernels.tick.controller_tick` (or the neural solvers' tick) runs this
    controller's whole tick (the network, compiled tasks, affine limits), i.e. whether a
    compiled loop may run it; ``reason`` says why not ("" when it does).
    """

    ws: np.ndarray
    iw: np.ndarray
    compiled: bool
    reason: str = ""

    @property
    def k(self) -> int:
        """The number of limit rows (the network state has ``6 + m + k`` entries)."""
        return int(self.iw[K.IW_K])

    @property
    def m(self) -> int:
        """The number of task rows (3 for the position task of the paper)."""
        return int(self.iw[K.IW_M])

    def segment(self, name: str) -> np.ndarray:
        """The segment ``name`` (one of ``_kernels.SEGMENTS``), shaped, read-only."""
        return K.segment_views(self.ws, self.iw)[name]
