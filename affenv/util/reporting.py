"""Helpers of the command-line tools and their reports (one place, the lowest layer that
needs them): seed lists, JSON-ready data, package versions, regenerated Markdown blocks."""

from __future__ import annotations

import argparse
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


def provenance(protocol: str | None = None) -> str:
    """What made an output, for its first or last line: ``"affenv 0.2.0"``, with the
    benchmark protocol's version when it scores under one (``"affenv 0.2.0, protocol v2"``)."""
    from affenv import __version__

    return f"affenv {__version__}" + (f", protocol {protocol}" if protocol else "")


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


def parse_seeds(text: str) -> list[int]:
    """``"0"``, ``"0,3,5"`` or ``"0-29"`` (inclusive) into a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
            lo_i, hi_i = int(lo), int(hi)
            if hi_i < lo_i:
                raise argparse.ArgumentTypeError(f"--seeds range {part!r} is empty")
            seeds.extend(range(lo_i, hi_i + 1))
        else:
            seeds.append(int(part))
    if not seeds or any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"--seeds must list non-negative integers, got {text!r}")
    return seeds


def write_marked_block(path: Path, body: str, name: str = "results") -> None:
    """Replace what stands between ``<!-- {name}:start -->`` and ``<!-- {name}:end -->`` in
    the Markdown file ``path`` with ``body`` (appending the markers if they are missing), so
    that a study script can regenerate its section of a document."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    doc = path.read_text() if path.exists() else ""
    block = f"{start}\n{body.strip()}\n{end}"
    if start in doc and end in doc:
        head, rest = doc.split(start, 1)
        doc = head + block + rest.split(end, 1)[1]
    else:
        doc = doc.rstrip() + "\n\n" + block + "\n"
    path.write_text(doc)


def format_number(value: Any, scale: float = 1.0, spec: str = ".3g", *,
                  missing: str | None = "-", infinite: str | None = None,
                  snap_below: float = 0.0) -> str:
    """One number of a report table: ``value * scale`` formatted with ``spec`` (``.3g``: three
    significant digits), the one formatter of every command.

    ``None`` and NaN (also NaN stored as the JSON text ``"nan"``) print as ``missing`` (its
    ``str`` if ``missing`` is None); infinities as ``infinite`` (if given); a finite value
    below ``snap_below`` in magnitude as 0 (the rounding noise of identical seeds); booleans
    as ``yes``/``no``; anything else as its ``str``.
    """
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)) and math.isfinite(value):
        if abs(value) < snap_below:
            value = 0.0
        return format(value * scale, spec)
    if value is None or value == "nan" or (isinstance(value, float) and math.isnan(value)):
        return str(value) if missing is None else missing
    if infinite is not None and isinstance(value, float) and math.isinf(value):
        return infinite
    return str(value)


def format_estimate(value: Any, half_width: Any = None, scale: float = 1.0,
                    spec: str = ".3g", *, min_half_width: float = -math.inf,
                    missing: str | None = "-", snap_below: float = 0.0) -> str:
    """An estimate and its interval, ``value ± half_width`` (both times ``scale``; the
    half-width with two significant digits), the one such cell of every report table. The
    interval is left out when it is missing or not above ``min_half_width`` (the rounding
    noise of identical seeds); ``value`` prints as :func:`format_number` does (``missing``,
    ``snap_below``)."""
    text = format_number(value, scale, spec, missing=missing, snap_below=snap_below)
    if (isinstance(value, (int, float)) and math.isfinite(value)
            and isinstance(half_width, (int, float)) and math.isfinite(half_width)
            and half_width > min_half_width):
        text += f" ± {format_number(half_width, scale, '.2g', snap_below=snap_below)}"
    return text
