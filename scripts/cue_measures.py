"""The cue measures of every shipped log on both shipped rigs: the table of docs/cueing.md.

    PYTHONPATH=src python scripts/cue_measures.py [--rate 1000] [--log cue_car.csv]

For each log (``src/stewart_dnn/scenarios/cue_*.csv``) and rig (``Geometry.paper()``,
``Geometry.hobby()``), three methods (:func:`stewart_dnn.cueing.evaluate.compare_rig`): the
rig's washout preset tracked by the controller (``PoseTask`` under every actuator limit, on
the kinematic plant at 1 kHz), the same washout path played with clipped targets and
saturated rates, and the "scale and clip" axes played the same way. Prints one markdown
table (columns explained in docs/cueing.md) and exits 1 if any run's actuator speed left
its bound.
"""

from __future__ import annotations

import argparse
import sys
from importlib import resources

from stewart_dnn import Geometry
from stewart_dnn.cueing import VehicleMotion
from stewart_dnn.cueing.evaluate import compare_rig, cue_table


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate (Hz)")
    ap.add_argument("--log", action="append", help="a shipped log's file name (repeatable)")
    args = ap.parse_args(argv)
    folder = resources.files("stewart_dnn") / "scenarios"
    logs = args.log or sorted(p.name for p in folder.iterdir()  # type: ignore[attr-defined]
                              if p.name.startswith("cue_") and p.name.endswith(".csv"))
    runs = []
    for name in logs:
        motion = VehicleMotion.from_csv(str(folder / name))
        for geometry in (Geometry.paper(), Geometry.hobby()):
            runs.extend(compare_rig(geometry, motion, args.rate))
    print(cue_table(runs))
    qp = [r for r in runs if r.method == "washout + QP"]
    worst = max(r.max_speed_ratio for r in qp)
    print(f"\nwashout + QP: largest |τ|/bound {worst:.6f}; relaxed ticks "
          f"{sum(r.relaxed_ticks for r in qp)} of {sum(r.ticks for r in qp)}")
    return 0 if worst <= 1.0 + 1e-9 else 1


if __name__ == "__main__":
    sys.exit(main())
