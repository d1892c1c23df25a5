"""Writing results safely: the output lock, staged (atomic) files, the --out rules, OS errors
in words."""

import errno
import json
import os
import stat
import subprocess
import sys
import threading

import numpy as np
import pytest

from stewart_dnn import Result
from stewart_dnn.errors import OutputError, StewartDnnError
from stewart_dnn.outputs import (
    INCOMPLETE_NAME,
    LOCK_NAME,
    atomic_path,
    check_complete,
    check_output_file,
    check_path,
    lock_directory,
    os_error_message,
    output_directory,
    staged,
    write_text,
)


def _partials(d):
    return [p.name for p in d.rglob(".*") if ".partial" in p.name]


def test_second_writer_in_another_thread_is_refused_naming_the_holder(tmp_path):
    with lock_directory(tmp_path, "--out", command="stewart-dnn simulate circle --out x"):
        assert (tmp_path / LOCK_NAME).read_text().startswith(f"pid {os.getpid()} ")
        errors = []

        def other():
            try:
                with lock_directory(tmp_path, "--out"):
                    pass
            except OutputError as exc:
                errors.append(str(exc))

        t = threading.Thread(target=other)
        t.start()
        t.join()
        assert len(errors) == 1
        assert f"being written by pid {os.getpid()} (stewart-dnn simulate circle --out x)" \
            in errors[0] and errors[0].startswith(f"--out {tmp_path}:")
        with lock_directory(tmp_path):  # the same thread again: re-entrant
            pass
        assert (tmp_path / LOCK_NAME).exists()
    assert not (tmp_path / LOCK_NAME).exists()  # released and removed
    with lock_directory(tmp_path):  # and free again
        pass


def test_second_writer_in_another_process_is_refused(tmp_path):
    code = ("import sys; from stewart_dnn.outputs import lock_directory\n"
            "try:\n"
            "    with lock_directory(sys.argv[1], '--out'): pass\n"
            "except Exception as e: print(e); sys.exit(2)\n")
    with lock_directory(tmp_path, command="holder-command"):
        p = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                           text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    assert f"pid {os.getpid()} (holder-command)" in p.stdout
    p = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stdout + p.stderr  # released: the next writer gets it


def test_lock_file_of_a_dead_process_does_not_block(tmp_path):
    code = ("import os, sys; from stewart_dnn.outputs import lock_directory\n"
            "with lock_directory(sys.argv[1]):\n"
            "    os._exit(9)\n")  # killed while holding it: no cleanup runs
    p = subprocess.Popen([sys.executable, "-c", code, str(tmp_path)])
    assert p.wait(timeout=120) == 9
    assert (tmp_path / LOCK_NAME).read_text().startswith(f"pid {p.pid} ")  # left behind
    with lock_directory(tmp_path, command="me"):
        assert (tmp_path / LOCK_NAME).read_text().startswith(f"pid {os.getpid()} (me)")


def test_staged_files_appear_together_or_not_at_all(tmp_path):
    (tmp_path / "a.txt").write_text("old a")
    with pytest.raises(RuntimeError), staged() as stage:
        stage.path(tmp_path / "a.txt").write_text("new a")
        stage.path(tmp_path / "b.txt").write_text("new b, half")
        raise RuntimeError("the writer fails midway")
    assert (tmp_path / "a.txt").read_text() == "old a" and not (tmp_path / "b.txt").exists()
    assert _partials(tmp_path) == []
    with staged() as stage:
        stage.path(tmp_path / "a.txt").write_text("new a")
        stage.path(tmp_path / "sub" / "b.txt").write_text("new b")
    assert (tmp_path / "a.txt").read_text() == "new a"
    assert (tmp_path / "sub" / "b.txt").read_text() == "new b"
    assert _partials(tmp_path) == []


