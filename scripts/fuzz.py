"""Fuzz the public boundary: every input ends in success or a message, never a traceback.

Run: python scripts/fuzz.py --n 10000   (about a minute or two on one core)

Targets (hypothesis generates the inputs; ``--n`` is split across them):

* ``scenario-toml``: the shipped scenarios and ``examples/my_hexapod.toml`` parsed, mutated
  (values replaced by wrong types, NaN, ±inf, huge, negative, zero, nested arrays, tables,
  dates; keys deleted, added, tables replaced, ``[[faults]]`` added), written back as TOML,
  sometimes damaged as text (lines dropped or doubled, characters inserted, truncated), then
  ``Scenario.from_toml``;
* ``scenario-dict``: the same mutations given to ``Scenario.from_dict``, and random
  ``Scenario.with_overrides(...)`` (what ``simulate(**overrides)`` and the CLI call);
* ``geometry-load``: ``Geometry.load`` on generated ``.toml`` / ``.json`` / other files
  (mutated valid geometries, garbage text, bytes that are not UTF-8, deep nesting, empty,
  a directory, a missing path, ``/dev/null``, a file over 1 MiB);
* ``cli-parse``: ``build_parser().parse_args`` on random argv;
* ``cli-main``: ``cli.main`` on random argv for ``ik``, ``fk``, ``simulate`` and
  ``reproduce``. ``simulate`` and ``reproduce`` never run: the functions that would start
  the work are replaced by one that raises ``Reached``, so an argv that gets there counts
  as accepted (it passed every check that comes before the work);
* ``solve``: ``solve(qp, method)`` for random ``RedundancyQP`` data (feasible, infeasible,
  singular, degenerate, badly scaled, with NaN) and methods ``exact``, ``pinv``, ``dnn``
  (small ``max_iter``), with some bad options;
* ``scaled``: a paper scenario (or the stroke-bound one of ``tests/data/runtime``) in another
  unit of length, ``Scenario.scaled(s)`` with ``s`` log-uniform in [1e-4, 1e4], run sampled
  for 60 ticks: its error and positions divided by ``s`` must be those at ``s = 1`` (to 1e-9
  of the error or 1e-12 of the rig's size; 1e-9 of the rig's size), its network steps and
  tick statuses the same —
  else a *wrong* answer (one given silently);
* ``paths``: ``PoseSamples.from_csv`` on generated CSV files (2-6 samples, times with
  spacings from 1e-300 to 1 s, positions from 1e-3 to 1e300 m, sometimes a header line that
  is no CSV's): an accepted file's spline, evaluated at 200 points of each piece, must stay
  within ``MAX_OVERSHOOT`` × the samples' box (else *wrong*); a refusal must name the file,
  and never echo a header field longer than 20 characters;
* ``files``: an output-file option (``compare --doc``, ``animate -o``, ``simulate
  --animate``) naming a symbolic link, a FIFO, a directory, an existing or a new file, with
  or without ``--overwrite``; and ``load_run`` of a run whose ``series.npz`` declares a
  random number of bytes (a decompression bomb) or is marked half-written: a refusal or an
  acceptance other than the rule's is *wrong*, and a link's target must keep its bytes;
* ``pages``: HTTP and websocket requests to a ``view`` server on 127.0.0.1 with random
  ``Host``, ``Origin`` and token (in the query, a cookie, or none): served exactly when all
  three are the page's (else *wrong*).
* ``tick``: a controller's tick under issue 27's attacks: a point task up to 10⁷ m out of
  reach with a gain up to 10⁶ (its command within η; "relaxed" only with a KKT residual
  within ``RELAXED_TOL_FACTOR`` × ``tol``, "optimal" only within ``tol``), a warm state of
  ±1e8 … 1e149 written into the buffer (solved at once, reset, or failed; the next tick
  "optimal"), a time of ``10**k`` beyond any float (a ValueError);
* ``sweeps``: sweep files with random names (path separators, ``..``), axis lengths up to
  10¹¹, Monte Carlo sizes up to 10⁶, run lengths and budgets: accepted only within
  ``MAX_SWEEP_CELLS`` and the budget, with a plain name, a refusal naming the file; and an
  output directory whose lock file is a link, a second name of a file or a FIFO: refused,
  its target untouched.

An input passes when it returns normally (and its result holds no NaN/inf: scenario fields,
geometry, solution arrays, CLI JSON) or raises ``StewartDnnError`` / ``ValueError`` with a
non-empty message (the CLI: exit 2 with a message on stderr). Any other exception, an empty
message, a NaN, a wrong answer, or an input over its budget is a failure; each is printed
with its input.
The budget is work, and (by default) time: a network solve may take at most the ``max_iter``
Euler steps it was given, and any input at most ``--time-limit`` seconds (default 5;
``--time-limit 0`` checks work only, which is what the test suite runs, since a busy machine
stretches the wall time of correct code). The last line is::

    N inputs: X ok, Y rejected with a message, 0 tracebacks, 0 NaN, 0 over budget, 0 wrong

and the exit status is 1 if any input failed.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import io
import json
import math
import re
import sys
import tempfile
import time
import traceback
import warnings
from dataclasses import dataclass, field
from datetime import datetime
from importlib import resources
from pathlib import Path

import numpy as np
from hypothesis import HealthCheck, Phase, given, seed, settings
from hypothesis import strategies as st

from stewart_dnn import cli
from stewart_dnn import report as report_mod
from stewart_dnn.errors import StewartDnnError
from stewart_dnn.geometry import Geometry
from stewart_dnn.qp import RedundancyQP, Solution
from stewart_dnn.scenario import Scenario
from stewart_dnn.solvers import solve
from stewart_dnn.tasks import PositionTask

ROOT = Path(__file__).resolve().parents[1]
# the module, not the function of the same name that the package re-exports
sim_mod = importlib.import_module("stewart_dnn.run")

LIMIT_S = 5.0  # the default --time-limit, seconds an input


class Reached(Exception):
    """Raised where a simulate/reproduce run would start its work."""


class OverBudget(Exception):
    """Raised by a target whose input did more work than it was allowed."""


class Wrong(Exception):
    """Raised by a target whose answer, checked against a known one, is not it."""


# --------------------------------------------------------------------------- bookkeeping
@dataclass
class Tally:
    ok: int = 0
    rejected: int = 0
    tracebacks: int = 0
    nan: int = 0
    over_budget: int = 0
    wrong: int = 0
    failures: list = field(default_factory=list)
    per_target: dict = field(default_factory=dict)

    @property
    def n(self) -> int:
        return self.ok + self.rejected + self.tracebacks + self.nan + self.over_budget \
            + self.wrong

    def add(self, target: str, outcome: str, detail: str = "", given=None) -> None:
        setattr(self, outcome, getattr(self, outcome) + 1)
        row = self.per_target.setdefault(target, dict.fromkeys(
            ("ok", "rejected", "tracebacks", "nan", "over_budget", "wrong"), 0))
        row[outcome] += 1
        if outcome not in ("ok", "rejected") and len(self.failures) < 50:
            self.failures.append((target, outcome, detail, given))


TALLY = Tally()


def _finite(x) -> bool:
    try:
        arr = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return True
    return bool(np.all(np.isfinite(arr)))


def run_one(target: str, fn, given, time_limit: float = LIMIT_S) -> None:
    """Call ``fn()``; classify the outcome. ``fn`` returns True when its result is finite.
    ``time_limit`` seconds (0: none) is the most an input may take."""
    t0 = time.perf_counter()
    outcome, detail = "ok", ""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            finite = fn()
        if finite is False:
            outcome, detail = "nan", "a NaN or infinity in the result"
    except Reached:
        outcome = "ok"
    except OverBudget as exc:
        outcome, detail = "over_budget", str(exc)
    except Wrong as exc:
        outcome, detail = "wrong", str(exc)
    except (StewartDnnError, ValueError) as exc:
        if str(exc).strip():
            outcome = "rejected"
        else:
            outcome, detail = "tracebacks", f"{type(exc).__name__} with an empty message"
    except Exception:  # noqa: BLE001 - the point is to catch everything else
        outcome, detail = "tracebacks", traceback.format_exc()[-1500:]
    if 0 < time_limit < time.perf_counter() - t0 and outcome in ("ok", "rejected"):
        outcome, detail = "over_budget", f"{time.perf_counter() - t0:.1f} s"
    TALLY.add(target, outcome, detail, given)


TIME_LIMIT = [LIMIT_S]  # set by main(): --time-limit


def drive(target: str, strategy, fn, n: int, base_seed: int) -> None:
    """Feed ``n`` hypothesis-generated inputs (at least) to ``fn`` via :func:`run_one`."""
    start = TALLY.per_target.get(target, {})
    done0 = sum(start.values()) if start else 0
    k = 0
    while True:
        done = sum(TALLY.per_target.get(target, {}).values()) - done0
        if done >= n:
            return

        @settings(max_examples=n - done, deadline=None, database=None,
                  phases=[Phase.generate], suppress_health_check=list(HealthCheck))
        @given(strategy)
        def test(x):
            run_one(target, lambda: fn(x), x, TIME_LIMIT[0])

        seed(base_seed + 1000 * k)(test)()
        k += 1


# --------------------------------------------------------------------------- TOML writing
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k) -> str:
    k = str(k)
    return k if _BARE.match(k) else json.dumps(k)


def _lit(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, datetime):
        return v.isoformat()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_lit(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_lit(x)}" for k, x in v.items()) + "}"
    if v is None:
        return '""'  # TOML has no null
    return json.dumps(str(v))


def to_toml(d: dict) -> str:
    lines, tables, arrays = [], [], []
    for k, v in d.items():
        if isinstance(v, dict):
            tables.append((k, v))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            arrays.append((k, v))
        else:
            lines.append(f"{_key(k)} = {_lit(v)}")
    for k, v in tables:
        lines.append(f"[{_key(k)}]")
        lines += [f"{_key(kk)} = {_lit(vv)}" for kk, vv in v.items()]
    for k, v in arrays:
        for item in v:
            lines.append(f"[[{_key(k)}]]")
            lines += [f"{_key(kk)} = {_lit(vv)}" for kk, vv in item.items()]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- strategies
WEIRD_FLOATS = [math.nan, math.inf, -math.inf, 0.0, -0.0, -1.0, 5e-324, 1e-300, 1e-12, 1e-6,
                0.001, 0.5, 2.0, 1e4 + 1, 1e5 + 1, 1e6, 1e6 * (1 + 1e-9), 1e9, 1e12, 1e308]
WEIRD_INTS = [0, -1, 1, 2, 5, 6, 7, 10**6, 10**6 + 1, 10**7, 2**63, -(2**63), 10**400]
WORDS = ["circle", "infinity", "square", "hexagon", "continuous", "sampled", "dnn", "exact",
         "pinv", "paper", "locked", "slow", "broken", "", " ", "nan", "1"]

scalars = st.one_of(
    st.floats(), st.sampled_from(WEIRD_FLOATS), st.integers(), st.sampled_from(WEIRD_INTS),
    st.booleans(), st.text(max_size=12), st.sampled_from(WORDS),
    st.datetimes(min_value=datetime(1900, 1, 1), max_value=datetime(2100, 1, 1)),
)
numbers = st.one_of(st.floats(), st.sampled_from(WEIRD_FLOATS),
                    st.floats(-2.0, 2.0), st.sampled_from(WEIRD_INTS))
values = st.recursive(scalars, lambda c: st.lists(c, max_size=7)
                      | st.dictionaries(st.text(max_size=6), c, max_size=3), max_leaves=12)


def shaped(rows: int | None, cols: int):
    row = st.lists(numbers, min_size=cols, max_size=cols)
    return row if rows is None else st.lists(row, min_size=rows, max_size=rows)


def _leaf_paths(d, prefix=()):
    for k, v in d.items():
        p = (*prefix, k)
        yield p
        if isinstance(v, dict):
            yield from _leaf_paths(v, p)


def _get(d, path):
    for k in path:
        d = d[k]
    return d


@st.composite
def mutated(draw, base: dict) -> dict:
    """A deep copy of ``base`` with 0-4 mutations."""
    d = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(0, 4))):
        paths = list(_leaf_paths(d))
        op = draw(st.sampled_from(["replace", "replace", "scale", "element", "delete", "add",
                                   "shape", "fault", "controller", "perturb", "perturb"]))
        if op == "fault":
            fault = draw(st.fixed_dictionaries(
                {"leg": st.one_of(st.integers(-2, 8), scalars),
                 "at": st.one_of(st.floats(0, 3), scalars),
                 "kind": st.sampled_from(["locked", "slow", "stuck", 1])},
                optional={"eta": st.one_of(st.floats(0, 1), scalars), "extra": scalars}))
            d.setdefault("faults", [])
            if isinstance(d["faults"], list):
                d["faults"].append(fault)
            continue
        if op == "controller":
            ctrl = d.setdefault("controller", {})
            if isinstance(ctrl, dict):
                key = draw(st.sampled_from(["stroke", "stroke_margin", "cond_threshold",
                                            "eps", "gain", "L1", "L2"]))
                ctrl[key] = draw(st.one_of(values, st.booleans(), st.floats(0, 1e7),
                                           shaped(None, 6), shaped(6, 6)))
            continue
        if not paths:
            continue
        path = draw(st.sampled_from(paths))
        parent = _get(d, path[:-1])
        key = path[-1]
        old = parent[key]
        if op == "replace":
            parent[key] = draw(values)
        elif op == "perturb":  # a plausible value: mostly still valid
            factor = draw(st.floats(0.5, 2.0))
            if isinstance(old, float):
                parent[key] = old * factor
            elif isinstance(old, list) and old and all(
                    isinstance(x, float) and not isinstance(x, bool) for x in old):
                parent[key] = [x * factor for x in old]
        elif op == "scale" and isinstance(old, (int, float)) and not isinstance(old, bool):
            parent[key] = old * draw(st.sampled_from([-1, 0, 1e-9, 1e-3, 10, 1e3, 1e6, 1e9,
                                                      1e300, math.nan, math.inf]))
        elif op == "element" and isinstance(old, list) and old:
            i = draw(st.integers(0, len(old) - 1))
            if isinstance(old[i], list) and old[i]:
                j = draw(st.integers(0, len(old[i]) - 1))
                old[i][j] = draw(numbers)
            else:
                old[i] = draw(values)
        elif op == "delete":
            del parent[key]
        elif op == "add":
            parent[draw(st.sampled_from(["colour", "rate", "eta", "x", "type", "stroke",
                                         "faults", "geometry"]))] = draw(values)
        elif op == "shape":
            parent[key] = draw(st.one_of(shaped(None, 3), shaped(6, 3), shaped(5, 3),
                                         shaped(6, 2), shaped(None, 6), shaped(6, 6)))
    return d


@st.composite
def damaged_text(draw, text: str) -> str:
    """``text`` with 0-2 text-level injuries."""
    for _ in range(draw(st.integers(0, 2))):
        lines = text.splitlines()
        op = draw(st.sampled_from(["none", "drop", "double", "insert", "truncate", "line"]))
        if op == "drop" and lines:
            del lines[draw(st.integers(0, len(lines) - 1))]
            text = "\n".join(lines)
        elif op == "double" and lines:
            i = draw(st.integers(0, len(lines) - 1))
            lines.insert(i, lines[i])
            text = "\n".join(lines)
        elif op == "insert":
            i = draw(st.integers(0, len(text)))
            text = text[:i] + draw(st.text(max_size=8)) + text[i:]
        elif op == "truncate":
            text = text[:draw(st.integers(0, len(text)))]
        elif op == "line":
            key = draw(st.sampled_from(["eta", "rate", "duration", "eps", "max_iter", "type",
                                        "stroke", "position", "leg"]))
            lines.insert(draw(st.integers(0, len(lines))), f"{key} = {_lit(draw(values))}")
            text = "\n".join(lines)
    return text


def _scenario_bases() -> list[dict]:
    import tomllib

    texts = [resources.files("stewart_dnn.scenarios").joinpath(f"{n}.toml").read_text()
             for n in ("circle", "infinity", "square")]
    example = ROOT / "examples" / "my_hexapod.toml"
    if example.exists():
        texts.append(example.read_text())
    bases = [tomllib.loads(t) for t in texts]
    # one with every new key in use: stroke limit, condition threshold, faults
    rich = json.loads(json.dumps(bases[-1]))
    rich["controller"].update({"stroke": True, "stroke_margin": 0.01, "cond_threshold": 1e5})
    rich["faults"] = [{"leg": 2, "at": 0.5, "kind": "locked"},
                      {"leg": 4, "at": 1.0, "kind": "slow", "eta": 0.05}]
    return [*bases, rich]


# --------------------------------------------------------------------------- result checks
def _scenario_finite(sc: Scenario) -> bool:
    nums = [sc.eta, sc.eps, sc.gain, sc.duration, sc.rate, sc.sampled_gain, sc.tol,
            sc.stroke_margin, sc.cond_threshold, sc.initial_pose.position,
            sc.initial_pose.rotation, sc.geometry.base_points, sc.geometry.platform_points,
            sc.geometry.home_height, *[f.at for f in sc.faults],
            *[f.eta for f in sc.faults if f.eta is not None]]
    if sc.L1 is not None:
        nums.append(sc.L1)
    if sc.L2 is not None:
        nums.append(sc.L2)
    p, v = sc.trajectory(np.linspace(0, sc.duration, 7))
    return all(_finite(x) for x in nums) and _finite(p) and _finite(v) and \
        _finite([lim.eta for lim in sc.limits])


def _geometry_finite(g: Geometry) -> bool:
    return _finite(g.base_points) and _finite(g.platform_points) and _finite(g.home_height)


def _solution_finite(sol: Solution) -> bool:
    return all(_finite(x) for x in (sol.tau, sol.pose_rate, sol.lambda1, sol.lambda2, sol.mu,
                                    sol.kkt_residual))


# --------------------------------------------------------------------------- targets
def fuzz_scenarios(n_toml: int, n_dict: int, seed0: int) -> None:
    bases = _scenario_bases()

    @st.composite
    def toml_input(draw):
        d = draw(mutated(draw(st.sampled_from(bases))))
        return draw(damaged_text(to_toml(d)))

    drive("scenario-toml", toml_input(),
          lambda text: _scenario_finite(Scenario.from_toml(text, source="fuzz.toml")),
          n_toml, seed0)

    @st.composite
    def dict_input(draw):
        return draw(mutated(draw(st.sampled_from(bases))))

    drive("scenario-dict", dict_input(),
          lambda d: _scenario_finite(Scenario.from_dict(d, source="fuzz")), n_dict // 2,
          seed0 + 1)

    shipped = {n: Scenario.load(n) for n in ("circle", "square")}
    fields = ["eta", "eps", "gain", "mode", "solver", "duration", "rate", "sampled_gain",
              "tol", "max_iter", "polish", "L1", "L2", "stroke", "stroke_margin",
              "cond_threshold", "faults", "name", "initial_pose", "trajectory", "geometry",
              "nonsense"]
    overrides = st.dictionaries(st.sampled_from(fields), st.one_of(
        values, st.floats(0, 1e6), st.sampled_from(["sampled", "continuous", "exact"]),
        shaped(None, 6), shaped(6, 6)), max_size=4)

    drive("scenario-dict", st.tuples(st.sampled_from(sorted(shipped)), overrides),
          lambda a: _scenario_finite(shipped[a[0]].with_overrides(**a[1])),
          n_dict - n_dict // 2, seed0 + 2)


def fuzz_geometry(n: int, seed0: int, tmp: Path) -> None:
    bases = [Geometry.paper().to_dict(),
             Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(0.4, 0.9)).to_dict()]
    (tmp / "a_dir.json").mkdir(exist_ok=True)
    big = tmp / "big.json"
    big.write_text(" " * ((1 << 20) + 10))
    specials = [tmp / "a_dir.json", tmp / "missing.json", big, Path("/dev/null")]
    counter = [0]

    @st.composite
    def geometry_file(draw):
        kind = draw(st.sampled_from(["json", "toml", "json", "toml", "garbage", "bytes",
                                     "deep", "suffix", "special"]))
        if kind == "special":
            return ("special", str(draw(st.sampled_from(specials))))
        if kind == "garbage":
            return (draw(st.sampled_from([".json", ".toml"])), draw(st.text(max_size=200)))
        if kind == "bytes":
            return (draw(st.sampled_from([".json", ".toml"])), draw(st.binary(max_size=100)))
        if kind == "deep":
            depth = draw(st.sampled_from([10, 100, 2000, 20000]))
            if draw(st.booleans()):
                return (".json", "[" * depth + "]" * depth)
            return (".toml", "base_points = " + "[" * depth + "]" * depth)
        d = draw(mutated(draw(st.sampled_from(bases))))
        if kind == "suffix":
            suffix = draw(st.sampled_from([".yaml", "", ".TOML", ".json.bak"]))
            return (suffix, json.dumps(d, default=str))
        if kind == "json":
            return (".json", draw(damaged_text(json.dumps(d, default=str))))
        return (".toml", draw(damaged_text(to_toml(d))))

    def load(spec):
        suffix, content = spec
        if suffix == "special":
            return _geometry_finite(Geometry.load(content))
        counter[0] += 1
        path = tmp / f"g{counter[0]}{suffix}"
        if isinstance(content, bytes):
            path.write_bytes(content)
        else:
            path.write_text(content, encoding="utf-8", errors="surrogatepass")
        try:
            return _geometry_finite(Geometry.load(path))
        finally:
            path.unlink()

    drive("geometry-load", geometry_file(), load, n, seed0)


NUM_TOKENS = ["nan", "inf", "-inf", "1e308", "1e-308", "1e400", "0", "-0", "-1", "1", "0.5",
              "1.0", "2", "1e12", "1e9", "1e6", "1e-12", "abc", "", "0x10", "1_000", "--",
              "1e5", "100001", "5000", "0.01"]
num_token = st.one_of(st.sampled_from(NUM_TOKENS), st.floats().map(repr),
                      st.floats(-2, 2).map(repr), st.integers(-10, 10**7).map(str),
                      st.text(max_size=6))


def _cli_files(tmp: Path) -> dict[str, list[str]]:
    good = tmp / "good.toml"
    good.write_text(to_toml(_scenario_bases()[-1]))
    bad = tmp / "bad.toml"
    bad.write_text('name = "x"\n[trajectory]\ntype = [1]\n')
    Geometry.paper().save(tmp / "paper.json")
    Geometry.symmetric(0.5, 0.3, 20, 30, stroke=(0.4, 0.9)).save(tmp / "sym.toml")
    (tmp / "bad_geom.json").write_text('{"base_points": 1}')
    readme = tmp / "README.md"
    readme.write_text(f"x\n{report_mod.README_BEGIN}\n{report_mod.README_END}\n")
    (tmp / "plain.md").write_text("no markers\n")
    (tmp / "a_file").write_text("x")
    return {
        "scenario": ["circle", "infinity", "square", str(good), str(bad), str(tmp / "no.toml"),
                     str(tmp), "/dev/null", ""],
        "geometry": [str(tmp / "paper.json"), str(tmp / "sym.toml"), str(tmp / "bad_geom.json"),
                     str(tmp / "none.json"), str(tmp), "/dev/null"],
        "out": [str(tmp / "out" / "a"), str(tmp / "out" / "b" / "c"), "/proc/x",
                str(tmp / "a_file"), str(tmp / "a_file" / "sub")],
        "readme": [str(readme), str(tmp / "plain.md"), "/missing/README.md", str(tmp)],
        "animate": [str(tmp / "a.gif"), str(tmp / "a.txt"), "/proc/x.gif", str(tmp),
                    str(tmp / "missing" / "a.gif")],
    }


@st.composite
def argv(draw, files: dict[str, list[str]]):
    cmd = draw(st.sampled_from(["ik", "fk", "simulate", "simulate", "reproduce", "bogus",
                                "--help", "--version", "random"]))
    if cmd in ("--help", "--version"):
        return [cmd]
    if cmd == "random":
        return draw(st.lists(st.one_of(num_token, st.sampled_from(
            ["ik", "fk", "simulate", "--rate", "--json", "-h", "--out", "circle"])),
            max_size=8))
    out = [cmd]

    def nums(k):
        return draw(st.lists(num_token, min_size=k, max_size=k))

    if cmd == "ik":
        if draw(st.booleans()):
            out += ["--position", *nums(draw(st.sampled_from([3, 3, 3, 2, 4])))]
        if draw(st.booleans()):
            out += ["--euler-deg", *nums(3)]
    elif cmd == "fk":
        if draw(st.booleans()):
            out += [repr(float(x)) for x in draw(st.lists(st.floats(0.5, 2.0), min_size=6,
                                                          max_size=6))]
        else:
            out += nums(draw(st.sampled_from([6, 6, 5, 7])))
    elif cmd == "simulate":
        out.append(draw(st.sampled_from(files["scenario"])))
        for flag in draw(st.lists(st.sampled_from(
                ["--mode", "--solver", "--gain", "--rate", "--eps", "--eta", "--duration",
                 "--out", "--json", "--plant", "--animate"]), max_size=4, unique=True)):
            if flag == "--json":
                out.append(flag)
            elif flag == "--mode":
                out += [flag, draw(st.sampled_from(["continuous", "sampled", "fast"]))]
            elif flag == "--solver":
                out += [flag, draw(st.sampled_from(["dnn", "exact", "pinv", "magic"]))]
            elif flag == "--out":
                out += [flag, draw(st.sampled_from(files["out"]))]
            elif flag == "--plant":
                out += [flag, draw(st.sampled_from(["kinematic", "mujoco", "real"]))]
            elif flag == "--animate":
                out += [flag, draw(st.sampled_from(files["animate"]))]
            else:
                out += [flag, draw(num_token)]
    elif cmd == "reproduce":
        if draw(st.booleans()):
            out += ["--out", draw(st.sampled_from(files["out"]))]
        if draw(st.booleans()):
            out += ["--readme", draw(st.sampled_from(files["readme"]))]
        if draw(st.booleans()):
            out.append("--no-figures")
    if cmd in ("ik", "fk") and draw(st.booleans()):
        out += ["--geometry", draw(st.sampled_from(files["geometry"]))]
    return out


def _strict_json(text: str):
    def bad(name):
        raise ValueError(f"JSON constant {name} in the output")

    return json.loads(text, parse_constant=bad)


def run_main(args: list[str]) -> bool:
    """``cli.main(args)``: returns True/False (finite JSON) or raises ValueError (rejected)."""
    stdout, stderr = io.StringIO(), io.StringIO()
    exited = False
    try:
        with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
            code = cli.main(args)
    except SystemExit as exc:  # argparse: --help/--version (0) or a usage error (2)
        code, exited = (exc.code if isinstance(exc.code, int) else 2), True
    err = stderr.getvalue().strip()
    if code == 2:
        if not err:
            raise RuntimeError(f"exit 2 without a message for {args}")
        if "Traceback" in err:
            raise RuntimeError(f"a traceback on stderr for {args}:\n{err}")
        raise ValueError(err.splitlines()[-1])
    if code != 0:
        raise RuntimeError(f"exit {code} for {args}: {err}")
    if args and args[0] in ("ik", "fk") and not exited:  # exited: help text, not JSON
        try:
            _strict_json(stdout.getvalue())
        except ValueError as exc:
            if "JSON constant" in str(exc):
                return False
            raise RuntimeError(f"output of {args} is not JSON: {stdout.getvalue()!r}") from None
    return True


def run_parse(args: list[str]) -> bool:
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(stderr):
            cli.build_parser().parse_args(args)
    except SystemExit as exc:
        if exc.code not in (0, 2):
            raise RuntimeError(f"parse_args exit {exc.code} for {args}") from None
        if exc.code == 2:
            msg = stderr.getvalue().strip()
            if not msg:
                raise RuntimeError(f"parse_args exit 2 without a message for {args}") from None
            raise ValueError(msg) from None
    return True


def fuzz_cli(n_parse: int, n_main: int, seed0: int, tmp: Path) -> None:
    files = _cli_files(tmp)

    def reached(*a, **k):
        raise Reached()

    # Nothing that would start a run (or the report's runs) is ever reached.
    for engine, name in ((sim_mod.continuous, "run_continuous"),
                         (sim_mod.sampled, "run_sampled"), (sim_mod.compiled, "run_compiled")):
        setattr(engine, name, reached)
    report_mod.reproduce = reached
    drive("cli-parse", argv(files), run_parse, n_parse, seed0)
    drive("cli-main", argv(files), run_main, n_main, seed0 + 1)


@st.composite
def qp_input(draw):
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    scale = draw(st.sampled_from([1.0, 1.0, 1.0, 1e-6, 1e-3, 1e3, 1e6, 1e12, 1e150, 1e160]))
    a1 = draw(st.sampled_from(["random", "random", "jacobian", "diagonal", "singular", "zero",
                               "nan"]))
    if a1 == "jacobian":
        from stewart_dnn.kinematics import jacobian
        from stewart_dnn.pose import Pose

        g = Geometry.paper()
        A1 = jacobian(g, Pose.from_euler(rng.normal(size=3) * 0.2,
                                         position=[*(rng.normal(size=2) * 0.1), 1.0]))
    elif a1 == "diagonal":
        A1 = np.diag(rng.uniform(0.5, 2.0, 6)) * scale
    else:
        A1 = rng.normal(size=(6, 6)) * scale
        if a1 == "singular":
            A1[draw(st.integers(0, 5))] = A1[draw(st.integers(0, 5))]
            A1[:, 5] = 0.0
        elif a1 == "zero":
            A1[:] = 0.0
        elif a1 == "nan":
            A1[rng.integers(6), rng.integers(6)] = draw(st.sampled_from([math.nan, math.inf]))
    m = draw(st.integers(1, 6))
    a2 = draw(st.sampled_from(["position", "random", "dependent", "badshape"]))
    if a2 == "position":
        m = 3
        A2 = np.eye(3, 6)
    else:
        A2 = rng.normal(size=(m, 6))
        if a2 == "dependent" and m > 1:
            A2[-1] = A2[0]
        elif a2 == "badshape":
            A2 = rng.normal(size=(m, draw(st.sampled_from([5, 7]))))
    alpha = rng.normal(size=m) * draw(st.sampled_from([1e-3, 0.1, 1.0, 10.0, 1e6, 1e100]))
    lim = draw(st.sampled_from(["box", "box", "none", "random", "infeasible", "zero"]))
    eta = draw(st.sampled_from([0.25, 0.01, 1.0, 1e-9, 1e6]))
    if lim == "none":
        B, b = np.zeros((0, 6)), np.zeros(0)
    elif lim == "random":
        k = draw(st.integers(1, 20))
        B, b = rng.normal(size=(k, 6)), rng.uniform(-0.5, 1.0, size=k)
    else:
        B = np.vstack([np.eye(6), -np.eye(6)])
        b = np.full(12, {"box": eta, "infeasible": -eta, "zero": 0.0}[lim])
    L = draw(st.sampled_from(["none", "none", "diag", "spd", "notspd", "asym"]))

    def weight():
        if L == "none":
            return None
        if L == "diag":
            return np.diag(rng.uniform(0.01, 100, 6))
        Q = rng.normal(size=(6, 6))
        if L == "spd":
            return Q @ Q.T + 1e-3 * np.eye(6)
        if L == "notspd":
            return -np.eye(6)
        return Q

    method = draw(st.sampled_from(["dnn", "dnn", "exact", "pinv"]))
    options = {}
    if method == "dnn":
        options = {"max_iter": draw(st.integers(1, 2000)),
                   "tol": draw(st.sampled_from([1e-10, 1e-9, 1e-6, 1e-3])),
                   "eps": draw(st.sampled_from([0.01, 1e-3, 1.0]))}
        if draw(st.integers(0, 9)) == 0:  # bad options
            options[draw(st.sampled_from(["max_iter", "tol", "eps", "colour"]))] = draw(
                st.sampled_from([0, -1, math.nan, math.inf, "x", None, 10**30]))
    elif method == "exact" and draw(st.integers(0, 9)) == 0:
        options = {draw(st.sampled_from(["solver", "primal_tol"])): draw(
            st.sampled_from(["nope", -1.0, math.nan]))}
    return dict(A1=A1, A2=A2, alpha=alpha, B=B, b=b, L1=weight(), L2=weight(),
                method=method, options=options)


def run_solve(spec: dict) -> bool:
    qp = RedundancyQP(spec["A1"], spec["A2"], spec["alpha"], spec["B"], spec["b"], spec["L1"],
                      spec["L2"])
    sol = solve(qp, spec["method"], **spec["options"])
    budget = spec["options"].get("max_iter")  # every dnn input is given one
    if spec["method"] == "dnn" and isinstance(budget, int) and sol.iterations > budget:
        raise OverBudget(f"{sol.iterations} network steps, max_iter = {budget}")
    return isinstance(sol, Solution) and _solution_finite(sol)


def fuzz_solve(n: int, seed0: int) -> None:
    drive("solve", qp_input(), run_solve, n, seed0)


SCALED_RUNS = ("circle", "infinity", "square", str(ROOT / "tests/data/runtime/stroke.toml"))
SCALED_TICKS = 60
_AT_SCALE_1: dict = {}


def _short(name: str) -> Scenario:
    sc = Scenario.load(name)
    return sc.with_overrides(mode="sampled", duration=(SCALED_TICKS - 1) / sc.rate)


def scaled_input():
    return st.tuples(st.sampled_from(SCALED_RUNS), st.floats(-4.0, 4.0))


def run_scaled(spec: tuple[str, float]) -> bool:
    name, exponent = spec
    s = 10.0 ** exponent
    if name not in _AT_SCALE_1:
        _AT_SCALE_1[name] = sim_mod.simulate(_short(name), compare_exact=False)
    ref = _AT_SCALE_1[name]
    res = sim_mod.simulate(_short(name).scaled(s), compare_exact=False)
    if res.status != ref.status:
        raise Wrong(f"status {res.status!r} at scale {s:.4g}, {ref.status!r} at 1")
    # The errors are differences of positions of the rig's size (1 m here), so their
    # round-off is of that size: they agree to 1e-9 of themselves or 1e-12 of the rig (1.3e-6
    # m on the infinity sign at scale 1e-3 differs by 2e-15 m from scale 1: 1.6e-9 of the
    # error). The positions agree to 1e-9 of the rig, the bound of tests/test_units.py: a
    # relaxed tick's QP has a condition number of 1e7 and more (note 8), which round-off
    # meets at any scale (1.2e-12 of the rig on the stroke-bound run at scale 3393).
    a, b = res.metrics["max_error_m"] / s, ref.metrics["max_error_m"]
    if not abs(a - b) <= 1e-9 * abs(b) + 1e-12:
        raise Wrong(f"max_error_m/s = {a!r} at scale {s:.4g}, {b!r} at 1")
    gap = float(np.max(np.abs(res.series["p"] / s - ref.series["p"])))
    if not gap <= 1e-9:
        raise Wrong(f"positions/s differ from those at 1 by {gap:.3g} at scale {s:.4g}")
    for key in ("iterations", "status"):
        if not np.array_equal(res.series[key], ref.series[key]):
            bad = int(np.argmax(res.series[key] != ref.series[key]))
            raise Wrong(f"{key} of tick {bad}: {res.series[key][bad]} at scale {s:.4g}, "
                        f"{ref.series[key][bad]} at 1")
    return _finite(res.series["p"]) and _finite(res.series["tau"])


def fuzz_scaled(n: int, seed0: int) -> None:
    drive("scaled", scaled_input(), run_scaled, n, seed0)


# --------------------------------------------------------------------------- files and pages
_JUNK = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\n\r"),
                min_size=21, max_size=60)


@st.composite
def csv_input(draw):
    n = draw(st.integers(2, 6))
    gaps = draw(st.lists(st.sampled_from([1e-300, 1e-12, 1e-6, 1e-3, 0.1, 1.0]),
                         min_size=n - 1, max_size=n - 1))
    t = np.concatenate([[0.0], np.cumsum(gaps)])
    scale = draw(st.sampled_from([1e-3, 1.0, 1e3, 1e300]))
    p = np.array(draw(st.lists(st.lists(st.floats(-1, 1), min_size=3, max_size=3),
                               min_size=n, max_size=n))) * scale
    yaw = draw(st.lists(st.floats(-180, 180), min_size=n, max_size=n))
    junk = draw(st.one_of(st.none(), _JUNK))
    return t.tolist(), p.tolist(), yaw, junk


def run_paths(spec, tmp: Path) -> bool:
    from stewart_dnn.paths import MAX_OVERSHOOT, PoseSamples

    t, p, yaw, junk = spec
    f = tmp / "poses.csv"
    header = "t,x,y,z,roll_deg,pitch_deg,yaw_deg" + (f",{junk}" if junk else "")
    rows = [f"{a!r},{b[0]!r},{b[1]!r},{b[2]!r},0,0,{c!r}" + (",0" if junk else "")
            for a, b, c in zip(t, p, yaw, strict=True)]
    f.write_text("\n".join([header, *rows]) + "\n")
    try:
        path = PoseSamples.from_csv(f)
    except ValueError as exc:
        msg = str(exc)
        if not msg.startswith(str(f)):
            raise Wrong(f"a refusal without its file: {msg[:200]}") from None
        if junk and junk.strip() in msg:
            raise Wrong("the header was echoed") from None
        raise
    ts = np.asarray(t)
    q = np.concatenate([np.linspace(a, b, 200) for a, b in zip(ts[:-1], ts[1:], strict=True)])
    P, _ = path(q)
    pts = np.asarray(p)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    size = max(float(np.max(hi - lo)), 1e-9 * (1.0 + float(np.max(np.abs(pts)))))
    over = float(np.max(np.maximum(P - hi, lo - P)))
    if not over <= MAX_OVERSHOOT * size * (1 + 1e-9):
        raise Wrong(f"an accepted spline leaves its samples' box by {over:.3g} (size {size:.3g})")
    return _finite(P)


def fuzz_paths(n: int, seed0: int, tmp: Path) -> None:
    d = tmp / "paths"
    d.mkdir()
    drive("paths", csv_input(), lambda x: run_paths(x, d), n, seed0)


_OPTIONS = (["compare", "--quick", "--doc"], ["simulate", "circle", "--animate"],
            ["animate", "RUN", "-o"])


def files_input():
    return st.one_of(
        st.tuples(st.just("option"), st.integers(0, len(_OPTIONS) - 1),
                  st.sampled_from(["new", "file", "link", "fifo", "dir"]), st.booleans()),
        st.tuples(st.just("bomb"), st.integers(0, 2 * 10**6), st.booleans()))


def run_files(spec, tmp: Path, run_dir: Path) -> bool:
    import os
    import shutil

    from stewart_dnn import outputs
    from stewart_dnn.animate import load_run

    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    if spec[0] == "bomb":
        _, extra, half = spec
        d = tmp / "run"
        shutil.copytree(run_dir, d)
        with np.load(run_dir / "series.npz") as z:
            series = {k: z[k] for k in z.files}
        np.savez_compressed(d / "series.npz", **series, extra=np.zeros(extra))
        if half:
            (d / outputs.INCOMPLETE_NAME).write_text("x\n")
        samples = len(series["t"])
        declared = sum(v.nbytes + 128 for v in series.values()) + 8 * extra + 128
        refuse = half or declared > samples * 1000 + 256 * (len(series) + 1) + 200 * 8
        try:
            load_run(d)
        except StewartDnnError:
            if not refuse and declared < samples * 1000:
                raise Wrong(f"a run of {samples} samples declaring {declared} B refused") \
                    from None
            raise
        if refuse and (half or declared > samples * 2000):
            raise Wrong(f"accepted: half-written {half}, {declared} B for {samples} samples")
        return True
    _, k, kind, overwrite = spec
    target, precious = tmp / "x.gif", tmp / "precious"
    precious.write_text("precious")
    if kind == "file":
        target.write_text("old")
    elif kind == "link":
        target.symlink_to(precious)
    elif kind == "fifo":
        os.mkfifo(target)
    elif kind == "dir":
        target.mkdir()
    args = [str(run_dir) if a == "RUN" else a for a in _OPTIONS[k]]
    args += [str(target)] + (["--overwrite"] if overwrite else [])
    allowed = kind == "new" or (kind == "file" and overwrite)
    with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = cli.main(args)
        except Reached:
            code = None
    if precious.read_text() != "precious":
        raise Wrong(f"{' '.join(args)} wrote through a link")
    if allowed != (code is None):
        raise Wrong(f"{' '.join(args)}: exit {code}, {'allowed' if allowed else 'refused'} "
                    "by the rule")
    if code is not None:
        raise ValueError(f"refused (exit {code})")
    return True


def fuzz_files(n: int, seed0: int, tmp: Path) -> None:
    import stewart_dnn.animate as animate_mod
    import stewart_dnn.compare as compare_mod

    run_dir = tmp / "saved-run"
    sim_mod.simulate("circle", mode="sampled", duration=0.05, compare_exact="off").save(run_dir)

    def reached(*a, **k):
        raise Reached

    old = (compare_mod.run_compare, animate_mod.animate)
    compare_mod.run_compare = animate_mod.animate = reached
    try:
        drive("files", files_input(), lambda x: run_files(x, tmp / "files", run_dir), n, seed0)
    finally:
        compare_mod.run_compare, animate_mod.animate = old


def page_input():
    host = st.sampled_from(["own", "foreign", "localhost", "junk", "none"])
    origin = st.sampled_from(["own", "foreign", "none", "junk", "https"])
    token = st.sampled_from(["right", "wrong", "none", "cookie", "bad-cookie"])
    return st.tuples(host, origin, token, st.booleans())


def run_page(spec, server) -> bool:
    import http.client

    import viser
    from websockets.exceptions import InvalidStatus, WebSocketException
    from websockets.sync.client import connect

    g = server.stewart_guard
    host_k, origin_k, token_k, websocket = spec
    if websocket and host_k == "none":  # the client always sends its own Host
        host_k = "own"
    hosts = {"own": g.authority, "foreign": f"evil.example:{g.port}",
             "localhost": f"localhost:{g.port}", "junk": "a b\x7f", "none": None}
    origins = {"own": f"http://{g.authority}", "foreign": "http://evil.example",
               "none": None, "junk": "::", "https": f"https://{g.authority}"}
    headers: dict[str, str] = {}
    path = "/"
    if token_k in ("right", "wrong"):
        path = f"/?token={g.token if token_k == 'right' else g.token[:-1] + 'x'}"
    elif token_k in ("cookie", "bad-cookie"):
        headers["Cookie"] = f"{g.cookie}={g.token if token_k == 'cookie' else 'nope'}"
    served_ok = (host_k == "own" and token_k in ("right", "cookie")
                 and (origin_k == "own" or (origin_k == "none" and not websocket)))
    if websocket:
        if hosts[host_k] is not None and host_k != "own":
            headers["Host"] = str(hosts[host_k])
        try:
            with connect(f"ws://{g.authority}{path}", origin=origins[origin_k],
                         additional_headers=headers, open_timeout=20,
                         subprotocols=[f"viser-v{viser.__version__}"]) as c:
                c.recv(timeout=20)
            status = 101
        except InvalidStatus as exc:
            status = exc.response.status_code
        except WebSocketException:  # a header the handshake's parser refuses
            status = 0
    else:
        c = http.client.HTTPConnection("127.0.0.1", g.port, timeout=20)
        try:
            c.putrequest("GET", path, skip_host=True)
            for k, v in {**headers, "Host": hosts[host_k], "Origin": origins[origin_k]}.items():
                if v is not None:
                    c.putheader(k, v)
            c.endheaders()
            r = c.getresponse()
            r.read()
            status = r.status
        except http.client.RemoteDisconnected:  # a header websockets' parser refuses
            status = 0
        finally:
            c.close()
    if (status in (101, 200)) != served_ok:
        raise Wrong(f"{spec}: status {status}, {'served' if served_ok else 'refused'} "
                    "by the rule")
    if not served_ok:
        raise ValueError(f"refused ({status})")
    return True


def fuzz_pages(n: int, seed0: int) -> None:
    from stewart_dnn.view._server import start_server

    with contextlib.redirect_stdout(io.StringIO()):
        server = start_server("127.0.0.1", 0)
    try:
        drive("pages", page_input(), lambda x: run_page(x, server), n, seed0)
    finally:
        server.stop()
# ------------------------------------------------------------------ the controller's tick
_P0 = np.array([0.04, 0.06, 1.05])


def tick_input():
    """Issue 27's tick attacks: a point task far out of reach with a huge gain (its status
    must say how well its relaxed QP was solved), a warm state below STATE_BOUND but beyond
    any answer (it must be reset and the next tick solved), a time beyond any float."""
    return st.one_of(
        st.tuples(st.just("target"), st.floats(0.0, 7.0), st.floats(-2.0, 6.0)),
        st.tuples(st.just("state"), st.floats(8.0, 149.0), st.sampled_from([1.0, -1.0])),
        st.tuples(st.just("time"), st.integers(309, 2000), st.just(0.0)))


def run_tick(spec: tuple[str, float, float]) -> bool:
    from stewart_dnn import Controller
    from stewart_dnn import _kernels as K
    from stewart_dnn.limits import LegSpeedLimit
    from stewart_dnn.trajectories import Circle

    kind, a, b = spec
    eta = 0.5
    if kind == "target":
        target = np.array([10.0 ** a, 0.0, 1.0])
        c = Controller(Geometry.paper(), [PositionTask(target, gain=10.0 ** b)],
                       [LegSpeedLimit(eta)], solver="dnn")
        tau = c.step_arrays(0.0, _P0, np.eye(3))
        tick = c.last
        if not np.max(np.abs(tau)) <= eta:
            raise Wrong(f"max|τ| = {np.max(np.abs(tau)):.6g} above η = {eta}")
        kkt = tick.solution.kkt_residual
        if tick.status == "relaxed" and not kkt <= K.RELAXED_TOL_FACTOR * c.tol:
            raise Wrong(f"status 'relaxed' with a KKT residual of {kkt:.3g}")
        if tick.status == "optimal" and not kkt <= c.tol:
            raise Wrong(f"status 'optimal' with a KKT residual of {kkt:.3g}")
        return _finite(tau)
    c = Controller(Geometry.paper(), Circle([-0.04, 0.06, 1.05], 0.08, 45, 2.0),
                   [LegSpeedLimit(eta)], solver="dnn", gain=50.0)
    if kind == "time":
        c.step_arrays(10 ** int(a), _P0, np.eye(3))  # a ValueError: rejected with a message
        raise Wrong(f"t = 10**{int(a)} accepted")
    c.step_arrays(0.0, _P0, np.eye(3))
    c._v["x"][:] = b * 10.0 ** a  # a stray write into the controller's buffer
    c.step_arrays(0.001, _P0, np.eye(3))
    # solved at once (a negative μ is projected back), failed, or reset: never kept
    if not (c.last.status in ("optimal", "failed") or c.last.state_reset):
        raise Wrong(f"a warm state of {b * 10.0 ** a:.3g} kept (status {c.last.status!r})")
    tau = c.step_arrays(0.002, _P0, np.eye(3))
    if c.last.status != "optimal":
        raise Wrong(f"the tick after a warm state of {b * 10.0 ** a:.3g} is "
                    f"{c.last.status!r}")
    return _finite(tau)


def fuzz_tick(n: int, seed0: int) -> None:
    drive("tick", tick_input(), run_tick, n, seed0)


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel signature the inputs can reach, so
    that no input pays for a compilation: QPs with and without limits (their arrays differ
    in layout), every method, and the CLI's ik/fk."""
    sc = Scenario.load("circle")
    for limits in (sc.limits, ()):
        for L in (None, np.diag(np.arange(1.0, 7.0))):
            qp = RedundancyQP.build(sc.geometry, sc.initial_pose, PositionTask(np.zeros(3)),
                                    limits, L, L)
            for method in ("dnn", "exact", "pinv"):
                solve(qp, method)
    with contextlib.redirect_stdout(io.StringIO()):
        cli.main(["ik"])
        cli.main(["fk", "1", "1", "1", "1", "1", "1"])


