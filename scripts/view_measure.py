"""The numbers and the picture of docs/view.md, measured in headless Chromium.

    python scripts/view_measure.py [--seconds S] [--rounds N] [--skip view|live]

* ``view``: the time from the command (``stewart-dnn view DIR``, a new process) to the first
  frame with the platform drawn, for a 2-s and a 20-s run of the circle (the browser is open
  already, polling the address);
* ``live``: the control loop's tick period (median, p99, max) in one run, in three
  conditions interleaved over N rounds of S seconds: no client, a websocket reader (another
  process that receives the page but draws nothing), Chromium drawing the page; the p99
  ratios to the first, and the page's update rate (redraws per second);
* the picture: ``view`` of the 2-s circle at t = 1.2 s, as the browser draws it.

Needs the ``view`` extra and a Chromium (see stewart_dnn.view.browser).
"""

from __future__ import annotations

import argparse
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from stewart_dnn.view import browser


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _simulate(out: Path, duration: float) -> None:
    subprocess.run([sys.executable, "-m", "stewart_dnn.cli", "simulate", "circle", "--mode",
                    "sampled", "--duration", f"{duration:g}", "--compare-exact", "off",
                    "--out", str(out)], check=True, stdout=subprocess.DEVNULL)


def time_to_first_frame(b, run_dir: Path) -> tuple[float, float, float]:
    """Seconds from starting ``stewart-dnn view run_dir`` to the page served, to the
    canvas in it, and to the platform on the canvas."""
    port = _free_port()
    page = b.new_page(viewport=browser.VIEWPORT)
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", "stewart_dnn.cli", "view", str(run_dir),
                             "--port", str(port)], stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stderr is not None
        url = ""
        while " open " not in url:  # the page's URL (with its token), once it is served
            url = proc.stderr.readline()
            if not url and proc.poll() is not None:
                raise RuntimeError("stewart-dnn view ended before serving")
        url = url.split(" open ", 1)[1].split()[0]
        while True:  # the user's browser, reloading until the page is served
            try:
                page.goto(url, timeout=5000)
                break
            except Exception:
                if proc.poll() is not None or time.monotonic() - t0 > 120:
                    raise
                time.sleep(0.05)
        served = time.monotonic() - t0
        page.wait_for_selector("canvas", timeout=60_000)
        canvas = time.monotonic() - t0
        return served, canvas, browser.wait_for_platform(page, least=500) - t0
    finally:
        page.close()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def picture(b, run_dir: Path, path: Path, t: float = 1.2) -> None:
    from stewart_dnn.view.run import serve_run

    server, view = serve_run(run_dir, port=0, block=False)
    try:
        page = browser.open_page(b, f"http://127.0.0.1:{server.get_port()}")
        browser.dismiss_notices(page)
        browser.wait_for_platform(page)
        view.slider.value = t  # as the slider would: the page follows the server
        deadline = time.monotonic() + 20
        while abs(view.t[view.index] - t) > 1e-6 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(2.0)  # the canvas and the plots redrawn
        path.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(path))
        page.close()
    finally:
        view.close()
        server.stop()


_READER = """
import asyncio, sys, viser, websockets
async def main():
    async with websockets.connect(sys.argv[1], subprotocols=[f"viser-v{viser.__version__}"],
                                  origin=sys.argv[2], max_size=None) as ws:
        n = 0
        async for _ in ws:
            n += 1
asyncio.run(main())
"""