def test_a_keyboard_interrupt_midway_leaves_no_partial_file(tmp_path):
    with pytest.raises(KeyboardInterrupt), atomic_path(tmp_path / "x.bin") as tmp:
        with open(tmp, "wb") as fh:
            fh.write(b"x" * 1000)
            raise KeyboardInterrupt
    assert list(tmp_path.iterdir()) == []


def test_new_files_get_the_usual_permissions(tmp_path):
    write_text(tmp_path / "new.txt", "x")
    mask = os.umask(0)
    os.umask(mask)
    assert (tmp_path / "new.txt").stat().st_mode & 0o777 == 0o666 & ~mask
    (tmp_path / "ro.txt").write_text("y")
    os.chmod(tmp_path / "ro.txt", 0o640)
    write_text(tmp_path / "ro.txt", "z")
    assert (tmp_path / "ro.txt").stat().st_mode & 0o777 == 0o640  # the old file's mode kept


def _result():
    from stewart_dnn import Scenario

    n = 5
    series = {"t": np.arange(n) * 1e-3, "p": np.ones((n, 3)), "tau": np.zeros((n, 6))}
    return Result(Scenario.load("circle"), series, {"max_error_m": 1e-5})


def test_result_save_that_fails_midway_keeps_the_old_run(tmp_path, monkeypatch):
    res = _result()
    res.save(tmp_path)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}

    def fail(*args, **kwargs):
        with open(args[0], "w") as fh:
            fh.write("t,p_0\n0.0,")  # half a file, then the writer dies
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(np, "savetxt", fail)
    changed = Result(res.scenario, {k: v + 1 for k, v in res.series.items()}, res.metrics)
    with pytest.raises(OSError):
        changed.save(tmp_path)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before
    assert _partials(tmp_path) == []


def test_result_save_refused_while_another_writer_holds_the_directory(tmp_path):
    res = _result()
    errors = []

    def other():
        try:
            res.save(tmp_path)
        except OutputError as exc:
            errors.append(str(exc))

    with lock_directory(tmp_path, command="the first writer"):
        t = threading.Thread(target=other)
        t.start()
        t.join()
    assert errors and "(the first writer)" in errors[0]
    assert not (tmp_path / "metrics.json").exists()
    res.save(tmp_path)  # free again
    assert json.loads((tmp_path / "metrics.json").read_text())["status"] == "ok"


def test_output_directory_rules(tmp_path):
    new = tmp_path / "new" / "deep"
    with output_directory(new, "--out") as d:
        assert d == new and (d / LOCK_NAME).exists()
        (d / "f.txt").write_text("x")
    assert not (new / LOCK_NAME).exists()
    with pytest.raises(OutputError, match=r"--out .*deep: exists and is not empty; add "
                       "--overwrite"), output_directory(new, "--out"):
        pass
    with output_directory(new, "--out", overwrite=True):
        pass
    with output_directory(new, "--out", resume=True):
        pass
    # a directory holding only a killed writer's lock and temporary files counts as empty
    other = tmp_path / "other"
    other.mkdir()
    (other / LOCK_NAME).write_text("pid 1 (gone)\n")
    (other / ".series.abc.partial.npz").write_bytes(b"half")
    with output_directory(other, "--out") as d:
        assert not (d / ".series.abc.partial.npz").exists()  # cleaned up
    # created here and the command fails before writing: removed again
    gone = tmp_path / "gone"
    with pytest.raises(RuntimeError), output_directory(gone, "--out"):
        raise RuntimeError
    assert not gone.exists()
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="exists and is not a directory"), \
            output_directory(tmp_path / "file", "--out"):
        pass


@pytest.mark.parametrize("bad", ["", "   ", None])
def test_empty_paths_are_errors_naming_the_option(bad):
    with pytest.raises(OutputError, match="^--animate: expected a path"):
        check_path(bad, "--animate")


