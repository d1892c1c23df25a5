"""Scheduled leg faults: a leg that stops (``"locked"``) or slows down (``"slow"``) at a time.

A scenario lists them as an array of tables::

    [[faults]]
    leg = 2          # 0..5, the paper's order
    at = 0.5         # s from the start of the run
    kind = "locked"  # the leg holds its length from then on

    [[faults]]
    leg = 4
    at = 1.0
    kind = "slow"
    eta = 0.05       # m/s: the leg's speed bound from then on (required for "slow")

This module only describes and checks a fault (and schedules it on a run's ticks); the
controller and the plants apply it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ._validate import as_int, as_number

__all__ = ["Fault", "FAULT_KINDS", "FAULT_KEYS", "fault_schedule"]

FAULT_KINDS = ("locked", "slow")
FAULT_KEYS = ("leg", "at", "kind", "eta")


@dataclass(frozen=True)
class Fault:
    """Leg ``leg`` (0..5) fails at time ``at`` (s, ≥ 0).

    ``kind="locked"``: the leg's rate is zero from ``at`` on (``eta`` must be omitted).
    ``kind="slow"``: the leg's speed bound becomes ``eta`` (m/s, > 0; required).
    Every check raises a ``ValueError`` that starts with the field's name.
    """

    leg: int
    at: float
    kind: str
    eta: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "leg", as_int(self.leg, "leg", lo=0, hi=5))
        at = as_number(self.at, "at")
        if at < 0:
            raise ValueError(f"at: expected a time ≥ 0 s, got {self.at!r}")
        object.__setattr__(self, "at", at)
        if not isinstance(self.kind, str) or self.kind not in FAULT_KINDS:
            raise ValueError(f"kind: expected one of {', '.join(FAULT_KINDS)}, got {self.kind!r}")
        if self.kind == "locked":
            if self.eta is not None:
                raise ValueError("eta: not allowed for a locked leg (its rate is zero)")
        else:
            if self.eta is None:
                raise ValueError("eta: required for a slow leg (its reduced speed bound, m/s)")
            eta = as_number(self.eta, "eta")
            if eta <= 0:
                raise ValueError(f"eta: expected a positive speed bound (m/s), got {self.eta!r}")
            object.__setattr__(self, "eta", eta)

    @classmethod
    def from_dict(cls, data: Any) -> Fault:
        """A fault from one ``[[faults]]`` table; unknown or missing keys name the key."""
        if not isinstance(data, dict):
            raise ValueError(f"expected a table with {', '.join(FAULT_KEYS)}, "
                             f"got {type(data).__name__}")
        for key in data:
            if key not in FAULT_KEYS:
                raise ValueError(f"{key}: unknown key (allowed: {', '.join(FAULT_KEYS)})")
        for key in ("leg", "at", "kind"):
            if key not in data:
                raise ValueError(f"{key}: missing (a fault needs leg, at and kind)")
        return cls(data["leg"], data["at"], data["kind"], data.get("eta"))


def fault_schedule(faults: Sequence[Fault], rate: float) -> list[tuple[int, int, float]]:
    """``(tick, leg, η)`` per fault of a run at ``rate`` Hz: from its first tick at or after
    ``at``, the leg moves at most ``η`` (0 when locked), for the plant whatever it is sent,
    and for the controller."""
    out = []
    for f in faults:
        tick = int(math.ceil(f.at * rate - 1e-9))
        eta = 0.0 if f.kind == "locked" else float(f.eta)  # type: ignore[arg-type]
        out.append((tick, int(f.leg), eta))
    return out
