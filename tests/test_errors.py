import subprocess
import sys

import pytest

import stewart_dnn
from stewart_dnn import KinematicsError, ScenarioError, SolverError, StewartDnnError, cli


def test_one_base_class_and_value_errors_stay_value_errors():
    for cls in (KinematicsError, ScenarioError, SolverError):
        assert issubclass(cls, StewartDnnError)
    assert issubclass(ScenarioError, ValueError)
    assert issubclass(SolverError, ValueError)


def test_core_is_reexported_and_plots_are_not_imported():
    for name in ("RedundancyQP", "solve", "Solution", "DualNeuralNetwork", "PositionTask",
                 "LegSpeedLimit", "Circle", "Controller", "KinematicPlant", "Scenario",
                 "simulate", "simulate_batch", "Result"):
        assert hasattr(stewart_dnn, name), name
    for name in stewart_dnn.__all__:
        assert hasattr(stewart_dnn, name), name
    # in a fresh process (other tests import the figures): the whole core, no figures
    code = ("import sys, stewart_dnn\n"
            "[getattr(stewart_dnn, n) for n in stewart_dnn.__all__]\n"
            "print('stewart_dnn.plots' in sys.modules, 'matplotlib.pyplot' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False"]


def test_cli_catches_the_base_class(monkeypatch, capsys):
    def boom(args):
        raise KinematicsError("leg 3 is broken")

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    args = parser.parse_args(["ik"])
    monkeypatch.setattr(args, "func", boom, raising=False)
    monkeypatch.setattr(parser, "parse_args", lambda argv=None: args)
    assert cli.main(["ik"]) == 2
    assert "leg 3 is broken" in capsys.readouterr().err


@pytest.mark.parametrize("mod", ["stewart_dnn.plots"])
def test_importing_plots_keeps_the_backend(mod):
    import importlib

    import matplotlib

    before = matplotlib.get_backend()
    importlib.import_module(mod)
    assert matplotlib.get_backend() == before
