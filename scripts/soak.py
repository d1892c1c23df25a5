"""Soak: a long closed loop on the circle with sensor noise, checking that nothing drifts.

Run: python scripts/soak.py --ticks 1000000   (about a minute and a half on one core)

The controller (network, 1 kHz, K = 50) reads the plant's pose with Gaussian noise of
``--noise`` m (default 1e-6) on the position; the kinematic plant integrates the commands.
Every block of ticks it checks: the plant's leg lengths against the leg lengths of its own
pose (forward kinematics must not drift: ≤ 1e-9 m), the network state's size (bounded), the
commands (never beyond η), and the block's wall time (no slowdown: the last block within
2× the first; ``soak(..., time_check=False)``, as the test suite calls it, reports it
but leaves it out of the verdict: a busy machine stretches the wall time of correct
code); it also prints how far the platform's rotation has wandered from where it
started (the position task leaves it free: velocity-level redundancy resolution is not
repeatable, so noise makes it a random walk; ``--orientation-gain k`` holds it, note 9 of
docs/paper-notes.md).

``--glitch-every N`` injects one glitch every N ticks, the attacks in turn (ATTACKS): a
measured position of 1e160, NaN or inf, a rotation that is no rotation (scaled, reflected,
zero), a NaN time, and a corrupt network state (NaN, or a finite 1e200, written into the
warm state; or 1e20, below STATE_BOUND but beyond any answer of the QP). The glitch tick
must send a zero command with status "invalid_input" (the NaN and 1e200 states: "failed";
the 1e20 state: "max_iter", its warm state reset, its command inside η), and the controller
must recover at once: the next tick
"optimal", its command a fresh controller's at that tick to 1e-12. Every other tick must be neither.

Prints one line per block and a verdict with the counts; exits 1 if any check fails or the
run stops (the plant refusing the legs' lengths), 2 for bad arguments.

``--interrupts N`` runs the interrupt check instead: N ``stewart-dnn simulate ... --out D``
processes (the continuous circle, the compiled sampled loop with its exact comparison, the
Python-ticked exact solver, and an ``--overwrite`` of a finished run), each sent SIGINT at a
random moment between its first progress line and ~6 s later (during the computation, the
comparison, the saving or the figures, or after it ended); then every file under ``D`` is
read back. Prints the counts (``files lost``, ``half-written``, ``tracebacks`` must be 0);
exits 1 otherwise.

``--writers N`` runs the writer check instead: N times, two ``simulate ... --out D
--overwrite`` processes (the circle and the infinity sign) into one directory, the second a
random moment after the first; each must exit 0 or 2 naming the holder, and ``D`` must hold
one whole run of a writer that exited 0 (``mixed or corrupt``, ``tracebacks`` must be 0).

``--foreign-clients N`` runs the page check instead: ``stewart-dnn live circle --port 0`` (the
real command), then N websocket clients in turn, each at random one of: the printed URL's
own (served), a foreign ``Origin`` (a page of another site), a foreign ``Host`` (DNS
rebinding), no token, a wrong token. Every foreign one must be refused with 403 and every
own one served, with the page still up at the end (``wrongly served``, ``wrongly refused``
must be 0).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import re
import signal
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

import numpy as np

from stewart_dnn import (
    Controller,
    ControllerOptions,
    KinematicPlant,
    KinematicsError,
    Scenario,
    leg_lengths,
)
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
    "huge state": (1e200, "failed"),  # a finite but absurd warm state, then a good tick
    # finite, below STATE_BOUND, but beyond any answer of the QP: reset (issue 27), the
    # command that tick the relaxed answer inside the box, not zero
    "implausible state": (1e20, "max_iter"),
}


def soak(ticks: int, noise: float = 1e-6, blocks: int = 10, seed: int = 0,
         orientation_gain: float = 0.0, glitch_every: int = 0, log=print,
         time_check: bool = True) -> dict:
    sc = Scenario.load("circle")
    plant = KinematicPlant(sc.geometry, sc.initial_pose)
    R0 = np.array(plant.pose.rotation)

    def controller() -> Controller:
        return Controller(sc.geometry, sc.trajectory, sc.limits, gain=sc.sampled_gain,
                          options=ControllerOptions.of(
                              tol=sc.tol, max_iter=sc.max_iter,
                              orientation_gain=orientation_gain, orientation_ref=R0))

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
                if attack is None or isinstance(attack, float):
                    # a stray write into the controller's buffer
                    ctrl._v["x"][:] = np.nan if attack is None else attack
                    tg, pg, Rg = t, p, R
                else:
                    tg, pg, Rg = attack(t, p, R)
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", RuntimeWarning)  # counted below
                    tau = ctrl.step_arrays(tg, pg, Rg)
                status = ctrl.last.status
                held = np.all(np.abs(tau) <= sc.eta) and ctrl.last.state_reset \
                    if expected == "max_iter" else np.all(tau == 0.0)
                if status != expected or not held:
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
          and np.isfinite(state_max) and state_max < 1e6
          and (slow <= 2.0 or not time_check)
          and unexpected == 0 and not wrong and recovered == checked)
    return {"ticks": i, "max_drift_m": worst_drift, "max_command": worst_cmd,
            "eta": sc.eta, "max_state": state_max, "last_over_first_block": slow,
            "rotation_drift_deg": angle, "stopped": stopped, "glitches": glitches,
            "checked": checked, "recovered": recovered,
            "invalid_input_ticks": counts["invalid_input"], "failed_ticks": counts["failed"],
            "unexpected_bad_ticks": unexpected,
            "wrong": wrong, "ok": ok}


# The commands of the interrupt check: (name, arguments after `simulate`, with --out D).
_INTERRUPTED = (
    ("continuous", ["circle", "--duration", "200"]),
    ("compiled", ["circle", "--mode", "sampled", "--duration", "300"]),
    ("python tick", ["square", "--mode", "sampled", "--solver", "exact", "--duration", "10"]),
    ("overwrite", ["infinity", "--duration", "200", "--overwrite"]),
)
_FIGURES = ("tracking.png", "states.png", "network.png")


def _read_run(d: Path) -> tuple[str, str, int, str]:
    """Read back the run in ``d``: ``(kind, what, samples, status)`` with kind ``""`` when it
    is one whole run (figures, where present, whole PNGs), ``"lost"`` when a file is missing
    or holds another number of samples than the metrics say, ``"half-written"`` when a file
    does not parse."""
    try:
        summary = json.loads((d / "metrics.json").read_text())
        n, status = int(summary["metrics"]["samples"]), summary["status"]
        with np.load(d / "series.npz") as z:
            t = z["t"]
        rows = (d / "series.csv").read_text().splitlines()
        json.loads((d / "geometry.json").read_text())
    except FileNotFoundError as exc:
        return "lost", f"{Path(exc.filename).name} missing", -1, ""
    except Exception as exc:  # anything that does not parse
        return "half-written", f"{type(exc).__name__}: {exc}", -1, ""
    if len(rows[-1].split(",")) != len(rows[0].split(",")):
        return "half-written", "series.csv ends mid-row", n, status
    if len(t) != n or len(rows) != n + 1:
        return "lost", f"series of {len(t)} and {len(rows) - 1} samples, metrics {n}", n, status
    for name in _FIGURES:
        f = d / name
        if f.exists() and not (f.read_bytes().startswith(b"\x89PNG")
                               and f.read_bytes().endswith(b"IEND\xaeB`\x82")):
            return "half-written", f"{name} is not a whole PNG", n, status
    return "", "", n, status


def _judge(d: Path, rc: int, err: str) -> tuple[str, str, int]:
    """What the directory should hold after exit code ``rc`` and the stderr ``err``, and
    whether it does: ``(kind, what, samples)``, kind ``""`` when it does."""
    kind, what, n, status = _read_run(d)
    if kind:
        return kind, what, n
    figures = all((d / name).exists() for name in _FIGURES)
    said = re.search(r"wrote the (\d+) samples reached", err)
    if said:  # interrupted while computing: the ticks reached, marked so
        ok = status == "interrupted" and n == int(said.group(1))
        return ("", "", n) if ok else ("lost", f"said {said.group(1)} samples, wrote {n} "
                                       f"({status})", n)
    if "wrote the finished run" in err:  # interrupted while saving: the whole run
        return ("", "", n) if status == "ok" else ("lost", f"status {status}", n)
    # finished (rc 0, or killed as it exited), or interrupted after saving: the whole run and
    # its figures
    return ("", "", n) if status == "ok" and figures else (
        "lost", f"exit {rc}, status {status}, figures {'all' if figures else 'missing'}", n)


def interrupt_check(runs: int, seed: int = 0, spread_s: float = 6.0, log=print) -> dict:
    """SIGINT ``runs`` simulate processes at random moments; count what was lost."""
    rng = random.Random(seed)
    counts = {"runs": runs, "finished": 0, "interrupted": 0, "killed at exit": 0, "other exit": 0,
              "tracebacks": 0, "lost": 0, "half-written": 0, "temporary files left": 0}
    env = dict(os.environ, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs):
            name, args = _INTERRUPTED[k % len(_INTERRUPTED)]
            d = Path(tmp) / (name if name == "overwrite" else f"run{k}")
            if name == "overwrite" and not d.exists():  # a finished run to replace
                subprocess.run([sys.executable, "-m", "stewart_dnn", "simulate", *args,
                                "--out", str(d)], env=env, capture_output=True, check=True)
            p = subprocess.Popen([sys.executable, "-m", "stewart_dnn", "simulate", *args,
                                  "--out", str(d), "--progress"], env=env, text=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE)
            lines: list[str] = []
            started = threading.Event()

            def read(p=p, lines=lines, started=started):
                for line in iter(p.stderr.readline, ""):
                    lines.append(line)
                    if " %" in line:  # a progress line: the run is computing
                        started.set()
                started.set()

            reader = threading.Thread(target=read, daemon=True)
            reader.start()
            started.wait(600)
            delay = rng.uniform(0.0, spread_s)
            time.sleep(delay)
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
            rc = p.wait(600)
            reader.join(60)
            err = "".join(lines)
            kind, what, n = _judge(d, rc, err)
            # -SIGINT: the signal came as the interpreter was exiting (its handlers gone),
            # after the command had finished; what it wrote must be whole
            counts["finished" if rc == 0 else "interrupted" if rc == 130 else
                   "killed at exit" if rc == -signal.SIGINT else "other exit"] += 1
            counts["tracebacks"] += "Traceback" in err
            left = [f.name for f in d.rglob(".*")] if d.exists() else []
            counts["temporary files left"] += bool(left)
            if kind:
                counts[kind] += 1
            said = [ln for ln in lines if ln.startswith("stewart-dnn: ")]
            log(f"{k + 1:3d} {name:12s} SIGINT at +{delay:4.2f} s: exit {rc}"
                + (f" ({said[-1][13:].split(';')[0].strip()})" if said else "") + ", "
                + (f"{n} samples read back" if not kind else f"{kind.upper()}: {what}")
                + (f"; left {', '.join(left)}" if left else "")
                + ("; TRACEBACK" if "Traceback" in err else ""))
            if kind or "Traceback" in err or rc not in (0, 130, -signal.SIGINT):
                log("      stderr: " + "      ".join(lines[-12:]))
    counts["ok"] = not (counts["tracebacks"] or counts["lost"] or counts["half-written"]
                        or counts["temporary files left"] or counts["other exit"])
    return counts


# The two writers of the writer check: different scenarios, so that rows of both in one
# directory would show (the scenario name is in metrics.json, the sample count differs).
_WRITERS = (("circle", "0.3"), ("infinity", "0.4"))


def writer_check(trials: int, seed: int = 0, spread_s: float = 3.0, log=print) -> dict:
    """``trials`` times, two ``stewart-dnn simulate ... --out D --overwrite`` processes into
    one directory ``D``, the second started a random 0–``spread_s`` s after the first. One
    writer per output (docs/robustness.md): each exits 0, or 2 saying who holds ``D``; ``D``
    ends holding one whole run, of a writer that exited 0."""
    rng = random.Random(seed)
    counts = {"trials": trials, "refused while held": 0, "one after the other": 0,
              "other exit": 0, "tracebacks": 0, "mixed or corrupt": 0, "lost": 0}
    env = dict(os.environ, MPLBACKEND="Agg")
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(trials):
            d = Path(tmp) / f"out{k}"
            procs = []
            delay = rng.uniform(0.0, spread_s)
            for j, (name, duration) in enumerate(_WRITERS):
                if j:
                    time.sleep(delay)
                procs.append(subprocess.Popen(
                    [sys.executable, "-m", "stewart_dnn", "simulate", name, "--mode", "sampled",
                     "--duration", duration, "--out", str(d), "--overwrite"], env=env,
                    text=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE))
            errs, rcs = [], []
            for p in procs:
                errs.append(p.communicate(timeout=600)[1])
                rcs.append(p.returncode)
            counts["tracebacks"] += sum("Traceback" in e for e in errs)
            refused = [rc == 2 and "being written by" in e for rc, e in zip(rcs, errs,
                                                                            strict=True)]
            wrote = [rc == 0 for rc in rcs]
            if not all(w or r for w, r in zip(wrote, refused, strict=True)) or not any(wrote):
                counts["other exit"] += 1
                verdict = "OTHER EXIT"
            else:
                counts["refused while held" if any(refused) else "one after the other"] += 1
                verdict = "refused" if any(refused) else "both wrote"
            kind, what, n, _ = _read_run(d)
            scenario = ""
            if not kind:
                # one whole run of a writer that exited 0: its scenario, and that scenario's
                # number of samples (1 kHz over its duration, both ends)
                scenario = json.loads((d / "metrics.json").read_text())["scenario"]
                mine = [i for i, (name, _) in enumerate(_WRITERS) if name == scenario]
                if not (mine and wrote[mine[0]]
                        and n == round(float(_WRITERS[mine[0]][1]) * 1000) + 1):
                    kind, what = "mixed or corrupt", f"holds {n} samples of {scenario!r}, " \
                        f"exits {rcs}"
            if kind:
                counts[kind] += 1
            log(f"{k + 1:3d} second writer at +{delay:4.2f} s: exits {rcs}, {verdict}; "
                + (f"{n} samples of {scenario} read back" if not kind else
                   f"{kind.upper()}: {what}")
                + ("; TRACEBACK" if any("Traceback" in e for e in errs) else ""))
    counts["ok"] = not (counts["tracebacks"] or counts["mixed or corrupt"] or counts["lost"]
                        or counts["other exit"])
    return counts


def page_check(clients: int, seed: int = 0, log=print) -> dict:
    """``--foreign-clients N``: see the module's docstring."""
    import viser
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    rng = random.Random(seed)
    proc = subprocess.Popen([sys.executable, "-m", "stewart_dnn", "live", "circle", "--port",
                             "0"], stderr=subprocess.PIPE, stdout=subprocess.DEVNULL,
                            text=True)
    counts = {"clients": clients, "served": 0, "refused": 0, "wrongly served": 0,
              "wrongly refused": 0, "not 403": 0, "page down": 0}
    try:
        assert proc.stderr is not None
        line = ""
        while " open " not in line:
            line = proc.stderr.readline()
            if not line and proc.poll() is not None:
                raise RuntimeError("stewart-dnn live ended before serving")
        url = line.split(" open ", 1)[1].split()[0]
        authority, token = url.split("//", 1)[1].split("/?token=")
        kinds = ("own", "foreign origin", "foreign host", "no token", "wrong token")
        for _ in range(clients):
            kind = rng.choice(kinds)
            origin = "http://evil.example" if kind == "foreign origin" else f"http://{authority}"
            query = {"no token": "", "wrong token": "?token=" + token[::-1]}.get(
                kind, f"?token={token}")
            headers = {"Host": "evil.example:" + authority.rsplit(":", 1)[1]} \
                if kind == "foreign host" else {}
            try:
                with connect(f"ws://{authority}/{query}", origin=origin, open_timeout=30,
                             additional_headers=headers,
                             subprotocols=[f"viser-v{viser.__version__}"]) as c:
                    c.recv(timeout=30)
                served = True
            except InvalidStatus as exc:
                served = False
                counts["not 403"] += exc.response.status_code != 403
            if served != (kind == "own"):
                counts["wrongly served" if served else "wrongly refused"] += 1
            counts["served" if served else "refused"] += 1
        counts["page down"] = int(proc.poll() is not None)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
    counts["ok"] = not (counts["wrongly served"] or counts["wrongly refused"]
                        or counts["not 403"] or counts["page down"])
    return counts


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
    ap.add_argument("--interrupts", type=_whole, metavar="N",
                    help="instead of the soak: SIGINT N simulate runs at random moments and "
                    "check their files (see the module's docstring)")
    ap.add_argument("--writers", type=_whole, metavar="N",
                    help="instead of the soak: N times two simulate runs into one --out "
                    "directory at once, and check what it holds (see writer_check)")
    ap.add_argument("--foreign-clients", type=_whole, metavar="N",
                    help="instead of the soak: N websocket clients, own or foreign, to a "
                    "running `stewart-dnn live` page (see page_check)")
    ap.add_argument("--seed", type=int, default=0, help="of the random moments (default 0)")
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
    if args.interrupts is not None:
        c = interrupt_check(args.interrupts, args.seed)
        print(f"{c['runs']} runs SIGINT at random moments: {c['interrupted']} interrupted, "
              f"{c['finished']} finished first, {c['killed at exit']} killed as they exited "
              f"after finishing, {c['other exit']} other exits; files lost "
              f"{c['lost']}, half-written {c['half-written']}, temporary files left "
              f"{c['temporary files left']}, tracebacks {c['tracebacks']}: "
              f"{'ok' if c['ok'] else 'FAILED'}")
        return 0 if c["ok"] else 1
    if args.writers is not None:
        c = writer_check(args.writers, args.seed)
        print(f"{c['trials']} pairs of writers into one directory: {c['refused while held']} "
              f"refused while the other held it, {c['one after the other']} one after the "
              f"other, {c['other exit']} other exits; mixed or corrupt "
              f"{c['mixed or corrupt']}, lost {c['lost']}, tracebacks {c['tracebacks']}: "
              f"{'ok' if c['ok'] else 'FAILED'}")
        return 0 if c["ok"] else 1
    if args.foreign_clients is not None:
        c = page_check(args.foreign_clients, args.seed)
        print(f"{c['clients']} clients to a live page: {c['served']} served, {c['refused']} "
              f"refused; wrongly served {c['wrongly served']}, wrongly refused "
              f"{c['wrongly refused']}, refused but not with 403 {c['not 403']}, page down "
              f"{c['page down']}: "
              f"{'ok' if c['ok'] else 'FAILED'}")
        return 0 if c["ok"] else 1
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
