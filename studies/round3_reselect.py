"""Round 3 (issue 35): does checkpoint selection on the bar's presets find what selection on
``train`` misses?

    python studies/round3_reselect.py runs/round3/ppo256-mix-4m-seed{0,1,2} --workers 2

Every run's training validates on both tasks' ``train`` preset and keeps a checkpoint at
each validation; the bar judges the wall's ``train``, ``medium`` and ``hard`` and ArmHuman's
``train``. This scores every checkpoint of each run, and ``ConstantGains-v2``, on validation
seeds of those four presets (``--seeds``, default 20000-20049: never the protocol's
10000-10099), and per checkpoint gives the paired geometric-mean cost ratio to the constant
gains on each preset and their geometric mean over the four presets (the "bar statistic",
each preset weighted alike). The checkpoint of least bar statistic is copied with the run's
config to ``RUN/selected_bar/``, to be scored on the protocol by ``round3_compare.py
--select bar``. Writes ``OUT/result.json`` (every validation cost) and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from round3_compare import PRESETS, REFERENCE, method_folder  # noqa: E402

from affenv.benchmark.protocol import V2  # noqa: E402
from affenv.benchmark.scoring import score  # noqa: E402
from affenv.util.execution import Execution  # noqa: E402
from affenv.util.reporting import jsonable, parse_seeds  # noqa: E402
from affenv.util.statistics import paired_ratio  # noqa: E402


def validation_seeds(text: str) -> list[int]:
    """:func:`~affenv.util.reporting.parse_seeds`, refusing any of the protocol's seeds."""
    seeds = parse_seeds(text)
    protocol_seeds = {s for _, preset in PRESETS for s in V2.seeds_of(preset)}
    if protocol_seeds.intersection(seeds):
        raise argparse.ArgumentTypeError(
            f"--seeds {text} overlaps the protocol's held-out seeds "
            f"({min(protocol_seeds)}-{max(protocol_seeds)}): choose validation seeds")
    return seeds


def checkpoints(run: Path, out: Path) -> dict[int, Path]:
    """Each checkpoint of ``run`` as a method folder (its ``model.zip`` and the run's
    ``config.json``) under ``out``, by agent step."""
    found = {}
    for zip_path in (run / "checkpoints").glob("model_*_steps.zip"):
        step = int(zip_path.stem.split("_")[1])
        found[step] = method_folder(run, zip_path, out / run.name / f"step_{step}")
    if not found:
        raise SystemExit(f"{run}: no checkpoints/model_*_steps.zip to select among")
    return dict(sorted(found.items()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--seeds", type=validation_seeds, default=validation_seeds("20000-20049"))
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("results/round3_reselect"))
    args = p.parse_args(argv)
    start = time.perf_counter()
    per_run = {run: checkpoints(run, args.out) for run in args.runs}
    methods = [REFERENCE] + [str(f) for steps in per_run.values() for f in steps.values()]
    episodes = [(task, preset, seed) for task, preset in PRESETS for seed in args.seeds]
    records = score(methods, V2, episodes, Execution(backend="processes", workers=args.workers))
    cost = {(r.method, r.task, r.preset): [] for r in records}
    for r in records:
        cost[(r.method, r.task, r.preset)].append(r.cost)
    print("| run | step | " + " | ".join(f"{t.split('/')[-1]} {p}" for t, p in PRESETS)
          + " | bar statistic |")
    print("|---|---|" + "---|" * (len(PRESETS) + 1))
    result: dict = {"seeds": args.seeds, "presets": PRESETS, "runs": {}}
    for run, steps in per_run.items():
        rows = {}
        for step, folder in steps.items():
            ratios = [paired_ratio(np.array(cost[(str(folder), t, p)]),
                                   np.array(cost[(REFERENCE, t, p)]))["ratio"]
                      for t, p in PRESETS]
            rows[step] = {"ratios": ratios, "bar": float(np.exp(np.mean(np.log(ratios))))}
        best = min(rows, key=lambda s: rows[s]["bar"])
        for step, row in rows.items():
            mark = " (least)" if step == best else ""
            print(f"| {run.name} | {step}{mark} | "
                  + " | ".join(f"{x:.3f}" for x in row["ratios"]) + f" | {row['bar']:.4f} |")
        method_folder(run, steps[best] / "model.zip", run / "selected_bar",
                      f"step {best}, bar statistic {rows[best]['bar']:.5f} (geometric mean "
                      f"over the bar's four presets of the ratio to {REFERENCE}, validation "
                      f"seeds {args.seeds[0]}-{args.seeds[-1]})")
        result["runs"][run.name] = {"selected": best, "rows": rows}
    result["costs"] = {f"{m}|{t}|{p}": c for (m, t, p), c in cost.items()}
    result["seconds"] = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "result.json").write_text(json.dumps(jsonable(result)))
    print(f"\n{len(records)} episodes in {result['seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
