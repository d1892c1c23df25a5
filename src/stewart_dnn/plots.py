"""The paper's figure sets for one run (matplotlib, headless).

* :func:`plot_tracking`: (a) desired vs actual path in 3-D, (b) error components vs time
  (Figs 3, 6, 9);
* :func:`plot_states`: (a) θ (paper Euler angles), (b) p, (c) τ with ±η dashed, (d) r
  (Figs 4, 7, 10);
* :func:`plot_network`: (a) λ1, (b) λ2, (c) μ (Figs 5, 8, 11).

:func:`save_figures` writes all three as PNG files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

# Figure objects, not pyplot: figures go to files and importing this module leaves the
# user's matplotlib backend alone.
from matplotlib.figure import Figure

from .result import Result

__all__ = ["plot_tracking", "plot_states", "plot_network", "save_figures", "remove_figures",
           "FIGURES"]

FIGURES = ("tracking", "states", "network")  # the files of save_figures, without prefix


def _title(result: Result) -> str:
    sc = result.scenario
    return (f"{sc.name}: {sc.mode}, solver {sc.solver}, K = {sc.gain:g} 1/s, "
            f"η = {sc.eta:g} m/s, ε = {sc.eps:g} s")


def _finish(fig, result: Result):
    fig.suptitle(_title(result), fontsize=9)
    fig.tight_layout()
    return fig


def _lines(ax, t, y, label: str, unit: str, title: str = "") -> None:
    if title:
        ax.set_title(title, fontsize=9)
    y = np.atleast_2d(y.T).T
    for j in range(y.shape[1]):
        ax.plot(t, y[:, j], lw=1.2, label=f"{label}({j + 1})")
    ax.set_xlabel("t (s)")
    ax.set_ylabel(f"{label} ({unit})" if unit else label)
    ax.grid(alpha=0.3)
    if y.shape[1] <= 12:
        ax.legend(fontsize=6, ncol=min(6, y.shape[1]), loc="best")


def plot_tracking(result: Result):
    """Figs 3, 6, 9: (a) 3-D path, desired dashed; (b) error components e = p_d − p (m)."""
    s = result.series
    fig = Figure(figsize=(11, 4.5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(*s["p_d"].T, "r--", lw=1.2, label="desired")
    ax.plot(*s["p"].T, "b-", lw=1.0, label="actual")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title("(a) end-effector path")
    ax.legend(fontsize=8)
    ax2 = fig.add_subplot(1, 2, 2)
    _lines(ax2, s["t"], s["error"], "e", "m",
           f"(b) tracking error, max |e| = {result.metrics['max_error_m']:.3g} m")
    return _finish(fig, result)


def plot_states(result: Result):
    """Figs 4, 7, 10: θ (rad), p (m), τ (m/s) with ±η dashed, r (m)."""
    s = result.series
    fig = Figure(figsize=(11, 7))
    axes = fig.subplots(2, 2)
    eta = result.scenario.eta
    for ax, key, label, unit, title in (
        (axes[0, 0], "theta", "θ", "rad", "(a) platform orientation θ (paper Euler angles, eq 8)"),
        (axes[0, 1], "p", "p", "m", "(b) end-effector position p"),
        (axes[1, 0], "tau", "τ", "m/s", f"(c) leg speeds τ, bound ±η = ±{eta:g} m/s dashed"),
        (axes[1, 1], "r", "r", "m", "(d) leg lengths r"),
    ):
        _lines(ax, s["t"], s[key], label, unit, title)
    for sign in (1, -1):
        axes[1, 0].axhline(sign * eta, color="r", ls="--", lw=1.0)
    return _finish(fig, result)


def plot_network(result: Result):
    """Figs 5, 8, 11: the dual variables λ1, λ2, μ."""
    s = result.series
    fig = Figure(figsize=(13, 4))
    axes = fig.subplots(1, 3)
    for ax, key, label, title in (
        (axes[0], "lambda1", "λ1", "(a) λ1 (leg-rate equality, eq 23b)"),
        (axes[1], "lambda2", "λ2", "(b) λ2 (task equality, eq 23c)"),
        (axes[2], "mu", "μ", "(c) μ (speed bounds, eq 23d)"),
    ):
        _lines(ax, s["t"], s[key], label, "", title)
    return _finish(fig, result)


def save_figures(result: Result, directory: str | Path, prefix: str = "") -> list[Path]:
    """Write ``{prefix}tracking.png``, ``{prefix}states.png``, ``{prefix}network.png`` (the
    directory locked, each file complete under its name: :mod:`stewart_dnn.outputs`)."""
    from .outputs import lock_directory, staged

    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    paths = []
    with lock_directory(d), staged() as stage:
        for name, fn in zip(FIGURES, (plot_tracking, plot_states, plot_network), strict=True):
            fig = fn(result)
            path = d / f"{prefix}{name}.png"
            fig.savefig(stage.path(path), dpi=110, format="png")
            paths.append(path)
    return paths


def remove_figures(directory: str | Path, prefix: str = "") -> None:
    """Delete the figures :func:`save_figures` writes, where there are any (so that a run
    saved without them is not shown beside another run's)."""
    for name in FIGURES:
        (Path(directory) / f"{prefix}{name}.png").unlink(missing_ok=True)
