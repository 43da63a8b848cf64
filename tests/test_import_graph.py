"""The package's import graph: no module reaches itself again, not even through an import inside
a function or under ``if TYPE_CHECKING:``, and the task layout stays below the trainers.

Every import of every module counts: at module level, in functions and under ``TYPE_CHECKING``,
relative ones resolved. The rules for packages:

* a package's ``__init__`` pointing down at its own submodules (its face, often lazy
  re-exports) is no edge: Python loads a package before its submodules anyway;
* ``from P import name`` is an edge to ``P.name`` when that is a module; else, for a package
  ``P``, to the module whose ``name`` its ``__init__`` hands on (a submodule that gets a sibling
  through its package's ``__init__`` depends on that sibling), or to ``P`` when the ``__init__``
  defines ``name`` itself;
* importing ``P.Q.m`` also runs the ``__init__`` of ``P`` and ``P.Q``: edges to them, except to
  the importer's own packages.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

import emdp_drive

PACKAGE_ROOT = Path(emdp_drive.__file__).parent


class ImportGraph:
    """The import graph of the package at ``root`` (its folder): nodes are dotted module
    names, each edge carries the importer's line and the import's kind (``module``,
    ``function`` or ``type``)."""

    def __init__(self, root: Path) -> None:
        self.name = root.name
        self.files: dict[str, Path] = {}
        for path in sorted(root.rglob("*.py")):
            parts = path.relative_to(root.parent).with_suffix("").parts
            self.files[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
        self.packages = {m for m, p in self.files.items() if p.name == "__init__.py"}
        self.trees = {m: ast.parse(p.read_text(), str(p)) for m, p in self.files.items()}
        self.graph = nx.DiGraph()
        self.graph.add_nodes_from(self.files)
        for module in self.files:
            for node, kind in self.imports(module):
                for target in self.targets(module, node):
                    if target == module or (module in self.packages and _inside(target, module)):
                        continue
                    if not self.graph.has_edge(module, target):
                        self.graph.add_edge(module, target, line=node.lineno, kind=kind)

    def imports(self, module: str) -> list[tuple[ast.Import | ast.ImportFrom, str]]:
        """Every import statement of ``module`` with its kind."""
        found: list[tuple[ast.Import | ast.ImportFrom, str]] = []

        def visit(node: ast.AST, kind: str) -> None:
            for child in ast.iter_child_nodes(node):
                inner = kind
                if isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
                    inner = "function"
                elif isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                    for statement in child.body:
                        visit_one(statement, "type" if kind == "module" else kind)
                    for statement in child.orelse:
                        visit_one(statement, kind)
                    continue
                visit_one(child, inner)

        def visit_one(node: ast.AST, kind: str) -> None:
            if isinstance(node, ast.Import | ast.ImportFrom):
                found.append((node, kind))
            visit(node, kind)

        visit(self.trees[module], "module")
        return found

    def source(self, module: str, node: ast.ImportFrom) -> str:
        """The absolute module a ``from ... import`` reads from."""
        if node.level == 0:
            return node.module or ""
        parts = module.split(".") if module in self.packages else module.split(".")[:-1]
        parts = parts[: len(parts) - node.level + 1]
        return ".".join([*parts, *([node.module] if node.module else [])])

    def provider(self, package: str, name: str, seen: frozenset[str] = frozenset()) -> str:
        """The module whose ``name`` the ``__init__`` of ``package`` hands on (itself if none)."""
        if package in seen:
            return package
        for node, _ in self.imports(package):
            if isinstance(node, ast.ImportFrom) and any(
                (alias.asname or alias.name) == name for alias in node.names
            ):
                origin = self.source(package, node)
                if f"{origin}.{name}" in self.files:
                    return f"{origin}.{name}"
                if origin in self.packages:
                    return self.provider(origin, name, seen | {package})
                if origin in self.files:
                    return origin
        return package

    def targets(self, module: str, node: ast.Import | ast.ImportFrom) -> list[str]:
        """The modules of this package that ``node`` (in ``module``) imports."""
        named: list[str] = []
        if isinstance(node, ast.Import):
            named = [self.owner(alias.name) for alias in node.names]
        elif self.source(module, node).split(".")[0] == self.name:
            origin = self.source(module, node)
            for alias in node.names:
                if f"{origin}.{alias.name}" in self.files:
                    named.append(f"{origin}.{alias.name}")
                elif origin in self.packages:
                    named.append(self.provider(origin, alias.name))
                else:
                    named.append(self.owner(origin))
        named = [m for m in named if m]
        # the __init__ of every package on the way, less the importer's own
        run = [
            package
            for target in named
            for package in self.packages
            if (package == target or _inside(target, package)) and not _inside(module, package)
        ]
        return list(dict.fromkeys(named + run))

    def owner(self, name: str) -> str:
        """The deepest module of this package that ``name`` names ("" outside it)."""
        while name and name not in self.files:
            name = name.rpartition(".")[0]
        return name

    def cycles(self) -> list[list[str]]:
        """The strongly connected components of more than one module, largest first."""
        components = [sorted(c) for c in nx.strongly_connected_components(self.graph)]
        return sorted((c for c in components if len(c) > 1), key=len, reverse=True)

    def describe(self, component: list[str]) -> str:
        """A component's modules and the imports that tie them, one a line."""
        edges = sorted(self.graph.subgraph(component).edges(data=True))
        lines = [f"{a} -> {b} (line {d['line']}, {d['kind']} level)" for a, b, d in edges]
        return ", ".join(component) + "\n    " + "\n    ".join(lines)


