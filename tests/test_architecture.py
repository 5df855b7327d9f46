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


def _private_reads(path: Path, root: Path = ROOT) -> list[str]:
    """Reads of another object's private members in ``path``: ``obj._name`` where ``obj`` is
    not ``self``/``cls``/``super()`` and ``_name`` is not a member this file defines
    (a module's own classes may read each other's state), and private names imported from
    another module of the packages."""
    tree = ast.parse(path.read_text(), str(path))
    own: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            own.add(node.name)
        elif isinstance(node, ast.Attribute) and isinstance(node.ctx, ast.Store):
            own.add(node.attr)
        elif isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            own.add(node.id)
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                and not node.attr.startswith("__") and node.attr not in own:
            value = node.value
            if isinstance(value, ast.Name) and value.id in ("self", "cls"):
                continue
            if isinstance(value, ast.Call) and getattr(value.func, "id", None) == "super":
                continue
            out.append(f"{path.relative_to(root)}:{node.lineno} reads {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                and node.module.split(".")[0] in LAYERS:
            out += [f"{path.relative_to(root)}:{node.lineno} imports {alias.name}"
                    for alias in node.names
                    if alias.name.startswith("_") and not alias.name.startswith("__")]
    return out


_KNOWN_PRIVATE_READS: set[str] = set()


@pytest.mark.parametrize("path", _package_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_no_reads_of_private_members(path: Path) -> None:
    reads = _private_reads(path)
    if str(path.relative_to(ROOT)) in _KNOWN_PRIVATE_READS and reads:
        pytest.xfail("; ".join(reads))
    assert not reads, "use the public contract instead: " + "; ".join(reads)


def test_the_check_sees_a_private_read(tmp_path: Path) -> None:
    bad = tmp_path / "probe.py"
    bad.write_text("from affenv.record import _HIDDEN\n\n\nclass A:\n"
                   "    def f(self, env):\n        self._own = 1\n"
                   "        return env._advance(self._own)\n")
    assert sorted(_private_reads(bad, tmp_path)) == ["probe.py:1 imports _HIDDEN",
                                                     "probe.py:7 reads env._advance"]


#: the longest a package function may be, in lines (signature and docstring included)
MAX_FUNCTION_LINES = 80
_KNOWN_LONG_FUNCTIONS: set[tuple[str, str]] = set()


@pytest.mark.parametrize("path", _package_files(), ids=lambda p: str(p.relative_to(ROOT)))
def test_functions_are_short(path: Path) -> None:
    rel = str(path.relative_to(ROOT))
    long = [f"{rel}:{node.lineno} {node.name} ({node.end_lineno - node.lineno + 1} lines)"
            for node in ast.walk(ast.parse(path.read_text(), rel))
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
            and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
            and (rel, node.name) not in _KNOWN_LONG_FUNCTIONS]
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: " + "; ".join(long)
