"""``stewart-dnn compare``: the measured Table I (eq 33 pure and polished, each network's
share of ticks at rest), the σ and stability studies, the verdicts (issues 20, 28)."""

import json

import numpy as np
import pytest

from stewart_dnn.cli import main
from stewart_dnn.compare import (
    SAMPLED,
    TIGHT_ETA,
    format_network_steps,
    markdown,
    network_steps,
    sliding_mode_run,
    verdicts,
)
from stewart_dnn.compare.flops import kkt, step_flops, tick_flops
from stewart_dnn.compare.solvers_doc import (
    BEGIN,
    measured_section,
    rewrite_solvers_doc,
    solvers_data,
    solvers_tables,
)
from stewart_dnn.compare.study import stability_limit
from stewart_dnn.scenario import Scenario
from stewart_dnn.solvers import NEURAL


def test_compare_quick_writes_its_table_and_verdicts(tmp_path, capsys):
    doc = tmp_path / "compare.md"
    out = tmp_path / "out"
    assert main(["compare", "--quick", "--scenarios", "circle", "--out", str(out),
                 "--doc", str(doc)]) == 0
    text = doc.read_text()
    assert (tmp_path / "compare-kkt.png").stat().st_size > 0
    assert "![KKT residual against steps](compare-kkt.png)" in text
    r = json.loads((out / "compare.json").read_text())
    # every method, sampled, on the circle and the tight circle; eq (33) pure and polished
    sampled = [(x["method"], x.get("polish"), x["eta"]) for x in r["rows"]
               if x["mode"] == "sampled"]
    want = [(s, p, eta) for eta in (0.25, TIGHT_ETA) for s in SAMPLED
            for p in ((False, True) if s == "dnn" else (None,))]
    assert sorted(sampled, key=str) == sorted(want, key=str)
    for x in r["rows"]:
        assert x["mode"] in ("sampled", "continuous") and "method" in x
        assert ("polish" in x) == (x["method"] == "dnn")
        if x["mode"] == "sampled" and x["method"] in ("dnn", *NEURAL):
            assert 0.0 <= x["rest_fraction"] <= 1.0 and "max_gap_tau_at_rest" in x
            # the flops of the mean tick, from the algorithm and the QP's sizes
            assert x["flops_per_tick"] == tick_flops(x["method"], x["m"], x["k"],
                                                     x["mean_iterations"]) > 0
        if x["mode"] == "sampled" and x["method"] == "exact":
            assert x["flops_per_tick"] is None
    rows = {(x["method"], x["mode"], x["eta"], x.get("polish")): x for x in r["rows"]}
    assert all(x["polish"] is False for x in r["rows"]
               if x["method"] == "dnn" and x["mode"] == "continuous")
    pure = rows["dnn", "sampled", TIGHT_ETA, False]
    polished = rows["dnn", "sampled", TIGHT_ETA, True]
    # a row labelled pure runs eq (33) alone: the polish would find the rest point at once
    assert polished["max_gap_tau"] < 1e-12 and pure["max_gap_tau"] > 1e-9
    assert pure["mean_iterations"] > 10 * polished["mean_iterations"]
    assert pure["rest_fraction"] < 1.0 and pure["max_gap_tau_at_rest"] < 1e-8
    assert polished["tau_over_eta"] <= 1 + 1e-9
    assert rows["pinv", "sampled", TIGHT_ETA, None]["tau_over_eta"] > 1.01
    assert rows["penalty", "sampled", TIGHT_ETA, None]["max_gap_tau"] > 1e-6
    sig = r["sigma"]
    assert -1.2 <= sig["gap_exponent"] <= -0.8 and -1.05 <= sig["step_exponent"] <= -0.95
    gaps = [x["gap_tau"] for x in sig["rows"]]
    assert all(b < a for a, b in zip(gaps, gaps[1:], strict=False))
    assert all(x["steps_from_rest"] > 0 for x in sig["rows"])
    # from the previous tick's rest point each decade of accuracy costs a decade of steps
    assert 0.8 <= sig["steps_exponent_from_previous"] <= 1.2
    stab = r["stability"]["networks"]
    assert list(stab) == ["dnn", *NEURAL]
    for x in stab.values():
        assert x["default_step"] < x["limit"] and x["step"] == 0.5 * x["limit"]
    for v in r["verdicts"]:
        assert v["holds"] in (True, False, None) and v["claim"] and "values" in v
        assert all(0 <= i < len(r["rows"]) for i in v["rows"])
    claims = {v["claim"].split(":")[0]: v["holds"] for v in r["verdicts"]}
    assert claims["Sec. IV"] is True
    decade = [v for v in r["verdicts"] if "decade" in v["claim"]][0]
    assert decade["holds"] is True
    for x in r["learned"]:
        assert "not simulated" in text and x["method"] in text
    assert "| claim | measured | rows | holds | verdict |" in text
    assert text == (out / "compare.md").read_text().replace("kkt.png", "compare-kkt.png")
    assert "equal_steps" not in r  # an option: the default run has none
    assert "# The paper's comparisons, measured" in capsys.readouterr().out


