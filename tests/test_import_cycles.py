"""No two modules of bt_interp import each other, directly or round a loop (issue 16).

Every import counts, the ones inside functions and under `TYPE_CHECKING` too: a loop of
lazy imports is still a loop in the design.  `from pkg import name` is an arrow to the module
`pkg.name` when there is one, else to `pkg` (its `__init__`); a package's `__init__` that defines
nothing (it only hands its modules' names on) is where imports go through, not a module that
takes part; one that defines code is a module like any other.
"""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / "bt_interp"


def _modules() -> dict[str, Path]:
    out = {}
    for p in PKG.rglob("*.py"):
        parts = list(p.relative_to(PKG.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = p
    return out


def _arrows(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name in modules)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[:len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:
                sub = f"{target}.{a.name}"
                if sub in modules:
                    found.add(sub)
                elif target in modules:
                    found.add(target)
    found.discard(name)
    return found


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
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

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _is_face(path: Path) -> bool:
    """An `__init__.py` that defines nothing: imports, a docstring, `__all__`."""
    if path.name != "__init__.py":
        return False
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)) or (isinstance(node, ast.Expr)
                                                             and isinstance(node.value, ast.Constant)):
            continue
        if isinstance(node, ast.Assign) and all(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            continue
        return False
    return True


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    faces = {m for m, p in modules.items() if _is_face(p)}
    return {m: {t for t in _arrows(m, p, modules) if t not in faces} for m, p in modules.items() if m not in faces}


#: circles left on purpose, each with its owner: nothing else may close one
KNOWN: list[list[str]] = []  # none left: a new circle is a failure


def test_no_import_circles():
    assert _circles(_graph()) == KNOWN


def test_the_check_sees_a_circle():
    """The check can fail: the loop the issue named (tree <-> api through `_no_gc`) is one."""
    graph = _graph()
    assert "bt_interp.engine.tree" in graph["bt_interp.api"]
    graph["bt_interp.engine.tree"].add("bt_interp.api")
    assert ["bt_interp.api", "bt_interp.engine.tree"] in _circles(graph)