# --------------------------------------------------------------------------- sweeps and locks
_NAMES = ["ok", "my sweep", "x/../../escape", "..", ".", "a\\b", "tab\there", "/abs", ""]


def sweeps_input():
    return st.one_of(
        st.tuples(st.just("spec"), st.sampled_from(_NAMES),
                  st.sampled_from([1, 7, 300, 10**6, 10**11]),
                  st.sampled_from([1, 2, 10**6]), st.booleans(),
                  st.sampled_from([0.01, 1.0, 100.0]), st.sampled_from([100.0, 1000.0, 1e5]),
                  st.sampled_from([None, 10.0, 3600.0, 1e6])),
        st.tuples(st.just("lock"), st.sampled_from(["link", "hardlink", "fifo", "file"])))


def run_sweeps(spec, tmp: Path) -> bool:
    """A sweep file with a random name, axis length, Monte Carlo size, run length and
    budget: accepted only within MAX_SWEEP_CELLS and the budget, with a plain name (else
    *wrong*); a refusal names the file. A lock file that is a link, a second name of a
    file or a FIFO: refused, its target untouched (else *wrong*)."""
    import os
    import shutil

    from stewart_dnn.outputs import LOCK_NAME, output_directory
    from stewart_dnn.sweep.spec import MAX_SWEEP_CELLS, estimate_cost, load_spec

    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    if spec[0] == "lock":
        target, d = tmp / "precious.txt", tmp / "out"
        target.write_text("precious\n")
        d.mkdir()
        kind = spec[1]
        {"link": lambda: (d / LOCK_NAME).symlink_to(target),
         "hardlink": lambda: os.link(target, d / LOCK_NAME),
         "fifo": lambda: os.mkfifo(d / LOCK_NAME),
         "file": lambda: (d / LOCK_NAME).write_text("pid 1 (gone)\n")}[kind]()
        try:
            with output_directory(d, "--out", overwrite=True):
                pass
        except StewartDnnError:
            if kind == "file":
                raise Wrong("a lock left by a killed writer was refused") from None
        else:
            if kind != "file":
                raise Wrong(f"a lock that is a {kind} was accepted") from None
        if target.read_text() != "precious\n":
            raise Wrong("the lock wrote through to another file")
        return True
    _, name, num, n_mc, with_mc, duration, rate, budget = spec
    axes = f"eta = {{from = 0.1, to = 0.3, num = {num}}}\n"
    if with_mc:
        axes += f'"geometry.perturb" = {{normal = 0.001, n = {n_mc}}}\n'
    f = tmp / "s.toml"
    f.write_text(f"name = {json.dumps(name)}\nbase = \"circle\"\n[set]\nmode = \"sampled\"\n"
                 f"duration = {duration!r}\nrate = {rate!r}\n[axes]\n{axes}")
    try:
        sw = load_spec(f) if budget is None else load_spec(f, budget_s=budget)
    except StewartDnnError as exc:
        if not str(exc).startswith(str(f)):
            raise Wrong(f"a refusal without its file: {str(exc)[:200]}") from None
        raise
    cells = sw.cells()
    if len(cells) > MAX_SWEEP_CELLS or "/" in sw.name or sw.name in (".", ".."):
        raise Wrong(f"accepted {len(cells)} cells named {sw.name!r}")
    cost = estimate_cost([c.scenario for c in cells if c.scenario is not None])
    if cost > (3600.0 if budget is None else budget):
        raise Wrong(f"accepted a sweep of {cost:.3g} s over its budget")
    return True


