"""``scores.json``: the one file format of scored episodes, written and read (and checked).

A path ending in ``.gz`` is the same JSON gzip-compressed (the shipped leaderboards).

Every scores file a command reads (``affenv-eval --leaderboard``, the shipped leaderboard,
``tools/leaderboard.py --import``) passes :func:`check_scores` first: a leaderboard that
people compare themselves on ranks nothing it has not checked. The rules, each error
naming the record (its index and its method, task, preset and seed) and the rule:

- the file is ``{"protocol", "seeds_complete", "records": [...]}`` and may say which
  ``"affenv_version"`` wrote it (a string), its protocol a known version, every record of
  that protocol;
- every record has exactly the fields of :class:`~affenv.benchmark.protocol.EpisodeRecord`
  (``wall_seconds`` may be left out), each of its type (a float field may be ``null``: NaN);
- its task, preset and seed are among the protocol's (a deterministic preset: its one seed);
- the cost is finite and non-negative (the protocol charges every episode, failed ones too),
  and so are ``cost_tracking`` and ``cost_force`` (NaN only for a failed episode whose
  policy diverged, which has no trace);
- ``completed_steps`` lies in ``0 .. N``; an episode that did not fail completed all ``N``
  steps and has no ``failure_reason``; a failed one names its reason and costs at least
  the failure charge of the steps it did not complete, ``failure_cost * (N - n) / N``;
- a protocol with components (v2): the record's components are finite, non-negative and
  add up to its cost, and ``cost_startup`` and ``time_above_force_limit`` are finite and
  non-negative; a protocol without (v1): those fields are null or absent;
- no (method, task, preset, seed) twice;
- ``seeds_complete`` true only if every method holds every episode of the protocol.
"""

from __future__ import annotations

import dataclasses
import gzip
import json
import math
from pathlib import Path
from typing import Any

from affenv.benchmark.protocol import COMPONENTS, EpisodeRecord, Protocol, get_protocol

_FIELDS = {f.name: f.type for f in dataclasses.fields(EpisodeRecord)}
#: v2's fields: a v1 file (written before they existed) may leave them out
_V2_FIELDS = (*(f"cost_{name}" for name in COMPONENTS), "cost_startup",
              "time_above_force_limit")
_OPTIONAL = {"wall_seconds", *_V2_FIELDS}
_FLOAT_FIELDS = {name for name, kind in _FIELDS.items() if kind == "float"}


class ScoresFileError(ValueError):
    """A scores file breaks a rule of :func:`check_scores` (the message says which)."""


def write_scores(path: Path, protocol: Protocol, records: list[EpisodeRecord],
                 complete: bool) -> None:
    """``scores.json``: ``{"protocol", "affenv_version", "seeds_complete", "records": [...]}``
    (NaN as null)."""
    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        return value

    from affenv import __version__

    payload = {"protocol": protocol.version, "affenv_version": __version__,
               "seeds_complete": bool(complete),
               "records": [{k: clean(v) for k, v in r.as_dict().items()} for r in records]}
    path = Path(path)
    if path.suffix == ".gz":
        # compact and without a time stamp: the same records make the same bytes
        text = json.dumps(payload, separators=(",", ":")) + "\n"
        path.write_bytes(gzip.compress(text.encode(), compresslevel=9, mtime=0))
    else:
        path.write_text(json.dumps(payload, indent=1) + "\n")


def read_scores(path: Path) -> tuple[str, bool, list[EpisodeRecord]]:
    """``(protocol, seeds_complete, records)`` of a ``scores.json`` (null as NaN), after
    :func:`check_scores`; a :class:`ScoresFileError` names what is wrong."""
    path = Path(path)
    try:
        data = json.loads(gzip.decompress(path.read_bytes()) if path.suffix == ".gz"
                          else path.read_text())
    except (json.JSONDecodeError, gzip.BadGzipFile, UnicodeDecodeError) as err:
        raise ScoresFileError(f"{path}: not JSON ({err})") from None
    return check_scores(data, str(path))


