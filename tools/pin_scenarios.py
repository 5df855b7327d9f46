"""Write ``tests/data/pinned_scenarios.json``: the scenario each preset draws for a few seeds.

Every robustness, residual and protocol number depends on *how* a preset draws its
parameters (the order of the draws, uniform or log-uniform, the mixture's component pick),
not only on the ranges that the tests of ``affenv.parts.scenarios`` check. The file holds, for
``affenv/ArmWall-v0`` and ``affenv/ArmHuman-v0``, every named distribution
(``affenv.parts.scenarios.DISTRIBUTIONS``) and the seeds :data:`SEEDS`, the whole
``info["scenario"]`` after ``reset(seed)`` (every field, floats exactly: JSON keeps a
float's shortest repr, which reads back to the same double).
``tests/test_scenarios.py::test_drawn_scenarios_are_pinned`` compares them exactly.

Rewrite only on purpose (a new draw is a new protocol version), saying why in the commit::

    python tools/pin_scenarios.py --check      # differences only, writes nothing
    python tools/pin_scenarios.py --write
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import gymnasium as gym

import affenv  # noqa: F401  (registers the environments)
from affenv.parts.scenarios import DISTRIBUTIONS

PATH = Path(__file__).resolve().parents[1] / "tests" / "data" / "pinned_scenarios.json"
TASKS = ("affenv/ArmWall-v0", "affenv/ArmHuman-v0")
#: a training seed, the first and last held-out seeds of the protocol, and one between
SEEDS = (0, 10000, 10042, 10099)


def drawn_scenarios() -> dict[str, Any]:
    """``{task: {distribution: {seed: info["scenario"]}}}`` drawn now."""
    out: dict[str, Any] = {}
    for task in TASKS:
        out[task] = {}
        for name in sorted(DISTRIBUTIONS):
            env = gym.make(task, scenario=name)
            out[task][name] = {str(seed): env.reset(seed=seed)[1]["scenario"]
                               for seed in SEEDS}
            env.close()
    return json.loads(json.dumps(out))  # tuples as lists, as in the file


def differences(stored: dict[str, Any], drawn: dict[str, Any]) -> list[str]:
    """One line per (task, distribution, seed, field) that differs."""
    lines = []
    for task, by_name in drawn.items():
        for name, by_seed in by_name.items():
            for seed, scenario in by_seed.items():
                old = stored.get(task, {}).get(name, {}).get(seed)
                if old is None:
                    lines.append(f"{task} {name} seed {seed}: not in the file")
                    continue
                lines += [f"{task} {name} seed {seed} {key}: {old.get(key)!r} -> {value!r}"
                          for key, value in scenario.items() if old.get(key) != value]
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--check", action="store_true", help="print differences only")
    group.add_argument("--write", action="store_true", help=f"rewrite {PATH.name}")
    args = parser.parse_args()
    drawn = drawn_scenarios()
    if args.write:
        PATH.write_text(json.dumps(drawn, indent=1) + "\n")
        print(f"wrote {PATH}")
        return 0
    lines = differences(json.loads(PATH.read_text()), drawn)
    print("\n".join(lines) if lines else "no differences")
    return 1 if lines else 0


if __name__ == "__main__":
    raise SystemExit(main())
