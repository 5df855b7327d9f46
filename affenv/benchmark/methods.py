"""Methods: anything that acts in an affenv environment through SB3's ``predict``.

The scorer knows a method only through :class:`Method`: a name, a factory ``make(env)``
that returns a :class:`~affenv.envs.rollout.Policy` (stable-baselines3's ``predict(observation,
state, episode_start, deterministic) -> (action, state)``) for the environment it is
given, and the environment it needs for a task (``env_for``; default: the task's own
environment, whose action is the Cartesian force in N at 1 kHz). The rate it acts at is
the method's business; the scorer only needs its environment to give a physics-rate trace
(the task env at ``frame_skip = 1``, or a residual env made with ``record=True``, whose
``physics_rollout()`` is that trace). An env around the task env must take the reset option
``task_seed`` and reset the task env inside it with that seed: the protocol's episode of a
seed is the task env's ``reset(seed)`` episode, the same scenario for every method.

Where methods come from (:func:`resolve`):

- **registered names**: the packages above this one register theirs through the
  ``affenv.methods`` entry-point group (``baselines``: PD, AFIC, AFFTCFIC, AFFTCFIC-tuned,
  Oracle, ConstantGains; ``agents``: the shipped agents), so that ``affenv`` imports neither;
- **``module:attr``** (an importable module) or **``path/to/file.py:attr``**: ``attr`` is a
  :class:`Method`, a class with ``from_env(env)``, or a factory ``make(env) -> policy``; a
  class or factory with ``acts_on_batches = True`` is scored on the fast path
  (:attr:`Method.batched`: ``make`` takes the task's vector env, ``predict`` a batch);
- **paths** handled by a registered resolver (``agents``: an SB3 run folder or ``.zip``).

Every problem is a ``ValueError`` naming the spec and what is wrong, raised by
:func:`check` before any episode runs.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from affenv.envs.rollout import Policy

#: the entry-point group through which packages register methods and resolvers
ENTRY_POINT_GROUP = "affenv.methods"


@dataclass(frozen=True)
class Method:
    """A named way of building a policy for an environment.

    Attributes:
        name: the name in scores and scorecards.
        make: ``make(env) -> Policy`` for the (wrapped) environment ``env``.
        env_for: ``env_for(task) -> (env_id, kwargs)``: the environment the method needs on
            ``task`` (the protocol adds the preset, duration and ``dt``); ``None``: the task's.
        description: one line for the scorecard.
        batched: ``make`` also takes a vector env of the task (``gym.make_vec``), and the
            policy acts on a batch of observations with per-row ``episode_start``, as the
            baselines do: the scorer then runs a preset's seeds as one batch. With
            ``env_for``: the method's env has a native vector env (the residual envs'), and
            the scorer runs the seeds in it side by side, asking the policy row by row.
    """

    name: str
    make: Callable[[Any], Policy]
    env_for: Callable[[str], tuple[str, dict[str, Any]]] | None = None
    description: str = ""
    batched: bool = False

    def environment(self, task: str) -> tuple[str, dict[str, Any]]:
        """``(env_id, kwargs)`` of the environment this method acts in on ``task``."""
        return (task, {}) if self.env_for is None else self.env_for(task)


_METHODS: dict[str, Method] = {}
_RESOLVERS: list[Callable[[str], Method | None]] = []
_loaded = False


def register(method: Method) -> None:
    """Register ``method`` under its name (a second registration replaces the first)."""
    _METHODS[method.name] = method


def register_resolver(resolver: Callable[[str], Method | None]) -> None:
    """Register ``resolver(spec) -> Method | None`` for specs that are no registered name
    (``None``: not its kind of spec)."""
    if resolver not in _RESOLVERS:
        _RESOLVERS.append(resolver)


def _load_entry_points() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    for entry in entry_points(group=ENTRY_POINT_GROUP):
        entry.load()()  # each is a register() function of its package


def registered() -> dict[str, Method]:
    """Every registered method by name (the entry points loaded on first use)."""
    _load_entry_points()
    return dict(_METHODS)


def resolve(spec: str) -> Method:
    """The :class:`Method` that ``spec`` names (see the module docstring)."""
    _load_entry_points()
    by_lower = {name.lower(): method for name, method in _METHODS.items()}
    if spec.lower() in by_lower:
        return by_lower[spec.lower()]
    for resolver in _RESOLVERS:
        method = resolver(spec)
        if method is not None:
            return method
    if ":" in spec:
        return _from_attribute(spec)
    raise ValueError(f"unknown method {spec!r}: not a registered name ({sorted(_METHODS)}), "
                     f"not a run folder or .zip, and not module:attr or path/to/file.py:attr")


def _from_attribute(spec: str) -> Method:
    """A method from ``module:attr`` or ``path/to/file.py:attr``."""
    where, _, attr = spec.rpartition(":")
    if not where or not attr:
        raise ValueError(f"method {spec!r}: expected module:attr or path/to/file.py:attr")
    if where.endswith(".py"):
        path = Path(where)
        if not path.is_file():
            raise ValueError(f"method {spec!r}: no file {path}")
        digest = hashlib.sha256(str(path.resolve()).encode()).hexdigest()[:16]
        name = f"affenv_user_method_{digest}"
        module = sys.modules.get(name)
        if module is None:
            loader_spec = importlib.util.spec_from_file_location(name, path)
            module = importlib.util.module_from_spec(loader_spec)
            sys.modules[name] = module
            try:
                loader_spec.loader.exec_module(module)
            except Exception as err:
                del sys.modules[name]
                raise ValueError(f"method {spec!r}: {path} does not import: "
                                 f"{type(err).__name__}: {err}") from err
    else:
        try:
            module = importlib.import_module(where)
        except Exception as err:
            raise ValueError(f"method {spec!r}: module {where!r} does not import: "
                             f"{type(err).__name__}: {err}") from err
    target = getattr(module, attr, None)
    if target is None:
        raise ValueError(f"method {spec!r}: {where} has no attribute {attr!r}")
    if isinstance(target, Method):
        return Method(spec, target.make, target.env_for, target.description, target.batched)
    make = getattr(target, "from_env", None) if isinstance(target, type) else None
    if make is None:
        if isinstance(target, type) or not callable(target):
            raise ValueError(f"method {spec!r}: {attr} must be a class with from_env(env), "
                             f"a factory make(env) -> policy, or an affenv Method")
        make = target
    batched = getattr(target, "acts_on_batches", False)
    if not isinstance(batched, bool):
        raise ValueError(f"method {spec!r}: {attr}.acts_on_batches must be True or False, "
                         f"got {batched!r}")
    return Method(spec, make, None, f"user method {spec}", batched=batched)


def check(method: Method, task: str, make_env: Callable[[str, dict[str, Any]], Any]) -> None:
    """Build ``method``'s environment on ``task`` and its policy once: a ``ValueError``
    naming the method if either fails or the policy has no ``predict``."""
    env_id, kwargs = method.environment(task)
    try:
        env = make_env(env_id, kwargs)
    except Exception as err:
        raise ValueError(f"method {method.name!r}: its environment {env_id} with {kwargs} "
                         f"cannot be made: {err}") from err
    try:
        policy = method.make(env)
    except Exception as err:
        raise ValueError(f"method {method.name!r}: make(env) failed on {env_id}: "
                         f"{type(err).__name__}: {err}") from err
    finally:
        env.close()
    if not callable(getattr(policy, "predict", None)):
        raise ValueError(f"method {method.name!r}: make(env) returned a "
                         f"{type(policy).__name__} without predict(observation, state, "
                         f"episode_start, deterministic)")
