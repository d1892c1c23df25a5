"""Calls between kernels compile each callee once: no constant int/bool arguments, no
omitted defaults, no ``None`` (see ``stewart_dnn._kernels.jit``).

Numba compiles a kernel once per distinct argument type, and ``f(x, 50)`` types its 50 as
``Literal[int](50)``: every distinct constant (and every omitted default) at a call site
compiled the callee, and all it calls, once more — a large part of the first run's compile.
This test reads the kernels' source and fails on any such call, naming it.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import stewart_dnn._kernels as K

_DIR = Path(K.__file__).parent


def _kernels() -> tuple[dict[str, ast.FunctionDef], set[str], set[str]]:
    """Compiled kernels by name, the inlined ones (numba inlines them before typing), and
    the module-level int/bool constants (numba freezes a global as a literal)."""
    defs: dict[str, ast.FunctionDef] = {}
    inlined: set[str] = set()
    consts: set[str] = set()
    for path in _DIR.glob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                decos = {d.id for d in node.decorator_list if isinstance(d, ast.Name)}
                if decos & {"_jit", "_pjit"}:
                    defs[node.name] = node
                elif "_jit_inline" in decos:
                    inlined.add(node.name)
            elif isinstance(node, ast.Assign):
                values = node.value.elts if isinstance(node.value, ast.Tuple) else [node.value]
                for target in node.targets:
                    names = target.elts if isinstance(target, ast.Tuple) else [target]
                    for name, value in zip(names, values * len(names), strict=False):
                        if (isinstance(name, ast.Name) and isinstance(value, ast.Constant)
                                and isinstance(value.value, (bool, int))):
                            consts.add(name.id)
    return defs, inlined, consts


def _specialising_calls() -> list[str]:
    defs, inlined, consts = _kernels()
    found = []
    for path in sorted(_DIR.glob("*.py")):
        # calls inside compiled or inlined kernels (a call from Python types 50 as int64)
        bodies = [n for n in ast.parse(path.read_text()).body if isinstance(n, ast.FunctionDef)
                  and (n.name in defs or n.name in inlined)]
        for node in (sub for body in bodies for sub in ast.walk(body)):
            if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id in defs and node.func.id not in inlined):
                continue
            what = []
            for i, arg in enumerate(node.args):
                if isinstance(arg, ast.UnaryOp):
                    arg = arg.operand
                if isinstance(arg, ast.Constant) and (arg.value is None
                                                      or isinstance(arg.value, (bool, int))):
                    what.append(f"argument {i} is the constant {arg.value!r}")
                elif isinstance(arg, ast.Name) and arg.id in consts:
                    what.append(f"argument {i} is the constant {arg.id}")
            given = len(node.args) + len(node.keywords)
            if given < len(defs[node.func.id].args.args):
                what.append("a default is omitted")
            if what:
                found.append(f"{path.name}:{node.lineno} {node.func.id}: {'; '.join(what)}")
    return found


def test_no_call_between_kernels_specialises_its_callee():
    assert _specialising_calls() == []


def test_the_check_sees_a_specialising_call(tmp_path, monkeypatch):
    # the test above can fail: a module with a literal argument and an omitted default
    (tmp_path / "m.py").write_text(
        "N = 50\n\n@_jit\ndef f(a, n, flag=True):\n    return a\n\n"
        "@_jit\ndef g(a):\n    return f(a, N) + f(a, 3, False)\n")
    monkeypatch.setattr(sys.modules[__name__], "_DIR", tmp_path)
    found = _specialising_calls()
    assert any("constant N" in f and "omitted" in f for f in found)
    assert any("constant 3" in f and "constant False" in f for f in found)


def test_every_kernel_is_stamped_with_the_whole_package(tmp_path):
    # a kernel's cached code contains the kernels it calls from other files, so its cache
    # entry must go stale when any kernel file changes, not only its own
    import shutil

    from stewart_dnn._kernels import jit, loops, plant

    kernels = (loops.sampled_loop, plant.plant_step, K.jacobian_into)
    stamps = {d._cache._impl.locator.get_source_stamp() for d in kernels}
    assert stamps == {jit.kernels_source_stamp()}
    copy = tmp_path / "k"
    shutil.copytree(_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = jit.kernels_source_stamp(copy)
    assert before == jit.kernels_source_stamp()
    (copy / "plant.py").write_text((copy / "plant.py").read_text() + "\n# changed\n")
    assert jit.kernels_source_stamp(copy) != before


def test_the_re_export_table_holds_no_kernel_and_no_stamp(tmp_path):
    # `_kernels/__init__.py` is left out of the stamp, which is right only while it defines
    # no kernel: every name it exports comes from a sibling module
    import shutil

    import stewart_dnn._kernels as package
    from stewart_dnn._kernels import jit

    tree = ast.parse((_DIR / "__init__.py").read_text())
    defined = [n.name for n in tree.body if isinstance(n, ast.FunctionDef | ast.ClassDef)]
    assert sorted(defined) == ["__dir__", "__getattr__"]  # no kernel, decorated or not
    called = {ast.unparse(n.func) for n in ast.walk(tree) if isinstance(n, ast.Call)}
    assert not {c for c in called if "jit" in c}, called
    assert len(package._EXPORTS) > 200 and "controller_tick_packed" in dir(package)
    copy = tmp_path / "k"
    shutil.copytree(_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = jit.kernels_source_stamp(copy)
    (copy / "__init__.py").write_text((copy / "__init__.py").read_text() + "\n# changed\n")
    assert jit.kernels_source_stamp(copy) == before


# Issue 16: narrow signatures. A kernel that needs more groups them into the declared
# named tuples of ``_kernels.qp`` (QPArrays, TickQP, Answer, NetworkConstants) or a buffer
# with a named layout (``_kernels.layout``).
MAX_KERNEL_PARAMETERS = 12


def _wide_kernels(directory: Path) -> list[str]:
    wide = []
    for path in sorted(directory.glob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef):
                n = len(node.args.posonlyargs) + len(node.args.args) + len(node.args.kwonlyargs)
                if n > MAX_KERNEL_PARAMETERS:
                    wide.append(f"{path.name}:{node.lineno} {node.name}: {n} parameters")
    return wide


def test_no_kernel_takes_more_than_twelve_parameters():
    assert _wide_kernels(_DIR) == []


def test_the_width_check_sees_a_wide_kernel(tmp_path):
    args = ", ".join(f"a{i}" for i in range(13))
    (tmp_path / "m.py").write_text(f"@_jit\ndef f({args}):\n    return a0\n")
    assert _wide_kernels(tmp_path) == ["m.py:2 f: 13 parameters"]
