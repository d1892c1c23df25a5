"""stewart_dnn.plots: the paper's three figure sets draw the run's own series, and go to files
without touching the user's matplotlib backend."""

import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

from stewart_dnn.plots import plot_network, plot_states, plot_tracking, save_figures
from stewart_dnn.result import Result


@pytest.fixture(scope="module")
def result():
    n = 50
    t = np.linspace(0.0, 1.0, n)
    rng = np.random.default_rng(0)
    series = {"t": t, "p": rng.normal(size=(n, 3)), "p_d": rng.normal(size=(n, 3)),
              "error": rng.normal(size=(n, 3)), "theta": rng.normal(size=(n, 3)),
              "tau": rng.uniform(-0.2, 0.2, size=(n, 6)), "r": 1 + rng.normal(size=(n, 6)),
              "lambda1": rng.normal(size=(n, 6)), "lambda2": rng.normal(size=(n, 3)),
              "mu": rng.uniform(0, 1, size=(n, 12))}
    sc = SimpleNamespace(name="circle", mode="sampled", solver="dnn", gain=50.0, eta=0.25,
                         eps=0.01)
    return Result(sc, series, {"max_error_m": 0.0123})


def _plotted(ax):
    return [np.asarray(line.get_ydata()) for line in ax.get_lines()]


def test_tracking(result):
    fig = plot_tracking(result)
    assert isinstance(fig, Figure) and len(fig.axes) == 2
    path, err = fig.axes
    xs = [np.asarray(line.get_data_3d()[0]) for line in path.get_lines()]
    np.testing.assert_array_equal(xs[0], result.series["p_d"][:, 0])  # desired, dashed
    np.testing.assert_array_equal(xs[1], result.series["p"][:, 0])
    assert path.get_lines()[0].get_linestyle() == "--"
    lines = _plotted(err)
    assert len(lines) == 3
    for j in range(3):
        np.testing.assert_array_equal(lines[j], result.series["error"][:, j])
    assert "max |e| = 0.0123 m" in err.get_title()
    assert fig._suptitle.get_text() == \
        "circle: sampled, solver dnn, K = 50 1/s, η = 0.25 m/s, ε = 0.01 s"


def test_states_with_the_bound_dashed(result):
    fig = plot_states(result)
    assert len(fig.axes) == 4
    theta, p, tau, r = fig.axes
    for ax, key in ((theta, "theta"), (p, "p"), (r, "r")):
        lines = _plotted(ax)
        assert len(lines) == result.series[key].shape[1]
        np.testing.assert_array_equal(lines[-1], result.series[key][:, -1])
    lines = _plotted(tau)
    assert len(lines) == 6 + 2  # six legs and ±η
    assert [tuple(y) for y in lines[6:]] == [(0.25, 0.25), (-0.25, -0.25)]
    assert "±η = ±0.25 m/s" in tau.get_title()


def test_network_duals(result):
    fig = plot_network(result)
    assert [len(ax.get_lines()) for ax in fig.axes] == [6, 3, 12]
    np.testing.assert_array_equal(_plotted(fig.axes[2])[11], result.series["mu"][:, 11])
    assert [ax.get_title()[:3] for ax in fig.axes] == ["(a)", "(b)", "(c)"]


@pytest.mark.slow
def test_save_figures(result, tmp_path):
    paths = save_figures(result, tmp_path / "figs", prefix="run-")
    assert [p.name for p in paths] == ["run-tracking.png", "run-states.png", "run-network.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.slow
def test_importing_leaves_pyplot_alone():
    code = "import sys, stewart_dnn.plots; print('matplotlib.pyplot' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"
