"""Sweeps: sweep files, cells, Dask execution, resume, lost workers, the results table."""

import builtins
import importlib
import json
import os
import re
import shutil
import signal
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from stewart_dnn import cli
from stewart_dnn.run import simulate
from stewart_dnn.scenario import Scenario
from stewart_dnn.sweep import (
    SweepError,
    feasible,
    load,
    load_spec,
    run_chunk,
    run_sweep,
)
from stewart_dnn.sweep import run as sweep_run
from stewart_dnn.trajectories import Circle

ROOT = Path(__file__).resolve().parents[1]
HEXAPOD = ROOT / "examples" / "my_hexapod.toml"
# Metrics that measure the machine, not the run.
TIMING = ["wall_s"]

GRID = """
base = "circle"
[set]
mode = "sampled"
duration = 0.05
[axes]
eta = [0.25, 0.3]
"trajectory.period" = [2.0, 2.5, 3.0]
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


@pytest.fixture(scope="module")
def client():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None, silence_logs=50) as cluster, \
            Client(cluster) as c:
        yield c


def metric_columns(df: pd.DataFrame) -> list[str]:
    first = df.columns.get_loc("feasible") + 1
    return [c for c in df.columns[first:] if c not in TIMING]


# ---------------------------------------------------------------------- the grid equals simulate
def test_grid_on_two_workers_equals_direct_simulate(tmp_path, client):
    spec = load_spec(write(tmp_path, GRID))
    rep = run_sweep(spec, tmp_path / "out", client=client, chunk=2, baseline=2)
    assert (rep["cells"], rep["done"], rep["failed"], rep["lost"]) == (6, 6, 0, 0)
    df = load(tmp_path / "out")
    assert list(df.columns[:3]) == ["eta", "trajectory.period", "cell_id"]
    assert len(df) == 6 and df["cell_id"].is_unique
    base = Scenario.load("circle")
    tr = base.trajectory
    checked = 0
    for _, row in df.iterrows():
        traj = Circle(tr.center, tr.radius, tr.tilt_deg, row["trajectory.period"])
        sc = base.with_overrides(mode="sampled", duration=0.05, eta=row["eta"], trajectory=traj)
        direct = simulate(sc, compare_exact=False).metrics  # the sweep's default
        for k in metric_columns(df):
            key = k.removeprefix("metric.")
            if key in ("lp_checked_ticks", "first_infeasible_t"):  # the sweep's own check
                continue
            want, got = direct[key], row[k]
            if isinstance(want, float) and np.isnan(want):
                assert np.isnan(got), k
            else:
                assert got == pytest.approx(want, rel=1e-12, abs=1e-15), k
            checked += 1
    assert checked >= 6 * 10
    # what the summary promises is there
    summary = (tmp_path / "out" / "summary.md").read_text()
    assert "## Feasibility frontier" in summary and "sweep cells/s" in summary
    for f in ("results.parquet", "results.csv", "max_error_m_heatmap.png",
              "max_error_m_vs_eta.png", "frontier.png"):
        assert (tmp_path / "out" / f).is_file(), f
    csv = pd.read_csv(tmp_path / "out" / "results.csv")
    np.testing.assert_allclose(csv["max_error_m"], df["max_error_m"], rtol=1e-15)
    assert rep["loop_cells"] == 2 and rep["loop_cells_per_s"] > 0 and rep["cells_per_s"] > 0


def test_cell_ids_and_seeds_are_stable_and_distinct(tmp_path):
    a = load_spec(write(tmp_path, GRID)).cells()
    b = load_spec(write(tmp_path, GRID.replace("[0.25, 0.3]", "[0.3, 0.25, 0.35]"),
                        "b.toml")).cells()
    ids_a = {tuple(c.params.items()): c.cell_id for c in a}
    ids_b = {tuple(c.params.items()): c.cell_id for c in b}
    assert len(set(ids_a.values())) == 6
    # a cell keeps its id when the axis around it changes; a new cell gets a new id
    for k, v in ids_a.items():
        assert ids_b[k] == v
    assert len(set(ids_b.values()) - set(ids_a.values())) == 3
    # a different [set] is a different cell
    c = load_spec(write(tmp_path, GRID.replace("0.05", "0.06"), "c.toml")).cells()
    assert not {x.cell_id for x in c} & set(ids_a.values())


def test_monte_carlo_axis_perturbs_points_with_stable_seeds(tmp_path):
    text = f"""
