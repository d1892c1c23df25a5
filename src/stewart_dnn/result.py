"""The result of a run: time series, metrics, and the scenario that produced them."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["Result"]


def _jsonable(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None  # JSON has no NaN; None reads as "not measured"
    return value


@dataclass(frozen=True, eq=False)
class Result:
    """``series``: arrays keyed ``t, p, p_d, v_d, error, theta, tau, tau_solver, r, lambda1,
    lambda2, mu, objective`` (+ ``kkt_residual, iterations, clip, gap_to_exact`` when
    sampled), first axis time. ``metrics``: see :mod:`stewart_dnn.metrics`."""

    scenario: object
    series: dict[str, np.ndarray]
    metrics: dict
    status: str = "ok"  # "ok", or "failed" when the run stopped early (see ``message``)
    message: str = ""

    def __getattr__(self, name: str) -> np.ndarray:
        series = self.__dict__.get("series", {})
        if name in series:
            return series[name]
        raise AttributeError(name)

    @property
    def label(self) -> str:
        sc = self.scenario
        plant = getattr(sc, "plant", "kinematic")
        return (f"{sc.name}-{sc.mode}-{sc.solver}-K{sc.gain:g}-eta{sc.eta:g}"
                + ("" if plant == "kinematic" else f"-{plant}"))

    def summary(self) -> dict:
        sc = self.scenario
        return {
            "scenario": sc.name, "mode": sc.mode, "solver": sc.solver, "gain": sc.gain,
            "eta": sc.eta, "eps": sc.eps, "rate": sc.rate, "duration": sc.duration,
            "plant": getattr(sc, "plant", "kinematic"),
            "plant_options": dict(getattr(sc, "plant_options", {})),
            "status": self.status, "message": self.message,
            "metrics": {k: _jsonable(v) for k, v in self.metrics.items()},
            "paper_max_error_m": sc.paper_max_error_m,
        }

    def save(self, directory: str | Path) -> Path:
        """Write ``series.npz``, ``series.csv`` (one row per sample), ``metrics.json`` and
        ``geometry.json`` (the platform, so that a saved run can be animated)."""
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        geometry = getattr(self.scenario, "geometry", None)
        if geometry is not None:
            geometry.save(d / "geometry.json")
        np.savez_compressed(d / "series.npz", **self.series)
        cols, names = [], []
        for key, arr in self.series.items():
            a = np.asarray(arr, dtype=float)
            a = a[:, None] if a.ndim == 1 else a.reshape(len(a), -1)
            cols.append(a)
            names += [key] if a.shape[1] == 1 else [f"{key}_{j}" for j in range(a.shape[1])]
        np.savetxt(d / "series.csv", np.hstack(cols), delimiter=",", header=",".join(names),
                   comments="", fmt="%.10g")
        (d / "metrics.json").write_text(json.dumps(self.summary(), indent=2) + "\n")
        return d
