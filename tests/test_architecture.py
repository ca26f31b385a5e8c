"""The import graph of ``src/cmommt``, built from the source: no cycles, declared layers.

Every ``.py`` file under ``src/cmommt`` is parsed with :mod:`ast` and every import of a
``cmommt`` module is collected, at module level and inside functions alike (a lazy import
is still a dependency).  Imports under ``if TYPE_CHECKING:`` are left out of the layer
check (they never run, and annotations may name a higher layer's types), but not out of
the cycle check between files: a loop that only the type checker sees is still two
modules that each need the other to be understood.

Resolution: ``import cmommt.a.b`` is an edge to module ``cmommt.a.b``; ``from cmommt.a
import b`` is an edge to ``cmommt.a.b`` when ``b`` is a submodule, otherwise to
``cmommt.a`` (the package's ``__init__``).  Importing a submodule also runs its parent
packages' ``__init__`` files; those implicit edges are not counted, since every package
that re-exports its submodules would otherwise form a cycle with each of them.  A package
``__init__`` is the node of the package name (``cmommt.sim`` is ``sim/__init__.py``), and
``cmommt`` is ``cmommt/__init__.py``, which only re-exports the version
(:mod:`cmommt._version`), so that modules importing the version do not depend on it.

Checked: (a) no cycle among files, with or without the imports under ``TYPE_CHECKING``;
(b) no cycle among the parts of the package -- the
subpackages (``cmommt.sim``, ``cmommt.mld``, ...) and each top-level module as its own
node; (c) every import between parts goes down the declared :data:`LAYERS`.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "cmommt"

#: The layers, lowest first.  A part may import only parts of strictly lower layers, so
#: parts of one layer are independent of each other.  Names not (yet) in the tree are
#: allowed, so the order can be declared before a part exists.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("cmommt._version", "cmommt.errors"),
    ("cmommt", "cmommt.validation", "cmommt.registry"),
    ("cmommt.fileio", "cmommt.config"),
    ("cmommt.sim", "cmommt.solvers"),   # the simulator and the MILP backends are apart
    ("cmommt.mld",                      # uses the solvers' MILP and the shared eq. (2)
     "cmommt.lattice"),                 # motion lattice + one robot's DP: for analysis and controllers
    ("cmommt.planning",                 # model bank and solve seam, above mld and solvers
     "cmommt.analysis"),                # post-hoc analysis of runs (upper bound)
    ("cmommt.controllers",),
    ("cmommt.rl", "cmommt.viz"),
    ("cmommt.experiments",),
    ("cmommt.training",),               # trains the learned controller; uses the seeds
    ("cmommt.cli",),
    ("cmommt.__main__",),
)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


class _Imports(ast.NodeVisitor):
    """Names of the ``cmommt`` modules one file imports (resolved, see module docstring)."""

    def __init__(self, module: str, is_package: bool, modules: dict[str, Path],
                 type_checking: bool = False) -> None:
        self.package = module if is_package else module.rpartition(".")[0]
        self.modules = modules
        self.type_checking = type_checking
        self.found: set[str] = set()
        self.unresolved: set[str] = set()

    def _add(self, name: str) -> None:
        if name.split(".")[0] != "cmommt":
            return
        if name in self.modules:
            self.found.add(name)
        else:
            self.unresolved.add(name)

    def visit_If(self, node: ast.If) -> None:
        if _is_type_checking(node.test) and not self.type_checking:
            for child in node.orelse:
                self.visit(child)
        else:
            self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        for alias in node.names:
            self._add(alias.name)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        if node.level:
            base = self.package.split(".")
            base = base[: len(base) - node.level + 1]
            base_name = ".".join(base + ([node.module] if node.module else []))
        else:
            base_name = node.module or ""
        for alias in node.names:
            sub = f"{base_name}.{alias.name}"
            self._add(sub if sub in self.modules else base_name)


def import_graph(type_checking: bool = False) -> dict[str, set[str]]:
    """``{module: modules it imports}`` over every file of the package (no self-edges);
    with ``type_checking``, the imports under ``if TYPE_CHECKING:`` too."""
    modules = _modules()
    graph: dict[str, set[str]] = {}
    unresolved: dict[str, set[str]] = {}
    for name, path in modules.items():
        visitor = _Imports(name, path.name == "__init__.py", modules, type_checking)
        visitor.visit(ast.parse(path.read_text(encoding="utf-8"), filename=str(path)))
        graph[name] = visitor.found - {name}
        if visitor.unresolved:
            unresolved[name] = visitor.unresolved
    assert not unresolved, f"imports of cmommt modules that do not exist: {unresolved}"
    return graph


def part_of(module: str) -> str:
    """The part a module belongs to: its subpackage, or the top-level module itself."""
    parts = module.split(".")
    if len(parts) == 1:
        return module  # cmommt/__init__.py
    candidate = ".".join(parts[:2])
    if len(parts) > 2 or (PACKAGE / parts[1]).is_dir():
        return candidate
    return module


def part_graph(graph: dict[str, set[str]]) -> dict[str, set[str]]:
    out: dict[str, set[str]] = defaultdict(set)
    for src, targets in graph.items():
        out[part_of(src)]
        for dst in targets:
            if part_of(dst) != part_of(src):
                out[part_of(src)].add(part_of(dst))
    return dict(out)


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle as ``[a, b, ..., a]``, or ``None`` (depth-first search, sorted order)."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state:
            found = visit(start)
            if found:
                return found
    return None


def components(graph: dict[str, set[str]]) -> list[dict[str, set[str]]]:
    """The strongly connected components with a cycle, each as its own subgraph."""
    nodes = set(graph) | {n for targets in graph.values() for n in targets}
    reach = {n: _reachable(graph, n) for n in nodes}
    seen: set[str] = set()
    out = []
    for n in sorted(nodes):
        if n in seen or n not in reach[n]:
            continue
        component = {m for m in reach[n] if n in reach[m]}
        seen |= component
        out.append({m: graph.get(m, set()) & component for m in component})
    return out


def all_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle per strongly connected component (of more than one node), sorted."""
    return [find_cycle(sub) for sub in components(graph)]


