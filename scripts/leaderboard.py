"""Make the leaderboard: the full protocol for the shipped methods, docs/leaderboard.md and
the records that ship with the package (``affenv/benchmark/data/leaderboard_v1.json``).

    python scripts/leaderboard.py                      # every registered method
    python scripts/leaderboard.py --methods PD AFFTCFIC Oracle --workers 2

runs ``affenv-eval --protocol v1 --methods ... --out results/leaderboard_v1`` (resumable:
``--resume``), records the command, its running time and the machine in ``run.json`` there,
then writes the outputs from its ``scores.json`` (``--no-run``: only that last part).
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
from affenv.benchmark.leaderboard import LEADERBOARD_FILES, table
from affenv.benchmark.methods import registered
from affenv.benchmark.scorecard import write_figures
from affenv.benchmark.scoring import read_scores
from affenv.reporting import write_marked_block

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "leaderboard.md"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--methods", nargs="+", default=None,
                        help="default: every registered method")
    parser.add_argument("--protocol", default="v1")
    parser.add_argument("--out", type=Path, default=ROOT / "results" / "leaderboard_v1")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--no-run", action="store_true",
                        help="rewrite the outputs from --out's scores.json and run.json")
    args = parser.parse_args()
    methods = args.methods or sorted(registered())
    argv = ["--protocol", args.protocol, "--methods", *methods, "--out", str(args.out)]
    argv += ["--workers", str(args.workers)] if args.workers else []
    argv += ["--resume"] if args.resume else []
    command = " ".join(["python scripts/leaderboard.py",
                        *(["--methods", *args.methods] if args.methods else []),
                        *([f"--workers {args.workers}"] if args.workers else [])])
    run_file = args.out / "run.json"
    if not args.no_run:
        start = time.perf_counter()
        if cli.main(argv) != 0:
            return 1
        run_file.write_text(json.dumps({
            "command": command, "seconds": time.perf_counter() - start,
            "workers": args.workers or os.cpu_count(),
            "machine": f"{platform.processor() or platform.machine()}, "
                       f"{os.cpu_count()} cores"}) + "\n")
    run = json.loads(run_file.read_text())
    protocol, complete, records = read_scores(args.out / "scores.json")
    if not complete:
        raise SystemExit("the leaderboard needs the full protocol")
    shutil.copyfile(args.out / "scores.json", LEADERBOARD_FILES[protocol])
    for path in write_figures(args.out, records):  # drawn anew: --no-run redraws them
        shutil.copyfile(path, ROOT / "docs" / f"leaderboard_{path.name}")
    block = "\n".join([
        table(records), "",
        f"Made by `{run['command']}`: {len(records)} episodes of "
        f"{len({r.method for r in records})} methods in {run['seconds'] / 60:.0f} min on "
        f"{run['workers']} local processes ({run['machine']}).", "",
        "![performance profile](leaderboard_performance_profile.png)", "",
        "![ratios to AFFTCFIC](leaderboard_ratios.png)"])
    write_marked_block(PAGE, block, "leaderboard")
    print(f"wrote {PAGE}, {LEADERBOARD_FILES[protocol]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
