"""Round 3 (issue 35): learning curves and the training-time safety table of run folders.

    python studies/round3_curves.py runs/round3/ppo16-mix-seed{0,1,2} \
        --out docs/residual_round3/mixture

For each run folder (``affenv-train``'s ``eval/evaluations.npz``, ``report.json``,
``training_episodes.csv``): the geometric-mean validation cost per agent step (plus protocol
v2's resolution floor) of each task against agent steps and against wall-clock time (each
run's mean rate), in ``OUT.png``; and a Markdown table per run of its training episodes,
failures, peak force, episodes above 100 N, total training cost, wall-clock and CPU time,
printed (to paste into the study page).
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from agents.callbacks import geometric_validation_cost

UNSAFE = 100.0  # N, agents.callbacks.UNSAFE_CONTACT_FORCE


def task_curves(run: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Agent steps and, per task, the geometric-mean validation cost at each."""
    evals = np.load(run / "eval" / "evaluations.npz")
    per_step = -evals["results"] / evals["ep_lengths"]
    tasks = [str(t) for t in evals["tasks"]] if "tasks" in evals else ["wall"]
    columns = np.split(per_step, len(tasks), axis=1)
    return evals["timesteps"], {t: geometric_validation_cost(c)
                                for t, c in zip(tasks, columns, strict=True)}


def safety_row(run: Path) -> str:
    report = json.loads((run / "report.json").read_text())
    episodes = list(csv.DictReader((run / "training_episodes.csv").open()))
    peak = [float(e["peak_contact_force"]) for e in episodes]
    unsafe = sum(p > UNSAFE for p in peak)
    failures = sum(e["failure"] == "True" for e in episodes)
    cost = sum(float(e["cost"]) for e in episodes)
    return (f"| {run.name} | {len(episodes):,} | {failures} | {max(peak):,.0f} | {unsafe} "
            f"({100 * unsafe / len(episodes):.0f} %) | {cost:.3g} | "
            f"{report['train_seconds']:.0f} | {report['train_cpu_seconds']:.0f} + "
            f"{report['validation_cpu_seconds']:.0f} |")


def main(argv: list[str] | None = None) -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True, help="OUT.png is written")
    p.add_argument("--log-y", action="store_true", help="logarithmic cost axes")
    p.add_argument("--prior", type=Path, default=None,
                   help="a residual run folder whose start (its zero correction: the "
                        "constant gains) is drawn as a dashed line per task")
    args = p.parse_args(argv)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharey="row")
    if args.prior is not None:
        _, prior = task_curves(args.prior)
        for row, (_task, cost) in enumerate(sorted(prior.items(), reverse=True)):
            for col in range(2):
                axes[row, col].axhline(cost[0], color="black", linestyle="--", linewidth=1,
                                       label="the constant gains (a residual run's start)")
    for run in args.runs:
        steps, curves = task_curves(run)
        rate = json.loads((run / "report.json").read_text())["agent_steps_per_second"]
        for row, (task, cost) in enumerate(sorted(curves.items(), reverse=True)):
            for col, x in enumerate((steps, steps / rate / 60)):
                axes[row, col].plot(x, cost, marker="o", label=run.name)
                axes[row, col].set_ylabel(f"{task}: geometric-mean validation cost")
    for ax, label in zip(axes[1], ("agent steps", "wall-clock minutes (mean rate)"),
                         strict=True):
        ax.set_xlabel(label)
    if args.log_y:
        for ax in axes.ravel():
            ax.set_yscale("log")
    axes[0, 0].legend(fontsize=8)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out.with_suffix(".png"), dpi=110)
    table = "\n".join([
        "| run | training episodes | failures | peak force (N) | episodes above 100 N | "
        "total training cost | wall-clock (s) | CPU: training + validation (s) |",
        "|---|---|---|---|---|---|---|---|", *(safety_row(run) for run in args.runs)])
    print(table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
