"""Helpers for the reports that the evaluation and training tools write (one place)."""

from __future__ import annotations

import math
import platform
from dataclasses import asdict, is_dataclass
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

CORE_PACKAGES = ("affenv", "gymnasium", "pymunk", "numpy")


def jsonable(value: Any) -> Any:
    """``value`` as plain JSON data: dataclasses and arrays become dicts and lists, numpy
    scalars Python numbers, paths strings, and non-finite floats the strings ``"nan"``,
    ``"inf"``, ``"-inf"`` (strict JSON has no NaN)."""
    if is_dataclass(value) and not isinstance(value, type):
        return jsonable(asdict(value))
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if math.isfinite(v) else str(v)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, Path):
        return str(value)
    return value


def package_versions(packages: tuple[str, ...] = CORE_PACKAGES,
                     with_platform: bool = False) -> dict[str, str]:
    """Python's and each package's installed version ("not installed" if absent)."""
    out = {"python": platform.python_version()}
    if with_platform:
        out["platform"] = platform.platform()
    for pkg in packages:
        try:
            out[pkg] = metadata.version(pkg)
        except metadata.PackageNotFoundError:
            out[pkg] = "not installed"
    return out