def test_sliding_mode_tracks_but_ignores_the_speed_bound():
    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.1)
    s = sliding_mode_run(sc)
    assert np.max(np.linalg.norm(s["error"], axis=1)) < 1e-5
    assert np.max(np.abs(s["tau"])) > 1.01 * TIGHT_ETA  # Table I: no compliance


def _fake(pen_gap, exponent, rest=1.0):
    row = {"mode": "sampled", "eta": TIGHT_ETA, "max_gap_tau": 1e-15, "tau_over_eta": 1.0,
           "max_rel_objective_gap": 1e-15, "max_error_m": 1e-5, "mean_iterations": 10.0,
           "max_iterations": 10, "us_per_tick": 1.0, "training": "none", "scenario": "circle",
           "ode_evaluations": 1}
    rows = [{**row, "method": s} for s in SAMPLED]
    rows.insert(0, {**rows[0], "polish": False})
    rows[1]["polish"] = True
    rows += [{**row, "mode": "continuous", "method": "dnn", "polish": False},
             {**row, "mode": "continuous", "method": "kennedy_chua", "max_gap_tau": pen_gap}]
    for x in rows:
        if x["mode"] == "sampled" and x["method"] in ("dnn", *NEURAL):
            at = rest if x["method"] in ("penalty", "kennedy_chua") else 1.0
            x.update(rest_fraction=at, rest_ticks=int(100 * at), tau_over_eta_at_rest=1.0,
                     max_gap_tau_at_rest=x["max_gap_tau"] if at else None)
        if x["method"] in ("penalty", "kennedy_chua"):
            x["max_gap_tau"] = pen_gap
            if x.get("rest_ticks"):
                x["max_gap_tau_at_rest"] = pen_gap
    sig = {"rows": [{"sigma": 1e4, "gap_tau": pen_gap, "step_phi": 1e-5, "step_s": 1e-7,
                     "rel_objective_gap": pen_gap, "violation": pen_gap, "steps": 1,
                     "status": "approximate", "steps_from_rest": 1,
                     "status_from_rest": "approximate"}],
           "gap_exponent": exponent, "step_exponent": -1.0, "dnn_gap_tau": 0.0,
           "steps_exponent_from_rest": None, "steps_exponent_warm": None, "max_iter": 10}
    conv = {"state_sizes": {"dnn": 21, "lvi": 33, "sdnn": 12, "penalty": 12,
                            "kennedy_chua": 12}, "m": 3, "k": 12,
            "curves": {"dnn": {"steps": [1], "kkt": [1.0]}}}
    return {"rows": rows, "sigma": sig, "convergence": conv, "learned": [], "quick": True,
            "wall_s": 0.0}


def _by_claim(vs):
    return {v["claim"]: v for v in vs}