def test_os_errors_in_words(tmp_path):
    long = tmp_path / ("a" * 300)
    with pytest.raises(OSError) as info:
        long.stat()
    msg = os_error_message(info.value)
    assert msg == f"{long}: the name is too long for the file system"
    (tmp_path / "f").write_text("x")
    with pytest.raises(OSError) as info:
        (tmp_path / "f" / "g").mkdir()
    assert os_error_message(info.value, "P") == "P: a part of the path is a file, not a " \
        "directory"
    assert "Errno" not in os_error_message(OSError(errno.EEXIST, "File exists", "x"))
    with pytest.raises(OutputError, match="the name is too long") as err:
        with output_directory(long, "--out"):
            pass
    assert isinstance(err.value, (StewartDnnError, ValueError))


# ---------------------------------------------------------------------- interrupted runs
def _ctrl_c_after(fraction):
    """A progress callback that presses Ctrl-C once the run is past ``fraction``."""
    def progress(f):
        if f > fraction:
            raise KeyboardInterrupt
    return progress


@pytest.mark.parametrize("kw", [
    dict(mode="sampled", duration=50.0, compare_exact="off"),  # compiled, in chunks
    dict(mode="sampled", solver="exact", duration=1.0),  # ticked from Python
    dict(mode="continuous", duration=20.0),  # LSODA, step by step
], ids=["compiled", "python", "continuous"])
def test_a_ctrl_c_keeps_the_ticks_reached(kw):
    from stewart_dnn import simulate
    from stewart_dnn.errors import Interrupted

    with pytest.raises(Interrupted) as info:
        simulate("circle", progress=_ctrl_c_after(0.3), **kw)
    assert isinstance(info.value, KeyboardInterrupt) and not isinstance(info.value, Exception)
    part = info.value.result
    n = len(part.series["t"])
    assert part.status == "interrupted" and part.metrics["samples"] == n
    full = simulate("circle", **kw)
    assert 0 < n < len(full.series["t"])
    assert f" {n} of {len(full.series['t'])})" in part.message
    for key in ("p", "tau", "r", "lambda1"):  # exactly the first n ticks of the whole run
        np.testing.assert_array_equal(part.series[key], full.series[key][:n])


def test_a_ctrl_c_during_the_exact_comparison_keeps_the_run(monkeypatch):
    from stewart_dnn import simulate
    from stewart_dnn.controller import Controller
    from stewart_dnn.errors import Interrupted

    calls = []
    step = Controller.step_arrays

    def counted(self, *args):
        calls.append(1)
        if len(calls) == 100:
            raise KeyboardInterrupt
        return step(self, *args)

    monkeypatch.setattr(Controller, "step_arrays", counted)
    with pytest.raises(Interrupted, match="while comparing with the exact QP") as info:
        simulate("circle", mode="sampled", duration=0.5, compare_exact="all")
    res = info.value.result
    assert res.status == "interrupted" and res.metrics["samples"] == 501  # every tick kept
    assert res.metrics["gap_to_exact_ticks"] == 99 and res.metrics["gap_to_exact_s"] > 0
    assert np.isnan(res.series["gap_to_exact"][99:]).all()


def test_a_late_ctrl_c_still_returns_the_run(monkeypatch):
    """After the last tick, while the result is being made: it is made again."""
    import importlib

    from stewart_dnn import simulate
    from stewart_dnn.errors import Interrupted

    S = importlib.import_module("stewart_dnn.run.compiled")  # the compiled loop's module
    real, pressed = S.compute_metrics, []

    def once(*args):
        if not pressed:
            pressed.append(1)
            raise KeyboardInterrupt
        return real(*args)

    monkeypatch.setattr(S, "compute_metrics", once)
    with pytest.raises(Interrupted) as info:
        simulate("circle", mode="sampled", duration=0.2)
    assert info.value.result.status == "interrupted"
    assert info.value.result.metrics["samples"] == 201


