"""Animations of saved runs: frame counts, renderers, and clear errors for bad input."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from stewart_dnn import StewartDnnError, cli
from stewart_dnn.animate import animate, frame_indices, load_run
from stewart_dnn.run import simulate


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    simulate("circle", mode="sampled", solver="exact", duration=0.3).save(d)
    return d


def _frames(path) -> int:
    with Image.open(path) as im:
        return im.n_frames


def run(*args, env=None):
    return subprocess.run([sys.executable, "-m", "stewart_dnn", *args], capture_output=True,
                          text=True, timeout=300, env=env)


def test_frame_indices():
    assert frame_indices(301, 100).tolist() == [0, 100, 200, 300]
    assert frame_indices(305, 100).tolist() == [0, 100, 200, 300, 304]
    assert frame_indices(1, 7).tolist() == [0]
    with pytest.raises(ValueError, match="every"):
        frame_indices(10, 0)


@pytest.mark.slow
def test_cli_animate_writes_the_expected_frames(run_dir, tmp_path, capsys):
    out = tmp_path / "run.gif"
    assert cli.main(["animate", str(run_dir), "-o", str(out), "--every", "40"]) == 0
    # 301 samples, every 40th and the last: 0, 40, ..., 280, 300.
    assert _frames(out) == math.ceil(300 / 40) + 1 == 9
    assert "9 frames" in capsys.readouterr().out
    # Default: real time at --fps (1 kHz samples, 10 fps: every 100th); over the first one
    # only with --overwrite.
    assert cli.main(["animate", str(run_dir), "-o", str(out), "--fps", "10"]) == 2
    assert _frames(out) == 9
    assert cli.main(["animate", str(run_dir), "-o", str(out), "--fps", "10",
                     "--overwrite"]) == 0
    assert _frames(out) == 4
    with Image.open(out) as im:
        assert im.info["duration"] == 100


def test_frames_change_and_show_the_run(run_dir, tmp_path):
    out = tmp_path / "a.gif"
    animate(run_dir, out, every=150)
    with Image.open(out) as im:
        first = np.asarray(im.convert("RGB")).copy()
        im.seek(im.n_frames - 1)
        last = np.asarray(im.convert("RGB"))
    assert first.shape == last.shape and np.any(first != last)


@pytest.mark.slow
def test_simulate_animate_writes_a_gif(tmp_path):
    out = tmp_path / "sim.gif"
    assert cli.main(["simulate", "square", "--mode", "sampled", "--duration", "0.1",
                     "--json", "--animate", str(out)]) == 0
    assert _frames(out) == 3  # 101 samples at 20 fps real time: 0, 50, 100


@pytest.mark.slow
@pytest.mark.parametrize("damage, match", [
    ("missing", "no such run directory"),
    ("no-series", "series.npz is missing"),
    ("garbage-series", "series.npz: corrupt"),
    ("short-series", "series.npz: corrupt"),
    ("garbage-metrics", "metrics.json: corrupt"),
    ("bomb", "more than a saved run of"),
    ("half-written", "half-written"),
])
def test_bad_run_directories_are_clear_errors(run_dir, tmp_path, damage, match):
    d = tmp_path / "broken"
    if damage != "missing":
        d.mkdir()
        for f in run_dir.iterdir():
            (d / f.name).write_bytes(f.read_bytes())
        if damage == "no-series":
            (d / "series.npz").unlink()
        elif damage == "garbage-series":
            (d / "series.npz").write_bytes(b"not a zip file")
        elif damage == "short-series":
            with np.load(run_dir / "series.npz") as z:
                series = {k: z[k] for k in z.files}
            series["p"] = series["p"][:10]
            np.savez(d / "series.npz", **series)
        elif damage == "garbage-metrics":
            (d / "metrics.json").write_text("{not json")
        elif damage == "bomb":  # a small file declaring a member of 16 MB
            with np.load(run_dir / "series.npz") as z:
                series = {k: z[k] for k in z.files}
            np.savez_compressed(d / "series.npz", **series, bomb=np.zeros(2 * 10**6))
            assert (d / "series.npz").stat().st_size < 10**6
        elif damage == "half-written":  # its writer killed between two of its files
            from stewart_dnn.outputs import INCOMPLETE_NAME

            (d / INCOMPLETE_NAME).write_text("being written by pid 1\n")
    with pytest.raises(StewartDnnError, match=match):
        load_run(d)
    p = run("animate", str(d), "-o", str(tmp_path / "x.gif"))
    assert p.returncode == 2 and match in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "x.gif").exists()


@pytest.mark.slow
def test_bad_output_names_and_missing_ffmpeg(run_dir, tmp_path, monkeypatch):
    p = run("animate", str(run_dir), "-o", str(tmp_path / "x.png"))
    assert p.returncode == 2 and ".gif or .mp4" in p.stderr
    p = run("simulate", "circle", "--animate", str(tmp_path / "x.avi"))
    assert p.returncode == 2 and ".gif or .mp4" in p.stderr
    import stewart_dnn.animate as anim

    monkeypatch.setattr(anim, "_ffmpeg", lambda: None)
    with pytest.raises(StewartDnnError, match="needs ffmpeg"):
        animate(run_dir, tmp_path / "x.mp4")


@pytest.mark.slow
def test_mujoco_renderer_renders_or_says_why(run_dir, tmp_path):
    """Where EGL works (this project's machine) the physics scene is rendered; elsewhere the
    error names the renderer and exits 2. A backend that cannot work is always an error."""
    out = tmp_path / "m.gif"
    p = run("animate", str(run_dir), "-o", str(out), "--renderer", "mujoco", "--every", "100")
    if p.returncode == 0:
        assert _frames(out) == 4
        with Image.open(out) as im:
            assert im.size == (640, 480)
    else:
        assert p.returncode == 2 and "renderer mujoco" in p.stderr, p.stderr
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    p = run("animate", str(run_dir), "-o", str(tmp_path / "g.gif"), "--renderer", "mujoco",
            env={**env, "MUJOCO_GL": "glfw"})
    assert p.returncode == 2 and "renderer mujoco" in p.stderr and "MUJOCO_GL=glfw" in p.stderr
    assert "Traceback" not in p.stderr


def _drawn_lines(monkeypatch, run, every):
    """Every line of the 3-D view at each frame the matplotlib renderer draws:
    [{label: (x, y, z) data}] per frame (captured at the canvas' draw)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from stewart_dnn.animate import _matplotlib_frames

    frames = []
    draw = FigureCanvasAgg.draw

    def capture(canvas, *a, **k):
        ax = canvas.figure.axes[0]
        frames.append({ln.get_label(): np.array(ln.get_data_3d()) for ln in ax.lines})
        return draw(canvas, *a, **k)

    monkeypatch.setattr(FigureCanvasAgg, "draw", capture)
    n = sum(1 for _ in _matplotlib_frames(run, frame_indices(len(run.series["t"]), every), 50))
    assert n == len(frames)
    return frames


def test_animation_draws_the_tool_axis_of_a_pointing_task(monkeypatch, tmp_path):
    from stewart_dnn.animate import _errors, _from_result, _poses

    res = simulate("pointing", duration=0.05)
    run = _from_result(res)
    task = res.scenario.tasks[0]
    frames = _drawn_lines(monkeypatch, run, 25)
    _, Rs = _poses(run)
    length = np.max(np.linalg.norm(res.scenario.geometry.platform_points, axis=1))
    for k, i in enumerate(frame_indices(len(run.series["t"]), 25)):
        seg = frames[k]["tool axis"].T  # (2, 3): from the tool point along R a'
        start = run.series["p"][i] + Rs[i] @ task.offset
        np.testing.assert_allclose(seg[0], start, rtol=0, atol=1e-12)
        np.testing.assert_allclose(seg[1] - seg[0], length * Rs[i] @ task.axis, atol=1e-12)
        # the trail and the error are the tool point's (the run's p_d is its path)
        np.testing.assert_allclose(frames[k]["followed"].T[-1], start, rtol=0, atol=1e-12)
    assert np.max(_errors(run)) == pytest.approx(res.metrics["max_error_m"], rel=1e-9)
    # a saved run keeps it (tool.json); a run without a tool axis draws none
    res.save(tmp_path / "run")
    saved = load_run(tmp_path / "run")
    np.testing.assert_array_equal(saved.tool[1], [task.axis])
    circle = simulate("circle", duration=0.02)
    plain = _from_result(circle)
    assert plain.tool is None
    assert "tool axis" not in _drawn_lines(monkeypatch, plain, 10)[0]
    circle.save(tmp_path / "run2")
    assert not (tmp_path / "run2" / "tool.json").exists()
    assert load_run(tmp_path / "run2").tool is None


def test_animation_draws_the_platform_frame_of_a_pose_task(monkeypatch):
    from stewart_dnn.animate import _from_result, _poses

    res = simulate("motion_seat", duration=0.03)
    run = _from_result(res)
    frames = _drawn_lines(monkeypatch, run, 30)
    _, Rs = _poses(run)
    last = len(run.series["t"]) - 1
    for j, name in enumerate("xyz"):
        seg = frames[-1][f"platform {name}"].T
        direction = (seg[1] - seg[0]) / np.linalg.norm(seg[1] - seg[0])
        np.testing.assert_allclose(direction, Rs[last][:, j], atol=1e-12)
