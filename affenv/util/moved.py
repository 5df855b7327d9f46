"""The modules that moved into ``affenv``'s folders by role (the release after 0.2.0),
importable by their 0.2 names until 1.0, with a ``DeprecationWarning`` naming the new one.

Code written for 0.2 (``from affenv.world import WallParameters``) keeps working, and so do
environment snapshots pickled by 0.2 (a pickle names the module of every class it holds).
An old name is the very module of the new one (``affenv.world is affenv.sim.world``), so
classes, isinstance checks and new pickles are those of the new path. Installed by
``import affenv`` (:func:`install`), consulted only for the names of :data:`MOVED`.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.util
import sys
import warnings
from types import ModuleType

#: each module's 0.2 name -> where it is now
MOVED: dict[str, str] = {
    **{f"affenv.{m}": f"affenv.util.{m}"
       for m in ("validation", "compiled", "execution", "statistics", "reporting")},
    **{f"affenv.{m}": f"affenv.sim.{m}" for m in ("model", "world", "batch_world")},
    **{f"affenv.{m}": f"affenv.parts.{m}"
       for m in ("actuators", "sensors", "scenarios", "human", "trajectories", "impedance",
                 "cost", "task", "observation", "record", "rendering")},
    "affenv.rollout": "affenv.envs.rollout",
    "affenv.wrappers": "affenv.envs.wrappers",
    "affenv.metrics": "affenv.benchmark.metrics",
}


class _Alias(importlib.abc.Loader):
    """Loads an old name as the module of its new one."""

    def __init__(self, new: str) -> None:
        self.new = new

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        warnings.warn(f"{spec.name} moved to {self.new}: import it from there (the old "
                      f"name goes in affenv 1.0)", DeprecationWarning, stacklevel=2)
        return importlib.import_module(self.new)

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to run: the new module is already imported."""


class MovedModuleFinder(importlib.abc.MetaPathFinder):
    """A finder of the old names of :data:`MOVED` (after the normal finders, which find
    no file there)."""

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = MOVED.get(fullname)
        return None if new is None else importlib.util.spec_from_loader(fullname, _Alias(new))


def install() -> None:
    """Put :class:`MovedModuleFinder` on ``sys.meta_path`` once."""
    if not any(isinstance(f, MovedModuleFinder) for f in sys.meta_path):
        sys.meta_path.append(MovedModuleFinder())
