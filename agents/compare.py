"""``affenv-eval-residual``: score trained agents and the base on the same held-out seeds.

    affenv-eval-residual runs/sac_residual_seed0 runs/sac_scratch_seed0 --out results/residual

For each run folder (written by ``affenv-train``) the model is loaded and run with the
run's environment kwargs on the held-out test scenarios (``agents.evaluation.TEST_SEEDS``)
and the nominal paper scenario; the base controller alone (zero residual) runs on the same
seeds. Writes ``results.json`` (per seed and summaries), ``results.md`` (the table of
``docs/residual.md``: means with 95 % intervals, paired differences against the base, win
rate, peak contact force, failures, residual share), ``learning_curve.png`` and
``learning_curve.md`` (the EvalCallback's validation cost per evaluation).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from affenv.reporting import jsonable
from agents.evaluation import TEST_SEEDS, evaluate_on_seeds, paired_comparison
from agents.train import NO_BASE_KWARGS

MODEL_FILES = {"last": "model.zip", "best": "best/best_model.zip"}


def load_run(run_dir: str | Path, which: str = "last") -> tuple[Any, dict[str, Any]]:
    """The trained model of a run folder (``"last"``: ``model.zip``; ``"best"``: the
    EvalCallback's best on the validation seeds) and its ``config.json``."""
    from agents.algorithms import ALGORITHMS

    run_dir = Path(run_dir)
    config = json.loads((run_dir / "config.json").read_text())
    model = ALGORITHMS[config["algo"]].load(run_dir / MODEL_FILES[which], device="cpu")
    return model, config


def _fmt(mean: float, half: float | None = None, scale: float = 1.0, digits: int = 3) -> str:
    if not isinstance(mean, (int, float)) or not math.isfinite(mean):
        return str(mean)
    text = f"{mean * scale:.{digits}g}"
    if half is not None and math.isfinite(half):
        text += f" ± {half * scale:.2g}"
    return text


def results_table(results: dict[str, Any]) -> str:
    """Markdown table of the comparison (one row per policy)."""
    header = ("| policy | cost | paired diff vs base | win rate | nominal cost | "
              "RMS e_x >2s (mm) | RMS e_y >2s (mm) | peak F (N) | RMS imp. resid. (N) | "
              "residual share | failures |")
    lines = [header, "|" + "---|" * 11]
    for name, entry in results.items():
        s = entry["summary"]
        pc = entry.get("paired")
        paired = (f"{pc['mean_diff']:+.3g} ± {pc['ci95']:.2g}" if pc else "0 (reference)")
        win = f"{pc['win_rate']:.2f}" if pc else "-"
        nominal = entry["nominal"]["cost"]
        lines.append(
            f"| {name} | {_fmt(s['cost'], s['cost_ci95'])} | {paired} | {win} | "
            f"{_fmt(nominal)} | "
            f"{_fmt(s['rms_error_x_after_2s'], s['rms_error_x_after_2s_ci95'], 1e3)} | "
            f"{_fmt(s['rms_error_y_after_2s'], s['rms_error_y_after_2s_ci95'], 1e3)} | "
            f"{_fmt(s['peak_contact_force'], s['peak_contact_force_ci95'])} | "
            f"{_fmt(s['rms_impedance_residual'], s['rms_impedance_residual_ci95'])} | "
            f"{_fmt(s['residual_share'], None, 1.0, 2)} | {s['failures']}/{s['n']} |")
    return "\n".join(lines) + "\n"


def learning_curve_table(run_dirs: list[Path], names: list[str],
                         base_cost: float | None) -> str:
    """Markdown table of the validation cost (mean over the EvalCallback's seeds) per
    evaluation, one column per run."""
    curves = {}
    for run_dir, name in zip(run_dirs, names, strict=True):
        log = run_dir / "eval" / "evaluations.npz"
        if log.exists():
            data = np.load(log)
            cfg = json.loads((run_dir / "config.json").read_text())["env_config"]
            steps = round(cfg["inner"]["duration"] / cfg["agent_dt"])
            curves[name] = dict(zip(data["timesteps"].tolist(),
                                    (-data["results"] / steps).mean(axis=1).tolist(),
                                    strict=True))
    if not curves:
        return ""
    all_steps = sorted({t for c in curves.values() for t in c})
    lines = ["| agent steps | " + " | ".join(curves) + " |", "|" + "---|" * (len(curves) + 1)]
    for t in all_steps:
        cells = [f"{c[t]:.3g}" if t in c else "" for c in curves.values()]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    if base_cost is not None:
        lines.append("| AFFTCFIC alone | " + " | ".join(f"{base_cost:.3g}" for _ in curves)
                     + " |")
    return "\n".join(lines) + "\n"


def learning_curves(run_dirs: list[Path], names: list[str], base_cost: float | None,
                    path: Path) -> Path | None:
    """Validation cost (mean over the EvalCallback's seeds) against agent steps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    drawn = False
    for run_dir, name in zip(run_dirs, names, strict=True):
        log = run_dir / "eval" / "evaluations.npz"
        if not log.exists():
            continue
        data = np.load(log)
        cfg = json.loads((run_dir / "config.json").read_text())["env_config"]
        steps = round(cfg["inner"]["duration"] / cfg["agent_dt"])  # agent steps per episode
        cost = -data["results"] / steps  # the evaluation's cost, -return / episode steps
        ax.errorbar(data["timesteps"], cost.mean(axis=1),
                    yerr=cost.std(axis=1) / np.sqrt(cost.shape[1]), marker="o", capsize=3,
                    label=name)
        drawn = True
    if not drawn:
        plt.close(fig)
        return None
    if base_cost is not None:
        ax.axhline(base_cost, color="k", ls="--", lw=1, label="AFFTCFIC alone (validation)")
    ax.set_xlabel("agent steps (50 Hz)")
    ax.set_ylabel("cost per agent step (validation seeds)")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def compare(run_dirs: list[str | Path], seeds: list[int], out: Path,
            progress: bool = True, models: tuple[str, ...] = ("last",)) -> dict[str, Any]:
    from agents.algorithms import ZeroPolicy
    from agents.evaluation import VALIDATION_SEEDS

    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    runs = [Path(r) for r in run_dirs]
    configs = [load_run(r)[1] for r in runs]
    base_kwargs: dict[str, Any] = {}
    for cfg in configs:
        if not cfg["no_base"]:
            base_kwargs = {k: v for k, v in cfg["env_kwargs"].items() if k not in NO_BASE_KWARGS}
            break
    results: dict[str, Any] = {"AFFTCFIC alone": evaluate_on_seeds(
        base_kwargs, ZeroPolicy(), seeds, progress=progress, desc="base")}
    names = []
    jobs = [(run_dir, which) for run_dir in runs for which in models]
    for run_dir, which in jobs:
        model, cfg = load_run(run_dir, which)
        label = (f"{cfg['algo'].upper()} {'from scratch' if cfg['no_base'] else 'residual'}, "
                 f"{which} model ({run_dir.name})")
        if which == models[0]:  # the learning curve is the run's, whichever model
            names.append(f"{cfg['algo'].upper()} "
                         f"{'from scratch' if cfg['no_base'] else 'residual'} "
                         f"({run_dir.name})")
        entry = evaluate_on_seeds(cfg["env_kwargs"], model, seeds, progress=progress,
                                  desc=run_dir.name)
        entry["paired"] = paired_comparison(entry["per_seed"],
                                            results["AFFTCFIC alone"]["per_seed"])
        entry["nominal_diff"] = entry["nominal"]["cost"] - \
            results["AFFTCFIC alone"]["nominal"]["cost"]
        entry["run"] = str(run_dir)
        entry["config"] = cfg
        report = run_dir / "report.json"
        if report.exists():
            rep = json.loads(report.read_text())
            entry["train_seconds"] = rep.get("train_seconds")
            entry["total_timesteps"] = rep.get("total_timesteps")
        results[label] = entry
    # The base on the validation seeds, for the learning-curve reference line.
    n_val = max((len(cfg.get("validation_seeds", [])) for cfg in configs), default=0)
    base_val = None
    if n_val:
        val = evaluate_on_seeds(base_kwargs, ZeroPolicy(), VALIDATION_SEEDS[:n_val],
                                nominal=False, progress=False)
        base_val = val["summary"]["cost"]
    table = results_table(results)
    (out / "results.md").write_text(table)
    meta = {"seeds": seeds, "eval_seconds": time.perf_counter() - start,
            "base_validation_cost": base_val}
    (out / "results.json").write_text(json.dumps(jsonable({"meta": meta, **results}),
                                                 indent=2) + "\n")
    (out / "learning_curve.md").write_text(learning_curve_table(runs, names, base_val))
    figure = learning_curves(runs, names, base_val, out / "learning_curve.png")
    meta["figure"] = str(figure) if figure else None
    return {"table": table, "results": results, "meta": meta}


def main(argv: list[str] | None = None) -> int:
    import torch

    from baselines.evaluate import parse_seeds

    torch.set_num_threads(1)
    p = argparse.ArgumentParser(prog="affenv-eval-residual", description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("runs", nargs="+", help="run folders written by affenv-train")
    p.add_argument("--seeds", type=parse_seeds,
                   default=list(TEST_SEEDS), help='held-out scenario seeds, e.g. "10000-10019"')
    p.add_argument("--out", type=Path, default=Path("results/residual"))
    p.add_argument("--models", nargs="+", choices=sorted(MODEL_FILES), default=["last"],
                   help="which saved model of each run to score")
    p.add_argument("--no-progress", action="store_true")
    args = p.parse_args(argv)
    if any(s < 10_000 for s in args.seeds):
        p.error("test seeds must be >= 10000 (seeds below are used for training)")
    res = compare(args.runs, args.seeds, args.out, progress=not args.no_progress,
                  models=tuple(args.models))
    print(res["table"])
    print(f"wrote {args.out}/ in {res['meta']['eval_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
