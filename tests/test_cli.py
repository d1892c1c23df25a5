import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from importlib.resources import files

import numpy as np
import pytest

from stewart_dnn import cli

from .conftest import imported_by


def run(*args):
    return subprocess.run([sys.executable, "-m", "stewart_dnn", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.mark.slow
def test_help_and_version():
    p = run("--help")
    assert p.returncode == 0 and "simulate" in p.stdout and "reproduce" in p.stdout
    p = run("--version")
    assert p.returncode == 0 and p.stdout.startswith("stewart-dnn ")


@pytest.mark.parametrize("argv", [["--version"], ["--help"], [], ["simulate", "--help"],
                                  ["workspace", "--help"], ["ik", "--help"],
                                  ["bench", "--help"], ["live", "--help"],
                                  ["geometry", "--help"]])
def test_version_and_help_import_no_numpy_scipy_numba_matplotlib(argv):
    # counted, not timed: what start-up costs is what it imports
    assert imported_by(*argv) == (0, [])


def test_the_lazy_package_exports_every_name():
    # the re-exports load on first use, each from the module that defines it
    code = ("import importlib, inspect, sys, stewart_dnn\n"
            "assert 'numpy' not in sys.modules\n"
            "mod = importlib.import_module('stewart_dnn.run')\n"
            "from stewart_dnn import simulate\n"
            "assert inspect.isfunction(simulate) and simulate is mod.simulate\n"
            "assert stewart_dnn.simulate is simulate and stewart_dnn.Controller.__name__\n"
            "print(sorted(set(stewart_dnn.__all__) - set(dir(stewart_dnn))))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["[]"]


def test_a_command_imports_its_heavy_dependencies_when_it_runs():
    rc, heavy = imported_by("ik")
    assert rc == 0 and "numpy" in heavy and "numba" in heavy
    assert "matplotlib" not in heavy  # ik draws nothing


def test_compile_stage_choices_are_the_warmup_stages(capsys):
    from stewart_dnn.warmup import STAGES

    with pytest.raises(SystemExit):
        cli.main(["compile", "--help"])
    out = re.sub(r"-\s+", "-", capsys.readouterr().out)  # help wraps after a hyphen
    assert all(s.slug in out for s in STAGES)  # read when the help is printed
    with pytest.raises(SystemExit) as exc:
        cli.main(["compile", "--stage", "no such stage"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'no such stage'" in err
    assert all(repr(s.slug) in err for s in STAGES)  # names a shell takes as they are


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
    sim = importlib.import_module("stewart_dnn.run")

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


# ---------------------------------------------------------------------- outputs, interrupts
def _start(*args):
    """A CLI subprocess whose stderr is read line by line."""
    return subprocess.Popen([sys.executable, "-m", "stewart_dnn", *args], text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def _wait_for_progress(p, timeout=300.0):
    """Block until the process has printed a progress line (it is computing), or fail."""
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(p.stderr.readline, "")),
                              daemon=True)
    reader.start()
    deadline = time.monotonic() + timeout  # a bound on waiting, not an assertion on speed
    while time.monotonic() < deadline:
        if any(" %" in line for line in lines):
            return lines, reader
        if p.poll() is not None:
            break
        time.sleep(0.05)
    p.kill()
    pytest.fail(f"no progress line from {p.args}: {''.join(lines)}")


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_simulate_keeps_the_samples_reached(tmp_path, sig):
    d = tmp_path / "d"
    # 200 s of the continuous circle take ~2 s here: long enough to be stopped midway
    p = _start("simulate", "circle", "--duration", "200", "--out", str(d), "--progress")
    lines, reader = _wait_for_progress(p)
    p.send_signal(sig)
    assert p.wait(timeout=300) == 130
    reader.join(timeout=60)
    err = "".join(lines)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert "stewart-dnn: interrupted at t = " in err and f"to {d} (status" in err
    summary = json.loads((d / "metrics.json").read_text())
    assert summary["status"] == "interrupted" and "sample" in summary["message"]
    n = summary["metrics"]["samples"]
    assert 0 < n < 200001
    with np.load(d / "series.npz") as z:
        assert len(z["t"]) == n and z["p"].shape == (n, 3)
    assert len((d / "series.csv").read_text().splitlines()) == n + 1  # header + rows
    assert not [f for f in d.iterdir() if f.name.startswith(".")]  # no lock, no partial


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_costly_compiled_run_is_stopped_by_a_signal_midway(tmp_path, sig):
    # issue 27: tol = 1e-300, max_iter = 10⁶ spends every tick's whole budget, and the
    # signal was seen only after a chunk of 2¹⁴ ticks (the whole run here). Counted, not
    # timed: the run stops before its last tick and keeps the ticks it reached.
    text = (files("stewart_dnn.scenarios") / "circle.toml").read_text()
    text = text.replace("tol = 1e-9 ", "tol = 1e-300 ").replace("max_iter = 5000 ",
                                                                 "max_iter = 1000000 ")
    src = tmp_path / "costly.toml"
    src.write_text(text)
    d = tmp_path / "d"
    p = _start("simulate", str(src), "--mode", "sampled", "--duration", "0.2",
               "--compare-exact", "off", "--out", str(d), "--progress")
    lines, reader = _wait_for_progress(p)
    p.send_signal(sig)
    assert p.wait(timeout=300) == 130  # a hang guard, not a measure of speed
    reader.join(timeout=60)
    err = "".join(lines)
    assert "Traceback" not in err and "stewart-dnn: interrupted at t = " in err
    summary = json.loads((d / "metrics.json").read_text())
    assert summary["status"] == "interrupted"
    n = summary["metrics"]["samples"]
    assert 0 < n < 201
    assert summary["metrics"]["max_iterations"] == 1_000_000  # the costly ticks it ran


@pytest.mark.slow
def test_second_simulate_into_a_locked_out_is_refused(tmp_path):
    from stewart_dnn.outputs import lock_directory

    d = tmp_path / "d"
    d.mkdir()
    with lock_directory(d, command="stewart-dnn simulate circle --out d"):
        p = run("simulate", "circle", "--duration", "0.1", "--out", str(d))
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip() == (f"stewart-dnn: error: --out {d}: being written by pid "
                                f"{os.getpid()} (stewart-dnn simulate circle --out d); wait "
                                "for it to finish, or write elsewhere")
    assert list(d.iterdir()) == []  # the refused writer wrote nothing


@pytest.mark.slow
def test_two_concurrent_simulate_into_one_out(tmp_path):
    d = tmp_path / "d"
    # the Python-ticked exact solver: slow enough to still be running when the second starts
    first = _start("simulate", "circle", "--mode", "sampled", "--solver", "exact",
                   "--duration", "20", "--out", str(d), "--progress")
    lines, reader = _wait_for_progress(first)
    second = run("simulate", "infinity", "--duration", "0.1", "--out", str(d))
    first.send_signal(signal.SIGINT)  # no need to wait for all of it
    assert first.wait(timeout=300) == 130
    reader.join(timeout=60)
    assert second.returncode == 2
    assert f"--out {d}: being written by pid {first.pid} (stewart-dnn simulate circle " \
        f"--mode sampled --solver exact --duration 20 --out {d} --progress)" in second.stderr
    summary = json.loads((d / "metrics.json").read_text())  # the first's files, intact
    assert summary["scenario"] == "circle" and summary["solver"] == "exact"
    with np.load(d / "series.npz") as z:
        assert len(z["t"]) == summary["metrics"]["samples"] > 0


def test_existing_nonempty_out_needs_overwrite(tmp_path, capsys):
    d = tmp_path / "d"
    d.mkdir()
    (d / "notes.txt").write_text("mine")
    called = []
    import importlib

    sim = importlib.import_module("stewart_dnn.run")
    orig = sim.simulate
    try:
        sim.simulate = lambda *a, **k: called.append(1)
        assert cli.main(["simulate", "circle", "--out", str(d)]) == 2
    finally:
        sim.simulate = orig
    assert not called
    err = capsys.readouterr().err
    assert err.strip() == (f"stewart-dnn: error: --out {d}: exists and is not empty; add "
                           "--overwrite to replace its files, or choose another directory")
    assert cli.main(["simulate", "circle", "--mode", "sampled", "--duration", "0.02",
                     "--out", str(d), "--overwrite"]) == 0
    assert (d / "notes.txt").read_text() == "mine" and (d / "metrics.json").exists()


@pytest.mark.parametrize("args, flag", [
    (["simulate", "circle", "--out", ""], "--out"),
    (["simulate", "circle", "--animate", ""], "--animate"),
    (["animate", "x", "-o", ""], "-o/--output"),
    (["reproduce", "--out", ""], "--out"),
    (["reproduce", "--readme", ""], "--readme"),
    (["workspace", "--box", "0", "0", "0", "0", "1", "1", "--out", ""], "--out"),
    (["sweep", "gains", "--out", ""], "--out"),
    (["ik", "--geometry", ""], "--geometry"),
])
def test_empty_paths_exit_2_naming_the_option(args, flag, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(args)
    assert exc.value.code == 2
    assert f"error: argument {flag}: expected a path, got ''" in capsys.readouterr().err


def test_os_errors_are_said_in_words(tmp_path, capsys):
    long = tmp_path / ("a" * 300)
    assert cli.main(["simulate", "circle", "--out", str(long)]) == 2
    err = capsys.readouterr().err
    assert "Errno" not in err and err.rstrip().endswith("the name is too long for the file "
                                                       "system)")
    (tmp_path / "f").write_text("x")
    assert cli.main(["workspace", "--box", "0", "0", "0", "0", "1", "1", "--n", "2",
                     "--out", str(tmp_path / "f" / "w")]) == 2
    err = capsys.readouterr().err
    assert "Errno" not in err and "a part of the path is a file, not a directory" in err


@pytest.mark.slow
def test_second_sweep_into_a_locked_out_is_refused(tmp_path):
    from stewart_dnn.outputs import lock_directory

    d = tmp_path / "d"
    d.mkdir()
    with lock_directory(d, command="stewart-dnn sweep gains --out d"):
        p = run("sweep", "gains", "--out", str(d), "--workers", "1", "--baseline", "0")
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert f"--out {d}: being written by pid {os.getpid()} (stewart-dnn sweep gains --out d)" \
        in p.stderr
    assert list(d.iterdir()) == []


def test_sweep_into_a_directory_with_files_needs_resume(tmp_path, capsys):
    (tmp_path / "x.txt").write_text("x")
    assert cli.main(["sweep", "gains", "--out", str(tmp_path), "--baseline", "0"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"stewart-dnn: error: --out {tmp_path}: exists and is not empty; add --resume to "
        "continue the sweep in it, or choose another directory")


@pytest.mark.slow
def test_ctrl_c_of_a_sweep_prints_no_worker_tracebacks(tmp_path):
    """A terminal's Ctrl-C goes to the whole process group, Dask's workers included."""
    p = subprocess.Popen([sys.executable, "-m", "stewart_dnn", "sweep", "feasibility", "--out",
                          str(tmp_path / "s"), "--workers", "2", "--baseline", "0"],
                         text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         start_new_session=True)
    lines = []
    reader = threading.Thread(target=lambda: lines.extend(iter(p.stderr.readline, "")),
                              daemon=True)
    reader.start()
    deadline = time.monotonic() + 600  # a bound on waiting, not an assertion on speed
    while not any(" cells " in line for line in lines) and p.poll() is None:
        assert time.monotonic() < deadline, "".join(lines)
        time.sleep(0.05)
    os.killpg(p.pid, signal.SIGINT)
    assert p.wait(timeout=300) == 130
    reader.join(timeout=60)
    err = "".join(lines)
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    assert err.rstrip().endswith(f"interrupted: finished cells are saved in {tmp_path / 's'}"
                                 "/parts; run again with --resume to continue")


# ---------------------------------------------------------------- the first hour (issue 30)
def test_ik_on_the_hobby_rig_defaults_to_its_home_pose():
    # the paper's (0, 0, 1) m is out of reach of a 12 cm rig: the default is the rig's home
    p = run("ik", "--geometry", "hobby")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["position_m"][2] == pytest.approx(0.1165473489694766)
    assert out["within_range"] and out["outside_range"] == []
    assert np.allclose(out["servo_angles_deg"], 0.0, atol=1e-9)  # horns level at home
    assert json.loads(run("ik", "--geometry", "hobby", "--json").stdout) == out


def test_analyze_on_a_rotary_rig_speaks_rad_per_s_at_its_own_bound():
    from stewart_dnn.actuation import HOBBY_SERVO_SPEED

    p = run("analyze", "--geometry", "hobby", "--json")
    assert p.returncode == 0, p.stderr
    cap = json.loads(p.stdout)["speed_capability"]
    assert cap["eta_rad_s"] == HOBBY_SERVO_SPEED and "eta_m_s" not in cap
    text = run("analyze", "--geometry", "hobby").stdout
    assert f"η = {HOBBY_SERVO_SPEED:g} rad/s" in text
    paper = json.loads(run("analyze", "--json").stdout)  # the paper's: home, 0.25 m/s
    assert paper["position_m"] == [0.0, 0.0, 1.0] and paper["speed_capability"]["eta_m_s"] == 0.25
    assert "rad/s for a rotary rig" in run("analyze", "--help").stdout


def test_workspace_defaults_to_a_box_about_the_home_pose_and_prints_json():
    p = run("workspace", "--geometry", "hobby", "--n", "5", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    x0, x1, _, _, z0, z1 = out["box_m"]
    assert x1 - x0 == pytest.approx(2 * 0.075 / 3) and z0 < 0.1165 < z1
    assert out["fraction_reachable"] > 0.5 and out["eta_rad_s"] > 10


def _stack_error(*extra):
    p = run("simulate", "motion_seat", "--duration", "0.2", "--json", *extra)
    return p.returncode, (json.loads(p.stdout) if p.stdout else None), p.stderr


def test_gain_on_a_task_stack_sets_the_tasks_gains_and_the_label_says_what_ran():
    rc, base, err = _stack_error()
    assert rc == 0, err
    assert base["gain"] is None and base["task_gains"] == [{"gain": 20.0, "rotation_gain": 20.0}]
    rc, five, err = _stack_error("--gain", "5")
    assert rc == 0, err
    assert five["task_gains"] == [{"gain": 5.0, "rotation_gain": 5.0}]
    assert five["metrics"]["max_error_m"] != base["metrics"]["max_error_m"]  # it ran K = 5
    label = run("simulate", "motion_seat", "--duration", "0.05").stdout.splitlines()[0]
    assert "-K20-" in label


def test_options_a_run_would_not_use_are_refused():
    p = run("simulate", "circle", "--mode", "sampled", "--eps", "0.001", "--duration", "0.01")
    assert p.returncode == 2 and "--eps" in p.stderr and "sampled" in p.stderr
    p = run("simulate", "circle", "--compare-exact", "all", "--duration", "0.01")
    assert p.returncode == 2 and "--compare-exact" in p.stderr


def test_a_run_that_does_not_track_says_so_at_the_end_whatever_strict_says():
    # 1 mm/s legs for a 8 cm circle (its first 0.5 s): every tick relaxed, the error above
    # the radius
    p = run("simulate", "circle", "--mode", "sampled", "--eta", "0.001", "--duration", "0.5")
    assert p.returncode == 0
    assert "most ticks were relaxed" in p.stderr and "exceeds the motion" in p.stderr
    ok = run("simulate", "circle", "--mode", "sampled", "--duration", "0.05")
    assert ok.returncode == 0 and "most ticks" not in ok.stderr


def test_help_lists_every_shipped_scenario():
    from stewart_dnn.scenario import SHIPPED_SCENARIOS

    text = run("simulate", "--help").stdout
    assert all(name in text for name in SHIPPED_SCENARIOS)
    assert "rad/s" in text  # --eta follows the actuation
    text = run("live", "--help").stdout
    assert all(name in text for name in SHIPPED_SCENARIOS)


def test_geometry_writes_a_file_that_round_trips_through_ik(tmp_path):
    from stewart_dnn import Geometry

    f = tmp_path / "rig.toml"
    args = ("geometry", "rotary-symmetric", "-o", str(f), "--base-radius", "0.08",
            "--platform-radius", "0.06", "--base-spread-deg", "30", "--platform-spread-deg",
            "40", "--crank-length", "0.025", "--rod-length", "0.13", "--name", "mine")
    p = run(*args)
    assert p.returncode == 0, p.stderr
    want = Geometry.rotary_symmetric(0.08, 0.06, 30, 40, 0.025, 0.13, name="mine")
    g = Geometry.load(f)
    assert g.name == "mine" and g.is_rotary and g.home_height == want.home_height
    np.testing.assert_array_equal(g.platform_points, want.platform_points)
    out = json.loads(run("ik", "--geometry", str(f)).stdout)
    assert out["geometry"] == "mine" and out["within_range"]
    assert out["position_m"][2] == pytest.approx(want.home_height)
    again = run(*args)  # never over a file without --overwrite
    assert again.returncode == 2 and "--overwrite" in again.stderr
    assert run(*args, "--overwrite").returncode == 0
    j = tmp_path / "paper.json"
    assert run("geometry", "paper", "-o", str(j)).returncode == 0
    np.testing.assert_array_equal(Geometry.load(j).base_points, Geometry.paper().base_points)


@pytest.mark.parametrize("argv, message", [
    (["paper", "--stroke", "1", "2"], "--stroke: a preset takes no parameters"),
    (["symmetric", "--base-radius", "1", "--platform-radius", "1",
      "--base-spread-deg", "10", "--platform-spread-deg", "10", "--rod-length", "1"],
     "--rod-length: not a parameter of symmetric"),
    (["rotary-symmetric", "--base-radius", "1"], "--platform-radius: required"),
    (["symmetric", "--base-radius", "1", "--platform-radius", "1", "--base-spread-deg",
      "130", "--platform-spread-deg", "10"], "base_spread_deg"),  # checked as at load
])
def test_geometry_refuses_what_it_cannot_write(tmp_path, argv, message):
    f = tmp_path / "g.toml"
    p = run("geometry", *argv, "-o", str(f))
    assert p.returncode == 2 and message in p.stderr and not f.exists()


def test_fk_flags_an_out_of_range_servo_and_leg(tmp_path):
    p = run("fk", "--geometry", "hobby", "--servo-deg", "62", "62", "62", "62", "62", "62")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["within_range"] is False and out["outside_range"] == [0, 1, 2, 3, 4, 5]
    assert out["angle_limits_deg"] == pytest.approx([-60.0, 60.0])
    inside = json.loads(run("fk", "--geometry", "hobby", "--servo-deg", *["10"] * 6).stdout)
    assert inside["within_range"] and inside["outside_range"] == []
    f = tmp_path / "hex.toml"
    assert run("geometry", "symmetric", "-o", str(f), "--base-radius", "1", "--platform-radius",
               "0.7", "--base-spread-deg", "20", "--platform-spread-deg", "20", "--stroke",
               "0.9", "1.3").returncode == 0
    legs = json.loads(run("fk", "--geometry", str(f), *["1.35"] * 3, *["1.25"] * 3).stdout)
    assert legs["within_range"] is False and legs["outside_range"] == [0, 1, 2]
    assert legs["stroke_m"] == [0.9, 1.3]


def test_compile_stage_names_are_slugs_and_the_old_names_still_parse():
    parser = cli.build_parser()
    args = parser.parse_args(["compile", "--stage", "neural-solvers-runs",
                              "--stage", "neural solvers' runs"])
    assert args.stage == ["neural-solvers-runs", "neural solvers' runs"]


def _never_runs(monkeypatch):
    """Make the runs and comparisons fail the test if a refused command starts them."""
    import importlib

    def boom(*a, **k):
        raise AssertionError("the work started")

    monkeypatch.setattr(importlib.import_module("stewart_dnn.run"), "simulate", boom)
    monkeypatch.setattr(importlib.import_module("stewart_dnn.compare"), "run_compare", boom)
    monkeypatch.setattr(importlib.import_module("stewart_dnn.animate"), "animate", boom)


@pytest.mark.parametrize("make, match", [
    ("file", "exists; add --overwrite"),
    ("link", "is a symbolic link"),
    ("fifo", "not a regular file"),
])
@pytest.mark.parametrize("args, flag", [
    (["compare", "--quick", "--doc"], "--doc"),
    (["simulate", "circle", "--animate"], "--animate"),
    (["animate", "RUN", "-o"], "--output"),
])
def test_an_output_file_option_follows_the_rule_of_out(tmp_path, monkeypatch, capsys, args,
                                                       flag, make, match):
    _never_runs(monkeypatch)
    target = tmp_path / "x.gif"
    precious = tmp_path / "precious.txt"
    precious.write_text("precious")
    if make == "file":
        target.write_text("old")
    elif make == "link":
        target.symlink_to(precious)
    else:
        os.mkfifo(target)
    args = [str(tmp_path) if a == "RUN" else a for a in args]
    assert cli.main([*args, str(target)]) == 2
    err = capsys.readouterr().err
    assert f"{flag} {target}" in err and match in err, err
    assert precious.read_text() == "precious"
    if make == "file":
        assert target.read_text() == "old"


def test_doc_checks_its_figure_too_and_overwrite_lets_it_replace(tmp_path, monkeypatch,
                                                                 capsys):
    _never_runs(monkeypatch)
    os.mkfifo(tmp_path / "c-kkt.png")  # the figure beside the document
    assert cli.main(["compare", "--quick", "--doc", str(tmp_path / "c.md")]) == 2
    assert "c-kkt.png" in capsys.readouterr().err
    (tmp_path / "c-kkt.png").unlink()
    (tmp_path / "c.md").write_text("old")
    with pytest.raises(AssertionError, match="the work started"):  # allowed: it starts
        cli.main(["compare", "--quick", "--doc", str(tmp_path / "c.md"), "--overwrite"])


def test_animate_refuses_a_half_written_run_and_overwrite_replaces(tmp_path, capsys):
    from stewart_dnn.outputs import INCOMPLETE_NAME

    d = tmp_path / "run"
    assert cli.main(["simulate", "circle", "--mode", "sampled", "--duration", "0.05",
                     "--compare-exact", "off", "--out", str(d)]) == 0
    gif = tmp_path / "x.gif"
    gif.write_text("old")
    assert cli.main(["animate", str(d), "-o", str(gif), "--overwrite", "--fps", "2"]) == 0
    assert gif.read_bytes()[:3] == b"GIF"
    (d / INCOMPLETE_NAME).write_text("being written by pid 1\n")
    capsys.readouterr()
    assert cli.main(["animate", str(d), "-o", str(tmp_path / "y.gif")]) == 2
    assert "half-written" in capsys.readouterr().err
    assert not (tmp_path / "y.gif").exists()


def test_sweep_budget_is_passed_to_the_spec(tmp_path, capsys):
    pytest.importorskip("dask")
    assert cli.main(["sweep", "gains", "--budget", "0.001", "--out", str(tmp_path / "s"),
                     "--baseline", "0"]) == 2
    assert "above the budget of 0.001 s" in capsys.readouterr().err
    assert not (tmp_path / "s").exists()
    with pytest.raises(SystemExit):
        cli.main(["sweep", "gains", "--budget", "-1"])
