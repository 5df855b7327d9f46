"""Residual round 2 on protocol v1: design B's three seeds (the validation-selected
checkpoints, ``runs/round2/td3_jump_start_seed<N>/best/best_model.zip`` with the run's
``config.json`` beside it) scored on every episode of v1, then compared with the shipped
leaderboard's AFFTCFIC and ConstantGains records (the same episodes, identical by
construction) and ranked with the leaderboard.

    python scripts/residual_round2_protocol.py            # score (resumable), then report
    python scripts/residual_round2_protocol.py --report   # the report of a finished run

Scores: ``docs/residual_round2/protocol_v1_jump_start.json``. About 16 min of wall time on
the 2 cores (2 worker processes, the agents' batched path), 2,406 episodes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCORES = ROOT / "docs" / "residual_round2" / "protocol_v1_jump_start.json"


def run(store: Path) -> None:
    from affenv.benchmark.protocol import get_protocol
    from affenv.benchmark.scoring import score, write_scores
    from affenv.execution import Execution

    v1 = get_protocol("v1")
    methods = []
    for seed in range(3):
        run_dir = ROOT / "runs" / "round2" / f"td3_jump_start_seed{seed}"
        shutil.copy(run_dir / "config.json", run_dir / "best" / "config.json")
        methods.append(f"runs/round2/td3_jump_start_seed{seed}/best/best_model.zip")
    records = score(methods, v1, v1.episodes(),
                    Execution(backend="processes", workers=2, resume=True, progress=False),
                    store=store)
    write_scores(SCORES, v1, records, complete=False)


def report() -> str:
    from affenv.benchmark.leaderboard import shipped, table
    from affenv.benchmark.protocol import EpisodeRecord
    from affenv.benchmark.scorecard import compare

    data = json.loads(SCORES.read_text())
    ours = [EpisodeRecord.from_dict(r) for r in data["records"]]
    ours = [dataclasses.replace(r, method="jump-start-seed" + r.method.split("seed")[1][0])
            for r in ours]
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
    parser.add_argument("--report", action="store_true", help="report only (no episode)")
    parser.add_argument("--store", type=Path, default=ROOT / "results" / "round2_protocol_B"
                        / ".jobs", help="the job store (an interrupted run resumes from it)")
    args = parser.parse_args(argv)
    if not args.report:
        run(args.store)
    print(report())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
