"""The package layers import one way: ``affenv`` <- ``baselines`` <- ``agents``.

``affenv`` (world, model, task, environments) imports neither of the others; ``baselines``
(controllers and their evaluation) imports ``affenv`` only; ``agents`` (residual env,
training) may import both. Every import statement counts, also one inside a function or
under ``TYPE_CHECKING``. The residual IDs are registered by ``import affenv`` through string
entry points, which are not imports (gymnasium imports them at ``gym.make``).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAYERS = {"affenv": 0, "baselines": 1, "agents": 2}


def _imported_packages(path: Path) -> list[tuple[int, str]]:
    """``(line, top-level package)`` of every absolute import in ``path``."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.append((node.lineno, node.module.split(".")[0]))
    return out


def _package_files() -> list[Path]:
    return sorted(p for package in LAYERS for p in (ROOT / package).rglob("*.py"))


@pytest.mark.parametrize("path", _package_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_upward_import(path: Path) -> None:
    own = path.relative_to(ROOT).parts[0]
    upward = [f"{path.relative_to(ROOT)}:{line} imports {package}"
              for line, package in _imported_packages(path)
              if LAYERS.get(package, -1) > LAYERS[own]]
    assert not upward, "imports must run affenv <- baselines <- agents: " + "; ".join(upward)


def test_the_check_sees_an_upward_import(tmp_path: Path) -> None:
    bad = tmp_path / "bad.py"
    bad.write_text("def f():\n    from agents.train import main\n    import baselines.pd\n")
    assert [p for _, p in _imported_packages(bad)] == ["agents", "baselines"]
