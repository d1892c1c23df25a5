"""Constant rows (m ≤ 6): :class:`LinearTask`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._validate import as_matrix, as_vector
from ..pose import Pose
from .base import CompiledTask, Task, task_record


@dataclass(frozen=True)
class LinearTask(Task):
    """Any constant rows ``A2 π̇ = α`` with ``A2`` of shape (m, 6) (m ≤ 6)."""

    A2: np.ndarray
    alpha: np.ndarray

    def __post_init__(self) -> None:
        A2 = as_matrix(self.A2, 6, "A2", max_rows=6)
        object.__setattr__(self, "A2", A2)
        object.__setattr__(self, "alpha", as_vector(self.alpha, A2.shape[0], "alpha"))

    @property
    def rows(self) -> int:
        """``m`` of this task."""
        return int(self.A2.shape[0])

    def matrices(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        return np.array(self.A2), np.array(self.alpha)

    def compiled_form(self) -> CompiledTask:
        """Kind ``"linear"``: its rows and ``α`` in the record's code."""
        m = self.A2.shape[0]
        rec = task_record("linear", m, (0.0, 0.0), np.zeros(3),
                          [float(m), *self.A2.ravel(), *self.alpha])
        return CompiledTask("linear", np.zeros(3), rec)
