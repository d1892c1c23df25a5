"""The package's structure in numbers: import cycles, private names imported across modules,
the largest files, the longest functions and the widest signatures.

    python scripts/structure.py            # a summary
    python scripts/structure.py --list     # every offender, named

Limits it checks (docs/architecture.md): no file over 700 lines, no function over 120 lines,
no public signature over 10 parameters, no kernel (``_kernels/``) over 12; 0 import cycles
(imports inside functions count); no module importing another module's private name
(the package's kernel layer ``_kernels``, which every module may import, aside).
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "src" / "stewart_dnn"
MAX_FILE, MAX_FUNCTION, MAX_PUBLIC_SIGNATURE, MAX_KERNEL_SIGNATURE = 700, 120, 10, 12


def _module(f: Path, pkg: Path) -> str:
    parts = list(f.relative_to(pkg.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _resolve(node: ast.ImportFrom, here: list[str]) -> str:
    if not node.level:
        return node.module or ""
    base = here[: len(here) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def analyse(pkg: Path = PKG) -> dict:
    files = {_module(f, pkg): f for f in sorted(pkg.rglob("*.py"))}
    root = pkg.name
    edges: dict[str, set[str]] = {m: set() for m in files}
    private, sizes, functions, signatures = [], [], [], []
    for m, f in files.items():
        text = f.read_text()
        sizes.append((len(text.splitlines()), str(f.relative_to(pkg))))
        tree = ast.parse(text)
        here = m.split(".") if f.name == "__init__.py" else m.split(".")[:-1]
        kernel = f"{root}._kernels" in m
        aliases: dict[str, str] = {}  # local names bound to a module of the package
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                mod = _resolve(node, here)
                for a in node.names:
                    if f"{mod}.{a.name}" in files:
                        aliases[a.asname or a.name] = f"{mod}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in files and a.asname:
                        aliases[a.asname] = a.name
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id in aliases and node.attr.startswith("_")
                    and not node.attr.startswith("__") and aliases[node.value.id] != m
                    and not (kernel and aliases[node.value.id].startswith(f"{root}._kernels"))):
                private.append(f"{m} uses {aliases[node.value.id]}.{node.attr}")
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in files and a.name not in (m, root):
                        edges[m].add(a.name)
            elif isinstance(node, ast.ImportFrom):
                mod = _resolve(node, here)
                for a in node.names:
                    full = f"{mod}.{a.name}"
                    target = full if full in files else mod
                    if target in files and target not in (m, root):
                        edges[m].add(target)
                    if (a.name.startswith("_") and not a.name.startswith("__")
                            and mod.startswith(root) and target != m
                            and full != f"{root}._kernels"  # the kernel layer itself
                            and not (kernel and target.startswith(f"{root}._kernels"))):
                        private.append(f"{m} imports {mod}.{a.name}")
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = (node.end_lineno or node.lineno) - node.lineno + 1
                where = f"{f.relative_to(pkg)}:{node.lineno} {node.name}"
                functions.append((n, where))
                a = node.args
                params = [*a.posonlyargs, *a.args, *a.kwonlyargs]
                count = len([p for p in params if p.arg not in ("self", "cls")])
                count += (a.vararg is not None) + (a.kwarg is not None)
                public = not node.name.startswith("_") or node.name == "__init__"
                signatures.append((count, where, kernel, public))
    return {"cycles": _cycles(edges), "private": private, "sizes": sorted(sizes, reverse=True),
            "functions": sorted(functions, reverse=True),
            "signatures": sorted(signatures, key=lambda s: -s[0])}


def _cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    sys.setrecursionlimit(10000)

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--list", action="store_true", help="name every offender")
    args = p.parse_args(argv)
    a = analyse()
    long_files = [s for s in a["sizes"] if s[0] > MAX_FILE]
    long_fns = [f for f in a["functions"] if f[0] > MAX_FUNCTION]
    wide_public = [s for s in a["signatures"] if not s[2] and s[3] and s[0] > MAX_PUBLIC_SIGNATURE]
    wide_kernels = [s for s in a["signatures"] if s[2] and s[0] > MAX_KERNEL_SIGNATURE]
    print(f"import cycles: {len(a['cycles'])}")
    print(f"private names imported across modules: {len(a['private'])}")
    print(f"largest file: {a['sizes'][0][1]} ({a['sizes'][0][0]} lines); "
          f"files over {MAX_FILE} lines: {len(long_files)}")
    print(f"longest function: {a['functions'][0][1]} ({a['functions'][0][0]} lines); "
          f"functions over {MAX_FUNCTION} lines: {len(long_fns)}")
    pub = [s for s in a["signatures"] if not s[2] and s[3]]
    ker = [s for s in a["signatures"] if s[2]]
    print(f"widest public signature: {pub[0][1]} ({pub[0][0]} parameters); "
          f"over {MAX_PUBLIC_SIGNATURE}: {len(wide_public)}")
    print(f"widest kernel signature: {ker[0][1]} ({ker[0][0]} parameters); "
          f"over {MAX_KERNEL_SIGNATURE}: {len(wide_kernels)}")
    if args.list:
        for c in a["cycles"]:
            print("cycle:", " ".join(c))
        for line in a["private"]:
            print("private:", line)
        for n, f in long_files:
            print(f"file: {f} {n}")
        for n, f in long_fns:
            print(f"function: {f} {n}")
        for n, f, _, _ in wide_public + wide_kernels:
            print(f"signature: {f} {n}")
    bad = a["cycles"] or a["private"] or long_files or long_fns or wide_public or wide_kernels
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
