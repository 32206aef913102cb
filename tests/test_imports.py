"""Imports run one way: entrypoints -> registry -> algorithms -> core (STYLE.md, issue #13).

Every module under ``src/rllab3`` is parsed with ``ast`` (nothing is imported) and every import
becomes an edge of the module graph, wherever it is written: at the top, inside a function, under
``if TYPE_CHECKING:``. Counted as imports:

- ``import a.b.c``: an edge to ``a.b.c``;
- ``from a.b import y``: an edge to ``a.b.y`` when that is a module, else to ``a.b`` (``y`` is
  then a name defined in ``a/b/__init__.py``); relative forms (``from . import x``,
  ``from ..config import RunConfig``) are resolved against the importing module's package;
- ``importlib.import_module("a.b")`` (and ``__import__``) with a literal string;
- a string constant ``"a.b:function"`` naming a module of the package (the registry's lazy
  trainer targets).

Importing a package's submodule is NOT counted as importing the package's ``__init__``, though
Python runs it first: ``import rllab3.algorithms.sb3`` is an edge to ``rllab3.algorithms.sb3``
only. Otherwise every module of a package would sit in a cycle with an ``__init__`` that imports
one of them, and the cycles printed would be noise rather than to-do items.

Imports of other packages (torch, stable_baselines3, ...) are ignored.
"""

from __future__ import annotations

import ast
import fnmatch
from dataclasses import dataclass
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src"

# The layers, lowest first. A module may import its own layer and the layers below it.
CORE, ALGORITHMS, REGISTRY = "core", "algorithms", "registry"
LAUNCH, ENTRYPOINT = "launch", "entrypoint"  # launch: pre-flight, plans, jobs, groups
LAYER_ORDER = (CORE, ALGORITHMS, REGISTRY, LAUNCH, ENTRYPOINT)

# Which layer a module is in: the first matching pattern (fnmatch) wins.
LAYERS: list[tuple[str, str]] = [
    ("rllab3.cli", ENTRYPOINT),
    ("rllab3.__main__", ENTRYPOINT),
    ("rllab3.evaluate", ENTRYPOINT),
    ("rllab3.report.__main__", ENTRYPOINT),
    ("rllab3.registry", REGISTRY),
    ("rllab3.launch", LAUNCH),
    ("rllab3.launch.*", LAUNCH),
    ("rllab3.algorithms", ALGORITHMS),  # the package docstring; the registry is rllab3.registry
    ("rllab3.algorithms.*", ALGORITHMS),
    ("rllab3", CORE),  # the package __init__ (registers the env)
    ("rllab3.*", CORE),  # config, rundir, runner, evaluation, envs.*, report library, ...
]


@dataclass(frozen=True)
class Edge:
    """``importer`` imports ``imported`` at ``path:line`` (``how``: import, from, importlib,
    target)."""

    importer: str
    imported: str
    path: str
    line: int
    how: str

    def __str__(self) -> str:
        return f"{self.importer} -> {self.imported} ({self.path}:{self.line}, {self.how})"


def package_modules(src: Path, package: str) -> dict[str, Path]:
    """Every module of ``package`` under ``src``: dotted name -> file (``__init__.py`` is the
    package itself)."""
    modules = {}
    for path in sorted((src / package).rglob("*.py")):
        parts = list(path.relative_to(src).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        modules[".".join(parts)] = path
    return modules


def _resolve_relative(module: str, is_package: bool, level: int, name: str | None) -> str:
    """The absolute name of ``from <level dots><name> import ...`` written in ``module``."""
    base = module.split(".") if is_package else module.split(".")[:-1]
    if level > 1:
        base = base[: len(base) - (level - 1)]
    return ".".join(base + ([name] if name else []))


def _literal_import_call(node: ast.Call) -> str | None:
    """``"a.b"`` of ``importlib.import_module("a.b")`` / ``import_module("a.b")`` /
    ``__import__("a.b")``."""
    func = node.func
    name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", None)
    if name not in {"import_module", "__import__"} or not node.args:
        return None
    arg = node.args[0]
    return arg.value if isinstance(arg, ast.Constant) and isinstance(arg.value, str) else None


def module_imports(
    module: str, path: Path, modules: dict[str, Path], package: str, shown: str
) -> list[Edge]:
    """Every import of ``module`` (file ``path``, named ``shown`` in messages) that lands in
    ``package``, as edges."""
    is_package = path.name == "__init__.py"
    edges = []

    def add(target: str, node: ast.AST, how: str) -> None:
        if target == package or target.startswith(package + "."):
            # an unknown name (a typo, a module not written yet) still names its nearest module
            while target not in modules and "." in target:
                target = target.rsplit(".", 1)[0]
            if target != module:
                edges.append(Edge(module, target, shown, node.lineno, how))

    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=shown)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                add(alias.name, node, "import")
        elif isinstance(node, ast.ImportFrom):
            base = (
                _resolve_relative(module, is_package, node.level, node.module)
                if node.level
                else node.module or ""
            )
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                add(sub if sub in modules else base, node, "from")
        elif isinstance(node, ast.Call) and (target := _literal_import_call(node)):
            add(target, node, "importlib")
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            target, colon, attr = node.value.partition(":")
            if colon and attr.isidentifier() and target in modules:
                add(target, node, "target")
    return list(dict.fromkeys(edges))  # one edge per line, however many names it imports


