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
docs/paper-notes.md).

``--glitch-every N`` injects one glitch every N ticks, the attacks in turn (ATTACKS): a
measured position of 1e160, NaN or inf, a rotation that is no rotation (scaled, reflected,
zero), a NaN time, and a corrupt network state (NaN written into the warm state). The
glitch tick must send a zero command with status "invalid_input" (the state attack:
"failed"), and the controller must recover at once: the next tick "optimal", its command a
fresh controller's at that tick to 1e-12. Every other tick must be neither.

Prints one line per block and a verdict with the counts; exits 1 if any check fails or the
run stops (the plant refusing the legs' lengths), 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
import warnings

import numpy as np

from stewart_dnn import Controller, KinematicPlant, KinematicsError, Scenario, leg_lengths
from stewart_dnn import _kernels as K

# name: (what the controller is given in place of t, p, R; the status that tick must have)
ATTACKS = {
    "position 1e160": (lambda t, p, R: (t, np.array([1e160, p[1], p[2]]), R), "invalid_input"),
    "NaN position": (lambda t, p, R: (t, np.array([p[0], np.nan, p[2]]), R), "invalid_input"),
    "inf position": (lambda t, p, R: (t, np.array([p[0], p[1], -np.inf]), R), "invalid_input"),
    "scaled rotation": (lambda t, p, R: (t, p, 1.01 * R), "invalid_input"),
    "reflected rotation": (lambda t, p, R: (t, p, R @ np.diag([1.0, 1.0, -1.0])),
                           "invalid_input"),
    "zero rotation": (lambda t, p, R: (t, p, np.zeros((3, 3))), "invalid_input"),
    "NaN time": (lambda t, p, R: (np.nan, p, R), "invalid_input"),
    "corrupt state": (None, "failed"),  # NaN written into the warm state, then a good tick
}


def soak(ticks: int, noise: float = 1e-6, blocks: int = 10, seed: int = 0,
         orientation_gain: float = 0.0, glitch_every: int = 0, log=print) -> dict:
    sc = Scenario.load("circle")
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    R0 = np.array(plant.pose.rotation)

    def controller() -> Controller:
        return Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain,
                          tol=sc.tol, max_iter=sc.max_iter, orientation_gain=orientation_gain,
                          orientation_ref=R0)

    ctrl = controller()
    out = ctrl.packed.segment("out")  # the live tick results (read-only)
    rng = np.random.default_rng(seed)
    dt = 1.0 / sc.rate
    per = max(1, ticks // blocks)
    worst_drift = worst_cmd = 0.0
    state_max = 0.0
    times = []
    pose = plant.pose
    stopped = ""
    angle = 0.0
    kinds = list(ATTACKS)
    glitches = checked = recovered = unexpected = 0
    counts = {"invalid_input": 0, "failed": 0}
    wrong = []  # what went wrong at a glitch, first few
    after_glitch = False
    i = 0
    while i < ticks and not stopped:
        n = min(per, ticks - i)
        noise_block = rng.normal(0.0, noise, (n, 3))
        t0 = time.perf_counter()
        for j in range(n):
            k = i + j
            t = k * dt
            p = pose.position + noise_block[j]
            R = np.array(pose.rotation)
            # mid-block (the block's checks read the state after good ticks)
            glitch = glitch_every > 0 and k % glitch_every == glitch_every // 2
            if glitch:
                name = kinds[glitches % len(kinds)]
                attack, expected = ATTACKS[name]
                glitches += 1
                if attack is None:
                    ctrl._v["x"][:] = np.nan  # a stray write into the controller's buffer
                    tg, pg, Rg = t, p, R
                else:
                    tg, pg, Rg = attack(t, p, R)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # counted below
                    tau = ctrl.step_arrays(tg, pg, Rg)
                status = ctrl.last.status
                if status != expected or np.any(tau != 0.0):
                    wrong.append(f"tick {k} ({name}): status {status!r}, max|τ| "
                                 f"{np.max(np.abs(tau)):.3g}")
            else:
                tau = ctrl.step_arrays(t, p, R)
            code = int(out[K.O_STATUS])
            if code == K.TICK_INVALID_INPUT or code == K.TICK_FAILED:
                counts["invalid_input" if code == K.TICK_INVALID_INPUT else "failed"] += 1
                unexpected += not glitch
            if after_glitch and not glitch:
                checked += 1
                fresh = controller().step_arrays(t, p, R)
                if code == K.TICK_OPTIMAL and np.max(np.abs(tau - fresh)) <= 1e-12:
                    recovered += 1
                else:
                    wrong.append(f"tick {k}, after a glitch: status "
                                 f"{ctrl.last.status!r}, |τ − fresh τ| "
                                 f"{np.max(np.abs(tau - fresh)):.3g}")
            after_glitch = glitch
            worst_cmd = max(worst_cmd, float(np.max(np.abs(tau))))
            try:
                pose = plant.apply(tau, dt)
            except KinematicsError as exc:
                stopped = f"stopped at tick {k}: {exc}"
                n = j + 1
                break
        times.append(time.perf_counter() - t0)
        i += n
        dR = R0.T @ pose.rotation
        angle = float(np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))))
        drift = float(np.max(np.abs(leg_lengths(sc.geometry, pose) - plant.lengths)))
        worst_drift = max(worst_drift, drift)
        state = ctrl.state
        state_max = max(state_max, float(np.max(np.abs(state))) if state is not None else 0.0)
        log(f"{i:9d} ticks: block {times[-1] / n * 1e6:6.1f} µs/tick, drift {drift:.2e} m, "
            f"|state| {state_max:.3g}, max|τ| {worst_cmd:.4f} m/s, rotation drift {angle:.2f}°"
            + (f", {glitches} glitches, {recovered} recovered" if glitch_every else "")
            + (f", {unexpected} ticks refused or failed unasked" if unexpected else ""))
    if stopped:
        log(stopped)
    for w in wrong[:5]:
        log(w)
    slow = times[-1] / max(times[0], 1e-12) if len(times) > 1 else 1.0
    ok = (not stopped and worst_drift <= 1e-9 and worst_cmd <= sc.eta * (1 + 1e-12)
          and np.isfinite(state_max) and state_max < 1e6 and slow <= 2.0
          and unexpected == 0 and not wrong and recovered == checked)
    return {"ticks": i, "max_drift_m": worst_drift, "max_command": worst_cmd,
            "eta": sc.eta, "max_state": state_max, "last_over_first_block": slow,
            "rotation_drift_deg": angle, "stopped": stopped, "glitches": glitches,
            "checked": checked, "recovered": recovered,
            "invalid_input_ticks": counts["invalid_input"], "failed_ticks": counts["failed"],
            "unexpected_bad_ticks": unexpected,
            "wrong": wrong, "ok": ok}