def fuzz_sweeps(n: int, seed0: int, tmp: Path) -> None:
    drive("sweeps", sweeps_input(), lambda x: run_sweeps(x, tmp / "sweeps"), n, seed0)


def main(argv_: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000, help="inputs in all (default 10000)")
    ap.add_argument("--seed", type=int, default=0, help="hypothesis seed (default 0)")
    ap.add_argument("--targets",
                    default="scenario,geometry,cli,solve,scaled,paths,files,pages,tick,sweeps",
                    help="comma-separated subset of scenario, geometry, cli, solve, scaled, "
                    "paths, files, pages, tick, sweeps (default all)")

    ap.add_argument("--time-limit", type=float, default=LIMIT_S,
                    help=f"seconds an input may take, 0 for no limit (default {LIMIT_S:g}); "
                         "the work budget (network steps) is always checked")
    args = ap.parse_args(argv_)
    groups = {"scenario": ("scenario-toml", "scenario-dict"), "geometry": ("geometry-load",),
              "cli": ("cli-parse", "cli-main"), "solve": ("solve",), "scaled": ("scaled",),
              "paths": ("paths",), "files": ("files",), "pages": ("pages",),
              "tick": ("tick",), "sweeps": ("sweeps",)}
    chosen = [g.strip() for g in args.targets.split(",") if g.strip()]
    for g in chosen:
        if g not in groups:
            ap.error(f"--targets: unknown target {g!r} (choose from {', '.join(groups)})")
    if args.n < 2 * len(chosen):
        ap.error(f"--n: at least {2 * len(chosen)} (two inputs per target)")
    if not (args.time_limit >= 0 and math.isfinite(args.time_limit)):
        ap.error(f"--time-limit: expected a finite number >= 0, got {args.time_limit}")
    TIME_LIMIT[0] = args.time_limit
    warm_up()
    t0 = time.perf_counter()
    n = args.n
    shares = {"scenario-toml": 0.3, "scenario-dict": 0.15, "geometry-load": 0.15,
              "cli-parse": 0.1, "cli-main": 0.15, "solve": 0.15, "scaled": 0.02,
              "paths": 0.05, "files": 0.02, "pages": 0.02, "tick": 0.02, "sweeps": 0.02}
    shares = {t: w for t, w in shares.items() if any(t in groups[g] for g in chosen)}
    total = sum(shares.values())
    k = {name: max(2, int(n * w / total)) for name, w in shares.items()}
    first = next(iter(k))
    k[first] += max(0, n - sum(k.values()))  # the rounding remainder
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        if "scenario" in chosen:
            fuzz_scenarios(k["scenario-toml"], k["scenario-dict"], args.seed)
        if "geometry" in chosen:
            fuzz_geometry(k["geometry-load"], args.seed + 10, tmp)
        if "cli" in chosen:
            fuzz_cli(k["cli-parse"], k["cli-main"], args.seed + 20, tmp)
        if "solve" in chosen:
            fuzz_solve(k["solve"], args.seed + 30)
        if "scaled" in chosen:
            fuzz_scaled(k["scaled"], args.seed + 40)
        if "paths" in chosen:
            fuzz_paths(k["paths"], args.seed + 50, tmp)
        if "files" in chosen:
            fuzz_files(k["files"], args.seed + 60, tmp)
        if "pages" in chosen:
            fuzz_pages(k["pages"], args.seed + 70)
        if "tick" in chosen:
            fuzz_tick(k["tick"], args.seed + 80)
        if "sweeps" in chosen:
            fuzz_sweeps(k["sweeps"], args.seed + 90, tmp)
    wall = time.perf_counter() - t0
    t = TALLY
    for target, row in t.per_target.items():
        print(f"  {target:14s} " + ", ".join(f"{v} {k}" for k, v in row.items()))
    for target, outcome, detail, inp in t.failures:
        print(f"--- {target}: {outcome}: {detail}\n    input: {inp!r}"[:4000])
    print(f"wall time {wall:.1f} s")
    limit = f"{args.time_limit:g} s an input" if args.time_limit else "no time limit"
    print(f"budget: a network solve's max_iter steps; {limit}")
    print(f"{t.n} inputs: {t.ok} ok, {t.rejected} rejected with a message, "
          f"{t.tracebacks} tracebacks, {t.nan} NaN, {t.over_budget} over budget, "
          f"{t.wrong} wrong")
    return 0 if (t.tracebacks + t.nan + t.over_budget + t.wrong) == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
