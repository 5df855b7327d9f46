"""Make the leaderboard: the full protocol for the shipped methods, docs/leaderboard.md and
the records that ship with the package (``affenv/benchmark/data/leaderboard_v1.json.gz``).

    python tools/leaderboard.py                      # every registered method
    python tools/leaderboard.py --methods PD AFFTCFIC Oracle --workers 2
    python tools/leaderboard.py --add --methods td3-impedance-seed0 --workers 2

runs ``affenv-eval --protocol v1 --methods ... --out results/leaderboard_v1`` (resumable:
``--resume``), logs the command, its running time and the machine in
``docs/leaderboard_runs.json``, then writes the outputs from the records (``--no-run``: only
that last part, from the shipped records). ``--add`` keeps the shipped records of every
method it does not run: a new method costs its own episodes (and AFFTCFIC's and the
Oracle's, which every run scores and which must reproduce the shipped records exactly).

    python tools/leaderboard.py --import docs/residual_round2/protocol_v1_jump_start.json \
        --rename runs/round2/td3_jump_start_seed0/best/best_model.zip=td3-jump-start-seed0

adds records scored earlier under another name (a run folder's checkpoint, since shipped
under ``agents/pretrained/``) without scoring them again: each renamed method's first seed
of every task and preset is scored anew under its new name and must reproduce the imported
record exactly (every field but the wall time).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import time
from pathlib import Path
from typing import Any

from affenv.benchmark import cli
from affenv.benchmark.leaderboard import (
    LEADERBOARD_FILES,
    add_to_shipped,
    imported_records,
    ship,
    shipped,
    table,
)
from affenv.benchmark.methods import registered
from affenv.benchmark.protocol import DEFAULT_PROTOCOL, EpisodeRecord, get_protocol
from affenv.benchmark.scorecard import components_section, write_figures
from affenv.benchmark.scores import read_scores
from affenv.util.reporting import write_marked_block

ROOT = Path(__file__).resolve().parents[1]


def _suffix(protocol: str) -> str:
    """v1's files keep their names; a later protocol's carry its version."""
    return "" if protocol == "v1" else f"_{protocol}"


def page(protocol: str) -> Path:
    """The protocol's leaderboard page (``docs/leaderboard.md`` for v1)."""
    return ROOT / "docs" / f"leaderboard{_suffix(protocol)}.md"


def runs_log(protocol: str) -> Path:
    """The protocol's run log (``docs/leaderboard_runs.json`` for v1)."""
    return ROOT / "docs" / f"leaderboard_runs{_suffix(protocol)}.json"


def run_entry(command: str, methods: Any, episodes: int, start: float, workers: int,
              note: str | None = None) -> dict[str, Any]:
    """One entry of docs/leaderboard_runs.json: the command, its methods and episodes, the
    seconds since ``start`` (``time.perf_counter``), the workers, the machine, the date."""
    run = {"command": command, "methods": sorted(methods), "episodes": episodes,
           "seconds": round(time.perf_counter() - start), "workers": workers,
           "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
           "date": time.strftime("%Y-%m-%d")}
    return run if note is None else {**run, "note": note}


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
    parser.add_argument("--protocol", default=DEFAULT_PROTOCOL)
    parser.add_argument("--out", type=Path, default=None,
                        help="default: results/leaderboard_<protocol>")
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--resume", action="store_true")
    parser.add_argument("--add", action="store_true",
                        help="keep the shipped records of the methods not run")
    parser.add_argument("--no-run", action="store_true",
                        help="rewrite the outputs from the shipped records")
    parser.add_argument("--import", dest="import_path", type=Path, default=None,
                        help="a scores.json of methods scored earlier under other names")
    parser.add_argument("--rename", nargs="+", default=[], metavar="OLD=NEW",
                        help="with --import: the methods to add and their shipped names")
    args = parser.parse_args()
    args.out = args.out or ROOT / "results" / f"leaderboard_{args.protocol}"
    # the figures are drawn there last: a missing folder failed an import after its records
    # were written (a fresh clone has no results/)
    args.out.mkdir(parents=True, exist_ok=True)
    runs_path = runs_log(args.protocol)
    if args.import_path is not None:
        if not args.rename or args.methods or args.no_run:
            parser.error("--import takes --rename OLD=NEW ... and neither --methods nor "
                         "--no-run")
        return import_records(args.protocol, args.import_path, args.rename, args.out)
    if args.add and not args.methods:
        parser.error("--add needs --methods: the methods to add or to score again")
    methods = args.methods or sorted(registered())
    argv = ["--protocol", args.protocol, "--methods", *methods, "--out", str(args.out)]
    argv += ["--workers", str(args.workers)] if args.workers else []
    argv += ["--resume"] if args.resume else []
    command = " ".join(["python tools/leaderboard.py", f"--protocol {args.protocol}",
                        *(["--add"] if args.add else []),
                        *(["--methods", *args.methods] if args.methods else []),
                        *([f"--workers {args.workers}"] if args.workers else [])])
    runs = json.loads(runs_path.read_text()) if runs_path.is_file() else []
    if args.no_run:
        records = shipped(args.protocol)
    else:
        start = time.perf_counter()
        if cli.main(argv) != 0:
            return 1
        protocol, complete, scored = read_scores(args.out / "scores.json")
        if not complete:
            raise SystemExit("the leaderboard needs the full protocol")
        try:
            records = add_to_shipped(protocol, scored) if args.add else scored
        except ValueError as err:
            raise SystemExit(str(err)) from None
        run = run_entry(command, methods, len(scored), start, args.workers or os.cpu_count())
        runs = ([] if not args.add else runs) + [run]
        runs_path.write_text(json.dumps(runs, indent=1) + "\n")
        ship(args.protocol, records)
    write_outputs(records, runs, args.out, args.protocol)
    return 0


