"""The residual-RL results of docs/residual_study.md, from trained run folders, in one command.

    python studies/residual_results.py --runs runs/final --workers 2

For each scenario preset (``train``, ``nominal``, ``easy``, ``medium``, ``hard``) and each
method (the base alone, the tuned constant-gain correction, every run folder under
``--runs``: each RL configuration and training seed, with the model chosen on the
validation seeds, ``best/best_model.zip``), scores the 20 held-out test seeds 10000-10019
(``nominal`` is deterministic: one episode). Writes ``docs/residual_results.json`` (per-seed
costs and metrics, paired differences against the base and the constant-gain correction
with 95 % Student-t intervals, win rates, failures, peak forces; across the training seeds
of each configuration the interquartile mean of the per-seed mean cost with a 95 %
bootstrap interval), ``docs/residual_learning_curve.png`` (validation cost, mean and 95 %
interval over training seeds, against the two references) and the block between
``<!-- results:start -->`` and ``<!-- results:end -->`` of ``docs/residual_study.md``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _job(preset: str, label: str, spec: dict[str, Any], seeds: list[int]) -> tuple:
    import torch

    torch.set_num_threads(1)
    from agents.compare import base_reference, load_run
    from agents.constant_gain import constant_gain_env_kwargs, constant_gain_policy
    from agents.evaluation import evaluate_on_seeds

    if spec["kind"] == "base":
        kwargs, policy = base_reference(constant_gain_env_kwargs())
    elif spec["kind"] == "constant":
        kwargs, policy = constant_gain_env_kwargs(), constant_gain_policy()
    else:
        policy, cfg = load_run(spec["path"], spec["which"])
        kwargs = cfg["env_kwargs"]
    start = time.perf_counter()
    res = evaluate_on_seeds(kwargs, policy, seeds, scenario=preset)
    res["eval_seconds"] = time.perf_counter() - start
    return preset, label, res


def configuration_of(run_dir: Path) -> tuple[str, int]:
    """``(configuration name, training seed)`` of a run folder named ``<config>_seed<N>``."""
    name, _, seed = run_dir.name.rpartition("_seed")
    return name, int(seed)


def learning_curve_figure(runs: list[Path], references: dict[str, float], path: Path) -> None:
    """Validation cost per agent step against agent steps: mean and 95 % t-interval over
    the training seeds of each configuration; the references as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from affenv.util.statistics import mean_ci
    from agents.learning_curves import validation_curves

    groups: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    for run, (t, cost) in validation_curves(runs).items():
        groups[configuration_of(Path(run))[0]].append((t, cost.mean(axis=1)))
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for config, curves in sorted(groups.items()):
        steps = sorted(set.intersection(*(set(t.tolist()) for t, _ in curves)))
        stats = [mean_ci([c[list(t).index(s)] for t, c in curves]) for s in steps]
        mean = np.array([m for m, _ in stats])
        half = np.array([h for _, h in stats])
        line, = ax.plot(steps, mean, marker="o", ms=3, label=f"{config} ({len(curves)} seeds)")
        low = np.maximum(mean - half, 0.5 * mean)  # log axis: a t-interval can reach below 0
        ax.fill_between(steps, low, mean + half, color=line.get_color(), alpha=0.2)
    for (name, value), style in zip(references.items(), ("--", ":"), strict=False):
        ax.axhline(value, color="k", ls=style, lw=1, label=name)
    ax.set_xlabel("agent steps")
    ax.set_ylabel("validation cost per agent step (10 seeds)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("Validation cost: mean and 95 % t-interval over training seeds (lower edge "
                 "clipped at half the mean)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def summarise(results: dict[str, dict[str, Any]], configs: dict[str, list[str]]
              ) -> dict[str, Any]:
    """Paired statistics against the base and the constant-gain correction, and the
    interquartile mean across the training seeds of each configuration."""
    from affenv.util.statistics import interquartile_mean
    from agents.compare import add_paired

    across: dict[str, Any] = {}
    for preset, rows in results.items():
        add_paired(rows)
        across[preset] = {
            config: interquartile_mean([rows[label]["summary"]["cost"] for label in labels])
            for config, labels in configs.items() if len(labels) > 1}
    return across


BASE_BAR_PRESETS = ("train", "easy", "medium", "hard")
CONSTANT_BAR_PRESETS = ("train", "medium", "hard")


def bars(results: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per method, issue 13's bars: against the base on ``train``, ``easy``, ``medium`` and
    ``hard`` (paired 95 % interval entirely below zero, win rate >= 0.8, no more failures
    than the base), the nominal cost at most the base's; against the constant-gain
    correction on ``train``, ``medium`` and ``hard`` (paired interval below zero)."""
    from agents.compare import BASE, CONSTANT

    out: dict[str, dict[str, Any]] = {}
    methods = [m for m in next(iter(results.values())) if m != BASE]
    for method in methods:
        row: dict[str, Any] = {}
        for preset in BASE_BAR_PRESETS:
            if preset not in results:
                continue
            e, b = results[preset][method], results[preset][BASE]
            pc = e["paired"]
            row[preset] = bool(pc["mean_diff"] + pc["ci95"] < 0 and pc["win_rate"] >= 0.8
                               and e["summary"]["failures"] <= b["summary"]["failures"])
        if "nominal" in results:
            row["nominal"] = bool(results["nominal"][method]["summary"]["cost"]
                                  <= results["nominal"][BASE]["summary"]["cost"])
        row["base_bar"] = all(row.values())
        if method != CONSTANT:
            for preset in CONSTANT_BAR_PRESETS:
                if preset in results:
                    pc = results[preset][method]["paired_vs_constant"]
                    row[f"vs_constant_{preset}"] = bool(pc["mean_diff"] + pc["ci95"] < 0)
            row["constant_bar"] = all(row.get(f"vs_constant_{p}", False)
                                      for p in CONSTANT_BAR_PRESETS)
        out[method] = row
    return out


PERFECT = "a perfect controller (cost 0 on every seed)"


def perfect_controller_bars(results: dict[str, Any]) -> dict[str, Any]:
    """The bars of :func:`bars` for a controller whose cost is 0 on every held-out seed
    (win rate 1, no failures), scored by :func:`bars` itself. A bar it misses cannot be met
    by any method on these seeds: a paired Student-t interval widens with the spread of the
    differences, and against a heavy-tailed reference a controller that removes the
    reference's worst seeds makes exactly that spread. Per bar, also the upper end of its
    interval (``*_upper``)."""
    from agents.compare import BASE, CONSTANT
    from agents.evaluation import paired_comparison

    scored: dict[str, dict[str, Any]] = {}
    for preset, rows in results.items():
        zero = {"per_seed": [{"seed": s["seed"], "cost": 0.0} for s in rows[BASE]["per_seed"]],
                "summary": {"cost": 0.0, "failures": 0}}
        zero["paired"] = paired_comparison(zero["per_seed"], rows[BASE]["per_seed"])
        if CONSTANT in rows:
            zero["paired_vs_constant"] = paired_comparison(zero["per_seed"],
                                                           rows[CONSTANT]["per_seed"])
        scored[preset] = {BASE: rows[BASE], PERFECT: zero}
    row = bars(scored)[PERFECT]
    for preset, rows in scored.items():  # the interval bars only (not the nominal cost)
        for key, pc in ((preset, rows[PERFECT]["paired"]),
                        (f"vs_constant_{preset}", rows[PERFECT].get("paired_vs_constant"))):
            if key in row and key != "nominal" and pc is not None:
                row[f"{key}_upper"] = pc["mean_diff"] + pc["ci95"]
    return row


def unattainable_note(results: dict[str, Any], perfect: dict[str, Any]) -> str:
    """One sentence per bar that no controller can meet on these seeds, with the numbers."""
    from agents.compare import BASE, CONSTANT

    lines = []
    for key, reference, preset in (
            [(p, BASE, p) for p in BASE_BAR_PRESETS]
            + [(f"vs_constant_{p}", CONSTANT, p) for p in CONSTANT_BAR_PRESETS]):
        if key in perfect and not perfect[key]:
            costs = sorted((s["cost"] for s in results[preset][reference]["per_seed"]),
                           reverse=True)
            lines.append(
                f"- `{preset}` against {reference}: a controller with cost 0 on every seed "
                f"would have a paired interval reaching {perfect[key + '_upper']:+.3g}; "
                f"{reference}'s costs on these {len(costs)} seeds are heavy-tailed (largest "
                f"{', '.join(f'{c:.3g}' for c in costs[:3])}, median "
                f"{float(np.median(costs)):.3g}).\n")
    if not lines:
        return ""
    return ("\nThe last row is a controller whose cost is 0 on every seed. **A bar it misses "
            "cannot be met by any method on these held-out seeds** (the paired Student-t "
            "interval is as wide as the reference's worst seeds make it, and a method that "
            "removes those seeds' cost widens it most):\n\n" + "".join(lines))


def bars_table(table: dict[str, dict[str, Any]]) -> str:
    cols = [*BASE_BAR_PRESETS, "nominal", "base_bar", *(f"vs_constant_{p}" for p in
                                                         CONSTANT_BAR_PRESETS), "constant_bar"]
    lines = ["| method | " + " | ".join(cols) + " |", "|" + "---|" * (len(cols) + 1)]
    for method, row in table.items():
        cells = ["yes" if row.get(c) else ("-" if c not in row else "no") for c in cols]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def ratio_table(rows: dict[str, Any]) -> str:
    """Per method of one preset: the paired difference and win rate against the
    constant-gain correction, and the geometric-mean cost ratios against the base and the
    constant-gain correction (:func:`affenv.util.statistics.paired_ratio`), which read the
    typical seed where the paired differences are dominated by a few blow-ups."""
    from affenv.util.statistics import paired_ratio
    from agents.compare import BASE, CONSTANT

    def costs(label: str) -> list[float]:
        return [s["cost"] for s in rows[label]["per_seed"]]

    def ratio(label: str, reference: str) -> str:
        r = paired_ratio(costs(label), costs(reference))
        return f"{r['ratio']:.3g} [{r['low']:.3g}, {r['high']:.3g}]"

    lines = ["\n| method | paired diff vs constant-gain | win rate vs constant | cost ratio vs "
             "base [95 % CI] | cost ratio vs constant [95 % CI] |\n|---|---|---|---|---|\n"]
    for label, entry in rows.items():
        if label == BASE:
            continue
        pc = entry.get("paired_vs_constant")
        vs_constant = (f"{pc['mean_diff']:+.3g} ± {pc['ci95']:.2g} | {pc['win_rate']:.2f}"
                       if pc else "- | -")
        lines.append(f"| {label} | {vs_constant} | {ratio(label, BASE)} | "
                     f"{ratio(label, CONSTANT) if label != CONSTANT else '-'} |\n")
    return "".join(lines)


def markdown(results: dict[str, Any], across: dict[str, Any]) -> str:
    from agents.compare import results_table

    perfect = perfect_controller_bars(results)
    parts = ["\n#### The bars (issue 13): met?\n\n",
             bars_table({**bars(results), PERFECT: perfect}),
             unattainable_note(results, perfect)]
    for preset, rows in results.items():
        n = len(next(iter(rows.values()))["per_seed"])
        parts.append(f"\n#### scenario `{preset}` ({n} held-out seed{'s' * (n > 1)})\n\n")
        parts.append(results_table(rows))
        parts.append(ratio_table(rows))
        if across.get(preset):
            parts.append("\n| configuration | IQM of mean cost over training seeds | 95 % "
                         "bootstrap CI |\n|---|---|---|\n")
            parts += [f"| {config} | {v['iqm']:.3g} | [{v['ci_low']:.3g}, {v['ci_high']:.3g}] "
                      f"|\n" for config, v in across[preset].items()]
    return "".join(parts)


def main(argv: list[str] | None = None) -> int:
    from affenv.util.reporting import parse_seeds, write_marked_block

    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--runs", type=Path, nargs="+", required=True,
                   help="folders holding run folders <config>_seed<N>, or run folders")
    p.add_argument("--which", choices=["best", "last"], default="best")
    p.add_argument("--presets", nargs="+", default=None)
    p.add_argument("--seeds", type=int, default=20, help="held-out test seeds per preset")
    p.add_argument("--test-seeds", type=parse_seeds, default=None, metavar="A-B",
                   help="score these held-out seeds instead of the first --seeds of "
                        "10000-10019 (each >= 10000 and not a validation seed 20000-20099), "
                        "e.g. 10000-10099 for a larger test set")
    p.add_argument("--no-figure", action="store_true", help="do not redraw the learning curve")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cache", type=Path, default=None,
                   help="keep each finished (preset, method) result here and reuse it")
    p.add_argument("--only", nargs="+", default=None,
                   help="score only these methods now (with --cache, to fill it in parts)")
    p.add_argument("--json", type=Path, default=ROOT / "docs" / "residual_results.json")
    p.add_argument("--doc", type=Path, default=ROOT / "docs" / "residual_study.md")
    p.add_argument("--figure", type=Path, default=ROOT / "docs" / "residual_learning_curve.png")
    args = p.parse_args(argv)
    from agents.compare import BASE, CONSTANT
    from agents.evaluation import PRESET_NAMES, TEST_SEEDS, TRAIN_SEED_LIMIT, VALIDATION_SEEDS

    presets = args.presets or list(PRESET_NAMES)
    if not 1 <= args.seeds <= len(TEST_SEEDS):
        p.error(f"--seeds must lie in [1, {len(TEST_SEEDS)}]")
    test_seeds = list(TEST_SEEDS[:args.seeds])
    if args.test_seeds is not None:
        bad = [s for s in args.test_seeds if s < TRAIN_SEED_LIMIT or s in VALIDATION_SEEDS]
        if bad:
            p.error(f"--test-seeds must be held out: >= {TRAIN_SEED_LIMIT} (training seeds "
                    f"lie below) and not the validation seeds {VALIDATION_SEEDS[0]}-"
                    f"{VALIDATION_SEEDS[-1]}; got {bad[:5]}")
        test_seeds = list(args.test_seeds)
    runs: list[Path] = []
    for folder in args.runs:
        runs += ([folder] if (folder / "config.json").is_file()
                 else sorted(r.parent for r in folder.glob("*/config.json")))
    if not runs:
        p.error(f"no run folders (with config.json) under {args.runs}")
    methods: dict[str, dict[str, Any]] = {BASE: {"kind": "base"},
                                          CONSTANT: {"kind": "constant"}}
    configs: dict[str, list[str]] = defaultdict(list)
    for run in runs:
        config, seed = configuration_of(run)
        label = f"{config} seed {seed}"
        methods[label] = {"kind": "run", "path": str(run), "which": args.which}
        configs[config].append(label)
    jobs = [(preset, label, spec, [0] if preset == "nominal" else test_seeds)
            for preset in presets for label, spec in methods.items()]
    jobs.sort(key=lambda job: job[0] == "nominal")  # jobs[0] has the test seeds
    if args.only is not None and args.cache is None:
        p.error("--only needs --cache")
    start = time.perf_counter()
    results: dict[str, dict[str, Any]] = {preset: {} for preset in presets}
    from tqdm import tqdm

    from affenv.util.reporting import jsonable

    def cached(preset: str, label: str) -> Path | None:
        if args.cache is None:
            return None
        # the first n of TEST_SEEDS keep their short name (the caches of earlier runs)
        key = (str(len(test_seeds)) if test_seeds == list(TEST_SEEDS[:len(test_seeds)])
               else f"{test_seeds[0]}-{test_seeds[-1]}_{len(test_seeds)}")
        return args.cache / f"{preset}__{label.replace(' ', '_')}__{key}.json"

    todo = []
    for job in jobs:
        path = cached(job[0], job[1])
        if path is not None and path.is_file():  # a finished job of an earlier run
            results[job[0]][job[1]] = json.loads(path.read_text())
        elif args.only is None or any(job[1].startswith(o) for o in args.only):
            todo.append(job)
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(_job, *job) for job in todo]
        for future in tqdm(futures, desc="episode sets"):
            preset, label, res = future.result()
            results[preset][label] = res
            path = cached(preset, label)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                path.write_text(json.dumps(jsonable(res)))
    if args.only is not None:
        print(f"scored {len(todo)} (preset, method) sets into {args.cache}")
        return 0
    for preset in presets:  # keep the method order
        results[preset] = {label: results[preset][label] for label in methods}
    across = summarise(results, configs)
    meta = {"command": "python studies/residual_results.py "
                       + " ".join(sys.argv[1:] if argv is None else argv),
            "runs": [str(r) for r in runs], "model": args.which,
            "test_seeds": test_seeds,
            "eval_seconds": time.perf_counter() - start}
    for run in runs:
        report = run / "report.json"
        if report.is_file():
            rep = json.loads(report.read_text())
            meta.setdefault("training", {})[run.name] = {
                "train_seconds": rep.get("train_seconds"),
                "total_timesteps": rep.get("total_timesteps"),
                "agent_steps_per_second": rep.get("agent_steps_per_second")}
    args.json.write_text(json.dumps(jsonable({"meta": meta, "bars": bars(results),
                                              "perfect_controller_bars":
                                                  perfect_controller_bars(results),
                                              "across_training_seeds": across,
                                              "results": results}), indent=1) + "\n")
    if not args.no_figure:
        references = {}
        if "train" in results:
            val_costs = _validation_references()
            references = {f"{BASE} (validation)": val_costs[0],
                          f"{CONSTANT} (validation)": val_costs[1]}
        learning_curve_figure(runs, references, args.figure)
    write_marked_block(args.doc, markdown(results, across))
    print(markdown(results, across))
    figure = "" if args.no_figure else f"{args.figure}, "
    print(f"{meta['eval_seconds']:.0f} s; wrote {args.json}, {figure}{args.doc}")
    return 0


def _validation_references() -> tuple[float, float]:
    """The base's and the constant-gain correction's cost per agent step on the validation
    seeds (the learning curve's reference lines)."""
    from agents.compare import base_reference
    from agents.constant_gain import constant_gain_env_kwargs, constant_gain_policy
    from agents.evaluation import VALIDATION_SEEDS, evaluate_on_seeds

    kwargs = constant_gain_env_kwargs()
    seeds = VALIDATION_SEEDS[:10]  # the 10 that rounds 1 and 2 validated on
    base = evaluate_on_seeds(*base_reference(kwargs), seeds)
    const = evaluate_on_seeds(kwargs, constant_gain_policy(), seeds)
    return base["summary"]["cost"], const["summary"]["cost"]


if __name__ == "__main__":
    raise SystemExit(main())