def module_graph(src: Path, package: str) -> tuple[dict[str, set[str]], list[Edge]]:
    """The import graph of ``package`` under ``src``: module -> the modules it imports, and the
    edges with where each import is written."""
    modules = package_modules(src, package)
    edges = [
        edge
        for name, path in modules.items()
        for edge in module_imports(
            name, path, modules, package, path.relative_to(src.parent).as_posix()
        )
    ]
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for edge in edges:
        graph[edge.importer].add(edge.imported)
    return graph, edges


def _strongly_connected(graph: dict[str, set[str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative order, sorted for stable output)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    components = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for succ in sorted(graph[node]):
            if succ not in index:
                visit(succ)
                low[node] = min(low[node], low[succ])
            elif succ in on_stack:
                low[node] = min(low[node], index[succ])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            components.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return components


def _shortest_cycle_through(graph: dict[str, set[str]], start: str, within: set[str]) -> list[str]:
    """The shortest path start -> ... -> start inside ``within`` (breadth first)."""
    parent: dict[str, str] = {}
    frontier = [start]
    while frontier:
        nxt = []
        for node in frontier:
            for succ in sorted(graph[node] & within):
                if succ == start:
                    path = [node]
                    while path[-1] != start:
                        path.append(parent[path[-1]])
                    return [*reversed(path), start]
                if succ not in parent:
                    parent[succ] = node
                    nxt.append(succ)
        frontier = nxt
    return []


def import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Cycles of the graph, each as ``[a, b, ..., a]``: for every module in a cycle, the shortest
    cycle through it (duplicates removed), so each tangle shows its short loops."""
    found: dict[tuple[str, ...], list[str]] = {}
    for component in _strongly_connected(graph):
        members = set(component)
        if len(component) == 1 and component[0] not in graph[component[0]]:
            continue
        for node in component:
            cycle = _shortest_cycle_through(graph, node, members)
            ring = cycle[:-1]
            first = ring.index(min(ring))
            canonical = ring[first:] + ring[:first]
            found.setdefault(tuple(canonical), [*canonical, canonical[0]])
    return sorted(found.values())


def layer_of(module: str, layers: list[tuple[str, str]] = LAYERS) -> str:
    for pattern, layer in layers:
        if fnmatch.fnmatchcase(module, pattern):
            return layer
    raise LookupError(f"{module} has no layer: add a pattern for it to LAYERS in {__file__}")


def wrong_way_imports(
    edges: list[Edge], layers: list[tuple[str, str]] = LAYERS, order: tuple[str, ...] = LAYER_ORDER
) -> list[str]:
    """The edges that import a higher layer than their own, one line each."""
    rank = {layer: i for i, layer in enumerate(order)}
    wrong = []
    for edge in edges:
        src, dst = layer_of(edge.importer, layers), layer_of(edge.imported, layers)
        if rank[dst] > rank[src]:
            wrong.append(f"{src} imports {dst}: {edge}")
    return sorted(set(wrong))


def _cycle_report(cycles: list[list[str]]) -> str:
    return "\n".join(" -> ".join(cycle) for cycle in cycles)


# --- the graph functions, on a tiny synthetic package -------------------------------------


def _write_package(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / "pkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return root


def test_graph_finds_a_cycle_through_lazy_relative_and_importlib_imports(tmp_path):
    src = _write_package(
        tmp_path,
        {
            "__init__.py": "",
            "a.py": "def f():\n    from . import b\n",
            "b.py": "import importlib\nimportlib.import_module('pkg.sub.c')\n",
            "sub/__init__.py": "",
            "sub/c.py": "from ..a import f\n",
            "d.py": "TARGET = 'pkg.a:f'\n",
        },
    )
    graph, edges = module_graph(src, "pkg")
    assert graph["pkg.a"] == {"pkg.b"}
    assert graph["pkg.b"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.a"}
    assert graph["pkg.d"] == {"pkg.a"}
    assert import_cycles(graph) == [["pkg.a", "pkg.b", "pkg.sub.c", "pkg.a"]]
    assert _cycle_report(import_cycles(graph)) == "pkg.a -> pkg.b -> pkg.sub.c -> pkg.a"
    assert {e.how for e in edges} == {"from", "importlib", "target"}


def test_graph_of_a_clean_package_has_no_cycle(tmp_path):
    # __init__ imports a submodule that imports a sibling through the package: not a cycle,
    # because importing pkg.sub.c does not count as importing pkg (or pkg.sub)
    src = _write_package(
        tmp_path,
        {
            "__init__.py": "from pkg.sub.c import g\nfrom pkg import a\n",
            "a.py": "import os\nimport pkg.sub.c\n",
            "sub/__init__.py": "",
            "sub/c.py": "from pkg.sub import helpers\nfrom pkg.sub.helpers import h as g\n",
            "sub/helpers.py": "def h():\n    return 1\n",
        },
    )
    graph, _ = module_graph(src, "pkg")
    assert graph["pkg"] == {"pkg.sub.c", "pkg.a"}
    assert graph["pkg.a"] == {"pkg.sub.c"}
    assert graph["pkg.sub.c"] == {"pkg.sub.helpers"}
    assert import_cycles(graph) == []


def test_a_name_from_a_package_init_is_an_edge_to_the_package(tmp_path):
    src = _write_package(
        tmp_path,
        {"__init__.py": "X = 1\n", "a.py": "from pkg import X\nfrom . import X as Y\n"},
    )
    graph, _ = module_graph(src, "pkg")
    assert graph["pkg.a"] == {"pkg"}


def test_wrong_way_import_is_named(tmp_path):
    src = _write_package(
        tmp_path,
        {
            "__init__.py": "",
            "cli.py": "from pkg import low\n",
            "low.py": "def f():\n    import pkg.cli\n",
        },
    )
    layers = [("pkg.cli", "top"), ("pkg*", "bottom")]
    _, edges = module_graph(src, "pkg")
    wrong = wrong_way_imports(edges, layers, order=("bottom", "top"))
    assert len(wrong) == 1
    assert wrong[0].startswith("bottom imports top: pkg.low -> pkg.cli (")
    assert wrong[0].endswith("low.py:2, import)")


# --- rllab3 itself ------------------------------------------------------------------------


def test_every_rllab3_module_has_a_layer():
    for module in package_modules(SRC, "rllab3"):
        layer_of(module)


def test_rllab3_has_no_import_cycle():
    graph, _ = module_graph(SRC, "rllab3")
    cycles = import_cycles(graph)
    assert not cycles, f"{len(cycles)} import cycle(s) in src/rllab3:\n{_cycle_report(cycles)}"


def test_rllab3_imports_run_one_way():
    _, edges = module_graph(SRC, "rllab3")
    wrong = wrong_way_imports(edges)
    order = " -> ".join(reversed(LAYER_ORDER))
    assert not wrong, f"{len(wrong)} import(s) against {order}:\n" + "\n".join(wrong)


def test_no_plugin_imports_an_entry_point():
    """Hydra's plugins (launchers, the sweeper) call the library (rllab3.launch, ...), never the
    entry point that launches them."""
    modules = package_modules(SRC, "rllab3")
    entry = {m for m in modules if layer_of(m) == ENTRYPOINT}
    wrong = []
    for path in sorted((SRC / "hydra_plugins").rglob("*.py")):
        shown = path.relative_to(SRC.parent).as_posix()
        name = ".".join(path.relative_to(SRC).with_suffix("").parts)
        wrong += [
            e for e in module_imports(name, path, modules, "rllab3", shown) if e.imported in entry
        ]
    assert not wrong, "\n".join(map(str, wrong))