def _is_type(value: Any, kind: str) -> bool:
    if kind == "str":
        return isinstance(value, str)
    if kind == "str | None":
        return value is None or isinstance(value, str)
    if kind == "bool":
        return isinstance(value, bool)
    if kind == "int":
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == "float":  # JSON null is NaN; an integer is a float here
        return value is None or (isinstance(value, (int, float)) and not isinstance(value, bool))
    raise AssertionError(f"EpisodeRecord field of unhandled type {kind!r}")


def _record(values: Any, where: str) -> EpisodeRecord:
    if not isinstance(values, dict):
        raise ScoresFileError(f"{where}: a record must be a JSON object, got "
                              f"{type(values).__name__}")
    unknown = sorted(set(values) - set(_FIELDS))
    missing = sorted(set(_FIELDS) - set(values) - _OPTIONAL)
    if unknown or missing:
        raise ScoresFileError(f"{where}: fields {'unknown ' + str(unknown) if unknown else ''}"
                              f"{' and ' if unknown and missing else ''}"
                              f"{'missing ' + str(missing) if missing else ''}; a record has "
                              f"exactly {sorted(_FIELDS)}")
    for name, value in values.items():
        if not _is_type(value, _FIELDS[name]):
            raise ScoresFileError(f"{where}: field {name!r} must be {_FIELDS[name]}, got "
                                  f"{value!r}")
    return EpisodeRecord(**{k: (math.nan if v is None and k in _FLOAT_FIELDS else
                                float(v) if k in _FLOAT_FIELDS else v)
                            for k, v in values.items()})


def _check_record(r: EpisodeRecord, protocol: Protocol, where: str) -> None:
    def refuse(rule: str) -> None:
        raise ScoresFileError(f"{where}: {rule}")

    if r.protocol != protocol.version:
        refuse(f"protocol {r.protocol!r} in a protocol {protocol.version} file")
    if r.task not in protocol.tasks:
        refuse(f"task {r.task!r} is not one of protocol {protocol.version}'s "
               f"{list(protocol.tasks)}")
    if r.preset not in protocol.presets:
        refuse(f"preset {r.preset!r} is not one of protocol {protocol.version}'s "
               f"{list(protocol.presets)}")
    seeds = protocol.seeds_of(r.preset)
    if r.seed not in seeds:
        refuse(f"seed {r.seed} is not one of protocol {protocol.version}'s seeds of "
               f"{r.preset!r} ({seeds[0]}-{seeds[-1]})" if len(seeds) > 1 else
               f"seed {r.seed}: the deterministic preset {r.preset!r} has the one seed "
               f"{seeds[0]}")
    if not (math.isfinite(r.cost) and r.cost >= 0):
        refuse(f"cost {r.cost!r} must be finite and >= 0 (protocol {protocol.version} "
               f"charges every episode, a failed one too, a finite cost)")
    for name in ("cost_tracking", "cost_force"):
        value = getattr(r, name)
        if math.isnan(value) and r.failure and r.completed_steps == 0:
            continue  # a diverged policy: no trace to split the cost into terms
        if not (math.isfinite(value) and value >= 0):
            refuse(f"{name} {value!r} must be finite and >= 0 (NaN only for a failed "
                   f"episode with no completed step)")
    steps = protocol.physics_steps
    if not 0 <= r.completed_steps <= steps:
        refuse(f"completed_steps {r.completed_steps} must lie in 0 .. {steps}")
    if protocol.has_components:
        parts = [getattr(r, f"cost_{name}") for name in COMPONENTS]
        if not all(math.isfinite(v) and v >= 0 for v in parts):
            refuse(f"components {dict(zip(COMPONENTS, parts, strict=True))} must be finite "
                   f"and >= 0 (protocol {protocol.version} records carry "
                   f"{[f'cost_{c}' for c in COMPONENTS]}; a missing one reads as null)")
        if not math.isclose(sum(parts), r.cost, rel_tol=1e-9, abs_tol=1e-12):
            refuse(f"components add up to {sum(parts)!r}, not the cost {r.cost!r}")
        for name in ("cost_startup", "time_above_force_limit"):
            value = getattr(r, name)
            if not (math.isfinite(value) and value >= 0):
                refuse(f"{name} {value!r} must be finite and >= 0")
    elif not all(math.isnan(getattr(r, name)) for name in _V2_FIELDS):
        refuse(f"protocol {protocol.version} has no components: {list(_V2_FIELDS)} must be "
               f"null or absent")
    if not r.failure:
        if r.completed_steps != steps:
            refuse(f"an episode that did not fail completes all {steps} physics steps, "
                   f"this one says {r.completed_steps}")
        if r.failure_reason is not None:
            refuse(f"failure_reason {r.failure_reason!r} on an episode that did not fail")
    else:
        if not r.failure_reason:
            refuse("a failed episode must name its failure_reason")
        charge = protocol.failure_cost * (steps - r.completed_steps) / steps + \
            protocol.cost_floor
        if r.cost < charge * (1 - 1e-12):
            refuse(f"cost {r.cost!r} is below the failure charge {charge!r} of the "
                   f"{steps - r.completed_steps} physics steps it did not complete")


