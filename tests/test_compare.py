"""``stewart-dnn compare``: the measured Table I (eq 33 pure and polished, each network's
share of ticks at rest), the σ and stability studies, the verdicts (issues 20, 28)."""

import json

import numpy as np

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
