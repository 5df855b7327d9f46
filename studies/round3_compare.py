"""Round 3 (issue 35): trained residual runs against the constant gains on protocol v2.

    python studies/round3_compare.py runs/round3/ppo16-v2-seed0 [more run folders]

Scores each run folder's final model (``model.zip`` with its ``config.json``; with
``--select geometric`` the checkpoint of least geometric-mean validation cost instead, from
``eval/evaluations.npz`` and ``checkpoints/``, copied with the config to ``selected/``; a run
whose best is its start, the zero-initialised correction, is the constant gains themselves
and is not scored again; a run from scratch never keeps its untrained start; with
``--select bar`` the checkpoint ``studies/round3_reselect.py`` chose on validation seeds of
the bar's four presets, ``selected_bar/``)
on protocol v2's held-out seeds of the wall's ``train``, ``medium``
and ``hard`` and ArmHuman's ``train`` (the presets of the issue's bar) and pairs it, seed by
seed, with the shipped v2 records of ``ConstantGains-v2``: the geometric-mean cost ratio
with its 95 % Student-t interval, the mean of each, failures, and the mean of the worst 10 %
of episodes (CVaR).
Writes ``OUT/<run>.json`` (every record) and prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from affenv.benchmark.leaderboard import shipped
from affenv.benchmark.protocol import V2
from affenv.benchmark.scoring import score
from affenv.util.execution import Execution
from affenv.util.reporting import jsonable
from affenv.util.statistics import cvar, paired_ratio

PRESETS = (("affenv/ArmWall-v0", "train"), ("affenv/ArmWall-v0", "medium"),
           ("affenv/ArmWall-v0", "hard"), ("affenv/ArmHuman-v0", "train"))
REFERENCE = "ConstantGains-v2"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", type=Path, default=Path("results/round3"))
    p.add_argument("--select", choices=["final", "geometric", "bar"], default="final",
                   help="the final model, the checkpoint of least geometric-mean "
                        "validation cost, or the one studies/round3_reselect.py chose on the "
                        "bar's presets (RUN/selected_bar/)")
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    reference = {(r.task, r.preset, r.seed): r for r in shipped("v2") if r.method == REFERENCE}
    episodes = [(task, preset, seed) for task, preset in PRESETS for seed in V2.seeds_of(preset)]
    execution = Execution(backend="processes", workers=args.workers)
    print("| run | task | preset | ratio to the constant gains [95 %] | mean (run / CG) | "
          "worst 10 % (run / CG) | failures (run / CG) |")
    print("|---|---|---|---|---|---|---|")
    for run in args.runs:
        scored = {"final": lambda r: r, "geometric": selected_checkpoint,
                  "bar": bar_checkpoint}[args.select](run)
        if scored is None:
            print(f"| {run.name} | - | - | its start (the constant gains) is its best: "
                  f"ratio 1 by construction | - | - | - |", flush=True)
            continue
        records = score([str(scored)], V2, episodes, execution)
        (args.out / f"{run.name}.json").write_text(json.dumps(jsonable(
            [r.as_dict() for r in records])))
        for task, preset in PRESETS:
            mine = [r for r in records if (r.task, r.preset) == (task, preset)]
            cost = np.array([r.cost for r in mine])
            ref = np.array([reference[(task, preset, r.seed)].cost for r in mine])
            ratio = paired_ratio(cost, ref)
            fails = sum(r.failure for r in mine), sum(
                reference[(task, preset, r.seed)].failure for r in mine)
            print(f"| {run.name} | {task.split('/')[-1]} | {preset} | {ratio['ratio']:.3f} "
                  f"[{ratio['low']:.3f}, {ratio['high']:.3f}] | {cost.mean():.3f} / "
                  f"{ref.mean():.3f} | {cvar(cost):.3f} / {cvar(ref):.3f} | "
                  f"{fails[0]} / {fails[1]} |", flush=True)
    return 0


def bar_checkpoint(run: Path) -> Path:
    """``run/selected_bar/``, the checkpoint ``studies/round3_reselect.py`` chose."""
    folder = run / "selected_bar"
    if not (folder / "model.zip").is_file():
        raise SystemExit(f"{run}: no selected_bar/model.zip; run studies/round3_reselect.py "
                         f"{run} first")
    return folder


def selected_checkpoint(run: Path) -> Path | None:
    """``run/selected/`` (the checkpoint of least geometric-mean validation cost and the
    run's config), or ``None`` if that is the start, before any update."""
    from agents.callbacks import geometric_validation_cost  # torch: only when selecting

    evals = np.load(run / "eval" / "evaluations.npz")
    per_step = -evals["results"] / evals["ep_lengths"]
    geometric = geometric_validation_cost(per_step)
    if json.loads((run / "config.json").read_text()).get("no_base"):
        # from scratch, the start is an untrained policy, not the constant gains: never kept
        geometric[evals["timesteps"] == 0] = np.inf
    step = int(evals["timesteps"][int(np.argmin(geometric))])
    if step == 0:
        return None
    checkpoint = run / "checkpoints" / f"model_{step}_steps.zip"
    if not checkpoint.is_file():
        raise SystemExit(f"{run}: validation's best is step {step}, and {checkpoint} is "
                         f"missing (checkpoint_freq must be a multiple of eval_freq)")
    return method_folder(run, checkpoint, run / "selected",
                         f"step {step}, geometric-mean validation cost "
                         f"{geometric.min():.5f} per agent step")


def method_folder(run: Path, checkpoint: Path, folder: Path, why: str | None = None) -> Path:
    """``folder`` made a method of the protocol: ``checkpoint`` as its ``model.zip`` beside
    ``run``'s ``config.json`` (and ``why`` it was chosen in ``selected.txt``)."""
    import shutil

    folder.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(checkpoint, folder / "model.zip")
    shutil.copyfile(run / "config.json", folder / "config.json")
    if why is not None:
        (folder / "selected.txt").write_text(why + "\n")
    return folder


if __name__ == "__main__":
    raise SystemExit(main())
