"""Vestibular models: what the inner ear feels of a specific force and an angular velocity.

- **Otoliths** (specific force, per head axis), Young & Meiry (1968), "A revised dynamic
  otolith model", Aerospace Medicine 39(6), in the form Reid & Nahon (1985) and Telban &
  Cardullo (2005, NASA CR-2005-213747) use:
  ``f̂/f = K (τ_a s + 1)/((τ_L s + 1)(τ_S s + 1))``, ``τ_a = 13.2 s``, ``τ_L = 5.33 s``,
  ``τ_S = 0.66 s``.
- **Semicircular canals** (angular velocity, per head axis), the torsion-pendulum model with
  adaptation of Young & Oman (1969), "Model for vestibular adaptation to horizontal rotation",
  Aerospace Medicine 40(10), as in Telban & Cardullo (2005):
  ``ω̂/ω = K τ_a τ_L s²/((τ_a s + 1)(τ_L s + 1)(τ_S s + 1))``, ``τ_L = 5.73 s``,
  ``τ_S = 0.005 s``, ``τ_a = 80 s``.

``K`` is set to 1 here (the published ``K`` scale the afferent firing rate): a perceived
cue then has the unit of its stimulus, in the band where the organ passes it at unit gain,
and the measures compare the vehicle's and the platform's perceived cues, which a common
gain would only scale. Perception thresholds (:data:`THRESHOLDS`): 0.17 m/s² (x, y) and
0.28 m/s² (z) of specific force, 3.0, 3.6, 2.6 °/s of roll, pitch and yaw rate, the values
tabulated by Telban & Cardullo (2005) from the literature they review.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .filters import LinearFilter

__all__ = ["OTOLITH", "CANAL", "THRESHOLDS", "Thresholds", "otolith_filter", "canal_filter",
           "perceived"]

#: Young & Meiry's otolith time constants (s): ``(τ_a, τ_L, τ_S)``.
OTOLITH = (13.2, 5.33, 0.66)
#: Young & Oman's canal time constants (s): ``(τ_L, τ_S, τ_a)``.
CANAL = (5.73, 0.005, 80.0)


@dataclass(frozen=True)
class Thresholds:
    """Perception thresholds: ``specific_force`` (3,) m/s², ``angular_velocity_deg`` (3,)
    °/s, per head axis x, y, z."""

    specific_force: tuple[float, float, float] = (0.17, 0.17, 0.28)
    angular_velocity_deg: tuple[float, float, float] = (3.0, 3.6, 2.6)

    @property
    def angular_velocity(self) -> np.ndarray:
        """The rate thresholds (3,) in rad/s."""
        return np.radians(self.angular_velocity_deg)


THRESHOLDS = Thresholds()


def otolith_filter(dt: float) -> LinearFilter:
    """Young & Meiry's ``(τ_a s + 1)/((τ_L s + 1)(τ_S s + 1))`` at the interval ``dt``."""
    ta, tl, ts = OTOLITH
    return LinearFilter([ta, 1.0], np.polymul([tl, 1.0], [ts, 1.0]), dt)


def canal_filter(dt: float) -> LinearFilter:
    """Young & Oman's ``τ_a τ_L s²/((τ_a s + 1)(τ_L s + 1)(τ_S s + 1))`` at ``dt``."""
    tl, ts, ta = CANAL
    den = np.polymul(np.polymul([ta, 1.0], [tl, 1.0]), [ts, 1.0])
    return LinearFilter([ta * tl, 0.0, 0.0], den, dt)


def perceived(t: np.ndarray, f: np.ndarray, omega: np.ndarray
              ) -> tuple[np.ndarray, np.ndarray]:
    """The perceived specific force (n, 3) and angular velocity (n, 3) of ``f`` and
    ``omega`` sampled at the uniform times ``t`` (n,), each organ at rest for its first
    sample (the otoliths adapted to ``f[0]``, e.g. gravity; the canals to ``ω[0]``)."""
    dt = float(t[1] - t[0])
    oto, can = otolith_filter(dt), canal_filter(dt)
    fh = np.column_stack([oto.run(f[:, i]) for i in range(3)])
    wh = np.column_stack([can.run(omega[:, i]) for i in range(3)])
    return fh, wh
