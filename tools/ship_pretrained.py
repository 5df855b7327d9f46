"""Copy trained residual agents into agents/pretrained/ (package data).

    python tools/ship_pretrained.py runs/final/td3_impedance_seed{0,1,2} \
        --prefix td3-impedance

For each run folder: the model chosen on the validation seeds (``best/best_model.zip``,
weights and optimiser state; SB3 never saves the replay buffer into it) becomes
``agents/pretrained/<prefix>-seed<N>/model.zip``, beside a ``config.json`` with the
algorithm, the resolved residual-env kwargs (what ``make_env`` rebuilds), the training
command, its cost and the validation cost of the chosen model. ``index.json`` lists every
shipped agent with its validation cost (validation seeds, never a test seed) and names the
recommended one: the highest headline score of protocol v1 among the shipped agents on the
shipped leaderboard (docs/leaderboard.md), whichever kind it is. A newly shipped agent
joins the leaderboard with ``tools/leaderboard.py --add`` (or ``--import``); then

    python tools/ship_pretrained.py          # no run: choose the recommended agent again
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
PRETRAINED = ROOT / "agents" / "pretrained"


def ship(run: Path, name: str) -> dict:
    config = json.loads((run / "config.json").read_text())
    report = json.loads((run / "report.json").read_text()) if (run / "report.json").is_file() \
        else {}
    evals = np.load(run / "eval" / "evaluations.npz")
    per_step = -evals["results"] / evals["ep_lengths"]
    selection = config.get("run", {}).get("selection", "mean")
    if selection == "geometric":
        from agents.callbacks import geometric_validation_cost

        cost = geometric_validation_cost(per_step)
    else:
        cost = per_step.mean(axis=1)
    best = int(np.argmin(cost))
    # a run stopped before its end has no report: it trained up to its last validation
    trained = int(report.get("total_timesteps") or evals["timesteps"][-1])
    folder = PRETRAINED / name
    folder.mkdir(parents=True, exist_ok=True)
    # the checkpoint of the selected step when there is one (a run whose best/ was kept by
    # another statistic), else the callback's best model
    checkpoint = run / "checkpoints" / f"model_{int(evals['timesteps'][best])}_steps.zip"
    shutil.copyfile(checkpoint if checkpoint.is_file() else run / "best" / "best_model.zip",
                    folder / "model.zip")
    env_kwargs = {k: v for k, v in config["env_kwargs"].items() if k != "scenario"}
    entry = {
        "name": name, "algo": config["algo"], "env_kwargs": {**env_kwargs, "scenario": "train"},
        "training_seed": config["seed"],
        "command": (f"affenv-train --algo {config['algo']} --hyperparams "
                    f"agents/hyperparams/{Path(config['hyperparams']['path']).name} "
                    f"--seed {config['seed']} --timesteps {trained}"
                    f"{' --no-base' if config['no_base'] else ''}"),
        "hyperparams": config["hyperparams"],
        "train_seconds": report.get("train_seconds"),
        "train_cpu_seconds": report.get("train_cpu_seconds"),
        "validation_cpu_seconds": report.get("validation_cpu_seconds"),
        "total_timesteps": trained,
        **({} if report else {"stopped": f"stopped after {trained} of "
                                          f"{config['run']['total_timesteps']} agent steps"}),
        "selected_at_step": int(evals["timesteps"][best]),
        "validation_cost": float(cost[best]),
        "selection": selection, "tasks": config.get("tasks", ["wall"]),
        "validation_seeds": config.get("validation_seeds"),
        "versions": json.loads((run / "versions.json").read_text()),
    }
    (folder / "config.json").write_text(json.dumps(entry, indent=1) + "\n")
    return entry


def recommend(agents: list[str]) -> tuple[str, dict[str, float]]:
    """The agent of ``agents`` with the highest headline score on the shipped v1
    leaderboard, and that score; agents not on it are named and left out."""
    from affenv.benchmark.leaderboard import shipped
    from affenv.benchmark.scorecard import headline

    records = shipped("v1")
    scored = {r.method for r in records}
    missing = [a for a in agents if a not in scored]
    if missing:
        print(f"not on the leaderboard (add them with tools/leaderboard.py --add): "
              f"{missing}")
    scores = headline(records)
    ranked = sorted((a for a in agents if a in scored), key=lambda a: -scores[a]["iqm"])
    if not ranked:
        raise SystemExit("no shipped agent is on the leaderboard: nothing to recommend")
    return ranked[0], scores[ranked[0]]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="*", type=Path)
    p.add_argument("--prefix", default=None, help="agent names are <prefix>-seed<N>")
    args = p.parse_args(argv)
    if args.runs and not args.prefix:
        p.error("shipping runs needs --prefix")
    shipped = []
    for run in args.runs:
        seed = json.loads((run / "config.json").read_text())["seed"]
        shipped.append(ship(run, f"{args.prefix}-seed{seed}"))
    index_path = PRETRAINED / "index.json"
    index = json.loads(index_path.read_text()) if index_path.is_file() else {"agents": {}}
    index["agents"].update({e["name"]: e["validation_cost"] for e in shipped})
    best, score = recommend(sorted(index["agents"]))
    index.update(recommended=best,
                 why=f"the highest headline score of protocol v1 among the shipped agents "
                     f"on the shipped leaderboard: {score['iqm']:.1f} [{score['low']:.1f}, "
                     f"{score['high']:.1f}]")
    index_path.write_text(json.dumps(index, indent=1) + "\n")
    for e in shipped:
        print(f"{e['name']}: validation cost {e['validation_cost']:.3f} at step "
              f"{e['selected_at_step']}")
    print(f"recommended: {best}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
