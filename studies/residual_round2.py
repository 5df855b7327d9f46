"""Residual learning, round 2: the equal-budget table, the learning curves and the
training-time safety of every configuration, from its run folders.

    affenv-train --algo td3 --hyperparams agents/hyperparams/td3_prior_kept.yaml \\
        --seeds 0-2 --out runs/round2 --name td3_prior_kept --workers 2
    ...                                           # one such command per configuration
    python studies/residual_round2.py --runs runs/round2

reads every run folder ``<configuration>_seed<N>`` under ``--runs`` (its
``eval/evaluations.npz``, ``report.json`` and ``config.json``), measures the two
references on the same validation seeds (AFFTCFIC alone and the tuned constant-gain
correction, by the same cost, ``info["cost"]`` per agent step), and writes
``<out>/round2.json``, ``<out>/learning_curves.png`` and ``<out>/round2.md``: per
configuration the budget and what the runs cost (CPU minutes), the area under the learning
curve, the budget at which it reaches the constant gains' cost, the final and best
validation cost (mean and 95 % interval over the seeds), and from the training episodes the
failures, the peak contact force, the episodes above 100 N and the total training cost.
Scoring on the protocol is ``affenv-eval --protocol v1 --methods runs/round2/<run> ...``.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from affenv.util.reporting import format_estimate, format_number, jsonable
from affenv.util.statistics import mean_ci


def configuration_of(run_dir: Path) -> tuple[str, int]:
    """``(configuration name, training seed)`` of a run folder named ``<config>_seed<N>``."""
    name, sep, seed = run_dir.name.rpartition("_seed")
    if not sep or not seed.isdigit():
        raise ValueError(f"{run_dir} is not named <configuration>_seed<N>")
    return name, int(seed)


def references(config: dict[str, Any]) -> dict[str, float]:
    """AFFTCFIC alone and the constant-gain correction on a run's validation seeds:
    ``info["cost"]`` per agent step, the mean over the seeds (the validation cost's
    definition, :class:`agents.callbacks.ValidationCostCallback`)."""
    import gymnasium as gym

    import affenv  # noqa: F401  (registers the IDs)
    from agents.callbacks import episode_cost
    from agents.compare import base_reference
    from agents.constant_gain import constant_gain_env_kwargs, constant_gain_policy

    # the episodes the runs were validated on: their scenario distribution and duration
    episodes = {k: v for k, v in config["env_kwargs"].items() if k in ("scenario", "duration")}
    constant = {**constant_gain_env_kwargs(), **episodes}
    out = {}
    for name, (kwargs, policy) in {"AFFTCFIC": base_reference(constant),
                                   "constant gains": (constant, constant_gain_policy())
                                   }.items():
        env = gym.make(config["env_id"], **kwargs)
        costs = [episode_cost(env, policy, seed)[0] for seed in config["validation_seeds"]]
        out[name] = float(np.mean(costs)) / env.unwrapped.episode_steps
        env.close()
    return out


#: the agent steps at which the table compares configurations at equal budgets
AT_STEPS = (20_000, 40_000, 60_000)


def summarise(runs: dict[str, list[Path]], refs: dict[str, float]) -> dict[str, Any]:
    """Per configuration: the table's numbers (see the module)."""
    from agents.learning_curves import area_under_curve, budget_to_reach, validation_curve

    table: dict[str, Any] = {}
    for name, folders in runs.items():
        curves = [validation_curve(f) for f in folders]
        # a round-1 run folder has its validation log only (no report, no safety log)
        reports = [json.loads((f / "report.json").read_text())
                   if (f / "report.json").is_file() else
                   {"total_timesteps": int(c[0][-1]), "train_cpu_seconds": np.nan,
                    "validation_cpu_seconds": np.nan, "training_safety": None}
                   for f, c in zip(folders, curves, strict=True)]
        budget = min(int(r["total_timesteps"]) for r in reports)
        aucs = [area_under_curve(steps, cost, budget) for steps, cost in curves]
        reach = [budget_to_reach(steps, cost, refs["constant gains"]) for steps, cost in curves]
        logged = all(r.get("training_safety") is not None for r in reports)
        safety = [r.get("training_safety") or {} for r in reports]
        table[name] = {
            "seeds": [configuration_of(f)[1] for f in folders],
            "agent_steps": budget,
            "train_cpu_minutes": [r.get("train_cpu_seconds", np.nan) / 60 for r in reports],
            "validation_cpu_minutes": [r.get("validation_cpu_seconds", np.nan) / 60
                                       for r in reports],
            "area_under_curve": mean_ci(aucs), "area_under_curve_per_seed": aucs,
            "steps_to_constant_gains": reach,
            "validation_cost_at": {
                step: mean_ci([float(cost[list(steps).index(step)]) for steps, cost in curves])
                for step in AT_STEPS if all(step in steps for steps, _ in curves)},
            "final_validation_cost": mean_ci([cost[-1] for _, cost in curves]),
            "best_validation_cost": mean_ci([cost.min() for _, cost in curves]),
            "safety_logged": logged,
            "training_episodes": sum(s.get("episodes", 0) for s in safety),
            "training_failures": sum(s.get("failures", 0) for s in safety),
            "peak_contact_force": max((s.get("peak_contact_force", np.nan) for s in safety),
                                      default=np.nan),
            "episodes_over_100N": sum(s.get("episodes_over_100N", 0) for s in safety),
            "total_training_cost": mean_ci([s.get("total_training_cost", np.nan)
                                            for s in safety]),
        }
    return table


