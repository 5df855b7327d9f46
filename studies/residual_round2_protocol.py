"""Residual round 2 on protocol v1: one configuration's three seeds (the validation-selected
checkpoints, ``runs/round2/td3_<design>_seed<N>/best/best_model.zip`` with the run's
``config.json`` beside it) scored on every episode of v1, then compared with the shipped
leaderboard's AFFTCFIC and ConstantGains records (the same episodes, identical by
construction) and ranked with the leaderboard.

    python studies/residual_round2_protocol.py                 # design B (jump_start)
    python studies/residual_round2_protocol.py --design prior_kept --workers 1
    python studies/residual_round2_protocol.py --report        # the report of a finished run

Scores: ``docs/residual_round2/protocol_v1_<design>.json``; the methods are named
``<design with dashes>-seed<N>``. About 16 min of wall time per design on the 2 cores
(2 worker processes, the agents' batched path), 2,406 episodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def scores_path(design: str) -> Path:
    return ROOT / "docs" / "residual_round2" / f"protocol_v1_{design}.json"


def seed_of(path: str) -> str:
    """The training seed of a run folder's name or of a path inside it
    (``..._seed<N>`` or ``..._seed<N>/...``)."""
    return path.rsplit("_seed", 1)[1].split("/")[0]


def run(design: str, store: Path, workers: int) -> None:
    from affenv.benchmark.protocol import get_protocol
    from affenv.benchmark.scores import write_scores
    from affenv.benchmark.scoring import score
    from affenv.util.execution import Execution

    v1 = get_protocol("v1")
    methods = []
    folders = sorted((ROOT / "runs" / "round2").glob(f"td3_{design}_seed*"),
                     key=lambda f: int(seed_of(f.name)))
    if not folders:
        raise SystemExit(f"no run folder runs/round2/td3_{design}_seed<N>")
    for run_dir in folders:
        shutil.copy(run_dir / "config.json", run_dir / "best" / "config.json")
        methods.append(f"runs/round2/{run_dir.name}/best/best_model.zip")
    records = score(methods, v1, v1.episodes(),
                    Execution(backend="processes", workers=workers, resume=True,
                              progress=False),
                    store=store)
    write_scores(scores_path(design), v1, records, complete=False)


def report(design: str) -> str:
    from affenv.benchmark.leaderboard import shipped, table
    from affenv.benchmark.protocol import EpisodeRecord
    from affenv.benchmark.scorecard import compare

    data = json.loads(scores_path(design).read_text())
    ours = [EpisodeRecord.from_dict(r) for r in data["records"]]
    stem = design.replace("_", "-")
    ours = [dataclasses.replace(r, method=f"{stem}-seed{seed_of(r.method)}") for r in ours]
    records = shipped("v1") + ours
    names = sorted({r.method for r in ours})
    vs_base, vs_const = compare(records, "AFFTCFIC"), compare(records, "ConstantGains")

    def cell(r):
        return "-" if r is None else f"{r['ratio']:.3g} [{r['low']:.3g}, {r['high']:.3g}]"

    lines = ["| task | preset | method | ratio to AFFTCFIC [95 %] | ratio to ConstantGains "
             "[95 %] | failures (AFFTCFIC's) |", "|---|---|---|---|---|---|"]
    for (task, preset), rows in vs_base.items():
        for m in names:
            lines.append(f"| {task.split('/')[-1]} | {preset} | {m} | "
                         f"{cell(rows[m].get('ratio'))} | "
                         f"{cell(vs_const[(task, preset)][m].get('ratio'))} | "
                         f"{rows[m]['failures']} ({rows['AFFTCFIC']['failures']}) |")
    lines += ["", "| method | task | beats AFFTCFIC on train, easy, medium, hard (no more "
              "failures) | nominal no worse | beats ConstantGains on train, medium, hard |",
              "|---|---|---|---|---|"]
    for m in names:
        for task in ("affenv/ArmWall-v0", "affenv/ArmHuman-v0"):
            def row(preset, against=vs_base, task=task, m=m):
                return against[(task, preset)][m]
            base_ok = all(row(p)["ratio"]["high"] < 1 and row(p)["failures"]
                          <= vs_base[(task, p)]["AFFTCFIC"]["failures"]
                          for p in ("train", "easy", "medium", "hard"))
            nominal_ok = row("nominal")["ratio"]["ratio"] <= 1
            const_ok = all(row(p, vs_const)["ratio"]["high"] < 1
                           for p in ("train", "medium", "hard"))
            lines.append(f"| {m} | {task.split('/')[-1]} | {'yes' if base_ok else 'no'} | "
                         f"{'yes' if nominal_ok else 'no'} | {'yes' if const_ok else 'no'} |")
    return "\n".join(lines) + "\n\n" + table(records, highlight=set(names))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--design", default="jump_start",
                        help="the run folders' stem after td3_ (jump_start, prior_kept, "
                             "impedance_60k, ...)")
    parser.add_argument("--report", action="store_true", help="report only (no episode)")
    parser.add_argument("--workers", type=int, default=2, help="worker processes")
    parser.add_argument("--store", type=Path, default=None,
                        help="the job store (an interrupted run resumes from it; default "
                             "results/round2_protocol_<design>/.jobs)")
    args = parser.parse_args(argv)
    store = args.store or ROOT / "results" / f"round2_protocol_{args.design}" / ".jobs"
    if not args.report:
        run(args.design, store, args.workers)
    print(report(args.design))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
