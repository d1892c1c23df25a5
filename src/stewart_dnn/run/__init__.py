"""Run a scenario: ``simulate(scenario, mode, solver, **overrides) -> Result``.

Two modes (design notes, "Two ways to run the network"):

* ``"continuous"`` (paper-faithful, :mod:`.continuous`): a network's ODE (eq 33, or a neural
  solver's) and the legs ``ṙ = τ`` are one ODE system, integrated by
  ``scipy.integrate.LSODA``. The pose at each evaluation is the forward kinematics of the
  integrated legs; ``A1`` is recomputed from it (eq 19, "computed in real time"). Samples
  are recorded at ``rate`` Hz.
* ``"sampled"`` (a real controller): a :class:`~stewart_dnn.controller.Controller` ticks at
  ``rate`` Hz against a plant (:func:`~stewart_dnn.plants.make_plant`: the ideal
  :class:`~stewart_dnn.plants.KinematicPlant`, or ``"mujoco"``, a physics model); each
  command is held for one period. Any solver. With the network (or a neural solver of
  ``docs/neural-solvers.md``) on the kinematic plant the whole loop runs in compiled code
  (:mod:`.compiled`); ``loop="python"`` runs the same ticks one :meth:`Controller.step` at a
  time (:mod:`.sampled`), and so does every run on the MuJoCo plant.

:func:`simulate_batch` runs many sampled scenarios in lockstep, in parallel over platforms.
:mod:`.record` makes the series and the :class:`~stewart_dnn.result.Result`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from ..errors import Interrupted, ScenarioError
from ..limits import Limit, check_limits
from ..plants import PLANTS
from ..result import Result
from ..scenario import MODES, Scenario
from ..solvers import METHODS, NEURAL
from ..tasks import Task, check_tasks
from . import compiled, continuous, sampled
from .record import Progress, check_series_size, finished, n_ticks

__all__ = ["simulate", "simulate_batch", "check_series_size", "stack_with_gain", "LOOPS",
           "RECORDS", "COMPARE_EXACT", "COMPARE_TICKS"]

LOOPS = ("auto", "python")
#: What a run keeps: every tick's series, or only the running metrics (bounded memory).
RECORDS = ("series", "metrics")
# How many ticks a sampled run also solves exactly (daqp) for ``max_gap_to_exact``: "all";
# "sampled", every tick of a run of at most COMPARE_TICKS ticks and COMPARE_TICKS evenly
# spaced ones of a longer run (a daqp solve from Python costs several compiled ticks, so the
# comparison's cost is bounded whatever the run's length); "off".
COMPARE_EXACT = ("all", "sampled", "off")
COMPARE_TICKS = 10_000


def simulate(
    scenario: Scenario | str,
    mode: str | None = None,
    solver: str | None = None,
    progress: Progress | None = None,
    compare_exact: bool | str | None = None,
    loop: str = "auto",
    tasks: Sequence[Task] = (),
    limits: Sequence[Limit] = (),
    record: str = "series",
    **overrides: Any,
) -> Result:
    """Run ``scenario`` (a :class:`Scenario` or a name/path for :meth:`Scenario.load`).

    ``mode`` and ``solver`` default to the scenario's. ``overrides`` replace scenario fields
    (``gain``, ``eta``, ``eps``, ``duration``, ``rate``, ``tol``, ``max_iter``, ``plant``,
    ...). In sampled mode the gain is ``overrides["gain"]`` if given, else the scenario's
    ``sampled_gain``; for a scenario with a task stack, a given ``gain`` sets every gain
    of every task (:func:`stack_with_gain`) and the stack's own gains run otherwise.
    ``compare_exact`` (:data:`COMPARE_EXACT`: ``"all"`` or ``True``, ``"sampled"``,
    ``"off"`` or ``False``; default ``"sampled"`` for sampled ``dnn`` runs, else off)
    solves the ticks' QPs exactly too and reports ``max_gap_to_exact`` over them (metrics
    ``gap_to_exact_ticks``, and ``gap_to_exact_s``, its time, beside ``wall_s``).
    ``progress(fraction)`` is called now and then. ``loop="auto"`` runs a sampled network
    run (the paper's or a neural solver's) as one compiled loop; ``loop="python"`` ticks
    :class:`Controller` and :class:`KinematicPlant` from Python (the two agree to
    round-off). ``plant`` (``"kinematic"`` or ``"mujoco"``, default the scenario's) is what
    the commands drive; the MuJoCo plant runs sampled only (the default mode with it),
    ticked from Python. ``tasks`` (stacked below the position task) and ``limits``
    (enforced with the scenario's own) are :class:`~stewart_dnn.tasks.Task` and
    :class:`~stewart_dnn.limits.Limit` objects, your own included (sampled mode): the run is
    compiled when they all have compiled forms (:attr:`Controller.compiled`), else ticked
    from Python. Ctrl-C raises :class:`~stewart_dnn.errors.Interrupted` (a
    ``KeyboardInterrupt``) whose ``result`` is the run up to the tick (or sample) reached,
    with ``status = "interrupted"``. ``record="metrics"`` keeps no series, only the running
    metrics of the compiled loop (bounded memory for any length; no exact comparison); a
    ``"series"`` run longer than :data:`~stewart_dnn.scenario.MAX_SERIES_TICKS` is refused
    before any work, and so is a sampled run whose worst case (every tick out of its
    ``max_iter`` steps) is above :data:`~stewart_dnn.scenario.TIME_BUDGET_S`.
    """
    tasks, limits = _extensions(tasks, limits)
    if record not in RECORDS:
        raise ScenarioError(f"record: expected one of {', '.join(RECORDS)}, got {record!r}")
    if loop not in LOOPS:
        raise ScenarioError(f"loop: expected one of {', '.join(LOOPS)}, got {loop!r}")
    sc = _scenario_of(scenario, mode, solver, overrides)
    if sc.mode == "continuous":
        _check_continuous(sc, tasks, limits, record)
        check_series_size(n_ticks(sc))
        return finished(continuous.run_continuous(sc, progress))
    if record == "metrics":
        _check_metrics_stack(sc)
        ctrl = sc.controller(tasks=tasks, limits=limits) if _may_compile(sc, loop) else None
        if ctrl is None or not ctrl.packed.compiled:
            raise ScenarioError("record: 'metrics' needs the compiled loop (the network solver "
                                "on the kinematic plant, with compiled tasks and limits)")
        if compare_exact not in (None, False, "off"):
            raise ScenarioError("compare_exact: the exact comparison needs the recorded series "
                                "(use record 'series', or compare_exact 'off')")
        return finished(compiled.run_compiled([sc], [ctrl.packed], "metrics", progress)[0])
    check_series_size(n_ticks(sc))
    stride = _compare_stride(compare_exact, sc.solver, n_ticks(sc))
    ctrl = sc.controller(compare_exact=stride > 0, tasks=tasks, limits=limits)
    if sc.solver == "dnn" or ctrl.packed.compiled:  # a network's steps: bounded by max_iter
        compiled.check_step_budget([sc], [ctrl.packed])
    if _may_compile(sc, loop) and ctrl.packed.compiled:
        return finished(compiled.run_compiled([sc], [ctrl.packed], "series", progress, stride,
                                              tasks, limits)[0])
    return finished(sampled.run_sampled(sc, ctrl, progress, stride))


def simulate_batch(scenarios: list[Scenario], *, threads: int | None = None,
                   record: str = "series", tasks: Sequence[Task] = (),
                   limits: Sequence[Limit] = ()) -> list[Result]:
    """Run N sampled network scenarios in lockstep in compiled code, parallel over platforms.

    The scenarios must share ``rate`` and ``duration``; geometry, trajectory, ``η``, ``ε``,
    ``K`` (``sampled_gain``), ``Λ1``, ``Λ2``, tolerance and initial pose may differ. Each
    result equals ``simulate(sc, mode="sampled", solver="dnn", compare_exact=False)``, or
    with the scenario's solver when it is a neural one (``docs/neural-solvers.md``; those
    run in the same compiled loop).
    ``record="series"`` keeps every tick (memory O(N × ticks)); ``"metrics"`` keeps only the
    metrics (memory O(N)). ``threads`` caps numba's threads (default: all cores). A scenario
    whose run fails (a leg would leave its stroke, no pose for the legs) stops alone:
    its result has ``status = "failed"``, the reason in ``message`` and the metrics of the
    ticks it ran. ``tasks`` and ``limits`` are added to every scenario's, as in
    :func:`simulate`; when some have no compiled form the scenarios run one after another
    through the Python tick (same results, far slower; see ``docs/extending.md``).
    """
    tasks, limits = _extensions(tasks, limits)
    if record not in RECORDS:
        raise ScenarioError(f"record: expected one of {', '.join(RECORDS)}, got {record!r}")
    prepared = _batch_scenarios(scenarios)
    if not prepared:
        return []
    if record == "series":
        check_series_size(len(prepared) * n_ticks(prepared[0]),
                          "scenarios × run.duration × run.rate")
    else:
        for sc in prepared:
            _check_metrics_stack(sc)
    ctrls = [sc.controller(tasks=tasks, limits=limits) for sc in prepared]
    if not all(c.packed.compiled for c in ctrls):
        compiled.check_step_budget(prepared, [c.packed for c in ctrls])
        return finished(_one_after_another(prepared, ctrls, record))
    packed = [c.packed for c in ctrls]
    if threads is None:
        return finished(compiled.run_compiled(prepared, packed, record, None, 0, tasks, limits))
    import numba

    most = numba.config.NUMBA_NUM_THREADS  # type: ignore[attr-defined]
    if not (isinstance(threads, int) and 1 <= threads <= most):
        raise ScenarioError(f"threads: expected 1..{most}, got {threads!r}")
    before = numba.get_num_threads()
    numba.set_num_threads(threads)
    try:
        return finished(compiled.run_compiled(prepared, packed, record, None, 0, tasks, limits))
    finally:
        numba.set_num_threads(before)


def _scenario_of(scenario: Scenario | str, mode: str | None, solver: str | None,
                 overrides: dict[str, Any]) -> Scenario:
    """The scenario ``simulate`` runs: ``scenario`` (or the one it names) with the mode,
    solver, plant and overrides asked for, each checked."""
    if not isinstance(scenario, Scenario):
        scenario = Scenario.load(scenario)
    plant = overrides.pop("plant", None)
    if plant is not None and plant not in PLANTS:
        raise ScenarioError(f"plant: expected one of {', '.join(PLANTS)}, got {plant!r}")
    plant = plant or scenario.plant
    if plant == "mujoco" and mode == "continuous":
        raise ScenarioError("plant: the MuJoCo plant runs only in sampled mode "
                            "(the network ODE needs the plant inside the ODE; use --mode sampled)")
    mode = mode or ("sampled" if plant == "mujoco" else scenario.mode)
    if mode not in MODES:
        raise ScenarioError(f"mode: expected one of {', '.join(MODES)}, got {mode!r}")
    solver = solver or scenario.solver
    if solver not in METHODS:
        raise ScenarioError(f"solver: expected one of {', '.join(METHODS)}, got {solver!r}")
    if scenario.tasks and overrides.get("gain") is not None:
        # a stack's tasks carry their own gains: K is theirs, every one of them
        overrides["tasks"] = stack_with_gain(scenario.tasks, overrides["gain"])
    if mode == "sampled" and overrides.get("gain") is None:
        overrides["gain"] = scenario.sampled_gain
    return scenario.with_overrides(mode=mode, solver=solver, plant=plant, **overrides)


def stack_with_gain(tasks: Sequence[Task], gain: float) -> tuple[Task, ...]:
    """A task stack with every feedback gain of every task (``gain``, ``rotation_gain``,
    ``axis_gain``: :attr:`~stewart_dnn.tasks.Task.gains`) set to ``gain`` (1/s): what
    ``simulate(..., gain=K)`` runs for a scenario with ``[[tasks]]``."""
    return tuple(t.with_gains(**dict.fromkeys(t.gains, gain)) if t.gains else t
                 for t in tasks)


def _check_continuous(sc: Scenario, tasks: list, limits: list, record: str) -> None:
    """What a continuous run refuses: a solver without dynamics, extra tasks and limits, and
    a metrics-only record."""
    if sc.solver in NEURAL and not (tasks or limits or record == "metrics"):
        return  # the other networks' ODEs
    if sc.solver != "dnn":
        raise ScenarioError(
            f"solver: continuous mode integrates the network ODE; {sc.solver!r} has no "
            "dynamics (use --mode sampled)")
    if tasks or limits:
        raise ScenarioError("tasks, limits: extra tasks and limits run in sampled mode "
                            "only (use --mode sampled)")
    if record == "metrics":
        raise ScenarioError("record: 'metrics' runs the compiled sampled loop only "
                            "(use --mode sampled, or record the series)")


def _may_compile(sc: Scenario, loop: str) -> bool:
    """Whether the compiled loop may run ``sc`` (then its controller decides: whether it
    is :attr:`~stewart_dnn.controller.PackedController.compiled`)."""
    return loop == "auto" and sc.mode == "sampled" and sc.plant == "kinematic"


def _check_metrics_stack(sc: Scenario) -> None:
    """``record="metrics"`` of a task stack: the compiled loop keeps the running error of its
    first point task (``p_d − (p + R e')``, ``_kernels.point_task_error_into``); a stack
    without one (orientation, height or linear tasks only) records the series."""
    if sc.tasks and not any(t.tool_point is not None for t in sc.tasks):
        raise ScenarioError("record: 'metrics' keeps the running error of a task stack's "
                            "first point task (position, pose or pointing on a path); this "
                            "stack has none: record the series")


def _compare_stride(compare_exact: bool | str | None, solver: str, ticks: int) -> int:
    """Ticks from one exact comparison to the next (0: none) for ``compare_exact``."""
    if compare_exact is None:
        compare_exact = "sampled" if solver == "dnn" else "off"
    mode = ("all" if compare_exact else "off") if isinstance(compare_exact, bool) \
        else compare_exact
    if mode not in COMPARE_EXACT:
        raise ScenarioError(f"compare_exact: expected one of {', '.join(COMPARE_EXACT)} "
                            f"(or True/False), got {compare_exact!r}")
    return {"all": 1, "off": 0}.get(mode, -(-ticks // COMPARE_TICKS))


def _extensions(tasks: Sequence[Task], limits: Sequence[Limit]) -> tuple[list, list]:
    """The extra tasks and limits of a run, checked once (a ``ScenarioError`` naming the
    first that is not a Task / Limit)."""
    try:
        return check_tasks(tasks), check_limits(limits)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None


def _batch_scenarios(scenarios: list[Scenario]) -> list[Scenario]:
    """The scenarios of a batch, each made a sampled network run, checked: kinematic plant,
    the rate and duration of the first."""
    prepared = []
    for i, sc in enumerate(list(scenarios)):
        if not isinstance(sc, Scenario):
            raise ScenarioError(f"scenarios[{i}]: expected a Scenario, got {type(sc).__name__}")
        # the other networks keep their solver (docs/neural-solvers.md)
        sc = sc.sampled_network() if sc.solver not in NEURAL else sc.with_overrides(
            mode="sampled", gain=sc.sampled_gain)
        if sc.plant != "kinematic":
            raise ScenarioError(f"scenarios[{i}]: the {sc.plant} plant is not batched "
                                "(run it with simulate)")
        prepared.append(sc)
    if prepared:
        rate, duration = prepared[0].rate, prepared[0].duration
        for i, sc in enumerate(prepared):
            if sc.rate != rate or sc.duration != duration:
                raise ScenarioError(f"scenarios[{i}]: rate and duration must be those of "
                                    f"scenarios[0] ({rate:g} Hz, {duration:g} s)")
    return prepared


def _one_after_another(scs: list[Scenario], ctrls: list, record: str) -> list[Result]:
    """A batch whose tasks or limits have no compiled form: each scenario ticked from Python
    in turn (a Ctrl-C keeps the results done, and the later scenarios are not run)."""
    out: list[Result] = []
    for sc, ctrl in zip(scs, ctrls, strict=True):
        try:
            res = sampled.run_sampled(sc, ctrl, None, 0)
        except Interrupted as exc:  # before this one's first tick: the others are kept
            raise Interrupted(out, str(exc)) from None
        out.append(res if record == "series" else
                   Result(sc, {}, res.metrics, res.status, res.message))
        if res.status == "interrupted":  # Ctrl-C: the later scenarios are not run
            break
    return out