base = "{HEXAPOD}"
[set]
duration = 0.05
[axes]
"geometry.perturb" = {{normal = [0.0, 0.001, 0.1], n = 4, seed = 3}}
"""
    cells = load_spec(write(tmp_path, text)).cells()
    again = load_spec(write(tmp_path, text, "again.toml")).cells()
    assert [c.cell_id for c in cells] == [c.cell_id for c in again]
    assert [c.seed for c in cells] == [c.seed for c in again]
    nominal = Scenario.load(HEXAPOD).geometry
    small = [c for c in cells if c.params["geometry.perturb"] == 0.001]
    assert len({c.seed for c in small}) == 4
    for c in small:
        d = np.concatenate([c.scenario.geometry.base_points - nominal.base_points,
                            c.scenario.geometry.platform_points - nominal.platform_points])
        assert 0 < np.abs(d).max() < 0.01 and np.abs(d).min() > 0  # every coordinate moved
    zero = [c for c in cells if c.params["geometry.perturb"] == 0.0]
    for c in zero:
        np.testing.assert_array_equal(c.scenario.geometry.base_points, nominal.base_points)
    # 10 cm errors push some initial poses out of the stroke: invalid cells, not errors
    big = [c for c in cells if c.params["geometry.perturb"] == 0.1]
    assert any(c.status == "invalid" for c in big)
    assert all("stroke" in c.message for c in big if c.status == "invalid")
    assert all(c.status == "pending" for c in small + zero)


def test_plant_axes_reach_the_scenario_and_its_runs(tmp_path):
    text = """
base = "circle"
[set]
mode = "sampled"
duration = 0.02
[axes]
plant = ["kinematic", "mujoco"]
"plant.payload_mass" = [2.0, 5.0]
"""
    cells = load_spec(write(tmp_path, text)).cells()
    assert [(c.scenario.plant, c.scenario.plant_options["payload_mass"]) for c in cells] == [
        ("kinematic", 2.0), ("kinematic", 5.0), ("mujoco", 2.0), ("mujoco", 5.0)]
    rows = run_chunk([(c.cell_id, c.scenario, False) for c in cells])
    assert all(r["status"] == "ok" for r in rows)
    assert "max_constraint_error_m" in rows[2] and "max_constraint_error_m" not in rows[0]
    assert rows[2]["max_leg_force_n"] != rows[3]["max_leg_force_n"]  # the payload mattered


def test_zip_pairs_axes(tmp_path):
    cells = load_spec(write(tmp_path, GRID.replace('base = "circle"',
                                                   'base = "circle"\ncombine = "zip"')
                            .replace("[2.0, 2.5, 3.0]", "[2.0, 2.5]"))).cells()
    assert [tuple(c.params.values()) for c in cells] == [(0.25, 2.0), (0.3, 2.5)]


def test_laps_sets_duration_from_each_cells_path(tmp_path):
    text = GRID.replace("duration = 0.05", "laps = 0.5")
    cells = load_spec(write(tmp_path, text)).cells()
    for c in cells:
        assert c.scenario.duration == pytest.approx(0.5 * c.params["trajectory.period"])


def test_shipped_sweeps_load():
    feas = load_spec("feasibility")
    assert len(feas.cells()) >= 400
    cell = next(c for c in feas.cells() if c.params["eta"] == pytest.approx(0.25)
                and c.params["trajectory.period"] == pytest.approx(2.0))
    assert cell.scenario.trajectory.period == pytest.approx(2.0)
    assert cell.scenario.duration == pytest.approx(2.0)  # one lap
    assert len(load_spec("tolerance").cells()) == 200
    assert {c.params["rate"] for c in load_spec("gains").cells()} >= {100.0, 1000.0}


# ---------------------------------------------------------------------- failures are rows
def test_runtime_failure_and_invalid_cells_are_rows(tmp_path, client):
    text = f"""
