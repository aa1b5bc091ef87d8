"""Each package sits on its own layer and imports only from the layers below it (every import
statement, also inside functions), so no two packages import each other; no module imports
itself round a cycle either.

    errors < paths < artifacts < data < envs < benchmarks < tokenizers < metrics < models <
    training < tracking < evaluation < policy < serving < stages < serving.loading < config <
    dashboards < analysis < commands < cli, __main__

A module belongs to the longest package of the list it lies in (``serving.loading`` reads the
stages' loaders, the rest of ``serving`` sits below the stages).

``analysis`` is the top-level folder of a checkout and ``cowvla._analysis`` in a wheel: one
package. The Hydra plugins import nothing of ours.
"""

from __future__ import annotations

import ast
from graphlib import CycleError, TopologicalSorter

import pytest

from tests.conftest import REPO

LAYERS = ("cowvla.errors", "cowvla.paths", "cowvla.artifacts", "cowvla.data", "cowvla.envs", "cowvla.benchmarks",
          "cowvla.tokenizers", "cowvla.metrics", "cowvla.models", "cowvla.training", "cowvla.tracking",
          "cowvla.evaluation", "cowvla.policy", "cowvla.serving", "cowvla.stages", "cowvla.serving.loading",
          "cowvla.config", "cowvla.dashboards", "analysis", "cowvla.commands", "cowvla.cli", "cowvla.__main__")
LAYER = {package: level for level, package in enumerate(LAYERS)}
ANALYSIS_IN_A_WHEEL = "cowvla._analysis"


def _canonical(module: str) -> str:
    return "analysis" + module.removeprefix(ANALYSIS_IN_A_WHEEL) if _within(module, ANALYSIS_IN_A_WHEEL) else module


def _within(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


def _package(module: str) -> str | None:
    return max((p for p in LAYERS if _within(_canonical(module), p)), key=len, default=None)


def _imports(tree: ast.AST, modules: set[str]) -> list[str]:
    """Every module an import statement names: ``from a.b import c`` is ``a.b.c`` where that is a module."""
    names = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
            names += [f"{node.module}.{a.name}" for a in node.names if f"{node.module}.{a.name}" in modules]
    return [_canonical(n) for n in names]


def _modules() -> dict[str, list[str]]:
    paths = {".".join(p.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__"): p
             for top in ("cowvla", "analysis", "hydra_plugins") for p in sorted((REPO / top).rglob("*.py"))}
    names = set(paths)
    return {name: _imports(ast.parse(path.read_text()), names) for name, path in paths.items()
            if not _within(name, ANALYSIS_IN_A_WHEEL)}  # the checkout's pointer to analysis/


MODULES = _modules()


def test_every_module_of_ours_has_a_layer():
    unplaced = [m for m in MODULES if m != "cowvla" and not _within(m, "hydra_plugins") and _package(m) is None]
    assert unplaced == []


@pytest.mark.parametrize("module", list(MODULES))
def test_imports_point_down(module):
    imported = MODULES[module]
    if _within(module, "hydra_plugins"):
        assert [n for n in imported if _within(n, "cowvla") or _within(n, "analysis")] == []
        return
    source = _package(module)
    level_up = [n for n in imported if source and (target := _package(n)) and LAYER[target] > LAYER[source]]
    assert level_up == [], f"{module} imports {level_up} from a layer above its own ({source})"


def test_no_module_imports_itself_round_a_cycle():
    graph = {module: {n for n in imported if n in MODULES and n != module} for module, imported in MODULES.items()}
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")