def test_verdicts_follow_the_numbers():
    good = verdicts(_fake(1e-4, -1.0))
    assert good[0]["claim"].startswith("Sec. IV") and good[0]["holds"] is True
    kc = [v for v in good if "Kennedy–Chua" in v["claim"]]
    assert [v["holds"] for v in kc] == [True, True]  # at rest; continuous
    # a penalty network as exact as the dual network: the claims against it fail
    bad = verdicts(_fake(1e-15, -1.0))
    assert bad[0]["holds"] is False and bad[1]["holds"] is False
    r = _fake(1e-4, -1.0)
    r["verdicts"] = verdicts(r)
    assert "**holds**" in markdown(r)


def test_a_verdict_never_rests_on_a_row_not_at_rest():
    # Kennedy–Chua out of steps on every tick, the σ study short of its gain: not decided
    r = _fake(1e-4, -1.0, rest=0.0)
    v = [x for x in verdicts(r) if "Kennedy–Chua" in x["claim"]][0]
    assert v["holds"] is None and v["verdict"].startswith("not decided")
    assert all(r["rows"][i].get("rest_ticks", 0) > 0 for i in v["rows"])
    # eq (33) pure out of steps everywhere: its optimality at rest is not decided either
    r = _fake(1e-4, -1.0)
    for x in r["rows"]:
        if x["method"] == "dnn" and x.get("polish") is False and x["mode"] == "sampled":
            x.update(rest_fraction=0.0, rest_ticks=0, max_gap_tau_at_rest=None)
    opt = [x for x in verdicts(r) if x["claim"].endswith("optimality yes (sampled, at rest)")]
    assert opt[0]["holds"] is None


def test_stability_limit_finds_the_euler_limit_of_a_linear_network():
    # ẏ = −λ (y − 1): forward Euler is stable exactly for steps below 2/λ
    lam = 7.0

    def run(s, steps, tol):
        y = np.zeros(1)
        with np.errstate(over="ignore", invalid="ignore"):
            for _ in range(steps):
                y = y - s * lam * (y - 1.0)
        return y, steps, 0.0

    limit = stability_limit(run, 0.1)
    assert 0.98 * 2 / lam <= limit <= 2 / lam * 1.001


def test_network_steps_times_every_network_over_all_its_steps():
    # the kernel-only cost: each network's compiled run takes every step asked for (an
    # unreachable tolerance), so µs per step divides a whole run; dnn is the ratios' base
    b = network_steps(steps=50, runs=1)
    nets = b["networks"]
    assert list(nets) == ["dnn", "penalty", "kennedy_chua", "lvi", "sdnn"]
    assert {k: v["steps_taken"] for k, v in nets.items()} == dict.fromkeys(nets, 50.0)
    assert [int(v["neurons"]) for v in nets.values()] == [21, 12, 12, 33, 12]
    assert all(np.isfinite(v["us_per_step"]) and v["us_per_step"] > 0 for v in nets.values())
    assert nets["dnn"]["ratio"] == 1.0
    text = format_network_steps(b)
    assert all(name in text for name in nets) and "kernel only" in text