def test_compare_exact_modes():
    from stewart_dnn import ScenarioError, simulate
    from stewart_dnn.run import COMPARE_TICKS

    n = COMPARE_TICKS * 3 // 2 + 1  # a run longer than COMPARE_TICKS: every 2nd tick
    sampled = simulate("circle", mode="sampled", duration=(n - 1) / 1000)
    allt = simulate("circle", mode="sampled", duration=(n - 1) / 1000, compare_exact="all")
    g, ga = sampled.series["gap_to_exact"], allt.series["gap_to_exact"]
    assert sampled.metrics["gap_to_exact_ticks"] == len(g[::2]) == (n + 1) // 2
    np.testing.assert_array_equal(g[::2], ga[::2])  # the same comparisons, fewer of them
    assert np.isnan(g[1::2]).all() and allt.metrics["gap_to_exact_ticks"] == n
    assert allt.metrics["gap_to_exact_s"] > 0 and sampled.metrics["gap_to_exact_s"] > 0
    short = simulate("circle", mode="sampled", duration=0.1)  # short: every tick, as before
    assert short.metrics["gap_to_exact_ticks"] == 101
    off = simulate("circle", mode="sampled", duration=0.1, compare_exact=False)
    assert off.metrics["gap_to_exact_ticks"] == 0 and off.metrics["gap_to_exact_s"] == 0.0
    with pytest.raises(ScenarioError, match="compare_exact: expected one of all, sampled"):
        simulate("circle", mode="sampled", duration=0.1, compare_exact="some")


def test_interrupted_reproduce_keeps_the_finished_runs(tmp_path, monkeypatch):
    import stewart_dnn.report as report
    from stewart_dnn.errors import Interrupted

    runs = [report.Run("circle", "sampled", "pinv", {"duration": 0.02}),
            report.Run("square", "sampled", "pinv", {"duration": 0.02}),
            report.Run("infinity", "sampled", "pinv", {"duration": 0.02})]
    real = report.simulate

    def second_is_interrupted(sc, **kw):
        res = real(sc, **kw)
        if sc.name == "square":
            from dataclasses import replace
            raise Interrupted(replace(res, status="interrupted", message="interrupted at t"),
                              "interrupted at t")
        return res

    monkeypatch.setattr(report, "simulate", second_is_interrupted)
    with pytest.raises(Interrupted) as info:
        report.reproduce(tmp_path, runs=runs, figures=False, log=lambda m: None)
    rows = json.loads((tmp_path / "summary.json").read_text())
    assert [r["status"] for r in rows] == ["ok", "interrupted", "not run"]
    assert [r["status"] for r in info.value.result] == ["ok", "interrupted", "not run"]
    md = (tmp_path / "summary.md").read_text()
    assert md.startswith("Interrupted (interrupted at t): 1 of 3 runs not run.")
    assert "| infinity | kinematic | sampled | pinv | not run (interrupted) |" in md
    assert (tmp_path / rows[1]["dir"] / "metrics.json").exists()
    assert _partials(tmp_path) == [] and not (tmp_path / LOCK_NAME).exists()


def test_interrupted_animation_writes_the_frames_rendered(tmp_path, monkeypatch):
    from PIL import Image

    import stewart_dnn.animate as A
    from stewart_dnn.errors import Interrupted

    real = A._matplotlib_frames

    def two_frames(*args):
        for i, f in enumerate(real(*args)):
            if i == 2:
                raise KeyboardInterrupt
            yield f

    monkeypatch.setattr(A, "_matplotlib_frames", two_frames)
    res = _animatable()
    with pytest.raises(Interrupted, match="interrupted after 2 of 11 frames; wrote") as info:
        A.animate(res, tmp_path / "a.gif", every=1, dpi=30)
    assert info.value.result == 2
    with Image.open(tmp_path / "a.gif") as im:
        assert im.n_frames == 2 and b"interrupted after 2 of 11" in im.info["comment"]
    assert _partials(tmp_path) == []


