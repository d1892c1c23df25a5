"""The cue measures of every shipped log on both shipped rigs: the table of docs/cueing.md.

    PYTHONPATH=src python scripts/cue_measures.py [--rate 1000] [--log cue_car.csv]
                                                  [--doc docs/cueing.md]

For each log (``src/stewart_dnn/scenarios/cue_*.csv``) and rig (``Geometry.paper()``,
``Geometry.hobby()``), six methods (:func:`stewart_dnn.cueing.evaluate.compare_rig`): the
rig's washout preset for the log's vehicle (``"paper"`` or ``"hobby"`` on the car log,
``"paper-aircraft"`` or ``"hobby-aircraft"`` on the aircraft's) tracked by the controller
(``PoseTask`` under every actuator limit, on the kinematic plant at 1 kHz) and the same
washout path played with clipped targets and saturated rates; the rig's preset for the other
vehicle, tracked by the controller; the washout with three times the gains, both ways; the "scale
and clip" axes played with clipping. Prints one markdown table (columns explained in
docs/cueing.md; ``--doc``: also written between the page's ``<!-- cue_measures:begin -->``
and ``<!-- cue_measures:end -->`` lines) and exits 1 if any QP run's actuator speed left its
bound.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from importlib import resources
from pathlib import Path

from stewart_dnn import Geometry
from stewart_dnn.cueing import VehicleMotion
from stewart_dnn.cueing.baseline import scale_and_clip
from stewart_dnn.cueing.evaluate import CLIP_AXES, compare_rig, cue_table, run_clipped, run_qp
from stewart_dnn.cueing.presets import VEHICLES, washout_for
from stewart_dnn.cueing.washout import ClassicalWashout


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate (Hz)")
    ap.add_argument("--log", action="append", help="a shipped log's file name (repeatable)")
    ap.add_argument("--doc", help="a page to write the table into, between its markers")
    ap.add_argument("--tilt-rate", type=float, metavar="DEG_S",
                    help="instead: each preset with its tilt's rate limit set to DEG_S °/s "
                    "(+ QP) beside scale and clip (the presets keep 3°/s, the canals' "
                    "threshold: this shows what a faster, felt, tilt would give)")
    args = ap.parse_args(argv)
    folder = resources.files("stewart_dnn") / "scenarios"
    logs = args.log or sorted(p.name for p in folder.iterdir()  # type: ignore[attr-defined]
                              if p.name.startswith("cue_") and p.name.endswith(".csv"))
    runs = []
    for name in logs:
        motion = VehicleMotion.from_csv(str(folder / name))
        vehicle = _vehicle(name)
        for geometry in (Geometry.paper(), Geometry.hobby()):
            if args.tilt_rate is not None:
                runs.extend(_tilt_rate_rows(geometry, motion, args.rate, vehicle,
                                            args.tilt_rate))
                continue
            other = next(v for v in VEHICLES if v != vehicle)
            runs.extend(compare_rig(geometry, motion, args.rate, vehicle=vehicle, other=other))
    qp = [r for r in runs if r.method.endswith("+ QP")]
    worst = max(r.max_speed_ratio for r in qp)
    text = (cue_table(runs) + f"\n\nThe QP runs: largest |τ|/bound {worst:.6f}; relaxed "
            f"ticks {sum(r.relaxed_ticks for r in qp)} of {sum(r.ticks for r in qp)}.")
    print(text)
    if args.doc:
        _write_between(Path(args.doc), text)
    return 0 if worst <= 1.0 + 1e-9 else 1


def _tilt_rate_rows(geometry: Geometry, motion: VehicleMotion, rate: float, vehicle: str,
                    deg_s: float) -> list:
    """The preset with its tilt rate limit at ``deg_s`` tracked by the QP, and scale and clip."""
    washout = washout_for(geometry, vehicle=vehicle, dt=1.0 / rate)
    p = washout.parameters
    faster = dataclasses.replace(p, tilt=dataclasses.replace(p.tilt, rate_limit_deg=deg_s))
    path = ClassicalWashout(faster, neutral=washout.neutral, dt=washout.dt).path(motion)
    axes = scale_and_clip(motion, CLIP_AXES[geometry.name], washout.neutral)
    return [run_qp(geometry, motion, path, rate=rate, method=f"tilt {deg_s:g}°/s + QP"),
            run_clipped(geometry, motion, axes, "scale and clip", rate=rate)]


def _vehicle(log: str) -> str:
    """The presets' vehicle of a shipped log ``cue_<vehicle>.csv`` (else the car's)."""
    stem = log.removeprefix("cue_").removesuffix(".csv")
    return stem if stem in VEHICLES else "car"


def _write_between(page: Path, text: str) -> None:
    begin, end = "<!-- cue_measures:begin -->", "<!-- cue_measures:end -->"
    doc = page.read_text()
    if begin not in doc or end not in doc:
        raise SystemExit(f"{page}: no {begin} ... {end} lines to write between")
    head, rest = doc.split(begin, 1)
    tail = rest.split(end, 1)[1]
    page.write_text(f"{head}{begin}\n{text}\n{end}{tail}")


if __name__ == "__main__":
    sys.exit(main())
