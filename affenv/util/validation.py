"""The validation of constructor arguments, in one place: one message format everywhere."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def check_number(name: str, value: Any, *, positive: bool = False,
                 nonnegative: bool = False, unit: str = "") -> float:
    """``value`` as a finite float, or a ``ValueError`` naming ``name`` and the bound
    (``> 0`` with ``positive``, ``>= 0`` with ``nonnegative``; ``unit`` follows the bound in
    the message, e.g. ``"wall_stiffness must be > 0 N/m and finite"``)."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    unit = f" {unit}" if unit else ""
    if positive:
        ok, bound = value > 0, f"> 0{unit} and finite"
    elif nonnegative:
        ok, bound = value >= 0, f">= 0{unit} and finite"
    else:
        ok, bound = True, "finite"
    if not (math.isfinite(value) and ok):
        raise ValueError(f"{name} must be {bound}, got {value}")
    return value


def check_range(name: str, value: Any, low: float, high: float = math.inf, *,
                low_open: bool = False, high_open: bool = False, integer: bool = False,
                unit: str = "", why: str = "") -> float:
    """``value`` if it is a number (not a string or bool) from ``low`` to ``high`` (closed ends
    unless ``low_open``/``high_open``; an integer with ``integer``), else a ``ValueError``
    naming ``name`` and the interval, e.g. ``"beta must lie in (0, 1], got 2.0"``; ``why``
    is appended to the message. Returns the value as a float (an int with ``integer``)."""
    is_number = (isinstance(value, (int, float, np.integer, np.floating))
                 and not isinstance(value, bool))
    is_integer = is_number and isinstance(value, (int, np.integer))
    number = float(value) if is_number else math.nan
    inside = (math.isfinite(number) and (number > low if low_open else number >= low)
              and (number < high if high_open else number <= high))
    if not inside or (integer and not is_integer):
        kind = "be an integer in" if integer else "lie in"
        upper = "inf" if math.isinf(high) else f"{high:g}"
        interval = f"{'(' if low_open else '['}{low:g}, {upper}{')' if high_open else ']'}"
        unit = f" {unit}" if unit else ""
        raise ValueError(f"{name} must {kind} {interval}{unit}, got {value!r}{why}")
    return int(value) if integer else number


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