def check_scores(data: Any, source: str = "scores") -> tuple[str, bool, list[EpisodeRecord]]:
    """``(protocol, seeds_complete, records)`` of a parsed scores file, or a
    :class:`ScoresFileError` naming ``source``, the record and the rule it breaks (see the
    module docstring)."""
    if not isinstance(data, dict) or "records" not in data or "protocol" not in data:
        raise ScoresFileError(f"{source}: not a scores.json (an object with 'protocol' and "
                              f"'records')")
    unknown = sorted(set(data) - {"protocol", "affenv_version", "seeds_complete", "records"})
    if unknown:
        raise ScoresFileError(f"{source}: unknown top-level keys {unknown}")
    if not isinstance(data.get("affenv_version", ""), str):
        raise ScoresFileError(f"{source}: 'affenv_version' must be a string (the version that "
                              f"wrote the file), got {data['affenv_version']!r}")
    try:
        protocol = get_protocol(data["protocol"])
    except (ValueError, TypeError) as err:
        raise ScoresFileError(f"{source}: {err}") from None
    complete = data.get("seeds_complete", False)
    if not isinstance(complete, bool):
        raise ScoresFileError(f"{source}: 'seeds_complete' must be true or false, got "
                              f"{complete!r}")
    if not isinstance(data["records"], list) or not data["records"]:
        raise ScoresFileError(f"{source}: 'records' must be a non-empty list")
    records, seen = [], {}
    for i, values in enumerate(data["records"]):
        key = tuple(values.get(k) for k in ("method", "task", "preset", "seed")) \
            if isinstance(values, dict) else ()
        where = f"{source}: record {i}" + (f" {key}" if key else "")
        record = _record(values, where)
        _check_record(record, protocol, where)
        episode = (record.method, record.task, record.preset, record.seed)
        if episode in seen:
            raise ScoresFileError(f"{where}: the same (method, task, preset, seed) as record "
                                  f"{seen[episode]}")
        seen[episode] = i
        records.append(record)
    if complete:
        for method, held in incomplete_methods(records, protocol).items():
            raise ScoresFileError(
                f"{source}: 'seeds_complete' is true, but method {method!r} holds "
                f"{held} of protocol {protocol.version}'s {len(protocol.episodes())} "
                f"episodes")
    return protocol.version, complete, records


def incomplete_methods(records: list[EpisodeRecord], protocol: Protocol) -> dict[str, int]:
    """``{method: episodes of the protocol it holds}`` for every method of ``records`` that
    does not hold all of ``protocol``'s episodes (empty: a complete run)."""
    every = set(protocol.episodes())
    held_by: dict[str, set[tuple[str, str, int]]] = {}
    for r in records:
        held_by.setdefault(r.method, set()).add((r.task, r.preset, r.seed))
    return {method: len(held & every) for method, held in held_by.items() if held != every}