base = "{HEXAPOD}"
[set]
eta = 2.0
duration = 0.3
rate = 200.0
"trajectory.tilt_deg" = 90.0
"trajectory.period" = 0.6
[axes]
"trajectory.radius" = [0.1, 0.2]
"""
    rep = run_sweep(write(tmp_path, text), tmp_path / "out", client=client, baseline=0)
    df = load(tmp_path / "out").set_index("trajectory.radius")
    assert rep["done"] == 2 and rep["failed"] == 1
    assert df.loc[0.1, "status"] == "ok" and df.loc[0.1, "feasible"]
    assert df.loc[0.2, "status"] == "failed" and not df.loc[0.2, "feasible"]
    assert "stroke" in df.loc[0.2, "message"]

    mc = f"""
base = "{HEXAPOD}"
[set]
duration = 0.05
rate = 200.0
[axes]
"geometry.perturb" = {{normal = 0.1, n = 4, seed = 3}}
"""
    rep = run_sweep(write(tmp_path, mc, "mc.toml"), tmp_path / "mc", client=client, baseline=0)
    df = load(tmp_path / "mc")
    invalid = df[df["status"] == "invalid"]
    assert rep["done"] == 4 and len(invalid) == rep["failed"] >= 1
    assert rep["ran"] == 4 - len(invalid)  # invalid cells are never sent to a worker
    assert invalid["message"].str.contains("stroke").all()
    assert df["seed"].notna().all()
    summary = (tmp_path / "mc" / "summary.md").read_text()
    assert "## Monte Carlo" in summary and "invalid" in summary
    assert (tmp_path / "mc" / "max_error_m_hist.png").is_file()


def test_feasible_criterion():
    ok = {"status": "ok", "max_error_after_transient_m": 2e-4, "clipped_ticks": 3,
          "first_infeasible_t": float("nan")}
    assert feasible(ok)  # clipped, but the LP found every clipped tick's QP feasible
    assert not feasible({**ok, "first_infeasible_t": 1.25})
    assert not feasible({**ok, "max_error_after_transient_m": 3e-3})
    assert feasible({**ok, "max_error_after_transient_m": 3e-3}, max_error_m=1e-2)
    assert not feasible({**ok, "relaxed_ticks": 1})
    assert not feasible({**ok, "status": "failed"})
    assert feasible({**ok, "max_error_after_transient_m": float("nan"), "max_error_m": 1e-5})


def test_lp_check_tells_infeasible_ticks_from_an_exhausted_budget():
    from stewart_dnn.trajectories import Infinity

    base = Scenario.load("infinity")
    tr = base.trajectory
    sc = base.with_overrides(mode="sampled", max_iter=50, duration=3.0,
                             trajectory=Infinity(tr.center, tr.a, tr.tilt_deg, 3.0))
    # the LP bound of this 3-s lap is about 0.305 m/s (docs/sweeps.md)
    below, above = (run_chunk([(str(e), sc.with_overrides(eta=e), False)])[0]
                    for e in (0.3, 0.35))
    # below the bound the box certificate finds the infeasible ticks (they are relaxed, and
    # their commands need no clip); the LP check then finds no infeasible clipped tick
    assert below["relaxed_ticks"] > 0 and not feasible(below)
    assert np.isnan(below["first_infeasible_t"])
    assert above["clipped_ticks"] > 0  # 50 steps are not always enough next to the bound
    assert above["lp_checked_ticks"] == above["clipped_ticks"]
    assert np.isnan(above["first_infeasible_t"]) and feasible(above)


# ---------------------------------------------------------------------- bad files, before work
S = '[set]\nmode = "sampled"\n'
BAD = [
    (S + "[axes]\netta = [0.2]", "axes.etta: unknown setting"),
    (S + "[axes]\neta = []", "axes.eta: empty list"),
    (S + '[axes]\neta = [0.2, "x"]', "axes.eta[1]: expected a number"),
    (S + "[axes]\nmax_iter = [10, 2.5]", "axes.max_iter[1]: expected an integer"),
    (S + "[axes]\npolish = [1]", "axes.polish[0]: expected true or false"),
    (S + "[axes]\neta = {from = 0.1, to = 0.2}", "axes.eta.num: missing"),
    (S + "[axes]\neta = {from = 0.1, to = 0.2, num = 3, step = 1}",
     "axes.eta.step: unknown key"),
    (S + "[axes]\neta = 0.2", "axes.eta: expected a list of values"),
    (S + "[axes]\neta = [0.25, -1.0]", "eta = -1.0: controller.eta: expected a positive number"),
    (S + '[axes]\n"trajectory.a" = [0.1]', "a circle trajectory has no numeric parameter 'a'"),
    (S + '[axes]\n"trajectory.period" = [1.0, 0.0]', "period"),
    (S + "[axes]\ngain = [1.0]", "gain: a sampled run's feedback gain is sampled_gain"),
    (S + '[axes]\nsolver = ["exact", "fast"]', "solver = 'fast': run.solver: expected one of"),
    ('[axes]\nsolver = ["exact"]', "continuous mode integrates the network ODE"),
    (S + '[axes]\n"geometry.perturb" = {normal = 0.001}', "needs normal"),
    (S + '[axes]\n"geometry.perturb" = {normal = 0.001, n = 2, sigma = 1}',
     "geometry.perturb.sigma: unknown key"),
    ('[set]\n"geometry.perturb" = {normal = 0.001, n = 2}\n[axes]\neta = [0.2]',
     "set.geometry.perturb: a Monte Carlo axis belongs in [axes]"),
    ("[set]\neta = 0.3\n[axes]\neta = [0.2]", "axes.eta: also in [set]"),
    (S + "[axes]", "axes: no axes"),
    ("[set]\nlaps = 1\n[axes]\nduration = [0.1]", "laps: give laps or duration"),
    ('combine = "zip"\n[axes]\neta = [0.2, 0.3]\nrate = [100.0]', "zip needs axes of equal"),
    ('combine = "grid"\n[axes]\neta = [0.2]', "combine: expected 'product' or 'zip'"),
    ("colour = 1\n[axes]\neta = [0.2]", "colour: unknown key"),
    (S + "[axes]\neta = [0.25, 0.25]", "two cells have the same parameters"),
    ("[axes\neta = [0.2]", "not valid TOML"),
    (S + '[axes]\n"plant.mass" = [1.0]', "axes.plant.mass: not a plant option"),
    (S + '[axes]\nplant = ["kinematic", "rigid"]', "plant = 'rigid': plant.kind: expected one"),
    (S + '[axes]\n"tasks[0].gain" = [10.0]', "axes.tasks[0].gain: the base scenario has no "
     "[[tasks]]"),
    (S + '[axes]\n"solver.rho" = [1.0]', "axes.solver.rho: not a solver option"),
    (S + '[axes]\n"solver.sigma" = [1e3]', "solver.sigma: an option of run.solver"),
    (S + 'solver = "penalty"\n[axes]\n"solver.sigma" = [1e3, 0.0]',
     "axes.solver.sigma[1]: expected a positive number"),
]


@pytest.mark.parametrize("body, match", BAD)
def test_bad_sweep_file_is_an_error_naming_the_key(tmp_path, body, match):
    with pytest.raises(SweepError, match=re.escape(match)):
        load_spec(write(tmp_path, 'base = "circle"\n' + body))


def test_bad_base_and_unknown_metric(tmp_path):
    with pytest.raises(SweepError, match="base: 'nowhere' is neither"):
        load_spec(write(tmp_path, 'base = "nowhere"\n[axes]\neta = [0.2]'))
    with pytest.raises(SweepError, match="base: missing"):
        load_spec(write(tmp_path, "[axes]\neta = [0.2]"))
    spec = load_spec(write(tmp_path, 'base = "circle"\nmetrics = ["max_eror_m"]\n'
                                     '[axes]\neta = [0.2]'))
    with pytest.raises(SweepError, match="metrics: 'max_eror_m' is not a metric"):
        run_sweep(spec, tmp_path / "out", baseline=0)  # before any cluster or cell
    assert not (tmp_path / "out").exists()


def test_cli_bad_file_exits_2_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    bad = write(tmp_path, 'base = "circle"\n[axes]\neta = []')
    assert cli.main(["sweep", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "axes.eta: empty list" in err[0]
    assert cli.main(["sweep", "no-such-sweep"]) == 2
    assert "shipped: feasibility, gains, tolerance" in capsys.readouterr().err
    assert cli.main(["sweep", "gains", "--chunk", "0"]) == 2
    assert "--chunk" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [bad]  # no output directory was made


def test_cli_without_the_sweep_extra_names_it(monkeypatch, capsys):
    real = builtins.__import__

    def no_dask(name, *args, **kwargs):
        if name.split(".")[0] in ("distributed", "dask"):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dask)
    assert cli.main(["sweep", "gains"]) == 2
    err = capsys.readouterr().err
    assert "stewart-dnn[sweep]" in err and "distributed" in err


def test_existing_results_need_resume(tmp_path, client):
    spec = load_spec(write(tmp_path, GRID.replace("[2.0, 2.5, 3.0]", "[2.0]")))
    run_sweep(spec, tmp_path / "out", client=client, baseline=0)
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(spec, tmp_path / "out", client=client, baseline=0)
    rep = run_sweep(spec, tmp_path / "out", client=client, baseline=0, resume=True)
    assert (rep["skipped"], rep["ran"], rep["done"]) == (2, 0, 2)


def test_resume_refuses_another_sweeps_directory(tmp_path, client):
    one = load_spec(write(tmp_path, GRID.replace("[2.0, 2.5, 3.0]", "[2.0]")))
    run_sweep(one, tmp_path / "out", client=client, baseline=0)
    before = load(tmp_path / "out")
    for other in (GRID.replace('"circle"', '"infinity"'),  # another base
                  GRID.replace("duration = 0.05", "duration = 0.04"),  # other settings
                  GRID.replace('"trajectory.period"', "sampled_gain")):  # another axis
        two = load_spec(write(tmp_path, other.replace("[2.0, 2.5, 3.0]", "[3.0]"), "t.toml"))
        with pytest.raises(SweepError, match="--resume: .* holds another sweep"):
            run_sweep(two, tmp_path / "out", client=client, baseline=0, resume=True)
    pd.testing.assert_frame_equal(load(tmp_path / "out"), before)  # its results kept
    # the same sweep with an axis extended is no other sweep: its new cells run
    more = load_spec(write(tmp_path, GRID.replace("[2.0, 2.5, 3.0]", "[2.0, 3.0]")))
    rep = run_sweep(more, tmp_path / "out", client=client, baseline=0, resume=True)
    assert (rep["skipped"], rep["ran"]) == (2, 2)


@pytest.fixture(scope="module")
def one_axis_sweep(tmp_path_factory, client):
    """A finished one-cell-a-part sweep, run once for the damage cases (each damages a copy)."""
    base = tmp_path_factory.mktemp("damage")
    spec = load_spec(write(base, GRID.replace("[2.0, 2.5, 3.0]", "[2.0]")))
    full = run_sweep(spec, base / "out", client=client, chunk=1, baseline=0)
    return spec, base / "out", full


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty", "fifo", "no cell_id"])
def test_resume_runs_the_cells_of_a_damaged_part_again(tmp_path, client, one_axis_sweep,
                                                       damage):
    spec, finished, full = one_axis_sweep
    shutil.copytree(finished, tmp_path / "out")
    parts = sorted((tmp_path / "out" / "parts").glob("*.parquet"))
    victim = parts[0]
    if damage == "truncated":
        victim.write_bytes(victim.read_bytes()[:40])
    elif damage == "garbage":
        victim.write_bytes(b"\x00garbage" * 10)
    elif damage == "empty":
        victim.write_bytes(b"")
    elif damage == "fifo":
        victim.unlink()
        os.mkfifo(victim)  # opened, it would block the resume for ever
    else:
        pd.DataFrame({"x": [1.0]}).to_parquet(victim, engine="pyarrow")
    rep = run_sweep(spec, tmp_path / "out", client=client, chunk=1, baseline=0, resume=True)
    assert rep["damaged_parts"] == [victim.name]
    assert (rep["skipped"], rep["ran"], rep["done"]) == (full["done"] - 1, 1, full["done"])


# ---------------------------------------------------------------------- CLI on a running cluster
def test_cli_json_on_a_running_scheduler(tmp_path, client, capsys):
    spec = write(tmp_path, GRID.replace("[0.25, 0.3]", "[0.3]"))
    out = tmp_path / "o"
    code = cli.main(["sweep", str(spec), "--out", str(out), "--scheduler",
                     client.scheduler.address, "--baseline", "1", "--json"])
    cap = capsys.readouterr()
    assert code == 0, cap.err
    rep = json.loads(cap.out)  # stdout is exactly one JSON object
    for k in ("cells", "done", "failed", "skipped", "wall_s", "cells_per_s", "out"):
        assert k in rep
    assert (rep["cells"], rep["done"], rep["failed"], rep["skipped"]) == (3, 3, 0, 0)
    assert rep["cluster"] == client.scheduler.address
    assert "3/3 cells" in cap.err  # the progress bar
    assert len(load(out)) == 3


# ---------------------------------------------------------------------- resume and lost workers
def _interrupt_after(n_chunks: int):
    def progress(done, total, elapsed):
        progress.calls += 1
        if progress.calls >= n_chunks:
            raise KeyboardInterrupt

    progress.calls = 0
    return progress


def test_resume_after_interruption_matches_full_run(tmp_path, client):
    spec = load_spec(write(tmp_path, GRID.replace("[0.25, 0.3]", "[0.25, 0.3, 0.35]")))
    full = run_sweep(spec, tmp_path / "full", client=client, chunk=1, baseline=0)
    assert full["done"] == 9
    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path / "part", client=client, chunk=1, baseline=0,
                  progress=_interrupt_after(4))
    saved = load(tmp_path / "part")  # rows saved before the interruption
    assert 4 <= len(saved) < 9 and not (tmp_path / "part" / "results.parquet").exists()
    rep = run_sweep(spec, tmp_path / "part", client=client, chunk=1, baseline=0, resume=True)
    assert rep["skipped"] == len(saved) and rep["ran"] == 9 - len(saved)
    a, b = load(tmp_path / "full"), load(tmp_path / "part")
    pd.testing.assert_frame_equal(a.drop(columns=TIMING), b.drop(columns=TIMING),
                                  check_exact=False, rtol=1e-12, atol=0.0)


def test_killed_worker_loses_no_cell_and_counts_none_twice(tmp_path, client):
    # compare_exact: every tick also solved by daqp from Python, so each cell takes a while
    text = GRID.replace("duration = 0.05", "duration = 0.15\ncompare_exact = true").replace(
        "[0.25, 0.3]", "[0.25, 0.3, 0.35, 0.4]")
    spec = load_spec(write(tmp_path, text))
    killed = []

    def kill_one(done, total, elapsed):
        if killed:
            return
        busy = {w: ks for w, ks in client.processing().items() if ks}
        for nanny in client.cluster.workers.values():
            if nanny.worker_address in busy:
                killed.append(busy[nanny.worker_address])
                os.kill(nanny.process.process.pid, signal.SIGKILL)
                return

    rep = run_sweep(spec, tmp_path / "out", client=client, chunk=1, baseline=0,
                    progress=kill_one)
    assert killed and killed[0]  # a worker died while it held a cell
    df = load(tmp_path / "out")
    assert (rep["done"], rep["lost"], rep["failed"]) == (12, 0, 0)
    assert len(df) == 12 and df["cell_id"].is_unique
    assert set(df["cell_id"]) == {c.cell_id for c in spec.cells()}
    parts = pd.concat(pd.read_parquet(p) for p in (tmp_path / "out" / "parts").glob("*.parquet"))
    assert len(parts) == 12 and parts["cell_id"].is_unique  # every cell saved exactly once
    # the nanny restarts the worker; wait so later users of the cluster see two again
    deadline = time.time() + 30
    while len(client.scheduler_info()["workers"]) < 2 and time.time() < deadline:
        time.sleep(0.2)


class _FakeFuture:
    """A chunk's future as as_completed hands it over just after its worker died: Dask is
    recomputing it (status back to pending), or gave up on it."""

    def __init__(self, key, payload, gave_up):
        self.key, self.payload, self.gave_up, self.status = key, payload, gave_up, "pending"

    def result(self):
        from types import SimpleNamespace

        from distributed.scheduler import KilledWorker

        if self.gave_up:
            raise KilledWorker(self.key, SimpleNamespace(address="tcp://127.0.0.1:1"), 3)
        return [{"cell_id": cid, "status": "ok"} for cid, _, _ in self.payload]


def test_a_recomputed_chunk_is_read_and_a_given_up_one_is_lost_with_its_reason(
        tmp_path, monkeypatch):
    import distributed

    from stewart_dnn import sweep

    cells = [c for c in load_spec(write(tmp_path, GRID)).cells() if c.status == "pending"]
    assert len(cells) >= 4

    class Client:
        def __init__(self):
            self.futures, self.cancelled = [], []

        def submit(self, fn, payload, key, pure):
            self.futures.append(_FakeFuture(key, payload, gave_up=len(self.futures) == 2))
            return self.futures[-1]

        def cancel(self, futures):
            self.cancelled += futures

    monkeypatch.setattr(distributed, "as_completed", iter)
    cl = Client()
    rep = sweep_run.fan_out(cl, tmp_path / "out", cells, 1, None)
    assert (rep["ran"], rep["lost"]) == (len(cells) - 1, 1) and not cl.cancelled
    assert len(rep["lost_errors"]) == 1 and "KilledWorker" in rep["lost_errors"][0]
    saved = {r["cell_id"] for r in sweep.read_parts(tmp_path / "out")}
    lost = {cid for cid, _, _ in cl.futures[2].payload}
    assert saved == {c.cell_id for c in cells} - lost


# ---------------------------------------------------------------------- the batch engine
def test_chunk_runner_uses_the_batch_engine_and_equals_simulate(monkeypatch):
    sim = importlib.import_module("stewart_dnn.run")  # the module, not the function

    calls = []
    real = sim.simulate_batch

    def spy(scenarios, **kw):
        calls.append(len(scenarios))
        return real(scenarios, **kw)

    monkeypatch.setattr(sim, "simulate_batch", spy)
    base = Scenario.load("circle").with_overrides(mode="sampled", duration=0.05)
    scs = [base.with_overrides(eta=e, sampled_gain=k) for e, k in ((0.25, 50.0), (0.3, 20.0))]
    rows = run_chunk([(str(i), sc, False) for i, sc in enumerate(scs)])
    assert calls == [2]  # one batch call for the chunk
    for row, sc in zip(rows, scs, strict=True):
        direct = simulate(sc, compare_exact=False).metrics
        assert row["status"] == "ok"
        for k, v in direct.items():
            if k in TIMING:
                continue
            assert row[k] == pytest.approx(v, rel=0, abs=1e-9, nan_ok=True), k
    # a chunk the batch engine cannot take (exact solver) runs cell by cell
    rows = run_chunk([("x", base.with_overrides(solver="exact"), False)])
    assert calls == [2] and rows[0]["status"] == "ok"


# ---------------------------------------------------------------------- task gains as axes
SEAT = """
base = "motion_seat"
metrics = ["max_error_m", "max_orientation_error_deg"]
[set]
duration = 0.05
[axes]
"tasks[0].gain" = [5.0, 40.0]
"""


def test_a_sweep_over_a_task_gain_runs_each_cell_with_that_gain(tmp_path, client):
    spec = load_spec(write(tmp_path, SEAT))
    base = spec.base_scenario
    assert base.name == "motion_seat"
    cells = spec.cells()
    assert [c.scenario.tasks[0].gain for c in cells] == [5.0, 40.0]
    for c in cells:  # only K changed: K_R, the path and the offset are the base task's
        t, b = c.scenario.tasks[0], base.tasks[0]
        assert t.rotation_gain == b.rotation_gain and t.path is b.path
        np.testing.assert_array_equal(t.offset, b.offset)
    rep = run_sweep(spec, tmp_path / "out", client=client, baseline=0)
    assert (rep["cells"], rep["done"], rep["failed"]) == (2, 2, 0)
    df = load(tmp_path / "out").set_index("tasks[0].gain")
    for gain in (5.0, 40.0):
        from stewart_dnn.tasks import PoseTask

        b = base.tasks[0]
        sc = base.with_overrides(duration=0.05, tasks=(PoseTask(
            b.path, gain=gain, rotation_gain=b.rotation_gain, offset=b.offset),))
        direct = simulate(sc, compare_exact=False).metrics
        for key in ("max_error_m", "max_orientation_error_deg", "max_abs_tau"):
            assert df.loc[gain, key] == pytest.approx(direct[key], rel=1e-12), key
    assert df.loc[5.0, "max_error_m"] != df.loc[40.0, "max_error_m"]


@pytest.mark.parametrize("axes, match", [
    ('"tasks[0].spin" = [1.0]', "axes.tasks[0].spin: a pose task has no gain 'spin' "
     "(sweepable: tasks[0].gain, tasks[0].rotation_gain)"),
    ('"tasks[1].gain" = [1.0]', "axes.tasks[1].gain: the base scenario has 1 task(s)"),
    ('"tasks[0]" = [1.0]', "axes.tasks[0]: expected tasks[<i>].<gain>"),
    ('"tasks[0].gain" = [-1.0]', "axes.tasks[0].gain[0]"),
])
def test_bad_task_gain_axes_name_the_key(tmp_path, axes, match):
    with pytest.raises(SweepError, match=re.escape(match)):
        load_spec(write(tmp_path, 'base = "motion_seat"\n[axes]\n' + axes))


def test_a_sigma_axis_runs_the_penalty_network_at_each_sigma(tmp_path, client):
    # issue 20 item 3: a sweep maps the penalty method's accuracy against σ
    text = """
base = "circle"
[set]
mode = "sampled"
solver = "penalty"
duration = 0.03
compare_exact = true
[axes]
"solver.sigma" = [100.0, 10000.0]
"""
    spec = load_spec(write(tmp_path, text))
    cells = spec.cells()
    assert [c.scenario.solver_options for c in cells] == [{"sigma": 100.0}, {"sigma": 1e4}]
    run_sweep(spec, tmp_path / "out", client=client, baseline=0, figures=False)
    df = load(tmp_path / "out").sort_values("solver.sigma")
    assert df["solver.sigma"].tolist() == [100.0, 10000.0]
    assert (df["status"] == "ok").all()
    gap = df["max_gap_to_exact"].to_numpy()
    # the penalty law: the gap to daqp's optimum ∝ 1/σ (a factor of 100 here)
    assert 30 < gap[0] / gap[1] < 300
