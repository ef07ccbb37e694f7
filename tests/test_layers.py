"""Imports point down the layer order: geometry < systems < planning, estimators, controllers < vehicles
< diagrams < qualification.

Every module of every package is parsed (``ast``, so imports inside functions count too) and each
import of a project package is checked against the order: a module may import its own package
and the layers below it, never a layer above and never a peer of its own layer.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAYERS = {"geometry": 0, "systems": 1, "planning": 2, "estimators": 2, "controllers": 2, "vehicles": 3,
          "diagrams": 4, "qualification": 5}
MODULES = sorted(p for package in LAYERS for p in (ROOT / package).rglob("*.py"))


def project_imports(source: str, own: str) -> list[tuple[int, str]]:
    """``(line, top-level package)`` of every import of a project package in ``source``, a module of the
    package ``own`` (relative imports are its own)."""
    tree = ast.parse(source)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [own] if node.level else [node.module or ""]
        else:
            continue
        out += [(node.lineno, name.split(".")[0]) for name in names if name.split(".")[0] in LAYERS]
    return out


def violations(source: str, own: str, name: str = "<source>") -> list[str]:
    return [f"{name}:{line} imports {target} ({own} is layer {LAYERS[own]}, {target} {LAYERS[target]})"
            for line, target in project_imports(source, own)
            if target != own and LAYERS[target] >= LAYERS[own]]


def test_the_modules_are_found():
    assert len(MODULES) >= 100
    assert {p.relative_to(ROOT).parts[0] for p in MODULES} == set(LAYERS)


def test_imports_point_down():
    found = [v for path in MODULES
             for v in violations(path.read_text(), path.relative_to(ROOT).parts[0], str(path.relative_to(ROOT)))]
    assert not found, "\n".join(found)


@pytest.mark.parametrize("source, own, bad", [
    ("from vehicles.templates import quadrotor\n", "controllers", True),
    ("def f():\n    import diagrams.rdd2\n", "vehicles", True),
    ("from . import lti\n", "controllers", False),
    ("from planning import waypoints\n", "estimators", True),  # a peer
    ("from geometry import so3\nimport numpy\n", "systems", False),
])
def test_the_checker_sees_upward_imports_inside_functions_and_peers(source, own, bad):
    assert bool(violations(source, own)) == bad