# ------------------------------------------------------------------ flops a tick
def test_the_flops_of_a_dual_network_tick_against_a_hand_count():
    # m = 1 task row, k = 2 limit rows: n = 9 neurons, the free block 7, the step's matrix 9
    m, k = 1, 2
    # eq (24)'s residuals: (24a) 3·36 + A1ᵀλ1 72 + A2ᵀλ2 12; (24b) Λ2τ 72 + Bᵀμ 24;
    # (24c) A1π̇ 72; (24d) A2π̇ 12 + λ2/ρ 2; (23d) Bτ 24; μ·(Bτ − b) 2
    assert kkt(m, k) == 108 + 72 + 12 + 72 + 24 + 72 + 12 + 2 + 24 + 2 == 400
    # a step of eq (44): M x + c, 81 multiply-adds; x − y, v − x, s·(), x += : 4 × 9
    assert step_flops("dnn", m, k) == 2 * 81 + 4 * 9 == 198
    # the tick's set-up: Z1 = U W1ᵀ, G and Z1ᵀZ1 (21 multiply-adds a free row each), the
    # free block of M (28 entries of 6 multiply-adds, added to the constant part), Z1ᵀW2
    # (36 of 6), c (6 + 1 rows of 6, and α), two power steps on the 9-square M (81
    # multiply-adds and 4 · 9 each), the Cholesky test (9³/3)
    setup = 3 * 42 * 7 + 28 * 12 + 28 + 36 * 12 + (72 + 12 + 1) + 2 * (162 + 36) + 243
    check = 2 * 6 * 9 + 72 + 400  # π̇ = G x, τ = A1 π̇, eq (24)
    assert setup == 2402
    assert tick_flops("dnn", m, k, 0) == setup + check  # the first check alone
    assert tick_flops("dnn", m, k, 20) == setup + 20 * 198 + 3 * check == 8102
    # the penalty network's gradient: 9 residuals (12 each) and their σ-scaling, Λ1(π̇ − π̇_r)
    # 108, A1ᵀ 72, A2ᵀ 12, Λ2τ 72, Bᵀ 24; a step adds z ← z − s g (24)
    assert step_flops("penalty", m, k) == 9 * 12 + 9 + 108 + 72 + 12 + 72 + 24 + 24 == 429
    assert step_flops("sdnn", m, k) == 2 * 4 + 4 * 2  # Ms u + qs; w, out, the step
    assert tick_flops("exact", m, k) is None
    for method in ("dnn", "penalty", "kennedy_chua", "lvi", "sdnn"):
        per = tick_flops(method, 3, 12, 110) - tick_flops(method, 3, 12, 100)
        assert per >= 10 * step_flops(method, 3, 12)  # each step, and the checks between


def test_a_flop_count_needs_a_known_method_and_a_count_of_steps():
    with pytest.raises(ValueError, match="method: expected one of exact, dnn"):
        tick_flops("newton", 3, 12)
    with pytest.raises(ValueError, match="steps"):
        tick_flops("dnn", 3, 12, float("nan"))


# ------------------------------------------------- docs/neural-solvers.md's tables
def _page():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "docs"
    return (root / "neural-solvers.md").read_text(), json.loads(
        (root / "neural-solvers.json").read_text())


def test_the_solvers_page_tables_are_what_the_generator_prints_for_its_data():
    text, data = _page()
    assert measured_section(text) == solvers_tables(data)
    assert solvers_data(data) == data  # the saved part is all the page reads
    # the flops a tick the page quotes are the count's at each row's mean steps
    for x in data["rows"]:
        if x["mode"] == "sampled":
            assert x["flops_per_tick"] == tick_flops(x["method"], x["m"], x["k"],
                                                     x["mean_iterations"])


def test_compare_from_a_saved_run_rewrites_the_measured_section_only(tmp_path, capsys):
    text, data = _page()
    saved = tmp_path / "run.json"
    saved.write_text(json.dumps(data))
    page = tmp_path / "page.md"
    page.write_text("# prose kept\n\n" + BEGIN + "\nstale numbers\n<!-- end of measured -->\n"
                    "tail kept\n")
    assert main(["compare", "--from", str(saved), "--solvers-doc", str(page)]) == 0
    out = page.read_text()
    assert out.startswith("# prose kept\n\n") and out.endswith("\ntail kept\n")
    assert measured_section(out) == measured_section(text)
    assert json.loads((tmp_path / "page.json").read_text()) == data
    # a page without the section, or a saved part where a whole run is needed: exit 2
    page.write_text("# no section\n")
    assert main(["compare", "--from", str(saved), "--solvers-doc", str(page)]) == 2
    assert "no measured section" in capsys.readouterr().err
    assert main(["compare", "--from", str(saved), "--doc", str(tmp_path / "c.md")]) == 2
    assert "not a saved compare run (no 'learned'" in capsys.readouterr().err
    with pytest.raises(ValueError, match="no measured section"):
        rewrite_solvers_doc("nothing", data)


