"""Copy trained residual agents into agents/pretrained/ (package data).

    python tools/ship_pretrained.py runs/final/td3_impedance_seed{0,1,2} \
        --prefix td3-impedance

For each run folder: the model chosen on the validation seeds (``best/best_model.zip``,
weights and optimiser state; SB3 never saves the replay buffer into it) becomes
``agents/pretrained/<prefix>-seed<N>/model.zip``, beside a ``config.json`` with the
algorithm, the resolved residual-env kwargs (what ``make_env`` rebuilds), the training
command, its cost and the validation cost of the chosen model. ``index.json`` lists every
shipped agent with its own run's validation cost (validation seeds, never a test seed) and
names the recommended one: the least :func:`validation_score` (protocol v2's cost on
validation seeds of both tasks, one statistic for every agent, whichever kind it is and
whatever its run validated on); the protocol's seeds play no part. A newly shipped agent
joins the leaderboard with ``tools/leaderboard.py --add`` (or ``--import``); then

    python tools/ship_pretrained.py          # no run: choose the recommended agent again
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from agents.evaluation import VALIDATION_SEEDS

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
        "train_scenario": config["env_kwargs"].get("scenario", "train"),
        "versions": json.loads((run / "versions.json").read_text()),
    }
    (folder / "config.json").write_text(json.dumps(entry, indent=1) + "\n")
    return entry


#: the recommendation's validation: protocol v2's episodes of both tasks' ``train`` preset
#: on the first 50 validation seeds (20000-20049; never a protocol seed, 10000-10099)
RECOMMENDATION_SEEDS = VALIDATION_SEEDS[:50]


def validation_score(agent: str, seeds: tuple[int, ...] = RECOMMENDATION_SEEDS) -> float:
    """The geometric-mean protocol-v2 cost of ``agent`` over both tasks' ``train`` episodes
    of ``seeds``: one validation statistic for every shipped agent, whatever each one's own
    training validated on (the wall alone or both tasks, v1's cost or v2's)."""
    from affenv.benchmark.protocol import V2
    from affenv.benchmark.scoring import score_batch

    costs = [r["cost"] for task in V2.tasks
             for r in score_batch(agent, task, "train", list(seeds), "v2")]
    return float(np.exp(np.mean(np.log(costs))))


def recommend(agents: list[str], known: dict[str, float] | None = None
              ) -> tuple[str, dict[str, float]]:
    """The agent of ``agents`` of least :func:`validation_score`, and every agent's score
    (``known`` scores are not measured again). The protocol's seeds play no part: the
    recommended agent is chosen on validation seeds, then scored once on the protocol."""
    scores = {a: (known or {}).get(a) or validation_score(a) for a in agents}
    if not scores:
        raise SystemExit("no shipped agent: nothing to recommend")
    return min(scores, key=scores.__getitem__), scores


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("runs", nargs="*", type=Path)
    p.add_argument("--prefix", default=None, help="agent names are <prefix>-seed<N>")
    p.add_argument("--measure-again", action="store_true",
                   help="score every shipped agent's validation again (default: only those "
                        "index.json has no recommendation score for)")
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
    known = {} if args.measure_again else index.get("recommendation_scores", {})
    best, scores = recommend(sorted(index["agents"]), known)
    runner_up = sorted(scores, key=scores.__getitem__)[1:2]
    # as many significant digits as tell the best from the runner-up (4 at least): a near
    # tie must not read as "0.0576 (... 0.0576)"
    digits = 4
    while runner_up and digits < 8 and (f"{scores[best]:.{digits}g}"
                                        == f"{scores[runner_up[0]]:.{digits}g}"):
        digits += 1
    index.update(
        recommended=best, recommendation_scores=scores,
        why=f"the least geometric-mean protocol-v2 cost on validation seeds "
            f"{RECOMMENDATION_SEEDS[0]}-{RECOMMENDATION_SEEDS[-1]} of both tasks' train "
            f"preset ({2 * len(RECOMMENDATION_SEEDS)} episodes; tools/ship_pretrained.py "
            f"validation_score) among the shipped agents: {scores[best]:.{digits}g}"
            + "".join(f" ({a} {scores[a]:.{digits}g})" for a in runner_up)
            + "; the protocol's seeds play no part in the choice")
    index_path.write_text(json.dumps(index, indent=1) + "\n")
    for e in shipped:
        print(f"{e['name']}: training's validation cost {e['validation_cost']:.3f} at step "
              f"{e['selected_at_step']}; recommendation score (validation_score) "
              f"{scores[e['name']]:.{digits}g}")
    print(f"recommended: {best} ({scores[best]:.{digits}g})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
