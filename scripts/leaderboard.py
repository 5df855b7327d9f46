"""Make the leaderboard: the full protocol for the shipped methods, docs/leaderboard.md and
the records that ship with the package (``affenv/benchmark/data/leaderboard_v1.json``).

    python scripts/leaderboard.py                      # every registered method
    python scripts/leaderboard.py --methods PD AFFTCFIC Oracle --workers 2
    python scripts/leaderboard.py --add --methods td3-impedance-seed0 --workers 2

runs ``affenv-eval --protocol v1 --methods ... --out results/leaderboard_v1`` (resumable:
``--resume``), logs the command, its running time and the machine in
``docs/leaderboard_runs.json``, then writes the outputs from the records (``--no-run``: only
that last part, from the shipped records). ``--add`` keeps the shipped records of every
method it does not run: a new method costs its own episodes (and AFFTCFIC's and the
Oracle's, which every run scores and which must reproduce the shipped records exactly).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time
from pathlib import Path

from affenv.benchmark import cli
from affenv.benchmark.leaderboard import LEADERBOARD_FILES, shipped, table
from affenv.benchmark.methods import registered
from affenv.benchmark.protocol import EpisodeRecord, get_protocol
from affenv.benchmark.scorecard import BASE, TOP, write_figures
from affenv.benchmark.scoring import read_scores, write_scores
from affenv.reporting import write_marked_block

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "leaderboard.md"
RUNS = ROOT / "docs" / "leaderboard_runs.json"


def add_to_shipped(protocol: str, new: list[EpisodeRecord]) -> list[EpisodeRecord]:
    """The shipped records with ``new``'s methods replaced by ``new``. The references that
    every run scores (AFFTCFIC, the Oracle) must reproduce the shipped costs exactly."""
    old = shipped(protocol)
    old_cost = {(r.method, r.task, r.preset, r.seed): r.cost for r in old}
    for r in new:
        key = (r.method, r.task, r.preset, r.seed)
        if r.method in (BASE, TOP) and old_cost.get(key, r.cost) != r.cost:
            raise SystemExit(f"{key}: cost {r.cost!r} differs from the shipped "
                             f"{old_cost[key]!r}")
    methods = {r.method for r in new}
    return [r for r in old if r.method not in methods] + new


def per_method_minutes(records: list[EpisodeRecord]) -> str:
    """What one method's full protocol costs: the sum of its episodes' wall times."""
    total: dict[str, float] = {}
    for r in records:
        total[r.method] = total.get(r.method, 0.0) + r.wall_seconds
    return ", ".join(f"{m} {s / 60:.0f}" for m, s in sorted(total.items(), key=lambda x: x[1]))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=None,
                        help="default: every registered method")
    parser.add_argument("--protocol", default="v1")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "leaderboard_v1")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--add", action="store_true",
                        help="keep the shipped records of the methods not run")
    parser.add_argument("--no-run", action="store_true",
                        help="rewrite the outputs from the shipped records")
    args = parser.parse_args()
    if args.add and not args.methods:
        parser.error("--add needs --methods: the methods to add or to score again")
    methods = args.methods or sorted(registered())
    argv = ["--protocol", args.protocol, "--methods", *methods, "--out", str(args.out)]
    argv += ["--workers", str(args.workers)] if args.workers else []
    argv += ["--resume"] if args.resume else []
    command = " ".join(["python scripts/leaderboard.py", *(["--add"] if args.add else []),
                        *(["--methods", *args.methods] if args.methods else []),
                        *([f"--workers {args.workers}"] if args.workers else [])])
    runs = json.loads(RUNS.read_text()) if RUNS.is_file() else []
    if args.no_run:
        records = shipped(args.protocol)
    else:
        start = time.perf_counter()
        if cli.main(argv) != 0:
            return 1
        protocol, complete, scored = read_scores(args.out / "scores.json")
        if not complete:
            raise SystemExit("the leaderboard needs the full protocol")
        records = add_to_shipped(protocol, scored) if args.add else scored
        run = {"command": command, "methods": sorted(methods), "episodes": len(scored),
               "seconds": round(time.perf_counter() - start),
               "workers": args.workers or os.cpu_count(),
               "machine": f"{platform.processor() or platform.machine()}, "
                          f"{os.cpu_count()} cores", "date": time.strftime("%Y-%m-%d")}
        runs = ([] if not args.add else runs) + [run]
        RUNS.write_text(json.dumps(runs, indent=1) + "\n")
        write_scores(LEADERBOARD_FILES[args.protocol], get_protocol(args.protocol), records,
                     True)
    for path in write_figures(args.out, records):  # drawn anew: --no-run redraws them
        shutil.copyfile(path, ROOT / "docs" / f"leaderboard_{path.name}")
    made = "; then ".join(
        f"`{run['command']}`: {run['episodes']} episodes in {run['seconds'] / 60:.0f} min on "
        f"{run['workers']} local processes ({run['machine']}, {run['date']})"
        + (f"; {run['note']}" if run.get("note") else "") for run in runs)
    block = "\n".join([
        table(records), "",
        f"{len(records)} episodes of {len({r.method for r in records})} methods, made by "
        f"{made}.", "",
        "One method's full protocol in minutes of one process (the sum of its episodes' "
        f"wall times): {per_method_minutes(records)}.", "",
        "![performance profile](leaderboard_performance_profile.png)", "",
        "![ratios to AFFTCFIC](leaderboard_ratios.png)"])
    write_marked_block(PAGE, block, "leaderboard")
    print(f"wrote {PAGE}, {LEADERBOARD_FILES[args.protocol]}")
    return 0

if __name__ == "__main__":
    raise SystemExit(main())
