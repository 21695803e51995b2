"""The package's layout keeps its promises: no import cycle, no private name shared, every package documented.

The import graph is read from the source (every ``import`` and ``from ... import`` statement, relative
ones resolved, those inside functions included), so a lazy import cannot hide a cycle.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

import repswitch

ROOT = Path(repswitch.__file__).resolve().parent


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = path.relative_to(ROOT.parent).with_suffix("").parts
        package = parts[-1] == "__init__"
        name = ".".join(parts[:-1] if package else parts)
        out[name] = (path, package)
    return out


MODULES = _modules()


def _imports(name: str, path: Path, package: bool):
    """``(target module, imported names, line)`` of every import statement of one module."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    here = name.split(".") if package else name.split(".")[:-1]
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = here[: len(here) - (node.level - 1)] if node.level > 1 else here
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target == "repswitch" or target.startswith("repswitch."):
                yield target, [a.name for a in node.names], node.lineno
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("repswitch"):
                    yield a.name, [], node.lineno


def _graph() -> dict[str, set[str]]:
    graph = {}
    for name, (path, package) in MODULES.items():
        deps = set()
        for target, names, _ in _imports(name, path, package):
            for candidate in [target] + [f"{target}.{n}" for n in names]:
                if candidate in MODULES and candidate != name:
                    deps.add(candidate)
        graph[name] = deps
    return graph


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    counter = 0
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = counter
                    counter += 1
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.append(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
    return out


def test_the_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_lazy_imports_included():
    assert _cycles(_graph()) == []


def test_no_private_name_is_imported_from_another_module():
    shared = [f"{path.relative_to(ROOT.parent)}:{line} imports {n} from {target}"
              for name, (path, package) in MODULES.items()
              for target, names, line in _imports(name, path, package)
              for n in names if n.startswith("_") and not n.startswith("__") and target != name]
    assert shared == []


@pytest.mark.parametrize("name", sorted(n for n, (_, package) in MODULES.items() if package))
def test_every_package_says_what_it_answers(name):
    path, _ = MODULES[name]
    doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8")))
    assert doc and len(doc.split()) >= 8, f"{name} has no docstring saying what it is for"
