"""``stewart-dnn view RUN_DIR``: a saved run in the browser.

The platform in 3-D at one sample (see :mod:`.scene`), a time slider, play/pause at real
speed or slowed, and beside it the tracking error ``|p_d − p|``, the largest ``|τ_i|/η`` and
the tick status (sampled runs: optimal / relaxed / max_iter) over time, each with a marker
at the sample shown. The run is read once (:func:`stewart_dnn.animate.load_run`); every
pose drawn is a row of its series (a rotary rig's cranks from its servo angles, the series
``r``). A run of a shipped scenario with a tool (``pointing``, ``motion_seat``) shows its
tool point, and a pointing task's tool axis (:func:`run_tool`).
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from ..animate import RunData, load_run
from ..pose import paper_euler_matrix
from .scene import SCALE_NOTE, PlatformScene

__all__ = ["RunView", "serve_run", "run_tool", "SPEEDS", "STATUS_NAMES"]

#: Playback speeds offered (× real time).
SPEEDS = ("1", "0.5", "0.25", "0.1")
#: Tick status codes of a sampled run's ``status`` series (``_kernels.TICK_*``).
STATUS_NAMES = ("optimal", "relaxed", "max_iter", "invalid_input", "failed")
_PLOT_POINTS = 1000  # samples per plot (each the largest of its bin, so peaks stay visible)
_FPS = 30.0  # frames per second while playing


def _length_unit(largest: float) -> tuple[str, float]:
    """The unit (and its factor from metres) in which ``largest`` reads as at least 1."""
    for unit, factor in (("m", 1.0), ("mm", 1e3), ("µm", 1e6)):
        if largest * factor >= 1.0:
            return unit, factor
    return "nm", 1e9


def _bins(n: int) -> np.ndarray:
    """Start indices of at most ``_PLOT_POINTS`` equal bins of ``n`` samples."""
    return np.unique(np.linspace(0, n, min(n, _PLOT_POINTS) + 1).astype(int)[:-1])


def run_tool(run_dir: str | Path, run: RunData) -> tuple[np.ndarray, np.ndarray | None] | None:
    """The tool (``(e', a')``, :func:`.scene.tool_of`) of the run saved in ``run_dir``: a
    saved run keeps no tasks, so only a run of a shipped scenario (its ``metrics.json``
    names it) on that scenario's geometry has one; ``None`` otherwise."""
    from ..scenario import SHIPPED_SCENARIOS, Scenario
    from .scene import tool_of

    try:
        name = json.loads((Path(run_dir) / "metrics.json").read_text())["scenario"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    if name not in SHIPPED_SCENARIOS:
        return None
    sc = Scenario.load(name)
    g = run.geometry
    if not (np.array_equal(sc.geometry.base_points, g.base_points)
            and np.array_equal(sc.geometry.platform_points, g.platform_points)):
        return None  # a run of another rig under the name
    return tool_of(list(sc.tasks))


class RunView:
    """The page of one run, on a running ``viser.ViserServer``; ``tool``: its tool point
    and axis (:func:`run_tool`)."""

    def __init__(self, server: Any, run: RunData,
                 tool: tuple[np.ndarray, np.ndarray | None] | None = None) -> None:
        self.server, self.run = server, run
        s = run.series
        self.t = s["t"]
        self.n = len(self.t)
        self.rotations = np.array([paper_euler_matrix(th) for th in s["theta"]])
        self.error = np.linalg.norm(s["p_d"] - s["p"], axis=1)
        self.speed = np.max(np.abs(s["tau"]), axis=1) / run.eta
        self.status = s["status"].astype(int) if "status" in s else None
        self.index = 0
        self.playing = False
        self._stop = threading.Event()
        server.gui.configure_theme(control_width="large", dark_mode=False)
        offset, axis = tool if tool is not None else (None, None)
        self.scene = PlatformScene(server, run.geometry, run.eta, desired=s["p_d"],
                                   offset=offset, axis=axis)
        gui = server.gui
        gui.add_markdown(f"**{run.title}** · {self.n} samples, "
                         f"{self.t[-1] - self.t[0]:.3f} s · {SCALE_NOTE}")
        dt = float(np.median(np.diff(self.t))) if self.n > 1 else 1.0
        self.slider = gui.add_slider("time (s)", min=float(self.t[0]),
                                     max=float(max(self.t[-1], self.t[0] + dt)), step=dt,
                                     initial_value=float(self.t[0]))
        self.play = gui.add_button("play / pause")
        self.speed_choice = gui.add_dropdown("speed (× real time)", SPEEDS, initial_value="1")
        self.readout = gui.add_markdown("")
        self._bins = _bins(self.n)
        self._ranges: dict[str, tuple[float, float]] = {}  # each plot's y range, by title
        x = self.t[self._bins]
        unit, scale = _length_unit(float(np.max(self.error)))
        self.plots = {
            "error": self._plot(f"|p_d − p| ({unit})", x,
                                scale * np.maximum.reduceat(self.error, self._bins)),
            "speed": self._plot("max |τ_i| / η", x,
                                np.maximum.reduceat(self.speed, self._bins), (0.0, 1.05)),
        }
        if self.status is not None:
            self.plots["status"] = self._plot(
                "status (0 optimal, 1 relaxed, 2 max_iter)", x,
                np.maximum.reduceat(self.status, self._bins).astype(float), (0.0, 2.2))
        self.slider.on_update(lambda _: self._seek(self.slider.value))
        self.play.on_click(lambda _: self.toggle())
        self._player = threading.Thread(target=self._play_loop, name="view-play", daemon=True)
        self._player.start()
        self.show(0)

    def _plot(self, title: str, x: np.ndarray, y: np.ndarray,
              y_range: tuple[float, float] | None = None) -> Any:
        """A uPlot of ``y`` over ``x`` with the time shown marked: the samples up to it
        shaded, its edge a red line (uPlot draws no series with missing values here)."""
        lo, hi = y_range if y_range is not None else (float(np.min(y)), float(np.max(y)))
        if hi <= lo:
            hi = lo + 1.0
        scales = {"x": {"time": False}, "y": {"range": [lo, hi]}}
        handle = self.server.gui.add_uplot(
            (x, y, self._marker(x, x[0], lo, hi)),
            ({"label": "t (s)"}, {"label": title, "stroke": "#2a6fdb", "width": 1.5},
             {"label": "shown", "stroke": "#d62728", "width": 1.5,
              "fill": "rgba(214, 39, 40, 0.07)"}),
            title=title, aspect=2.4, legend={"show": False}, scales=scales)
        self._ranges[title] = (lo, hi)
        return handle

    @staticmethod
    def _marker(x: np.ndarray, now: float, lo: float, hi: float) -> np.ndarray:
        return np.where(x <= now, hi, lo).astype(np.float64)

    # ------------------------------------------------------------------ drawing
    def _seek(self, t: float) -> None:
        i = int(np.clip(np.searchsorted(self.t, t - 1e-12), 0, self.n - 1))
        if i != self.index or not self.playing:
            self.show(i)

    def show(self, i: int) -> None:
        """Draw sample ``i``: the pose, the leg colours, the trail, the readout, the markers."""
        i = int(np.clip(i, 0, self.n - 1))
        s = self.run.series
        q = s["r"][i] if self.run.geometry.is_rotary else None  # the servo angles θ
        self.drawn = self.scene.show(s["p"][i], self.rotations[i], s["tau"][i],
                                     trail=s["p"][: i + 1], q=q)
        status = STATUS_NAMES[self.status[i]] if self.status is not None else "continuous"
        self.readout.content = (
            f"t = {self.t[i]:.3f} s · |e| = {self.error[i]:.2e} m · "
            f"max|τ|/η = {self.speed[i]:.2f} · status **{status}**")
        for h in self.plots.values():
            x, y, _ = h.data
            h.data = (x, y, self._marker(x, self.t[i], *self._ranges[h.title]))
        # published once the sample is drawn: whoever reads index (the page's callbacks,
        # the player, a test) then finds drawn, readout and markers of that sample
        self.index = i

    # ------------------------------------------------------------------ playback
    def toggle(self) -> None:
        """Play from the sample shown (from the start when at the end), or pause."""
        if not self.playing and self.index >= self.n - 1:
            self.show(0)
            self.slider.value = float(self.t[0])
        self.playing = not self.playing

    def _play_loop(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / _FPS):
            now = time.monotonic()
            if self.playing:
                t = self.t[self.index] + (now - last) * float(self.speed_choice.value)
                if t >= self.t[-1]:
                    t, self.playing = float(self.t[-1]), False
                i = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.n - 1))
                if i == self.index and self.playing:  # slower than one sample per frame
                    continue
                self.show(i)
                self.slider.value = float(self.t[i])
            last = now

    def close(self) -> None:
        self._stop.set()
        self._player.join(timeout=2.0)


def serve_run(run_dir: str | Path, port: int = 8080, host: str = "127.0.0.1",
              block: bool = True) -> tuple[Any, RunView]:
    """Serve the page of the run saved in ``run_dir`` on ``http://host:port``; with
    ``block``, until Ctrl-C. Returns the server and the page (for tests: ``block=False``,
    then ``server.stop()``)."""
    from ._server import start_server

    run = load_run(run_dir)
    server = start_server(host, port)
    try:
        page = RunView(server, run, run_tool(run_dir, run))
        if (Path(run_dir) / "cue.npz").is_file():  # a cueing run's (stewart-dnn cue --out)
            from ..cueing.saved import cue_plots

            for title, (x, y) in cue_plots(run_dir).items():
                page.plots[title] = page._plot(title, x, y)
    except BaseException:
        server.stop()
        raise
    if block:
        from ._server import serve_forever

        serve_forever(server, f"view {Path(run_dir)}", page.close)
    return server, page
