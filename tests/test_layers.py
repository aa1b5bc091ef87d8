"""No import runs from a lower layer to a higher one (every import statement, also inside functions).

    errors, paths  <  artifacts, config, metrics, tokenizers, benchmarks, envs, data, models  <
    training, tracking, evaluation, policy  <  stages  <  commands, dashboards, analysis  <  cli, __main__

``analysis`` and ``cowvla.commands`` share a layer; commands may use analysis's figures, never
the other way round. The Hydra plugins import nothing of ours.
"""

from __future__ import annotations

import ast

import pytest

from tests.conftest import REPO

LAYERS = {
    "cowvla.errors": 0, "cowvla.paths": 0,
    "cowvla.artifacts": 1, "cowvla.config": 1, "cowvla.metrics": 1, "cowvla.tokenizers": 1, "cowvla.benchmarks": 1, "cowvla.envs": 1,
    "cowvla.data": 1, "cowvla.models": 1,
    "cowvla.training": 2, "cowvla.tracking": 2, "cowvla.evaluation": 2, "cowvla.policy": 2,
    "cowvla.stages": 3,
    "cowvla.commands": 4, "cowvla.dashboards": 4, "analysis": 4,
    "cowvla.cli": 5, "cowvla.__main__": 5,
}
FORBIDDEN = {("analysis", "cowvla.commands"), ("hydra_plugins", "cowvla"), ("hydra_plugins", "analysis")}


def _group(module: str, groups) -> str | None:
    matches = [g for g in groups if module == g or module.startswith(g + ".")]
    return max(matches, key=len) if matches else None


def _modules() -> list[tuple[str, list[str]]]:
    out = []
    for top in ("cowvla", "analysis", "hydra_plugins"):
        for path in sorted((REPO / top).rglob("*.py")):
            name = ".".join(path.relative_to(REPO).with_suffix("").parts).removesuffix(".__init__")
            imported = []
            for node in ast.walk(ast.parse(path.read_text())):
                if isinstance(node, ast.Import):
                    imported += [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    imported.append(node.module)
            out.append((name, imported))
    return out


MODULES = _modules()


def test_every_module_of_ours_has_a_layer():
    unplaced = [m for m, _ in MODULES
                if m != "cowvla" and not m.startswith("hydra_plugins") and _group(m, LAYERS) is None]
    assert unplaced == []


def _within(module: str, group: str) -> bool:
    return module == group or module.startswith(group + ".")


@pytest.mark.parametrize("module, imported", MODULES, ids=[m for m, _ in MODULES])
def test_imports_point_down(module, imported):
    source = _group(module, LAYERS)
    upward = [name for name in imported
              if source and (target := _group(name, LAYERS)) and LAYERS[target] > LAYERS[source]]
    upward += [name for name in imported
               if any(_within(module, low) and _within(name, high) for low, high in FORBIDDEN)]
    assert upward == [], f"{module} imports {upward}"
