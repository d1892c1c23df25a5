"""`stewart-dnn bench` on a tiny workload: every key docs/performance.md documents, sane
values."""

import json
from pathlib import Path

import numpy as np
import pytest

from stewart_dnn import cli
from stewart_dnn.bench import format_bench, run_bench


@pytest.mark.slow
def test_bench_reports_its_keys_and_the_network_matches_exact():
    r = run_bench(ticks=40, batch=(1, 3), batch_duration=0.02, cold=False, runs=2,
                  log=lambda msg: None)
    for key in ("median_us", "p99_us", "p99_work_us"):
        assert r["baseline"][key] > 0
    dnn = r["ticks_ours"]["dnn step_arrays"]
    for key in ("median_us", "p99_us", "p99_work_us", "ratio_median", "ratio_p99",
                "ratio_p99_work", "max_gap_to_exact"):
        assert np.isfinite(dnn[key]), key
    assert dnn["max_gap_to_exact"] <= 1e-8
    assert dnn["median_us"] <= dnn["p99_us"]
    assert r["ticks_ours"]["exact step"]["max_gap_to_exact"] == 0.0
    e = r["relaxed_ticks"]
    for key in ("feasible_median_us", "relaxed_median_us", "relaxed_p99_us",
                "first_relaxed_tick_us", "first_feasible_tick_us",
                "turning_infeasible_tick_us", "ratio_median", "ratio_first",
                "ratio_turning_infeasible"):
        assert e[key] > 0, key
    c = r["simulate_circle_2s"]
    assert c["times_real_time"] == 2.0 / c["wall_s"]
    rows = r["batch"]["rows"]
    assert [row["N"] for row in rows] == [1, 3]
    assert all(row["failed"] == 0 and row["platform_ticks_per_s"] > 0 for row in rows)
    text = format_bench(r)
    assert "(a) plain numpy + daqp" in text and "work p99" in text
    doc = (Path(__file__).parents[1] / "docs" / "performance.md").read_text()
    a = r["allocations_per_tick"]  # its values: test_engine
    g = r["slow_ticks"]
    assert g["budget_tick"]["max_iter"] == 5000 and g["budget_tick"]["us_per_step"] > 0
    assert g["locked_leg"]["leg0"]["ticks_at_budget"] == 0  # feasible: never out of steps
    keys = {*r, *r["baseline"], *dnn, *e, *c, *r["batch"], *rows[0], *a, *a["simulate"], *g,
            *g["budget_tick"], *g["locked_leg"], *g["locked_leg"]["leg0"]}
    keys -= {"scenario", "ticks", "wall_s", "failed", "extensions"}
    missing = sorted(k for k in keys if f"`{k}`" not in doc)
    assert not missing, f"bench keys not documented in docs/performance.md: {missing}"


@pytest.mark.slow
def test_bench_extensions_part_reports_each_path():
    from stewart_dnn.bench import extension_ticks
    from stewart_dnn.scenario import Scenario

    x = extension_ticks(Scenario.load("circle").with_overrides(eta=0.22), ticks=30, runs=1)
    compiled = {name: v["compiled"] for name, v in x.items() if isinstance(v, dict)}
    assert compiled == {"compiled_position": True, "user_task_python": False,
                        "user_limit_python": False, "user_limit_affine": True}
    for name, v in x.items():
        if isinstance(v, dict):
            assert v["max_gap_to_exact"] <= 1e-8, name
            assert v["median_us"] > 0 and v["ratio_median"] > 0, name
    assert x["compiled_position"]["ratio_median"] == 1.0
    doc = (Path(__file__).parents[1] / "docs" / "extending.md").read_text()
    keys = {*x, *x["user_task_python"]}
    missing = sorted(k for k in keys if f"`{k}`" not in doc)
    assert not missing, f"bench keys not documented in docs/extending.md: {missing}"


@pytest.mark.slow
def test_bench_cli_prints_one_json_object(capsys):
    assert cli.main(["bench", "--ticks", "100", "--batch", "2", "--runs", "1", "--no-cold",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["runs"] == 1 and out["ticks"] == 100


def test_slow_ticks_statistics_are_of_one_kind():
    # the max and the count over 1 ms are of the same per-tick medians (once the max was of
    # every sample and the count of medians: "max 1228 µs … 0 over 1 ms")
    from stewart_dnn.bench import format_slow_ticks, slow_ticks

    g = slow_ticks(runs=3, ticks=520)
    for v in g["locked_leg"].values():
        assert v["runs"] == 3
        assert v["median_us"] <= v["p99_us"] <= v["max_us"]
        assert (v["ticks_over_1ms"] > 0) == (v["max_us"] > 1000.0)
    text = "\n".join(format_slow_ticks(g))
    assert "a tick's median of 3 runs" in text


def test_bench_part_solvers_prints_every_solvers_tick_against_the_networks(capsys):
    import json

    from stewart_dnn.cli import main
    from stewart_dnn.solvers import NEURAL

    assert main(["bench", "--part", "solvers", "--ticks", "100", "--runs", "1", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)["solvers"]
    rows = out["solvers"]
    assert set(rows) == {"dnn", *NEURAL, "exact", "pinv"}
    assert rows["dnn"]["ratio_median"] == 1.0  # the ratios are to the network's own median
    for row in rows.values():
        assert np.isfinite(row["median_us"]) and row["median_us"] > 0
