"""Score the protocol's references anew and compare them with the shipped leaderboard.

    python tools/rescore_references.py v1 v2              # AFFTCFIC and the Oracle, serial
    python tools/rescore_references.py v2 --methods Oracle-true-plant --workers 2

After a refactor that must not change behaviour (issue 34): every episode of each method on
the full protocol, its cost against the shipped record. Prints, per protocol and method, how
many costs are bit-identical and the largest relative difference; exits 1 if any lies beyond
``affenv.benchmark.leaderboard.REFERENCE_TOLERANCE`` (then every shipped method must be
rescored, and docs/leaderboard.md say which records moved and by how much).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from affenv.benchmark.leaderboard import REFERENCE_TOLERANCE
from affenv.benchmark.protocol import get_protocol
from affenv.benchmark.scores import read_scores
from affenv.benchmark.scoring import score
from affenv.util.execution import Execution

ROOT = Path(__file__).resolve().parents[1]


def compare(version: str, methods: list[str], workers: int) -> list[tuple[str, int, int, float]]:
    """``(method, episodes, bit-identical, largest relative difference)`` per method."""
    protocol = get_protocol(version)
    _, _, shipped = read_scores(ROOT / "affenv" / "benchmark" / "data"
                                / f"leaderboard_{version}.json")
    old = {(r.method, r.task, r.preset, r.seed): r.cost for r in shipped}
    execution = Execution(backend="serial" if workers < 2 else "processes", workers=workers)
    new = score(methods, protocol, protocol.episodes(), execution)
    out = []
    for method in methods:
        mine = [r for r in new if r.method == method]
        pairs = [(r.cost, old[(r.method, r.task, r.preset, r.seed)]) for r in mine]
        worst = max(abs(a - b) / abs(b) if b else abs(a) for a, b in pairs)
        out.append((method, len(pairs), sum(a == b for a, b in pairs), worst))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("protocols", nargs="+", choices=["v1", "v2"])
    p.add_argument("--methods", nargs="+", default=["AFFTCFIC", "Oracle"])
    p.add_argument("--workers", type=int, default=1)
    args = p.parse_args(argv)
    tolerance, bad = REFERENCE_TOLERANCE, 0
    for version in args.protocols:
        for method, n, identical, worst in compare(version, args.methods, args.workers):
            bad += worst > tolerance
            print(f"{version} {method}: {n} episodes, {identical} bit-identical costs, "
                  f"largest relative difference {worst:.3g} (tolerance {tolerance:g})")
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