def _reachable(graph: dict[str, set[str]], start: str) -> set[str]:
    """Nodes reachable from ``start`` by at least one edge."""
    todo, found = list(graph.get(start, ())), set()
    while todo:
        n = todo.pop()
        if n not in found:
            found.add(n)
            todo.extend(graph.get(n, ()))
    return found


def _message(kind: str, graph: dict[str, set[str]]) -> str:
    """Each tangle: one cycle through it, then every edge inside it (all must be cut)."""
    lines = [f"import cycles between {kind}:"]
    for sub in components(graph):
        lines.append("  cycle " + " -> ".join(find_cycle(sub)) + "; edges inside:")
        lines += [f"    {a} -> {b}" for a in sorted(sub) for b in sorted(sub[a])]
    return "\n".join(lines)


def test_no_import_cycle_between_files():
    graph = import_graph()
    assert not all_cycles(graph), _message("files", graph)


def test_no_import_cycle_between_files_under_type_checking():
    graph = import_graph(type_checking=True)
    assert not all_cycles(graph), _message("files (imports under TYPE_CHECKING counted)",
                                           graph)


def test_no_import_cycle_between_packages():
    parts = part_graph(import_graph())
    assert not all_cycles(parts), _message("parts of cmommt", parts)


def test_imports_go_down_the_declared_layers():
    layer = {name: i for i, names in enumerate(LAYERS) for name in names}
    graph = import_graph()
    undeclared = sorted({part_of(m) for m in graph} - set(layer))
    upward = sorted(
        f"{src} -> {dst}" for src, targets in graph.items() for dst in targets
        if part_of(src) != part_of(dst) and part_of(src) in layer and part_of(dst) in layer
        and layer[part_of(dst)] >= layer[part_of(src)])
    order = " < ".join("/".join(names) for names in LAYERS)
    assert not undeclared and not upward, (
        f"parts missing from LAYERS (declare their place): {undeclared}; imports that do "
        f"not go down the layers ({order}):\n  " + "\n  ".join(upward))


# ---------------------------------------------------------------- the checker itself
def test_cycle_finder_on_known_graphs():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": set()}) is None
    assert all_cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": {"b2", "c"}, "b2": set(), "c": {"b"}}) == [
        "b", "c", "b"]
    # Two separate cycles are both reported; a diamond is not a cycle.
    two = {"a": {"b"}, "b": {"a", "c"}, "c": {"d"}, "d": {"e"}, "e": {"c"}, "x": {"y", "z"},
           "y": {"w"}, "z": {"w"}, "w": set()}
    assert all_cycles(two) == [["a", "b", "a"], ["c", "d", "e", "c"]]


def test_resolution_of_import_forms(tmp_path: Path):
    modules = {"cmommt": PACKAGE, "cmommt.sim": PACKAGE, "cmommt.sim.views": PACKAGE,
               "cmommt.sim.world": PACKAGE, "cmommt.config": PACKAGE}
    source = (
        "from typing import TYPE_CHECKING\n"
        "import numpy\n"
        "from cmommt.sim import views\n"          # submodule -> the submodule
        "from cmommt.sim import Geometry\n"       # a name -> the package __init__
        "from . import world\n"                   # relative, from inside cmommt.sim
        "def f():\n"
        "    from cmommt.config import Scenario\n"  # lazy imports count
        "if TYPE_CHECKING:\n"
        "    from cmommt.viz import plot_run\n"     # ignored
    )
    visitor = _Imports("cmommt.sim.result", False, modules)
    visitor.visit(ast.parse(source))
    assert visitor.found == {"cmommt.sim.views", "cmommt.sim", "cmommt.sim.world",
                             "cmommt.config"}
    assert not visitor.unresolved
    assert part_of("cmommt.sim.views") == "cmommt.sim"
    assert part_of("cmommt.config") == "cmommt.config" and part_of("cmommt") == "cmommt"
