"""The folders are the architecture: imports point one way (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[1] / "src" / "l1track"
# layer of each package; a module may import only from layers <= its own
LAYER = {
    "validation": 0,
    "plain": 0,
    "math": 0,
    "vehicle": 1,
    "dynamics": 2,
    "trajectories": 2,
    "control": 2,
    "analysis": 3,
    "engine": 4,
    "experiments": 5,
    "logs": 5,
    "interop": 5,
    "io": 6,
    "plotting": 6,
    "cli": 7,
}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("l1track."):
            out.add(node.module.split(".")[1])
        elif isinstance(node, ast.Import):
            for a in node.names:
                if a.name.startswith("l1track."):
                    out.add(a.name.split(".")[1])
    return out


def test_imports_point_one_way():
    bad = []
    for path in SRC.rglob("*.py"):
        rel = path.relative_to(SRC)
        pkg = rel.parts[0].removesuffix(".py")
        if pkg == "__init__":
            continue
        for dep in _imports(path):
            if dep == pkg or dep == "__init__":
                continue
            if LAYER.get(dep, 0) > LAYER.get(pkg, 0) or (dep == "control" and pkg == "dynamics"):
                bad.append(f"{rel} imports l1track.{dep}")
    assert not bad, bad


def test_nothing_imports_cli():
    for path in SRC.rglob("*.py"):
        if path.relative_to(SRC).parts[0] not in ("cli", "cli.py"):
            assert "cli" not in _imports(path), path


def test_only_plotting_and_cli_import_matplotlib():
    """Figures belong in plotting/ (issue 9): the layers below it never import matplotlib."""
    bad = []
    for path in SRC.rglob("*.py"):
        pkg = path.relative_to(SRC).parts[0]
        if pkg in ("plotting", "cli"):
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            if any(n == "matplotlib" or n.startswith("matplotlib.") for n in names):
                bad.append(str(path.relative_to(SRC)))
    assert not bad, bad
