"""Soak: a long closed loop on the circle with sensor noise, checking that nothing drifts.

Run: python scripts/soak.py --ticks 1000000   (about a minute and a half on one core)

The controller (network, 1 kHz, K = 50) reads the plant's pose with Gaussian noise of
``--noise`` m (default 1e-6) on the position; the kinematic plant integrates the commands.
Every block of ticks it checks: the plant's leg lengths against the leg lengths of its own
pose (forward kinematics must not drift: ≤ 1e-9 m), the network state's size (bounded), the
commands (never beyond η), and the block's wall time (no slowdown: the last block within
2× the first); it also prints how far the platform's rotation has wandered from where it
started (the position task leaves it free: velocity-level redundancy resolution is not
repeatable, so noise makes it a random walk; ``--orientation-gain k`` holds it, note 9 of
docs/paper-notes.md). Prints one line per block and a verdict;
exits 1 if any check fails or the run stops (the plant refusing the legs' lengths).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

from stewart_dnn import Controller, KinematicPlant, KinematicsError, Scenario, leg_lengths


def soak(ticks: int, noise: float = 1e-6, blocks: int = 10, seed: int = 0,
         orientation_gain: float = 0.0, log=print) -> dict:
    sc = Scenario.load("circle")
    ctrl = Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain,
                      tol=sc.tol, max_iter=sc.max_iter, orientation_gain=orientation_gain)
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    rng = np.random.default_rng(seed)
    dt = 1.0 / sc.rate
    per = max(1, ticks // blocks)
    worst_drift = worst_cmd = 0.0
    state_max = 0.0
    times = []
    pose = plant.pose
    R0 = np.array(pose.rotation)
    stopped = ""
    angle = 0.0
    i = 0
    while i < ticks and not stopped:
        n = min(per, ticks - i)
        noise_block = rng.normal(0.0, noise, (n, 3))
        t0 = time.perf_counter()
        for j in range(n):
            p = pose.position + noise_block[j]
            tau = ctrl.step_arrays((i + j) * dt, p, np.array(pose.rotation))
            worst_cmd = max(worst_cmd, float(np.max(np.abs(tau))))
            try:
                pose = plant.apply(tau, dt)
            except KinematicsError as exc:
                stopped = f"stopped at tick {i + j}: {exc}"
                n = j + 1
                break
        times.append(time.perf_counter() - t0)
        i += n
        dR = R0.T @ pose.rotation
        angle = float(np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))))
        drift = float(np.max(np.abs(leg_lengths(sc.geometry, pose) - plant.lengths)))
        worst_drift = max(worst_drift, drift)
        state_max = max(state_max, float(np.max(np.abs(ctrl.state))))
        log(f"{i:9d} ticks: block {times[-1] / n * 1e6:6.1f} µs/tick, drift {drift:.2e} m, "
            f"|state| {state_max:.3g}, max|τ| {worst_cmd:.4f} m/s, rotation drift {angle:.2f}°")
    if stopped:
        log(stopped)
    slow = times[-1] / max(times[0], 1e-12) if len(times) > 1 else 1.0
    ok = (not stopped and worst_drift <= 1e-9 and worst_cmd <= sc.eta * (1 + 1e-12)
          and np.isfinite(state_max) and state_max < 1e6 and slow <= 2.0)
    return {"ticks": ticks, "max_drift_m": worst_drift, "max_command": worst_cmd,
            "eta": sc.eta, "max_state": state_max, "last_over_first_block": slow,
            "rotation_drift_deg": angle, "stopped": stopped, "ok": ok}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=1_000_000)
    ap.add_argument("--noise", type=float, default=1e-6)
    ap.add_argument("--orientation-gain", type=float, default=0.0,
                    help="k (1/s) of the preferred rotation rate back to the start (note 9 "
                    "of docs/paper-notes.md); 0: the paper's objective, the rotation is free")
    args = ap.parse_args()
    r = soak(args.ticks, args.noise, orientation_gain=args.orientation_gain)
    print(f"{r['ticks']} ticks: max drift {r['max_drift_m']:.2e} m (≤ 1e-9), max|τ| "
          f"{r['max_command']:.4f} m/s (η = {r['eta']}), max |state| {r['max_state']:.3g}, "
          f"last block {r['last_over_first_block']:.2f}× the first, rotation drift "
          f"{r['rotation_drift_deg']:.2f}°{'; ' + r['stopped'] if r['stopped'] else ''}: "
          f"{'ok' if r['ok'] else 'FAILED'}")
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