def _inside(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def test_no_import_cycles():
    graph = ImportGraph(PACKAGE_ROOT)
    cycles = graph.cycles()
    assert not cycles, (
        f"{len(cycles)} import cycle(s) in emdp_drive; move code to where it belongs (a "
        "function-level or TYPE_CHECKING import does not break a cycle):\n"
        + "\n".join(graph.describe(c) for c in cycles)
    )


def test_layout_imports_nothing_of_the_trainers():
    """The layout stores a kernel by registered name: it imports nothing of
    ``emdp_drive.baselines``, at any level."""
    graph = ImportGraph(PACKAGE_ROOT).graph
    taken = sorted(
        t for t in graph.successors("emdp_drive.layout") if _inside(t, "emdp_drive.baselines")
    )
    assert not taken, f"emdp_drive/layout.py imports {taken}"
    import networkx as nx

    reached = sorted(
        t for t in nx.descendants(graph, "emdp_drive.layout") if _inside(t, "emdp_drive.baselines")
    )
    assert not reached, f"emdp_drive/layout.py reaches {reached} through the modules it imports"


def _write(root: Path, files: dict[str, str]) -> Path:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "pkg"


def test_the_graph_sees_cycles_that_imports_in_functions_and_type_checking_hide(tmp_path):
    package = _write(
        tmp_path,
        {
            "pkg/__init__.py": "from ._lazy import where\nif TYPE_CHECKING:\n    from .a import A\n",
            "pkg/_lazy.py": "where = {}\n",
            "pkg/a.py": "from . import b\n\nclass A: ...\n",
            "pkg/b.py": "def f():\n    from .a import A\n    return A\n",
            "pkg/c.py": "from typing import TYPE_CHECKING\nfrom pkg.d import D\nif TYPE_CHECKING:\n"
            "    from pkg import a\n",
            "pkg/d.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .c import C\n"
            "D = 1\n",
            "pkg/sub/__init__.py": "from .x import X\n",
            "pkg/sub/x.py": "X = 1\n",
            "pkg/sub/y.py": "from . import X\n",
            "pkg/e.py": "import pkg.sub.y\n",
        },
    )
    graph = ImportGraph(package)
    assert graph.cycles() == [["pkg.a", "pkg.b"], ["pkg.c", "pkg.d"]]
    edges = graph.graph
    assert edges.edges["pkg.b", "pkg.a"]["kind"] == "function"
    assert edges.edges["pkg.d", "pkg.c"]["kind"] == "type"
    assert not edges.has_edge("pkg", "pkg.a")  # a package's face points down: no edge
    assert edges.has_edge("pkg.sub.y", "pkg.sub.x")  # a sibling through its package's __init__
    assert not edges.has_edge("pkg.sub.y", "pkg.sub")
    assert edges.has_edge("pkg.e", "pkg.sub")  # importing pkg.sub.y runs pkg/sub/__init__
    assert "pkg.a, pkg.b" in graph.describe(graph.cycles()[0])
