"""The package's import graph, read from the import lines of its source (every import, at
module level or inside a function): no circle of modules, and no layer importing a higher
one. The layers, lowest first, follow the pipeline: foundations (files, provenance, the
C API, worker pools), the contact laws (the model file names one), the generator, the
generated model, the controller, the adapters to other engines (some run our controller),
the optimizer, and the outward tools (the command line, benchmarks, the FMU, the install,
the examples)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# source folder → the package it installs as (pyproject.toml: [tool.setuptools] package-dir)
FOLDERS = {
    "biogait": "biogait",
    "codegen": "biogait.codegen",
    "generated": "biogait.generated",
    "controller": "biogait.controller",
    "optimize": "biogait.optimize",
}
LAYERS = (
    (
        "biogait",
        "biogait.atomic",
        "biogait.input_files",
        "biogait.provenance",
        "biogait.casadi_c_api",
        "biogait.checks",
        "biogait.workers",
        "biogait.result_files",
    ),
    ("biogait.contact",),
    ("biogait.codegen",),
    (
        "biogait.generated",
        "biogait.model",
        "biogait.model_spec",
        "biogait.legs",
        "biogait.clib",
        "biogait.lane_codegen",
        "biogait.anthropometry",
    ),
    ("biogait.controller",),
    ("biogait.interop",),
    ("biogait.optimize",),
    ("biogait.cli", "biogait.bench", "biogait.fmu", "biogait.install", "biogait.examples"),
)


def _modules() -> dict[str, Path]:
    """Every module of the package by its dotted name (a package by its own name)."""
    modules = {}
    for folder, package in FOLDERS.items():
        for path in (ROOT / folder).rglob("*.py"):
            parts = path.relative_to(ROOT / folder).with_suffix("").parts
            if ".venv" in parts:
                continue
            modules[".".join([package, *[p for p in parts if p != "__init__"]])] = path
    return modules


def _imports(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The package's modules that ``name`` (at ``path``) imports."""
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join(base + ([node.module] if node.module else []))
            for alias in node.names:  # `from package import module` imports the module
                submodule = f"{module}.{alias.name}"
                found.add(submodule if submodule in modules else module)
    return {m for m in found if m in modules and m != name}


def _graph() -> dict[str, set[str]]:
    modules = _modules()
    return {name: _imports(name, path, modules) for name, path in modules.items()}


def _layer(module: str) -> int:
    """The index in LAYERS of ``module``'s layer: its longest listed prefix's (the package
    itself, ``biogait``, stands for its ``__init__`` only)."""
    best, rank = "", None
    for index, layer in enumerate(LAYERS):
        for prefix in layer:
            inside = module == prefix or (prefix != "biogait" and module.startswith(prefix + "."))
            if inside and len(prefix) > len(best):
                best, rank = prefix, index
    assert rank is not None, f"{module} is in no layer: add it to LAYERS"
    return rank


def test_the_graph_is_read():
    """The reader finds the imports it must: the model loads the generated package, the
    evaluation the simulation, the CLI the controller (relative imports, in functions too),
    and the FMU example the model (an absolute import)."""
    graph = _graph()
    assert "biogait.generated" in graph["biogait.model"]
    assert "biogait.controller.simulation" in graph["biogait.controller.evaluation"]
    assert any(m.startswith("biogait.controller") for m in graph["biogait.cli.simulate"])
    assert "biogait.model" in graph["biogait.examples.fmu_walk"]
    assert len(graph) > 80


def test_no_module_imports_a_higher_layer():
    graph = _graph()
    upward = [
        f"{a} (layer {_layer(a)}) imports {b} (layer {_layer(b)})"
        for a, imported in sorted(graph.items())
        for b in sorted(imported)
        if _layer(b) > _layer(a)
    ]
    assert not upward, "\n".join(upward)


def test_no_circle_of_modules():
    """Tarjan's strongly connected components of the graph are all single modules."""
    graph = _graph()
    index, low, stack, on_stack, circles = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                circles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert not circles, circles
