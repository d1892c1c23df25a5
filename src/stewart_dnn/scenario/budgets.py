"""The shipped scenarios, and the bounds and budgets every scenario is held to, checked
before any work (``docs/robustness.md``, "Budgets")."""

from __future__ import annotations

from .._validate import MAX_MAGNITUDE
from ..scenarios import PAPER_SCENARIOS, SHIPPED_SCENARIOS

__all__ = ["PAPER_SCENARIOS", "SHIPPED_SCENARIOS", "MODES", "MAX_TICKS", "MAX_RATE_HZ",
           "MAX_DURATION_S", "MAX_ITER", "MAX_TIME_CONSTANTS", "MAX_MAGNITUDE", "MIN_TIME_S",
           "MIN_LENGTH_SCALE", "MEMORY_BUDGET_BYTES", "TIME_BUDGET_S", "BUDGET_CORES",
           "SERIES_BYTES_PER_TICK", "MAX_SERIES_TICKS", "PHYSICS_STEP_COST_S",
           "MAX_PHYSICS_STEPS", "TICK_COST_S", "MAX_SWEEP_TICKS", "MAX_WORKERS_PER_CORE",
           "MAX_PATH_REACH", "STEP_COST_S", "STEP_COST_STATE", "CHUNK_WORST_S"]

# PAPER_SCENARIOS, SHIPPED_SCENARIOS: defined beside the files (stewart_dnn.scenarios).
MODES = ("continuous", "sampled")

#: Most ticks (sampled) or recorded samples (continuous) in one run: ``duration × rate``;
#: 10⁷ ticks is 2.8 hours of control at 1 kHz. A run that records its series is bounded
#: further by MAX_SERIES_TICKS (the memory budget, below).
MAX_TICKS = 10_000_000
#: Highest control / sample rate (Hz). A 10 µs period is beyond any hexapod servo loop
#: (1-10 kHz).
MAX_RATE_HZ = 1e5
#: Longest run (s), 2.8 hours; longer runs are a loop of shorter ones.
MAX_DURATION_S = 1e4
#: Largest network step budget per tick (``[sampled] max_iter``): it bounds a tick's time
#: (each Euler step is a product with the (6+m+k)² matrix ``M``, i.e. under a microsecond).
MAX_ITER = 1_000_000
#: Continuous mode: most network time constants ``duration / ε`` in one run. The ODE solver
#: steps at most ``ε`` (the network's time constant), so it takes at least this many steps.
#: Sampled mode does not care: its Euler steps are counted in ``φ = t/ε`` and do not depend on
#: ``ε`` (:mod:`stewart_dnn.solvers.dnn`).
MAX_TIME_CONSTANTS = 1_000_000
# MAX_MAGNITUDE (from _validate, shared with the command line): the largest absolute value
# of any number in a scenario (SI units), 1e6.
#: Shortest trajectory period / edge time (s): one microsecond, below the shortest control
#: period (1 / MAX_RATE_HZ); it keeps the reference velocity finite.
MIN_TIME_S = 1e-6
#: Smallest ``[controller] length_scale`` (in the rig's unit of length), ``1/MAX_MAGNITUDE``:
#: the rotational weight ``L² Λ1`` stays within 12 orders of magnitude of the linear one, the
#: range of MAX_MAGNITUDE (whose bound the largest length scale shares).
MIN_LENGTH_SCALE = 1.0 / MAX_MAGNITUDE
# Budgets of one run or sweep, and the ceilings derived from them, all checked before any
# work (docs/robustness.md, "Budgets"). The costs are measured on the 2-core reference machine.
#: Memory a run's recorded series may take (bytes): 2 GB.
MEMORY_BUDGET_BYTES = 2_000_000_000
#: Wall time a run's physics, or a sweep, may take (s): one hour ...
TIME_BUDGET_S = 3600.0
#: ... on this many cores (a sweep's workers share them).
BUDGET_CORES = 2
#: Bytes one recorded tick costs, rounded up: the compiled loop's record row (≈ 60 floats)
#: plus the result's derived series and the saved frame; ``simulate circle --rate 100000
#: --duration 100`` (10⁷ ticks) held 6.3 GB before it finished (≈ 630 B a tick).
SERIES_BYTES_PER_TICK = 1000
#: Most ticks (or samples) a run may record as a series: MEMORY_BUDGET_BYTES /
#: SERIES_BYTES_PER_TICK = 2·10⁶; longer runs keep only running metrics (``--record metrics``).
MAX_SERIES_TICKS = MEMORY_BUDGET_BYTES // SERIES_BYTES_PER_TICK
#: Cost of one MuJoCo physics step of the paper platform (s), measured: 12.7 µs.
PHYSICS_STEP_COST_S = 1.3e-5
#: Most MuJoCo physics steps in one run (``duration / [plant] timestep``, i.e. physics steps
#: per tick × ticks): TIME_BUDGET_S / PHYSICS_STEP_COST_S ≈ 2.8·10⁸ (the run is one process).
MAX_PHYSICS_STEPS = int(TIME_BUDGET_S / PHYSICS_STEP_COST_S)
#: Cost of one compiled network tick (s), measured: 10⁶ ticks in 10.9 s.
TICK_COST_S = 1.1e-5
#: Cost of one network step (an Euler step of eq 33, or a neural solver's) at a state of
#: STEP_COST_STATE entries (the paper's 6 + 3 + 12), measured: ``[sampled] tol = 1e-300``,
#: ``max_iter = 10⁶`` spends 0.21 s a tick. A step is a product with the square matrix
#: ``M``: at a larger state it costs ``(n / STEP_COST_STATE)²`` times more. A run's worst case
#: is ticks × ``max_iter`` × this (every tick out of steps), held to TIME_BUDGET_S.
STEP_COST_S = 2.5e-7
STEP_COST_STATE = 21
#: The worst case of one chunk of the compiled loop (s): a Ctrl-C or SIGTERM, seen between
#: chunks, is honoured within it whatever ``max_iter`` (chunks are sized by worst-case work,
#: at least one tick; one tick's worst case is under it for every ``max_iter ≤ MAX_ITER``).
CHUNK_WORST_S = 0.5
#: Most ticks in one sweep (cells × ticks per cell): BUDGET_CORES × TIME_BUDGET_S /
#: TICK_COST_S ≈ 6.5·10⁸.
MAX_SWEEP_TICKS = int(BUDGET_CORES * TIME_BUDGET_S / TICK_COST_S)
#: Most local sweep workers per core (``--workers`` ≤ MAX_WORKERS_PER_CORE × os.cpu_count()):
#: more only adds processes that wait (and memory, ≈ 100 MB each).
MAX_WORKERS_PER_CORE = 4
#: How far a task's sampled path (a CSV) may go from the base's origin, in multiples of the
#: rig's reach (its size plus its home height): beyond it the path is refused at load.
MAX_PATH_REACH = 10.0
