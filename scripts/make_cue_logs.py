"""Write the shipped motion-cueing logs from the vehicles' own kinematics.

    PYTHONPATH=src python scripts/make_cue_logs.py [--out src/stewart_dnn/scenarios]

writes ``cue_car.csv`` and ``cue_aircraft.csv`` (100 Hz; columns ``t, fx, fy, fz, p_deg,
q_deg, r_deg``, what :meth:`stewart_dnn.cueing.VehicleMotion.from_csv` reads; frames in
``docs/cueing.md``). Each vehicle is a rigid body given by its speed ``V(t)``, its flight
path (heading ``ψ(t)``, climb angle ``γ(t)``: the velocity ``v = V (cos γ cos ψ, cos γ sin ψ,
sin γ)`` in a level, inertial frame, z up) and its attitude ``R(t) = R_z(ψ) R_y(−θ) R_x(φ)``
(``θ`` the pitch attitude, nose up positive; ``φ`` the bank, right side down positive),
every profile a C² blend of constant stretches (:func:`blend`). On a 1 kHz grid, by central
differences, the specific force at the head is ``f = Rᵀ (v̇ + (0, 0, g))`` and the body
angular velocity ``ω = Rᵀ ω_w`` (``[ω_w]× = Ṙ Rᵀ``); the logs keep every tenth sample.

- **car** (32 s): at rest; a launch (3 m/s² to 15 m/s); a slalom at 15 m/s (heading
  ``±ψ_0 sin(π t)``, 0.5 Hz, lateral peaks 4 m/s²); a braking to rest (−6 m/s²); at rest.
  The body pitches 0.25°/(m/s²) nose down under braking and rolls 0.4°/(m/s²) to the outside
  of the turn, as a car on its springs does.
- **aircraft** (45 s): a take-off roll (2.5 m/s² to 35 m/s), rotation (8° nose up) and
  climb (γ to 8°), level-off, a coordinated turn (bank 25° right, turn rate ``g tan φ/V``,
  so no side force), roll-out, steady level flight.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from stewart_dnn.cueing import GRAVITY, VehicleMotion

FINE = 1e-3  # s: the grid the derivatives are taken on
KEEP = 10  # every tenth sample: 100 Hz


def smoothstep(x: np.ndarray) -> np.ndarray:
    """The C² ramp ``6x⁵ − 15x⁴ + 10x³`` from 0 (x ≤ 0) to 1 (x ≥ 1)."""
    x = np.clip(x, 0.0, 1.0)
    return x ** 3 * (10 - 15 * x + 6 * x ** 2)


def blend(t: np.ndarray, knots: list[tuple[float, float, float]], start: float = 0.0
          ) -> np.ndarray:
    """A profile from ``start`` through ramps ``(t0, t1, value)``: from ``t0`` to ``t1``
    it moves to ``value`` by :func:`smoothstep`, and holds it until the next ramp."""
    y = np.full_like(t, start)
    last = start
    for t0, t1, value in knots:
        y = y + (value - last) * smoothstep((t - t0) / (t1 - t0))
        last = value
    return y


def motion(t: np.ndarray, speed: np.ndarray, heading: np.ndarray, climb: np.ndarray,
           pitch: np.ndarray, bank: np.ndarray, name: str) -> VehicleMotion:
    """The specific force and body rates at the head (module docstring), every KEEP-th
    sample."""
    v = speed[:, None] * np.column_stack([np.cos(climb) * np.cos(heading),
                                          np.cos(climb) * np.sin(heading), np.sin(climb)])
    a = np.gradient(v, FINE, axis=0)
    rot = Rotation.from_euler("xyz", np.column_stack([bank, -pitch, heading]))
    R = rot.as_matrix()
    f = np.einsum("nji,nj->ni", R, a + np.array([0.0, 0.0, GRAVITY]))
    rv = (rot[2:] * rot[:-2].inv()).as_rotvec() / (2 * FINE)  # world ω, central
    w_world = np.vstack([rv[:1], rv, rv[-1:]])
    w = np.einsum("nji,nj->ni", R, w_world)
    k = slice(None, None, KEEP)
    return VehicleMotion(np.round(t[k], 6), f[k], w[k], name)


def car() -> VehicleMotion:
    t = np.arange(0.0, 32.0 + FINE / 2, FINE)
    # launch 3 m/s² from 2 s until 15 m/s, braking from 22 s until rest
    accel = blend(t, [(2.0, 2.6, 3.0), (6.4, 7.6, 0.0)])
    v_launch = np.cumsum(accel) * FINE
    brake_shape = blend(t, [(22.0, 22.6, 1.0), (24.0, 24.8, 0.0)])
    v_top = v_launch[-1]
    brake = brake_shape * v_top / (np.sum(brake_shape) * FINE)
    speed = np.maximum(v_launch - np.cumsum(brake) * FINE, 0.0)
    # slalom 11-19 s: ψ = ψ0 sin(π (t − 11)) faded in and out over a second
    fade = blend(t, [(11.0, 12.0, 1.0), (18.0, 19.0, 0.0)])
    psi0 = 4.0 / (15.0 * np.pi)  # lateral peak V ψ̇ ≈ V ψ0 π = 4 m/s²
    heading = fade * psi0 * np.sin(np.pi * (t - 11.0))
    a_long = np.gradient(speed, FINE)
    a_lat = speed * np.gradient(heading, FINE)
    pitch = np.radians(0.25) * a_long  # nose down (θ < 0) under braking
    bank = np.radians(0.4) * a_lat  # a left turn (a_lat > 0) rolls the body right
    return motion(t, speed, heading, np.zeros_like(t), pitch, bank, "car")


def aircraft() -> VehicleMotion:
    t = np.arange(0.0, 45.0 + FINE / 2, FINE)
    accel = blend(t, [(1.0, 2.0, 2.5), (14.0, 17.0, 0.0)])
    speed = np.cumsum(accel) * FINE
    pitch = blend(t, [(12.5, 15.0, np.radians(8.0)), (21.0, 24.0, 0.0)])
    climb = blend(t, [(13.5, 17.0, np.radians(8.0)), (21.5, 24.5, 0.0)])
    bank = blend(t, [(26.0, 29.0, np.radians(25.0)), (35.0, 38.0, 0.0)])
    turn_rate = -GRAVITY * np.tan(bank) / np.maximum(speed, 1.0)  # right bank: turn right
    heading = np.cumsum(turn_rate) * FINE
    return motion(t, speed, heading, climb, pitch, bank, "aircraft")


LOGS = {"cue_car.csv": (car, "A car at the head: launch 3 m/s² to 15 m/s, a 0.5 Hz slalom "
                        "(±4 m/s²), braking −6 m/s² to rest."),
        "cue_aircraft.csv": (aircraft, "An aircraft at the head: take-off roll 2.5 m/s², "
                             "rotation 8°, climb, level-off, a coordinated 25° turn.")}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="src/stewart_dnn/scenarios", help="the directory")
    args = ap.parse_args(argv)
    for name, (make, what) in LOGS.items():
        m = make()
        comment = (f"{what}\nWritten by scripts/make_cue_logs.py from the vehicle's own "
                   "kinematics (docs/cueing.md).\nt (s); fx, fy, fz: specific force at the "
                   "head (m/s², gravity included: at rest fz = 9.81);\np_deg, q_deg, r_deg: "
                   "body rates (°/s); body frame x forward, y left, z up.")
        path = m.to_csv(Path(args.out) / name, comment)
        print(f"{path}: {m.t.size} samples, {m.duration:g} s, |f_xy| ≤ "
              f"{np.abs(m.f[:, :2]).max():.2f} m/s², fz {m.f[:, 2].min():.2f}..."
              f"{m.f[:, 2].max():.2f}, |ω| ≤ {np.degrees(np.abs(m.omega)).max():.1f} °/s")


if __name__ == "__main__":
    main()
