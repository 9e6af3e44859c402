"""The import graph of src/armtune: layers point one way and there are no cycles.

Every module is parsed (not imported) and every ``armtune.*`` import is resolved, at module level,
under ``TYPE_CHECKING`` and inside functions alike. A module may import its own layer or a lower
one; the only upward imports allowed are those listed in :data:`ALLOWED`, each made lazily inside
the function it names.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

import armtune

SRC = Path(armtune.__file__).resolve().parent

#: Layer of each top-level folder of armtune (a package), lowest first. A folder may import its own
#: layer or a lower one. ``sim`` and ``analysis`` share a layer: the simulator scores its runs and checks
#: its step with the analysis, and the step check reads a scenario's sensing. ``plotting`` sits below
#: the experiments, which draw their figures with it.
FOLDER_LAYERS: tuple[tuple[str, ...], ...] = (
    ("robot", "motion", "disturbances", "optim", "problems"),
    ("control",),
    ("sim", "analysis"),
    ("tuning",),
    ("plotting", "campaign"),
    ("experiments",),
    ("results",),
    ("cli",),
)
#: Layer of the modules at the package's root: the leaves every layer uses, and the package itself (its
#: lazy ``armtune.simulate``) on top.
ROOT_LAYERS: dict[str, int] = {
    "_version": 0,
    "errors": 0,
    "_io": 0,
    "_checks": 0,
    "_forward": 0,
    "sections": 1,
    "config_files": 1,
    "uncertainty": 1,
    "": len(FOLDER_LAYERS),
}
LAYERS: dict[str, int] = {
    **ROOT_LAYERS,
    **{name: level + 1 for level, names in enumerate(FOLDER_LAYERS) for name in names},
}


#: (importer, imported, function): the upward imports allowed, with the reason. A result object's
#: ``plot()`` imports its plotting module when called, so that the result stays free of matplotlib.
ALLOWED = {
    ("armtune.optim.result", "armtune.plotting.optim", "plot"): "Result.plot() draws with plotting",
    ("armtune.sim.result", "armtune.plotting.sim", "plot"): "SimulationResult.plot() draws with plotting",
    ("armtune.sim.trials", "armtune.plotting.ilc", "plot"): "ILCResult.plot() draws with plotting",
    ("armtune.tuning.pareto", "armtune.plotting.pareto", "plot"): "ParetoResult.plot() draws with plotting",
    (
        "armtune.tuning.cost_landscape",
        "armtune.plotting.stability",
        "plot",
    ): "Landscape.plot() draws with plotting",
    ("armtune.analysis.stability", "armtune.plotting.stability", "plot"): (
        "StabilityReport.plot() draws with plotting"
    ),
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        parts = ["armtune", *path.relative_to(SRC).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(module: str, path: Path, known: set[str]) -> list[tuple[str, str | None]]:
    """``(imported module, enclosing function or None)`` for every armtune import of ``module``;
    the function is ``"TYPE_CHECKING"`` for an import made for type checkers only."""
    tree = ast.parse(path.read_text(encoding="utf-8"), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[tuple[str, str | None]] = []

    def visit(node: ast.AST, func: str | None) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child.name if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                inner = "TYPE_CHECKING"
            names: list[str] = []
            if isinstance(child, ast.Import):
                names = [a.name for a in child.names]
            elif isinstance(child, ast.ImportFrom):
                if child.level:
                    base = package.split(".")[: len(package.split(".")) - child.level + 1]
                    mod = ".".join(base + ([child.module] if child.module else []))
                else:
                    mod = child.module or ""
                names = [mod] + [f"{mod}.{a.name}" for a in child.names]
            for name in names:
                # the deepest known module the name refers to (a submodule, else its package)
                while name and name not in known:
                    name = name.rpartition(".")[0]
                if name and name != module:
                    found.append((name, func))
            visit(child, inner)

    visit(tree, None)
    return found


def _layer(module: str) -> int:
    parts = module.split(".")
    return LAYERS[parts[1] if len(parts) > 1 else ""]


@pytest.fixture(scope="module")
def graph() -> dict[str, list[tuple[str, str | None]]]:
    mods = _modules()
    return {m: _imports(m, p, set(mods)) for m, p in mods.items()}


def test_every_top_level_folder_and_module_has_a_layer():
    folders = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").is_file()}
    assert folders == {name for names in FOLDER_LAYERS for name in names}, (
        f"give these a layer: {sorted(folders - set(LAYERS))}; "
        f"gone: {sorted(set(LAYERS) - folders - set(ROOT_LAYERS))}"
    )
    modules = {p.stem for p in SRC.glob("*.py")} - {"__init__"}
    assert modules <= set(ROOT_LAYERS), (
        f"give these root modules a layer: {sorted(modules - set(ROOT_LAYERS))}"
    )


def test_the_parser_finds_lazy_relative_and_type_checking_imports(graph):
    # premises: imports inside functions and relative imports are seen, with their function
    assert ("armtune.plotting.sim", "plot") in graph["armtune.sim.result"]
    assert ("armtune.sim", "__getattr__") in graph["armtune"]
    assert any(name == "armtune.control.base" for name, _ in graph["armtune.sim.engine"])
    assert ("armtune.sim.scenario", "TYPE_CHECKING") in graph["armtune.analysis.stepcheck"]


def test_no_layer_imports_a_higher_one(graph):
    upward = []
    for module, imports in graph.items():
        for name, func in imports:
            if _layer(name) > _layer(module) and (module, name, func) not in ALLOWED:
                upward.append(f"{module} -> {name}" + (f" (in {func})" if func else ""))
    assert not upward, "upward imports:\n" + "\n".join(sorted(upward))


def test_the_allowed_exceptions_are_lazy_plots_and_all_still_needed(graph):
    for module, name, func in ALLOWED:
        assert func is not None and func.startswith("plot")
        assert (name, func) in graph[module], f"{module} no longer imports {name} in {func}: drop it"
        assert _layer(name) > _layer(module)


def test_no_import_cycles(graph):
    """No cycle among modules, counting every import (lazy ones included) except the allowed lazy
    plots and the imports for type checkers only (which never run)."""
    edges = {
        m: sorted({n for n, f in imports if (m, n, f) not in ALLOWED and f != "TYPE_CHECKING"})
        for m, imports in graph.items()
    }
    state: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def dfs(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in edges[m]:
            if state.get(n) == 1:
                cycles.append(stack[stack.index(n) :] + [n])
            elif n not in state:
                dfs(n)
        stack.pop()
        state[m] = 2

    for m in sorted(edges):
        if m not in state:
            dfs(m)
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles)


def test_no_test_skips_when_an_armtune_module_fails_to_import():
    """``pytest.importorskip`` is for optional third-party packages: on armtune's own modules it would
    turn a broken import into a skip."""
    tests = Path(__file__).resolve().parent
    found = []
    for path in sorted(tests.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
            if (
                isinstance(node, ast.Call)
                and ast.unparse(node.func).endswith("importorskip")
                and node.args
                and isinstance(node.args[0], ast.Constant)
                and str(node.args[0].value).split(".")[0] == "armtune"
            ):
                found.append(f"{path.relative_to(tests)}:{node.lineno}")
    assert not found, "importorskip of armtune modules: " + ", ".join(found)
