import json
import subprocess
import sys

import pytest

from stewart_dnn import cli


def run(*args):
    return subprocess.run([sys.executable, "-m", "stewart_dnn", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_help_and_version():
    p = run("--help")
    assert p.returncode == 0 and "simulate" in p.stdout and "reproduce" in p.stdout
    p = run("--version")
    assert p.returncode == 0 and p.stdout.startswith("stewart-dnn ")


@pytest.mark.slow
def test_simulate_json_prints_one_object():
    p = run("simulate", "circle", "--mode", "sampled", "--duration", "0.05", "--json")
    assert p.returncode == 0, p.stderr
    obj = json.loads(p.stdout)  # exactly one JSON document, nothing else on stdout
    assert obj["scenario"] == "circle" and obj["mode"] == "sampled"
    assert obj["metrics"]["max_bound_violation"] == 0.0


@pytest.mark.slow
def test_simulate_out_writes_series_metrics_figures(tmp_path, capsys):
    assert cli.main(["simulate", "square", "--mode", "sampled", "--duration", "0.05",
                     "--out", str(tmp_path / "o")]) == 0
    names = {p.name for p in (tmp_path / "o").iterdir()}
    assert {"series.npz", "series.csv", "metrics.json", "tracking.png", "states.png",
            "network.png"} <= names


@pytest.mark.slow
@pytest.mark.parametrize("args, match", [
    (["simulate", "circle", "--gain", "-1"], "--gain"),
    (["simulate", "circle", "--mode", "fast"], "--mode"),
    (["simulate", "circle", "--eta", "nan"], "--eta"),
    (["simulate", "nowhere.toml"], "no such scenario"),
    (["simulate", "circle", "--solver", "exact"], "continuous mode"),
    (["bogus"], "invalid choice"),
])
def test_bad_arguments_exit_2_with_one_line(args, match):
    p = run(*args)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert match in lines[-1]
    assert "Traceback" not in p.stderr


def test_bad_scenario_file_rejected_before_computation(tmp_path, monkeypatch):
    from importlib import resources

    text = resources.files("stewart_dnn.scenarios").joinpath("circle.toml").read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("eta = 0.25", "eta = -0.25"))
    called = []
    import importlib

    # the module, not the function re-exported under the same name by the package
    sim = importlib.import_module("stewart_dnn.simulate")

    monkeypatch.setattr(sim, "simulate", lambda *a, **k: called.append(1))
    assert cli.main(["simulate", str(bad)]) == 2
    assert not called


def test_ik_then_fk_round_trip(capsys):
    assert cli.main(["ik", "--position", "0.01", "0.02", "1.03", "--euler-deg", "1", "2",
                     "3"]) == 0
    lengths = json.loads(capsys.readouterr().out)["leg_lengths_m"]
    assert cli.main(["fk", *map(str, lengths)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["position_m"] == pytest.approx([0.01, 0.02, 1.03], abs=1e-10)
    assert out["euler_paper_deg"] == pytest.approx([1, 2, 3], abs=1e-8)
    assert cli.main(["fk", "0.5", "3", "0.5", "3", "0.5", "3"]) == 2  # unreachable