def import_records(protocol: str, path: Path, renames: list[str], out: Path) -> int:
    """``--import``: the shipped records with ``path``'s renamed methods added, logged as a
    run whose note says that its episodes were imported, not scored again."""
    start = time.perf_counter()
    try:
        new, checked = imported_records(path, renames, protocol)
        records = add_to_shipped(protocol, new)
    except ValueError as err:
        raise SystemExit(str(err)) from None
    runs_path = runs_log(protocol)
    runs = json.loads(runs_path.read_text()) if runs_path.is_file() else []
    names = {r.method for r in new}
    command = (f"python tools/leaderboard.py --import "
               f"{os.path.relpath(path.resolve(), ROOT)} --rename {' '.join(renames)}")
    runs.append(run_entry(command, names, len(new), start, 1,
                          note=f"imported, not scored again: {checked} of the episodes scored "
                               f"anew under the shipped names reproduced the imported records"))
    runs_path.write_text(json.dumps(runs, indent=1) + "\n")
    ship(protocol, records)
    write_outputs(records, runs, out, protocol)
    return 0


def write_outputs(records: list[EpisodeRecord], runs: list[dict], out: Path,
                  protocol: str) -> None:
    """docs/leaderboard.md's block and figures from ``records`` and the run log."""
    prefix = f"leaderboard{_suffix(protocol)}_"
    for path in write_figures(out, records):  # drawn anew: --no-run redraws them
        shutil.copyfile(path, ROOT / "docs" / f"{prefix}{path.name}")
    made = "; then ".join(
        f"`{run['command']}`: {run['episodes']} episodes in {run['seconds'] / 60:.0f} min on "
        f"{run['workers']} local processes ({run['machine']}, {run['date']})"
        + (f"; {run['note']}" if run.get("note") else "") for run in runs)
    spec = get_protocol(protocol)
    parts = [] if not spec.has_components else components_section(records, spec)
    block = "\n".join([
        table(records), "", *parts,
        f"{len(records)} episodes of {len({r.method for r in records})} methods, made by "
        f"{made}.", "",
        "One method's full protocol in minutes of one process (the sum of its episodes' "
        f"wall times): {per_method_minutes(records)}.", "",
        f"![performance profile]({prefix}performance_profile.png)", "",
        f"![ratios to AFFTCFIC]({prefix}ratios.png)",
        *([] if not spec.has_components else
          ["", f"![component shares]({prefix}components.png)"])])
    write_marked_block(page(protocol), block, "leaderboard")
    print(f"wrote {page(protocol)}, {LEADERBOARD_FILES[protocol]}")

if __name__ == "__main__":
    raise SystemExit(main())