# ------------------------------------------------------- equal steps in the loop
def test_an_equal_step_run_at_scale_one_is_the_compiled_loop_bit_for_bit():
    from stewart_dnn.compare.equal_steps import equal_step_run
    from stewart_dnn.run import simulate

    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.02)  # continuous
    for method in NEURAL:
        s = equal_step_run(sc, method, 1.0)
        se = simulate(sc, mode="sampled", solver=method, compare_exact=False).series
        np.testing.assert_array_equal(se["tau"], s["command"], err_msg=method)
        np.testing.assert_array_equal(se["tau_solver"], s["tau"], err_msg=method)
        np.testing.assert_array_equal(se["iterations"], s["iterations"], err_msg=method)
    # eq (33): the compiled tick brackets λ_max (a step ≤ 1e-4 shorter), the Python one
    # solves for it: the same rest points, to the stopping rule's tolerance
    s = equal_step_run(sc, "dnn", 1.0)
    se = simulate(sc.with_overrides(polish=False), mode="sampled", compare_exact=False).series
    np.testing.assert_allclose(se["tau_solver"], s["tau"], rtol=0, atol=1e-7)


def test_a_larger_step_share_takes_fewer_steps_and_bad_ones_are_refused():
    from stewart_dnn.compare.equal_steps import equal_step_run, step_scales

    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.02, mode="sampled")
    one, two = (equal_step_run(sc, "dnn", f) for f in (1.0, 2.0))
    assert np.sum(two["iterations"]) < 0.9 * np.sum(one["iterations"])
    stab = {"fraction": 0.5, "networks": {"dnn": {"limit": 0.3, "default_step": 0.15},
                                          "lvi": {"limit": float("inf"), "default_step": 1}}}
    assert step_scales(stab) == {"dnn": 0.5 * 0.3 / 0.15, "lvi": 1.0}
    with pytest.raises(ValueError, match="method: expected one of dnn, penalty"):
        equal_step_run(sc, "exact", 1.0)
    with pytest.raises(ValueError, match="scale: expected a positive number"):
        equal_step_run(sc, "lvi", 0.0)


def test_equal_step_rows_are_measured_and_reported():
    from stewart_dnn.compare.equal_steps import EQUAL_STEP_METHODS, equal_step_rows

    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.005, mode="sampled")
    stab = {"fraction": 0.5, "networks": {m: {"limit": 2.0, "default_step": 1.0}
                                          for m in EQUAL_STEP_METHODS}}
    eq = equal_step_rows([sc], stab, lambda msg: None)
    assert [x["method"] for x in eq["rows"]] == list(EQUAL_STEP_METHODS)
    for x in eq["rows"]:
        assert x["step_scale"] == 1.0 and 0.0 <= x["rest_fraction"] <= 1.0
        assert x["flops_per_tick"] == tick_flops(x["method"], 3, 12, x["mean_iterations"])
    r = _fake(1e-4, -1.0)
    r["verdicts"] = verdicts(r)
    assert "Equal steps in the loop" not in markdown(r)  # the option's rows only
    r["equal_steps"] = eq
    assert "Equal steps in the loop" in markdown(r) and "| 1.000 |" in markdown(r)


def test_a_network_that_diverges_at_its_equal_step_is_a_failed_row():
    from stewart_dnn.compare.equal_steps import EQUAL_STEP_METHODS, equal_step_rows

    sc = Scenario.load("circle").with_overrides(eta=TIGHT_ETA, duration=0.005, mode="sampled")
    stab = {"fraction": 0.5, "networks": {m: {"limit": 200.0, "default_step": 1.0}
                                          for m in EQUAL_STEP_METHODS}}
    with np.errstate(all="ignore"):
        eq = equal_step_rows([sc], stab, lambda msg: None)
    assert all(x["status"] == "failed" and x["message"] for x in eq["rows"])
    r = _fake(1e-4, -1.0)
    r["equal_steps"] = eq
    r["verdicts"] = verdicts(r)
    assert "**the run failed: " in markdown(r)
