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
    bad.write_text("from affenv.parts.record import _HIDDEN\n\n\nclass A:\n"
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


def _module_names(root: Path = ROOT) -> dict[str, Path]:
    """Every module of the packages under ``root`` by dotted name (a package by its own)."""
    out = {}
    for package in LAYERS:
        for path in (root / package).rglob("*.py"):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


def _import_graph(root: Path = ROOT) -> dict[str, set[str]]:
    """Which modules of the packages each module imports (every import statement, also
    inside a function; ``from package import module`` is an edge to the module)."""
    modules = _module_names(root)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = set()
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                targets |= {a.name for a in node.names if a.name in modules}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                for alias in node.names:
                    full = f"{node.module}.{alias.name}"
                    if full in modules:
                        targets.add(full)
                    elif node.module in modules:
                        targets.add(node.module)
        graph[name] = targets - {name}
    return graph


def _import_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected sets of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return cycles


def test_no_import_cycles() -> None:
    cycles = _import_cycles(_import_graph())
    assert not cycles, "modules that import each other (directly or round a circle): " + \
        "; ".join(" <-> ".join(c) for c in cycles)


def test_the_check_sees_an_import_cycle(tmp_path: Path) -> None:
    (tmp_path / "affenv" / "envs").mkdir(parents=True)
    for name in ("affenv/__init__.py", "affenv/envs/__init__.py"):
        (tmp_path / name).write_text("")
    (tmp_path / "affenv" / "envs" / "vector.py").write_text(
        "def f():\n    from affenv.envs.batched import BatchedGroup\n")
    (tmp_path / "affenv" / "envs" / "batched.py").write_text(
        "from affenv.envs import vector\n")
    (tmp_path / "affenv" / "model.py").write_text("import affenv.envs.vector\n")
    assert _import_cycles(_import_graph(tmp_path)) == [["affenv.envs.batched",
                                                         "affenv.envs.vector"]]


#: ``affenv``'s folders by role, lowest first: a module imports modules of its own folder
#: or of the folders below it, never above (the top package ``affenv`` holds the version
#: and re-exports only)
AFFENV_LAYERS = ("util", "sim", "parts", "envs", "benchmark")


def _affenv_layer(module: str) -> int | None:
    parts = module.split(".")
    if parts[0] != "affenv" or len(parts) < 2:
        return None
    if parts[1] not in AFFENV_LAYERS:
        raise AssertionError(f"{module} is in no folder of AFFENV_LAYERS {AFFENV_LAYERS}: "
                             f"put it in the folder of its role")
    return AFFENV_LAYERS.index(parts[1])


def _upward_affenv_imports(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for module, targets in sorted(graph.items()):
        own = _affenv_layer(module)
        if own is None:
            continue
        out += [f"{module} imports {target}" for target in sorted(targets)
                if (layer := _affenv_layer(target)) is not None and layer > own]
    return out


def test_affenv_folders_are_layers() -> None:
    """The tree is the diagram: ``affenv/util`` (validation, compiled code, parallel runs,
    statistics) <- ``affenv/sim`` (the plant: model, pymunk worlds) <- ``affenv/parts``
    (what an env is made of: actuators, sensors, scenarios, the human, trajectories, the
    impedance reference, cost, task, observation, record, drawing) <- ``affenv/envs`` <-
    ``affenv/benchmark``."""
    upward = _upward_affenv_imports(_import_graph())
    assert not upward, "affenv's folders import downwards only: " + "; ".join(upward)


def test_the_check_sees_an_upward_folder_import(tmp_path: Path) -> None:
    for folder in ("affenv", "affenv/sim", "affenv/envs"):
        (tmp_path / folder).mkdir(parents=True, exist_ok=True)
        (tmp_path / folder / "__init__.py").write_text("")
    (tmp_path / "affenv" / "sim" / "world.py").write_text(
        "def f():\n    from affenv.envs.vector import X\n")
    (tmp_path / "affenv" / "envs" / "vector.py").write_text("import affenv.sim.world\n")
    assert _upward_affenv_imports(_import_graph(tmp_path)) == [
        "affenv.sim.world imports affenv.envs.vector"]
    (tmp_path / "affenv" / "stray.py").write_text("")
    with pytest.raises(AssertionError, match="affenv.stray is in no folder"):
        _upward_affenv_imports(_import_graph(tmp_path))


def test_the_0_2_module_names_import_as_the_moved_modules_with_a_warning() -> None:
    """Code and snapshots of affenv 0.2 name the flat modules (``affenv.world``): each old
    name is the very module of its new one, with a ``DeprecationWarning`` naming it; every
    new name exists, and no module of the tree is still at its old place."""
    import importlib
    import sys

    from affenv.util.moved import MOVED

    assert len(MOVED) == 22
    for old, new in MOVED.items():
        assert not (ROOT / (old.replace(".", "/") + ".py")).exists(), old
        sys.modules.pop(old, None)
        with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
            module = importlib.import_module(old)
        assert module is importlib.import_module(new)
    with pytest.raises(ModuleNotFoundError):
        importlib.import_module("affenv.no_such_module")