def markdown(table: dict[str, Any], refs: dict[str, float]) -> str:
    """The equal-budget table and the training-time safety table."""
    def est(pair: tuple[float, float], spec: str = ".3g") -> str:
        return format_estimate(pair[0], pair[1], spec=spec)

    lines = ["| configuration | seeds | agent steps | CPU min (train + validation) | "
             "area under the curve | steps to the constant gains | validation cost at "
             "20,000 / 40,000 / 60,000 steps | final validation cost | best validation cost |",
             "|" + "---|" * 9]
    for name, t in table.items():
        cpu = np.mean(t["train_cpu_minutes"]) + np.mean(t["validation_cpu_minutes"])
        reach = ", ".join("never" if r is None else f"{r:,}" for r in t["steps_to_constant_gains"])
        at = " / ".join(est(t["validation_cost_at"][k]) if k in t["validation_cost_at"]
                        else "-" for k in AT_STEPS)
        lines.append(f"| {name} | {len(t['seeds'])} | {t['agent_steps']:,} | "
                     f"{format_number(cpu, spec='.0f')} | {est(t['area_under_curve'])} | "
                     f"{reach} | {at} | {est(t['final_validation_cost'])} | "
                     f"{est(t['best_validation_cost'])} |")
    lines += ["", "| configuration | training episodes | failures | peak contact force (N) | "
              "episodes above 100 N | total training cost per seed |", "|" + "---|" * 6]
    for name, t in table.items():
        if not t["safety_logged"]:
            lines.append(f"| {name} | not logged (trained before the safety log) |||||")
            continue
        lines.append(f"| {name} | {t['training_episodes']} | {t['training_failures']} | "
                     f"{format_number(t['peak_contact_force'], spec='.0f')} | "
                     f"{t['episodes_over_100N']} | {est(t['total_training_cost'], '.3g')} |")
    ref_text = ", ".join(f"{k} {v:.3g}" for k, v in refs.items())
    return "\n".join(lines) + (
        f"\n\nCosts are the evaluation cost per agent step (`info[\"cost\"]`) on the "
        f"validation seeds; ± a 95 % Student-t interval over the training seeds; the area "
        f"under the curve is its mean over the budget. References on the same seeds: "
        f"{ref_text}.\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=Path, required=True,
                        help="folder of run folders named <configuration>_seed<N>")
    parser.add_argument("--out", type=Path, default=None, help="default: --runs")
    parser.add_argument("--earlier", type=Path, nargs="*", default=[],
                        help="earlier run folders with a validation log only (round 1's, "
                             "docs/residual_runs/<config>_seed<N>): curves and table rows, "
                             "no safety")
    args = parser.parse_args(argv)
    folders = sorted(f for f in args.runs.iterdir()
                     if f.is_dir() and (f / "report.json").is_file())
    if not folders:
        parser.error(f"--runs {args.runs}: no finished run folder (with report.json) in it")
    runs: dict[str, list[Path]] = defaultdict(list)
    try:
        for folder in folders:
            runs[configuration_of(folder)[0]].append(folder)
        for folder in args.earlier:
            if not (folder / "eval" / "evaluations.npz").is_file():
                parser.error(f"--earlier {folder}: no eval/evaluations.npz")
            runs[configuration_of(folder)[0] + " (round 1 code)"].append(folder)
    except ValueError as err:
        parser.error(f"--runs: {err}")
    from agents.learning_curves import plot_learning_curves, validation_curve

    refs = references(json.loads((folders[0] / "config.json").read_text()))
    table = summarise(dict(runs), refs)
    out = args.out or args.runs
    out.mkdir(parents=True, exist_ok=True)
    (out / "round2.json").write_text(json.dumps(jsonable({"references": refs,
                                                          "configurations": table}),
                                                indent=1) + "\n")
    plot_learning_curves({name: [validation_curve(f) for f in fs] for name, fs in runs.items()},
                         refs, out / "learning_curves.png")
    text = markdown(table, refs)
    (out / "round2.md").write_text("# Round 2: the equal-budget table\n\n" + text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
