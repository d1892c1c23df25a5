"""A cueing run's saved cue (``cue.npz``, ``cue.csv``) and the plots ``view`` shows of it.

``cue.npz`` holds, on the platform's 100 Hz grid ``t``: the platform's specific force ``f``
(m/s²) and angular velocity ``omega`` (rad/s) at the head (platform frame) and the vehicle's,
``f_vehicle`` and ``omega_vehicle`` (body frame at the head, its log interpolated to ``t``);
``cue.csv`` the same columns. ``stewart-dnn cue --out DIR`` writes them beside the run's own
files (``series.npz``, ``metrics.json``, ...), so ``stewart-dnn view DIR`` shows the platform
with the cue's plots (:func:`cue_plots`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .evaluate import CueRun
from .motion import VehicleMotion

__all__ = ["CUE_FILE", "cue_arrays", "save_cue", "cue_plots"]

CUE_FILE = "cue.npz"


def cue_arrays(run: CueRun, vehicle: VehicleMotion) -> dict[str, np.ndarray]:
    """The arrays of ``cue.npz`` (module docstring)."""
    p = run.platform
    fv = np.column_stack([np.interp(p.t, vehicle.t, vehicle.f[:, i]) for i in range(3)])
    wv = np.column_stack([np.interp(p.t, vehicle.t, vehicle.omega[:, i]) for i in range(3)])
    return {"t": p.t, "f": p.f, "omega": p.omega, "f_vehicle": fv, "omega_vehicle": wv}


def save_cue(npz: Path, csv: Path, run: CueRun, vehicle: VehicleMotion) -> None:
    """Write ``cue.npz`` and ``cue.csv`` of ``run`` against ``vehicle``."""
    a = cue_arrays(run, vehicle)
    np.savez(npz, t=a["t"], f=a["f"], omega=a["omega"], f_vehicle=a["f_vehicle"],
             omega_vehicle=a["omega_vehicle"])
    np.savetxt(csv, np.column_stack([a["t"], a["f"], a["omega"], a["f_vehicle"],
                                     a["omega_vehicle"]]), delimiter=",", comments="",
               header="t,fx,fy,fz,p,q,r,fx_vehicle,fy_vehicle,fz_vehicle,p_vehicle,"
                      "q_vehicle,r_vehicle")


def cue_plots(directory: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The cue's plots of a run directory, ``{title: (t, y)}``: the specific-force and
    angular-velocity errors at the head, ``|platform − vehicle|``; empty without a
    ``cue.npz`` (or with one that is not a cue's)."""
    path = Path(directory) / CUE_FILE
    if not path.is_file():
        return {}
    try:
        with np.load(path) as z:
            a = {k: np.asarray(z[k], dtype=np.float64) for k in
                 ("t", "f", "omega", "f_vehicle", "omega_vehicle")}
    except (OSError, ValueError, KeyError):
        return {}
    n = a["t"].shape[0]
    if n < 2 or any(a[k].shape != (n, 3) for k in ("f", "omega", "f_vehicle",
                                                  "omega_vehicle")):
        return {}
    ef = np.linalg.norm(a["f"] - a["f_vehicle"], axis=1)
    ew = np.degrees(np.linalg.norm(a["omega"] - a["omega_vehicle"], axis=1))
    return {"cue: |f − f_vehicle| at the head (m/s²)": (a["t"], ef),
            "cue: |ω − ω_vehicle| (°/s)": (a["t"], ew)}
