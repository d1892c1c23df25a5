"""``stewart-dnn cue``: a live UDP stream in a subprocess, the MuJoCo plant, a bounded run."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

from stewart_dnn.cueing import GRAVITY, MotionSample, encode_datagram


def _short_log(path, seconds: float = 1.0):
    t = np.arange(int(round(seconds * 100)) + 1) * 0.01  # a 1 m/s² surge from 0.2 s
    rows = np.column_stack([t, np.where(t >= 0.2, 1.0, 0.0), 0 * t, 0 * t, 0 * t, 0 * t,
                            np.where(t >= 0.5, 0.1, 0.0)])
    np.savetxt(path, rows, delimiter=",", header="t,ax,ay,az,p,q,r", comments="")
    return path


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _cue(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "stewart_dnn", "cue", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _stream(port: int, proc: subprocess.Popen, until: float, ax: float = 1.0) -> int:
    """Send a 100 Hz stream (a surge step after 0.1 s) until ``proc`` ends or ``until``."""
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        while proc.poll() is None and time.monotonic() < until:
            f = np.array([ax if sent >= 10 else 0.0, 0.0, GRAVITY])
            tx.sendto(encode_datagram(MotionSample(0.01 * sent, f, np.zeros(3), sent)),
                      ("127.0.0.1", port))
            tx.sendto(b"not a datagram", ("127.0.0.1", port))  # rejected, counted
            sent += 1
            time.sleep(0.01)
    return sent


def test_the_cue_command_tracks_a_udp_stream_within_the_bound():
    port = _free_port()
    proc = _cue(f"udp://127.0.0.1:{port}", "--seconds", "0.5", "--wait", "60", "--json")
    sent = _stream(port, proc, time.monotonic() + 120)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    rep = json.loads(out)
    assert rep["status"] == "ok" and rep["ticks"] == 500 and rep["rig"] == "paper"
    assert rep["max_bound_violation"] == 0.0 and 0 < rep["max_speed_ratio"] <= 1.0
    assert 1 < rep["samples"] <= sent and rep["rejected"] >= 1 and rep["dropped"] == 0
    assert rep["cue"]["f_rms"] >= 0 and "false_cues" in rep["cue"]


def test_the_udp_cue_is_bounded_before_it_starts_and_hears_ctrl_c(capsys):
    from stewart_dnn import cli

    for argv, what in ((["udp://127.0.0.1:9"], "--seconds"),
                       (["udp://127.0.0.1", "--seconds", "1"], "udp://HOST:PORT"),
                       (["udp://127.0.0.1:70000", "--seconds", "1"], "udp://HOST:PORT"),
                       (["udp://127.0.0.1:9", "--seconds", "1", "--plant", "mujoco"],
                        "--plant")):
        assert cli.main(["cue", *argv]) == 2  # refused before any socket is opened
        err = capsys.readouterr().err
        assert what in err, err
    assert cli.main(["cue", "udp://127.0.0.1:9", "--seconds", "601"]) == 2
    with pytest.raises(SystemExit):  # argparse: not a positive number
        cli.main(["cue", "udp://127.0.0.1:9", "--seconds", "-1"])
    # no datagram within --wait: a clear error, not a hang
    proc = _cue(f"udp://127.0.0.1:{_free_port()}", "--seconds", "1", "--wait", "0.2")
    _, err = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "no new sample within 0.2 s" in err
    # Ctrl-C (SIGINT) during the run: the ticks so far measured and printed, exit 130
    port = _free_port()
    proc = _cue(f"udp://127.0.0.1:{port}", "--seconds", "60", "--wait", "60", "--json")
    while "listening on" not in (line := proc.stderr.readline()):  # the loop is built
        assert line, proc.communicate(timeout=60)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for k in range(100):  # 1 s of a stream, then Ctrl-C
            tx.sendto(encode_datagram(MotionSample(0.01 * k, np.array([0.0, 0.0, GRAVITY]),
                                                   np.zeros(3), k)), ("127.0.0.1", port))
            time.sleep(0.01)
    os.kill(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    rep = json.loads(out)
    assert rep["status"] == "interrupted" and 3 <= rep["ticks"] < 60_000
    assert rep["max_bound_violation"] == 0.0


@pytest.mark.parametrize("rig", ["paper", "hobby"])
def test_the_cue_command_on_the_mujoco_plant(tmp_path, capsys, rig):
    pytest.importorskip("mujoco")
    from stewart_dnn import cli

    log = _short_log(tmp_path / "surge.csv", 1.0)
    code = cli.main(["cue", str(log), "--geometry", rig, "--plant", "mujoco", "--json"])
    rep = json.loads(capsys.readouterr().out)
    assert code == 0 and rep["plant"] == "mujoco" and rep["ticks"] == 1001
    assert rep["metrics"]["max_bound_violation"] == 0.0  # the commands, within the bound
    assert rep["max_speed_ratio"] <= 1.0 + 1e-12
    assert np.isfinite(rep["cue"]["f_rms"])


def test_the_cue_command_runs_a_logs_first_seconds(tmp_path, capsys):
    from stewart_dnn import cli

    log = _short_log(tmp_path / "surge.csv", 3.0)
    assert cli.main(["cue", str(log), "--seconds", "0.5", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["ticks"] == 501 and rep["duration"] == 0.5
    assert cli.main(["cue", "car", "--seconds", "0.2"]) == 0
    assert "cue_car.csv on paper" in capsys.readouterr().out


def test_view_shows_the_cue_beside_the_platform(tmp_path, capsys):
    pytest.importorskip("viser", reason="the 'view' extra is not installed (viser)")
    from stewart_dnn import cli
    from stewart_dnn.cueing.saved import cue_plots
    from stewart_dnn.view.run import serve_run

    out = tmp_path / "out"
    assert cli.main(["cue", str(_short_log(tmp_path / "surge.csv")), "--out", str(out)]) == 0
    capsys.readouterr()
    plots = cue_plots(out)
    assert len(plots) == 2 and all(y.shape == x.shape for x, y in plots.values())
    server, page = serve_run(out, port=0, block=False)
    try:
        assert set(plots) <= set(page.plots) and {"error", "speed"} <= set(page.plots)
        page.show(page.n // 2)  # the cue plots' markers move with the time shown
        x, _, marker = page.plots[next(iter(plots))].data
        assert marker[0] > marker[-1]
    finally:
        page.close()
        server.stop()
    assert cue_plots(tmp_path) == {}  # no cue.npz: no cue plots
    np.savez(tmp_path / "cue.npz", t=np.arange(3.0))
    assert cue_plots(tmp_path) == {}  # not a cue's


def test_cue_takes_the_rig_s_preset_for_the_vehicle_and_says_which(capsys):
    from stewart_dnn.cli import cue as cue_cli
    from stewart_dnn.cli import main
    from stewart_dnn.cueing.presets import VEHICLES

    assert cue_cli.VEHICLES == VEHICLES  # written out so that --help imports nothing
    seen = {}
    for argv, preset, seconds in ((["aircraft"], "paper-aircraft", "0.5"),
                                  (["car", "--vehicle", "aircraft"], "paper-aircraft", "4"),
                                  (["car"], "paper", "4"),  # 4 s: the car's launch
                                  (["car", "--geometry", "hobby", "--vehicle", "aircraft"],
                                   "hobby-aircraft", "0.5")):
        assert main(["cue", *argv, "--seconds", seconds, "--json"]) == 0
        out = json.loads(capsys.readouterr().out)
        assert out["preset"] == preset, argv
        seen[(argv[0], preset)] = out["cue"]["perceived_f_rms"]
    # the preset changed what ran
    assert seen[("car", "paper-aircraft")] != seen[("car", "paper")]


def test_cue_refuses_a_run_too_short_to_measure(capsys):
    from stewart_dnn.cli import main

    assert main(["cue", "car", "--seconds", "0.005"]) == 2
    err = capsys.readouterr().err
    assert "at least 2 samples" in err and "Traceback" not in err
