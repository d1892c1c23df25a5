"""The summary of a sweep: ``summary.md`` and the figures chosen from its axes (a metric
against one axis, a heat map for two, the feasibility frontier, Monte Carlo histograms).
Needs pandas and matplotlib, imported when used.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._validate import is_number
from ..geometry import Geometry
from ..outputs import atomic_path, write_text
from ..pose import Pose
from ..trajectories import Trajectory
from .spec import PERTURB, SAMPLE_COLUMN, Axis, SweepSpec, lap_time

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["write_summary", "frontier", "path_bound"]

_MAX_LINES = 10
_MAX_PIVOT = 12  # pivot tables in summary.md up to this many rows and columns


def _slug(s: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in s).strip("_")


def _fmt(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "–" if not math.isfinite(v) else f"{v:.4g}"
    return str(v)


def _axes_by_kind(spec: SweepSpec, df) -> tuple[list[str], list[str]]:
    """(numeric, categorical) non-Monte-Carlo axis columns that take more than one value."""
    num: list[str] = []
    cat: list[str] = []
    for ax in spec.axes:
        if ax.monte_carlo or df[ax.key].nunique(dropna=True) < 2:
            continue
        (num if all(is_number(v) for v in ax.values) else cat).append(ax.key)
    return num, cat


def _spread(values) -> bool:
    """Positive values spanning two decades or more: plotted on a log scale."""
    v = np.asarray([x for x in values if is_number(x) and math.isfinite(x)], dtype=float)
    return bool(v.size and np.all(v > 0) and v.max() / v.min() >= 100)


def _log_axis(spec: SweepSpec, key: str, values) -> bool:
    ax = next((a for a in spec.axes if a.key == key), None)
    return bool((ax is not None and isinstance(ax.spec, dict) and "logspace" in ax.spec)
                or _spread(values))


def _thin(values: list, n: int) -> list:
    if len(values) <= n:
        return values
    return [values[i] for i in np.unique(np.linspace(0, len(values) - 1, n).round().astype(int))]


def _ok_metric(df, metric: str):
    """The metric where the run finished, NaN elsewhere (failed cells leave gaps)."""
    import pandas as pd

    y = pd.to_numeric(df[metric], errors="coerce")
    return y.where(df["status"] == "ok")


def _figure(w: float = 6.4, h: float = 4.2):
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h))


def _save(fig, out: Path, name: str) -> str:
    fig.tight_layout()
    with atomic_path(out / name) as tmp:  # never half a figure under its name
        fig.savefig(tmp, dpi=110, format=Path(name).suffix[1:])
    return name


def _plot_lines(spec, df, metric, x, group, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    d = df.assign(_y=_ok_metric(df, metric))
    groups = [None] if group is None else _thin(sorted(d[group].dropna().unique()), _MAX_LINES)
    for g in groups:
        sub = d if g is None else d[d[group] == g]
        line = sub.groupby(x, sort=True)["_y"].median()
        label = None if g is None else f"{group} = {_fmt(g)}"
        ax.plot(line.index.to_numpy(dtype=float), line.to_numpy(dtype=float), "o-", ms=3,
                lw=1.2, label=label)
    if _log_axis(spec, x, d[x]):
        ax.set_xscale("log")
    if _spread(d["_y"].dropna()):
        ax.set_yscale("log")
    ax.set_xlabel(x)
    ax.set_ylabel(metric + (" (median over other axes)" if len(spec.axes) > 2 else ""))
    ax.grid(alpha=0.3)
    if group is not None:
        ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: {metric} against {x}", fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_vs_{_slug(x)}.png")


def _pivot(df, metric, x, y):
    d = df.assign(_y=_ok_metric(df, metric))
    return d.pivot_table(index=y, columns=x, values="_y", aggfunc="median", dropna=False)


def _plot_heat(spec, df, metric, x, y, out: Path) -> str:
    from matplotlib.colors import LogNorm

    p = _pivot(df, metric, x, y)
    z = p.to_numpy(dtype=float)
    fig = _figure(6.8, 4.8)
    ax = fig.add_subplot(1, 1, 1)
    finite = z[np.isfinite(z)]
    norm = LogNorm() if _spread(finite) else None
    im = ax.imshow(z, origin="lower", aspect="auto", norm=norm, cmap="viridis")
    fig.colorbar(im, ax=ax, label=metric)
    for labels, setter in ((p.columns, ax.set_xticks), (p.index, ax.set_yticks)):
        pos = _thin(list(range(len(labels))), 10)
        setter(pos, [_fmt(labels[j]) for j in pos], fontsize=7)
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    if "feasible" in df:
        feas = df.pivot_table(index=y, columns=x, values="feasible", aggfunc="min",
                              dropna=False).to_numpy(dtype=float)
        if np.isfinite(feas).all() and 0 < feas.sum() < feas.size:
            ax.contour(feas, levels=[0.5], colors="white", linewidths=1.2)
    ax.set_title(f"{spec.name}: {metric}" + (" (white: feasibility boundary)"
                                             if "feasible" in df else ""), fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_heatmap.png")


def frontier(spec: SweepSpec, df: pd.DataFrame) -> pd.DataFrame | None:
    """Per group of the other axes: the smallest feasible η, the largest infeasible η below
    it, and :func:`path_bound` of the group's path, against the path's mean speed. ``None``
    unless the sweep varies ``eta`` and the path speed."""
    import pandas as pd

    if "eta" not in df or df["eta"].nunique() < 2 or df["path_speed_mps"].nunique() < 2:
        return None
    scenarios = {c.cell_id: c.scenario for c in spec.cells()}
    others = [c for c in spec.columns if c not in ("eta", SAMPLE_COLUMN)]
    rows = []
    for key, g in df.groupby(others, sort=True, dropna=False):
        key = key if isinstance(key, tuple) else (key,)
        feas = g[g["feasible"]]
        best = float(feas["eta"].min()) if len(feas) else float("nan")
        below = g[(~g["feasible"]) & (g["eta"] < best if len(feas) else True)]
        sc = next((scenarios[i] for i in g["cell_id"] if scenarios.get(i) is not None), None)
        rows.append({**dict(zip(others, key, strict=True)),
                     "path_speed_mps": float(g["path_speed_mps"].iloc[0]),
                     "largest_infeasible_eta": float(below["eta"].max()) if len(below)
                     else float("nan"),
                     "smallest_feasible_eta": best,
                     "lp_bound_at_R_I": path_bound(sc.geometry, sc.trajectory) if sc
                     else float("nan")})
    return pd.DataFrame(rows).sort_values("path_speed_mps", ignore_index=True)


def _plot_frontier(spec, fr, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    label_cols = [c for c in fr.columns if c not in (
        "path_speed_mps", "largest_infeasible_eta", "smallest_feasible_eta", "lp_bound_at_R_I")
        and not c.startswith("trajectory.")]
    groups = fr.groupby(label_cols, sort=True) if label_cols else [((), fr)]
    for key, g in groups:
        lab = ", ".join(f"{c} = {_fmt(v)}" for c, v in zip(
            label_cols, key if isinstance(key, tuple) else (key,), strict=True))
        x = g["path_speed_mps"].to_numpy(float)
        ax.plot(x, g["smallest_feasible_eta"].to_numpy(float), "o-", ms=3,
                label="smallest feasible η" + (f" ({lab})" if lab else ""))
        ax.plot(x, g["largest_infeasible_eta"].to_numpy(float), "x:", ms=4,
                label="largest infeasible η" + (f" ({lab})" if lab else ""))
        ax.plot(x, g["lp_bound_at_R_I"].to_numpy(float), "--", lw=1, color="gray",
                label="LP bound on the path at R = I" + (f" ({lab})" if lab else ""))
    ax.set_xlabel("path speed, mean over a lap (m/s)")
    ax.set_ylabel("η (m/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: feasibility frontier", fontsize=9)
    return _save(fig, out, "frontier.png")


def _plot_hist(spec, df, metric, out: Path) -> str:
    fig = _figure()
    ax = fig.add_subplot(1, 1, 1)
    d = df.assign(_y=_ok_metric(df, metric))
    for sigma, g in d.groupby(PERTURB, sort=True):
        y = g["_y"].dropna().to_numpy(float)
        if y.size:
            ax.hist(y, bins=min(40, max(5, y.size // 5)), alpha=0.6,
                    label=f"σ = {sigma * 1e3:g} mm (n = {y.size})")
    ax.set_xlabel(metric)
    ax.set_ylabel("cells")
    ax.legend(fontsize=7)
    ax.set_title(f"{spec.name}: {metric} over attachment-point errors", fontsize=9)
    return _save(fig, out, f"{_slug(metric)}_hist.png")


def _md_table(header: list[str], rows: list[list]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(v) for v in r) + " |" for r in rows]
    return lines


def _axis_text(ax: Axis) -> str:
    if ax.monte_carlo:
        sig = sorted({v[0] for v in ax.values})
        n = len(ax) // len(sig)
        seed = ax.spec.get("seed", 0) if isinstance(ax.spec, dict) else 0
        return (f"`{ax.key}`: {n} samples of N(0, σ²) per coordinate, σ = "
                f"{', '.join(_fmt(s) for s in sig)} m, seed {seed}")
    vals = list(ax.values)
    shown = ", ".join(_fmt(v) for v in vals) if len(vals) <= 6 else \
        f"{_fmt(vals[0])} … {_fmt(vals[-1])}"
    return f"`{ax.key}`: {len(vals)} values ({shown})"


def write_summary(spec: SweepSpec, df: pd.DataFrame, report: dict, out: Path,
                  figures: bool = True) -> Path:
    """``summary.md`` and figures chosen from the axes: a metric against one axis (lines per
    second axis), a heat map for two, the feasibility frontier when ``eta`` and the path
    speed vary, histograms for Monte Carlo axes."""
    out = Path(out)
    num, cat = _axes_by_kind(spec, df)
    metrics = [m for m in spec.metrics if m in df]
    L = [f"# Sweep `{spec.name}`", ""]
    if spec.description:
        L += [spec.description, ""]
    L += [f"- base scenario: `{spec.base}`; combine: {spec.combine}; {report['cells']} cells",
          "- set: " + (", ".join(f"`{k}` = {_fmt(v)}" for k, v in spec.set.items()) or "–")]
    L += [f"- axis {_axis_text(ax)}" for ax in spec.axes]
    L += [f"- `feasible`: the run finished, no tick was relaxed (where `relaxed_ticks` is "
          "reported), an LP found none of its clipped ticks' QPs infeasible "
          f"(`first_infeasible_t` empty), and `max_error_after_transient_m` ≤ "
          f"{spec.feasible_error_m:g} m (`feasible_error_m`).", ""]
    L += ["## Run", ""]
    L += _md_table(
        ["cells", "done", "failed", "skipped (resume)", "lost", "wall (s)", "sweep cells/s",
         "loop over simulate, cells/s", "ratio"],
        [[report["cells"], report["done"], report["failed"], report["skipped"],
          report["lost"], report["wall_s"], report["cells_per_s"] or float("nan"),
          report["loop_cells_per_s"] or float("nan"), report.get("speedup", float("nan"))]])
    if report.get("cluster"):
        L += ["", f"Cluster: {report['cluster']}, {report['chunk']} cells per task. Sweep "
              "cells/s: cells run / time from the first submission to the last result. The "
              f"loop ran {report['loop_cells']} cells of this sweep (spread across it) one "
              "after another with `simulate` in the client process."]
    if report.get("lost_errors"):
        L += ["", "Lost tasks (run again with `--resume` to fill their cells):", ""]
        L += [f"- {e}" for e in report["lost_errors"]]
    L += [""]
    figs: list[str] = []
    status = df["status"].value_counts().to_dict()
    L += ["## Results", "", "Status: " + ", ".join(f"{k} {v}" for k, v in status.items())
          + f"; feasible {int(df['feasible'].sum())} of {len(df)}.", ""]
    for m in spec.metrics:
        if m not in df:
            L += [f"Metric `{m}`: not in the results (no cell finished).", ""]
    for m in metrics:
        y = _ok_metric(df, m)
        if y.notna().any():
            best, worst = df.loc[y.idxmin()], df.loc[y.idxmax()]
            where = lambda r: ", ".join(f"{c} = {_fmt(r[c])}" for c in spec.columns)  # noqa: E731
            L += [f"`{m}`: smallest {_fmt(y.min())} ({where(best)}); largest "
                  f"{_fmt(y.max())} ({where(worst)}); median {_fmt(y.median())}.", ""]
        if len(num) == 2 and not any(ax.monte_carlo for ax in spec.axes):
            p = _pivot(df, m, num[0], num[1])
            if p.shape[0] <= _MAX_PIVOT and p.shape[1] <= _MAX_PIVOT:
                L += [f"`{m}` (rows {num[1]}, columns {num[0]}):", ""]
                L += _md_table([f"{num[1]} \\ {num[0]}", *[_fmt(c) for c in p.columns]],
                               [[i, *row] for i, row in zip(p.index, p.to_numpy(), strict=True)])
                L += [""]
        elif len(num) == 1 and not cat and len(df) <= 40:
            L += _md_table([num[0], m], [[r[num[0]], v] for (_, r), v in zip(df.iterrows(), y,
                                                                              strict=True)])
            L += [""]
        if figures:
            if num:
                group = num[1] if len(num) > 1 else (cat[0] if cat else None)
                figs.append(_plot_lines(spec, df, m, num[0], group, out))
            if len(num) >= 2:
                figs.append(_plot_heat(spec, df, m, num[0], num[1], out))
    fr = frontier(spec, df)
    if fr is not None:
        L += ["## Feasibility frontier", "",
              "Smallest η with a feasible run, and the largest infeasible η below it, for each "
              "path (mean speed over one lap); `lp_bound_at_R_I`: the largest over the lap of "
              "the smallest achievable max |τ| for α = ṗ_d at (p_d, R = I), an LP per point "
              "(errata 5's number; the runs' rotations are not I, so it is a reference):", ""]
        cols = [c for c in fr.columns]
        L += _md_table(cols, fr.to_numpy().tolist())
        L += [""]
        if figures:
            figs.append(_plot_frontier(spec, fr, out))
    if any(ax.monte_carlo for ax in spec.axes):
        L += ["## Monte Carlo", ""]
        rows = []
        for sigma, g in df.groupby(PERTURB, sort=True):
            for m in metrics:
                y = _ok_metric(g, m).dropna().to_numpy(float)
                q = np.percentile(y, [5, 50, 95]) if y.size else [float("nan")] * 3
                rows.append([sigma, m, int(y.size), int((g["status"] == "invalid").sum()),
                             y.mean() if y.size else float("nan"),
                             y.std() if y.size else float("nan"), *q,
                             y.max() if y.size else float("nan")])
        L += _md_table(["σ (m)", "metric", "ok", "invalid", "mean", "std", "p5", "p50", "p95",
                        "max"], rows)
        L += [""]
        if figures:
            figs += [_plot_hist(spec, df, m, out) for m in metrics]
    bad = df[df["status"] != "ok"]
    if len(bad):
        L += ["## Cells that did not finish", ""]
        L += _md_table([*spec.columns, "status", "message"],
                       [[*(r[c] for c in spec.columns), r["status"], r["message"][:160]]
                        for _, r in bad.head(20).iterrows()])
        if len(bad) > 20:
            L += ["", f"… and {len(bad) - 20} more (see `results.csv`)."]
        L += [""]
    if figs:
        L += ["## Figures", ""] + [f"![{f}]({f})" for f in figs] + [""]
    L += ["Table: `results.parquet` / `results.csv` (one row per cell); "
          "`stewart_dnn.sweep.load(DIR)` reads it as a pandas DataFrame.", ""]
    return write_text(out / "summary.md", "\n".join(L))


def path_bound(geometry: Geometry, traj: Trajectory, n: int = 101) -> float:
    """The largest, over ``n`` points of one lap, smallest achievable max ``|τ|`` for the
    task ``α = ṗ_d`` at the pose ``(p_d, R = I)`` (one LP each, :func:`minimum_speed_bound`);
    the number behind errata 5. The runs' rotations differ from ``I``, so it is a reference,
    not the frontier."""
    from ..qp import RedundancyQP
    from ..solvers import minimum_speed_bound
    from ..tasks import PositionTask

    T = lap_time(traj)
    if T is None:
        return float("nan")
    worst = 0.0
    for t in np.linspace(0.0, T, n):
        p, v = traj(t)
        qp = RedundancyQP.build(geometry, Pose(p, np.eye(3)), [PositionTask(v)])
        worst = max(worst, minimum_speed_bound(qp))
    return worst


