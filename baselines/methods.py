"""The baselines as benchmark methods (:mod:`affenv.benchmark.methods`).

``register()`` is this package's ``affenv.methods`` entry point: every controller and
variant of :data:`baselines.registry.REGISTRY`, each built by ``from_env`` in the task's own
environment (the Cartesian force at 1 kHz, the protocol's physics rate), or in its native
vector env: every controller acts on batches, so a preset's seeds run as one batch.
"""

from __future__ import annotations

from functools import partial
from typing import Any

from affenv.benchmark.methods import Method
from affenv.benchmark.methods import register as register_method


def _build(name: str, env: Any) -> Any:
    from baselines.registry import build_controller

    return build_controller(name, env)


def register() -> None:
    """Register every controller and variant of :data:`baselines.registry.REGISTRY`."""
    from baselines.registry import REGISTRY

    for name, spec in REGISTRY.items():
        register_method(Method(name, partial(_build, name), None, spec.description,
                               batched=spec.batched))