def live_jitter(b, seconds: float, rounds: int = 3, picture_path: Path | None = None,
                loop_in: str = "process") -> dict:
    """Tick periods in three conditions, interleaved over ``rounds`` rounds of ``seconds``
    each (so that a change in the machine's other load falls on all three alike): no
    client; a websocket client in another process that reads every message of the page
    but draws nothing (what serving the page costs the loop's process); Chromium drawing
    the page (which also takes this machine's CPUs). ``loop_in``: ``"thread"`` (a thread of
    the page's process) or ``"process"`` / ``"process:PRIORITY"`` (its own process, at
    ``PRIORITY`` of stewart_dnn.view.process.PRIORITIES, ``auto`` by default)."""
    from stewart_dnn.view.live import period_stats
    from stewart_dnn.view.serve import serve_live

    kind, _, priority = loop_in.partition(":")
    server, live = serve_live("circle", port=0, block=False, process=kind == "process",
                              priority=priority or "auto")
    loop = live.loop
    url = server.stewart_guard.url
    got: dict[str, list[np.ndarray]] = {"alone": [], "client": [], "browser": []}
    frames, wall = 0, 0.0
    try:
        time.sleep(2.0)  # past the first ticks (numba's cache loaded, warm state)
        for r in range(rounds):
            k = loop.ticks
            time.sleep(seconds)
            got["alone"].append(loop.periods(k))
            reader = subprocess.Popen([sys.executable, "-c", _READER,
                                       url.replace("http", "ws", 1),
                                       f"http://{server.stewart_guard.authority}"])
            try:
                time.sleep(2.0)  # connected, the page's backlog sent
                k = loop.ticks
                time.sleep(seconds)
                got["client"].append(loop.periods(k))
            finally:
                reader.terminate()
                reader.wait(timeout=10)
            page = browser.open_page(b, url)
            try:
                browser.dismiss_notices(page)
                browser.wait_for_platform(page)
                f0, k, w0 = live.frames, loop.ticks, time.monotonic()
                time.sleep(seconds)
                got["browser"].append(loop.periods(k))
                frames, wall = frames + live.frames - f0, wall + time.monotonic() - w0
                if picture_path is not None and r == rounds - 1:
                    page.screenshot(path=str(picture_path))
            finally:
                page.close()
        stats = {key: period_stats(np.concatenate(v)) for key, v in got.items()}
        return {**stats, "p99_ratio": stats["browser"]["p99_s"] / stats["alone"]["p99_s"],
                "client_ratio": stats["client"]["p99_s"] / stats["alone"]["p99_s"],
                "page_hz": frames / wall, "error": loop.error, "rounds": rounds,
                "loop": loop_in if kind == "thread" else f"process, priority {loop.priority}"}
    finally:
        live.close()
        server.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0,
                    help="each live measurement, s (< 60: the loop keeps 65536 periods)")
    ap.add_argument("--rounds", type=int, default=3, help="rounds of the live measurements")
    ap.add_argument("--picture", type=Path, default=Path("docs/img/view-circle.png"))
    ap.add_argument("--live-picture", type=Path, default=Path("docs/img/live-circle.png"))
    ap.add_argument("--skip", choices=["view", "live"], action="append", default=[])
    ap.add_argument("--loop", nargs="+", default=["process"],
                    help="where the live loop runs, one measurement each: thread, process, "
                         "process:auto|realtime|high|normal (default: process)")
    args = ap.parse_args()
    os.environ.setdefault("MPLBACKEND", "Agg")
    with tempfile.TemporaryDirectory() as tmp, browser.browser() as b:
        if "view" not in args.skip:
            runs = {}
            for duration in (2.0, 20.0):
                d = Path(tmp) / f"circle-{duration:g}s"
                _simulate(d, duration)
                runs[duration] = d
            picture(b, runs[2.0], args.picture)
            print(f"wrote {args.picture}")
            for duration, d in runs.items():
                times = np.array([time_to_first_frame(b, d) for _ in range(3)])
                served, canvas, frame = np.median(times, axis=0)
                print(f"view, {duration:g}-s run: command to first frame {frame:.2f} s "
                      f"(median of 3: {', '.join(f'{x:.2f}' for x in times[:, 2])}; the "
                      f"page served after {served:.2f} s, its canvas after {canvas:.2f} s)")
        if "live" not in args.skip:
            def ms(x: dict) -> str:
                return (f"p99 {x['p99_s'] * 1e3:.3f} ms (median {x['median_s'] * 1e3:.3f}, "
                        f"max {x['max_s'] * 1e3:.2f}, {x['ticks']} ticks)")
            for i, where in enumerate(args.loop):
                last = i == len(args.loop) - 1
                r = live_jitter(b, args.seconds, args.rounds,
                                args.live_picture if last else None, where)
                a, c, w = r["alone"], r["client"], r["browser"]
                print(f"live, the loop in a {r['loop']}, {args.rounds} rounds of "
                      f"{args.seconds:g} s each: tick period without a client {ms(a)}; "
                      f"with a websocket reader {ms(c)}: ratio {r['client_ratio']:.2f}; with "
                      f"Chromium drawing the page {ms(w)}: ratio {r['p99_ratio']:.2f}; page "
                      f"updates {r['page_hz']:.1f} /s", flush=True)
                if r["error"] is not None:
                    print(f"the loop stopped: {r['error']!r}")
                    return 1
            print(f"wrote {args.live_picture}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