def _whole(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    return v


def _non_negative(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        v = math.nan
    if not (math.isfinite(v) and v >= 0):
        raise argparse.ArgumentTypeError(f"expected a non-negative finite number, got {text!r}")
    return v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=_whole, default=1_000_000)
    ap.add_argument("--noise", type=_non_negative, default=1e-6,
                    help="standard deviation (m) of the noise on the measured position")
    ap.add_argument("--orientation-gain", type=_non_negative, default=0.0,
                    help="k (1/s) of the preferred rotation rate back to the start (note 9 "
                    "of docs/paper-notes.md); 0: the paper's objective, the rotation is free")
    ap.add_argument("--glitch-every", type=_whole, default=None, metavar="N",
                    help="inject one glitch every N ticks, the attacks in turn (a huge, NaN "
                    "or inf position, a rotation that is none, a NaN time, a corrupt state)")
    args = ap.parse_args(argv)
    r = soak(args.ticks, args.noise, orientation_gain=args.orientation_gain,
             glitch_every=args.glitch_every or 0)
    glitch = ""
    if r["glitches"] or r["unexpected_bad_ticks"]:
        glitch = (f"; {r['glitches']} glitches, {r['invalid_input_ticks']} ticks invalid_input "
                  f"and {r['failed_ticks']} failed ({r['unexpected_bad_ticks']} unasked), "
                  f"{r['recovered']} of {r['checked']} recovered at once")
    print(f"{r['ticks']} ticks: max drift {r['max_drift_m']:.2e} m (≤ 1e-9), max|τ| "
          f"{r['max_command']:.4f} m/s (η = {r['eta']}), max |state| {r['max_state']:.3g}, "
          f"last block {r['last_over_first_block']:.2f}× the first, rotation drift "
          f"{r['rotation_drift_deg']:.2f}°{glitch}"
          f"{'; ' + r['stopped'] if r['stopped'] else ''}: "
          f"{'ok' if r['ok'] else 'FAILED'}")
    return 0 if r["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
