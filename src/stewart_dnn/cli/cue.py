"""``stewart-dnn cue``: vehicle motion in, platform motion out (:mod:`stewart_dnn.cueing`).

A vehicle log (``LOG.csv``, :meth:`~stewart_dnn.cueing.VehicleMotion.from_csv`; the shipped
``car`` and ``aircraft`` by name) is turned into a platform pose path by the rig's classical
washout (:func:`~stewart_dnn.cueing.washout_for`) and tracked by the controller on the
kinematic plant at 1 kHz within every limit of the rig; the run's metrics, the actuators
against their bound and the cue measures at the head are printed, and with ``--out`` the
series (``cue.npz``, ``cue.csv``) and a figure (``cue.png``) are written.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from .common import count, geometry_arg, out_dir, path_arg, positive, print_json

SHIPPED_LOGS = ("car", "aircraft")


def add_parsers(sub: Any) -> None:
    cue = sub.add_parser("cue", help="motion cueing: a vehicle log through the washout and the "
                         "controller, the cue measured at the head")
    cue.add_argument("log", type=path_arg,
                     help=f"vehicle log (CSV: t, ax..az or fx..fz, p..r; docs/cueing.md) or a "
                     f"shipped one ({', '.join(SHIPPED_LOGS)})")
    cue.add_argument("--geometry", type=path_arg,
                     help="a preset with a washout preset (paper, hobby); default: the paper's")
    cue.add_argument("--gain", type=positive, default=20.0,
                     help="the pose task's feedback gain K, 1/s (default 20)")
    cue.add_argument("--rate", type=count(100, 100_000), default=1000,
                     help="control rate, Hz (default 1000)")
    cue.add_argument("--out", type=path_arg, help="directory for cue.npz, cue.csv, cue.png "
                     "(a new or empty one, unless --overwrite)")
    cue.add_argument("--overwrite", action="store_true",
                     help="write into an existing, non-empty --out")
    cue.add_argument("--json", action="store_true", help="print one JSON object")
    cue.set_defaults(func=_cue)


def _log_path(text: str) -> Path:
    from importlib import resources

    if text in SHIPPED_LOGS and not Path(text).exists():
        return Path(str(resources.files("stewart_dnn.scenarios").joinpath(f"cue_{text}.csv")))
    return Path(text)


def _cue(args: argparse.Namespace) -> int:
    from ..cueing import VehicleMotion
    from ..cueing.evaluate import run_qp
    from ..cueing.presets import PRESETS

    g = geometry_arg(args.geometry)
    if g.name not in PRESETS:
        raise ValueError(f"--geometry: no washout preset for {g.name!r} (presets: "
                         f"{', '.join(PRESETS)}; docs/cueing.md says how to tune one)")
    motion = VehicleMotion.from_csv(_log_path(args.log))
    with out_dir(args) as out:  # checked and locked before the run
        run = run_qp(g, motion, gain=args.gain, rate=float(args.rate))
        report = _report(run)
        if out is not None:
            _save(out, run)
    if args.json:
        print_json(report)
    else:
        s = report
        print(f"{s['log']} on {s['rig']}: max |τ|/bound {s['max_speed_ratio']:.3f} "
              f"({'within' if s['max_bound_violation'] <= 0 else 'BEYOND'} the bound), "
              f"{s['relaxed_ticks']} of {s['ticks']} ticks relaxed; specific force error "
              f"RMS {s['cue']['f_rms']:.3f} m/s², angular velocity error RMS "
              f"{s['cue']['omega_rms_deg']:.2f} °/s, {s['cue']['false_cues']} false cues")
    return 0


def _report(run: Any) -> dict:
    """What ``--json`` prints: the run's bound, relaxed ticks and the cue measures."""
    return {"log": run.log, "rig": run.rig, "method": run.method, "ticks": run.ticks,
            "max_speed_ratio": run.max_speed_ratio,
            # > 0: an actuator beyond its bound (never, by construction of the QP)
            "max_bound_violation": run.max_speed_ratio - 1.0,
            "relaxed_ticks": run.relaxed_ticks, "inside_fraction": run.inside,
            "cue": run.measures.summary()}


def _save(out: Path, run: Any) -> None:
    import numpy as np

    from ..outputs import staged

    plat = run.platform
    with staged() as stage:
        np.savez(stage.path(out / "cue.npz"), t=plat.t, f=plat.f, omega=plat.omega)
        rows = np.column_stack([plat.t, plat.f, plat.omega])
        np.savetxt(stage.path(out / "cue.csv"), rows, delimiter=",",
                   header="t,fx,fy,fz,p,q,r", comments="")
        _figure(stage.path(out / "cue.png"), run)


def _figure(path: Path, run: Any) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    plat = run.platform
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    for i, name in enumerate("xyz"):
        axes[0].plot(plat.t, plat.f[:, i], label=f"f{name}")
        axes[1].plot(plat.t, plat.omega[:, i], label="pqr"[i])
    axes[0].set_ylabel("specific force at the head (m/s²)")
    axes[1].set_ylabel("angular velocity (rad/s)")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.legend(loc="upper right", ncols=3)
    fig.suptitle(f"{run.log} on {run.rig}: the platform's cue ({run.method})")
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)