def _animatable():
    from stewart_dnn import simulate

    return simulate("circle", mode="sampled", solver="pinv", duration=0.01)


# ---------------------------------------------------------------------- written only where asked
def test_a_symlinked_lock_file_is_refused_and_its_target_untouched(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("precious\n")
    d = tmp_path / "d"
    d.mkdir()
    (d / LOCK_NAME).symlink_to(target)
    with pytest.raises(OutputError, match="symbolic link"), output_directory(d, "--out"):
        pass
    with pytest.raises(OutputError, match="symbolic link"), lock_directory(d):
        pass
    assert target.read_text() == "precious\n"


def test_a_lock_file_that_is_another_name_of_a_file_is_refused(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("precious\n")
    d = tmp_path / "d"
    d.mkdir()
    os.link(target, d / LOCK_NAME)
    with pytest.raises(OutputError, match="hard link"), lock_directory(d):
        pass
    assert target.read_text() == "precious\n"


def test_staged_never_writes_through_a_link_or_over_a_special_file(tmp_path):
    target = tmp_path / "precious.txt"
    target.write_text("precious\n")
    link = tmp_path / "x.gif"
    link.symlink_to(target)
    with pytest.raises(OutputError, match="symbolic link"), atomic_path(link) as tmp:
        tmp.write_bytes(b"GIF")
    assert target.read_text() == "precious\n" and link.is_symlink()
    fifo = tmp_path / "fifo.png"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="not a regular file"), atomic_path(fifo) as tmp:
        tmp.write_bytes(b"PNG")
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert _partials(tmp_path) == []


def test_an_output_file_option_follows_the_overwrite_rule(tmp_path):
    f = tmp_path / "doc.md"
    assert check_output_file(f, "--doc") == f  # a new file
    f.write_text("mine\n")
    with pytest.raises(OutputError, match="--doc .*exists; add --overwrite"):
        check_output_file(f, "--doc")
    assert check_output_file(f, "--doc", overwrite=True) == f
    (tmp_path / "l.md").symlink_to(f)
    with pytest.raises(OutputError, match="symbolic link"):
        check_output_file(tmp_path / "l.md", "--doc", overwrite=True)
    os.mkfifo(tmp_path / "p")
    with pytest.raises(OutputError, match="not a regular file"):
        check_output_file(tmp_path / "p", "-o", overwrite=True)
    with pytest.raises(OutputError, match="no such directory"):
        check_output_file(tmp_path / "none" / "x.md", "--doc")


def test_a_symlinked_out_directory_is_refused(tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    (tmp_path / "link").symlink_to(real)
    with pytest.raises(OutputError, match="symbolic link"), \
            output_directory(tmp_path / "link", "--out"):
        pass
    assert list(real.iterdir()) == []


def test_a_refused_run_leaves_no_directory_it_created(tmp_path):
    deep = tmp_path / "a" / "b" / "c"
    with pytest.raises(RuntimeError), output_directory(deep, "--out"):
        raise RuntimeError("refused before writing")
    assert list(tmp_path.iterdir()) == []


def test_a_directory_whose_writer_died_is_marked_half_written(tmp_path):
    d = tmp_path / "run"
    code = ("import os, sys; from stewart_dnn.outputs import output_directory\n"
            f"with output_directory({str(d)!r}, '--out') as d:\n"
            "    (d / 'series.npz').write_bytes(b'new')\n"
            "    os._exit(9)  # killed between two files\n")
    subprocess.run([sys.executable, "-c", code], check=False)
    assert (d / "series.npz").exists()
    with pytest.raises(OutputError, match="half-written"):
        check_complete(d)
    with output_directory(d, "--out", overwrite=True):  # written again, to the end
        assert (d / INCOMPLETE_NAME).exists()
        check_complete(d)  # a live writer's marker is no leftover
    check_complete(d)
    assert not (d / INCOMPLETE_NAME).exists()
