"""The validation of constructor arguments, in one place: one message format everywhere."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_number(name: str, value: Any, *, positive: bool = False,
                 nonnegative: bool = False) -> float:
    """``value`` as a finite float, or a ``ValueError`` naming ``name`` and the bound
    (``> 0`` with ``positive``, ``>= 0`` with ``nonnegative``)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if positive:
        ok, bound = value > 0, "> 0 and finite"
    elif nonnegative:
        ok, bound = value >= 0, ">= 0 and finite"
    else:
        ok, bound = True, "finite"
    if not (math.isfinite(value) and ok):
        raise ValueError(f"{name} must be {bound}, got {value}")
    return value


def check_pair(name: str, value: Any, *, nonnegative: bool = False) -> tuple[float, float]:
    """A number or an ``(x, y)`` pair as a pair of finite floats (``>= 0`` with
    ``nonnegative``), or a ``ValueError`` naming ``name``."""
    v = np.broadcast_to(np.asarray(value, dtype=float), (2,))
    if not (np.all(np.isfinite(v)) and (not nonnegative or np.all(v >= 0))):
        bound = ">= 0 and finite" if nonnegative else "finite"
        raise ValueError(f"{name} must be a number or an (x, y) pair, {bound}, got {value!r}")
    return float(v[0]), float(v[1])


def check_choice(name: str, value: Any, choices: tuple[Any, ...]) -> Any:
    """``value`` if it is one of ``choices``, else a ``ValueError`` listing them."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
    return value
