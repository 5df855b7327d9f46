"""``affenv-eval-residual``: score residual agents, the base and the constant-gain correction
on the same held-out seeds of each scenario preset.

    affenv-eval-residual --pretrained td3-impedance-seed0 --scenario hard --seeds 10000-10019
    affenv-eval-residual runs/td3_residual_seed0 --scenario train medium --json out.json

Every method runs in the residual env with the same scenario and seed: the base alone
(``base_only=True``), the tuned constant-gain correction (:mod:`agents.constant_gain`) and
each agent (a shipped one by ``--pretrained``, or run folders written by ``affenv-train``,
with the env kwargs they were trained with). Writes ``results.json`` (per preset and method:
per-seed metrics, means with 95 % Student-t intervals, paired differences against the
base, win rates, failures, and the benchmark's statistic: the geometric-mean ratio of protocol
v1's episode cost, which has no correction-effort term, so methods of different action
spaces compare on it), ``results.md`` (one table per preset) and, for run folders,
``learning_curve.md`` (validation cost per evaluation).
"""

from __future__ import annotations

import argparse
import functools
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from affenv.util import execution as ex
from affenv.util.reporting import format_estimate, format_number, jsonable, provenance
from affenv.util.statistics import paired_ratio
from agents.evaluation import (
    PRESET_NAMES,
    TEST_SEEDS,
    base_kwargs_of,
    paired_comparison,
    paired_values,
)
from agents.learning_curves import validation_curves

MODEL_FILES = {"last": "model.zip", "best": "best/best_model.zip"}
BASE = "AFFTCFIC alone"
CONSTANT = "constant-gain correction"


def load_run(run_dir: str | Path, which: str = "last") -> tuple[Any, dict[str, Any]]:
    """The trained model of a run folder (``"last"``: ``model.zip``; ``"best"``: the best on
    the validation seeds) and its ``config.json``."""
    from agents.algorithms import ALGORITHMS

    run_dir = Path(run_dir)
    if not (run_dir / "config.json").is_file():
        raise FileNotFoundError(f"{run_dir} is not a run folder of affenv-train (no "
                                f"config.json)")
    config = json.loads((run_dir / "config.json").read_text())
    path = run_dir / MODEL_FILES[which]
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist")
    model = ALGORITHMS[config["algo"]].load(path, device="cpu")
    return model, config


def results_table(results: dict[str, Any]) -> str:
    """Markdown table of one preset's comparison (one row per method)."""
    header = ("| method | cost | paired diff vs base | win rate | benchmark cost | "
              "ratio vs base [95 %] | RMS e_x >2s (mm) | RMS e_y >2s (mm) | peak F (N) | "
              "failures |")
    lines = [header, "|" + "---|" * 10]
    for name, entry in results.items():
        s = entry["summary"]
        pc = entry.get("paired")
        paired = (format_estimate(pc["mean_diff"], pc["ci95"], spec="+.3g") if pc
                  else "0 (reference)")
        win = format_number(pc["win_rate"], spec=".2f") if pc else "-"
        r = entry.get("ratio")
        ratio = (f"{format_number(r['ratio'])} [{format_number(r['low'])}, "
                 f"{format_number(r['high'])}]" if r else "1 (reference)")
        benchmark = format_estimate(s.get("benchmark_cost"), s.get("benchmark_cost_ci95"))
        cells = [format_estimate(s[key], s[f"{key}_ci95"], scale, missing=None)
                 for key, scale in (("rms_error_x_after_2s", 1e3), ("rms_error_y_after_2s", 1e3),
                                    ("peak_contact_force", 1.0))]
        lines.append(f"| {name} | {format_estimate(s['cost'], s['cost_ci95'], missing=None)} | "
                     f"{paired} | {win} | {benchmark} | {ratio} | " + " | ".join(cells)
                     + f" | {s['failures']}/{s['n_seeds']} |")
    return "\n".join(lines) + "\n"


def learning_curve_table(curves: dict[str, tuple[np.ndarray, np.ndarray]]) -> str:
    """Markdown table of the mean validation cost per evaluation, one column per run."""
    if not curves:
        return ""
    by_run = {name: dict(zip(t.tolist(), c.mean(axis=1).tolist(), strict=True))
              for name, (t, c) in curves.items()}
    all_steps = sorted({t for c in by_run.values() for t in c})
    lines = ["| agent steps | " + " | ".join(by_run) + " |", "|" + "---|" * (len(by_run) + 1)]
    for t in all_steps:
        cells = [f"{c[t]:.3g}" if t in c else "" for c in by_run.values()]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def base_reference(env_kwargs: dict[str, Any]) -> tuple[dict[str, Any], Any]:
    """``(env kwargs, policy)`` of the base alone in the env of ``env_kwargs``
    (``base_only=True``; the zero action of that env's action space)."""
    from agents.policies import ZeroPolicy

    kwargs = base_kwargs_of(env_kwargs)
    return kwargs, ZeroPolicy(2 if kwargs.get("residual", "force") == "force" else 6)


def benchmark_ratio(candidate: list[dict], reference: list[dict]) -> dict[str, float]:
    """The benchmark's statistic of ``candidate`` against ``reference`` on the same seeds:
    the geometric-mean ratio of their ``benchmark_cost`` (protocol v1's cost) with its 95 %
    interval (:func:`affenv.util.statistics.paired_ratio`)."""
    return paired_ratio(*paired_values(candidate, reference, "benchmark_cost"))


def add_paired(rows: dict[str, Any]) -> None:
    """Add to every method of one preset's ``rows`` its paired comparison with the base
    (``"paired"``: the difference of ``cost``; ``"ratio"``: the geometric-mean ratio of the
    benchmark cost) and, for the agents, with the constant-gain correction if it was scored
    (``"paired_vs_constant"``, ``"ratio_vs_constant"``)."""
    for label, entry in rows.items():
        if label != BASE:
            entry["paired"] = paired_comparison(entry["per_seed"], rows[BASE]["per_seed"])
            entry["ratio"] = benchmark_ratio(entry["per_seed"], rows[BASE]["per_seed"])
        if label not in (BASE, CONSTANT) and CONSTANT in rows:
            entry["paired_vs_constant"] = paired_comparison(entry["per_seed"],
                                                            rows[CONSTANT]["per_seed"])
            entry["ratio_vs_constant"] = benchmark_ratio(entry["per_seed"],
                                                         rows[CONSTANT]["per_seed"])


@dataclass(frozen=True)
class ModelRef:
    """A trained model named by where it lives, so that a worker process loads it itself
    (:func:`load_policy`): a shipped agent (``kind="pretrained"``, ``source`` its name) or
    a run folder of affenv-train (``kind="run"``, ``source`` the folder, ``which`` the
    model of :data:`MODEL_FILES`)."""

    kind: str
    source: str
    which: str = "last"


@functools.cache
def _load_model(ref: ModelRef) -> Any:
    if ref.kind == "pretrained":
        from agents import pretrained

        return pretrained.load(ref.source)[0]
    if ref.kind == "run":
        return load_run(ref.source, ref.which)[0]
    raise ValueError(f"ModelRef.kind must be 'pretrained' or 'run', got {ref.kind!r}")


def load_policy(policy: Any) -> Any:
    """The policy of a :class:`ModelRef` (loaded once per process), or ``policy`` itself."""
    return _load_model(policy) if isinstance(policy, ModelRef) else policy


def episode_job(env_kwargs: dict[str, Any], policy: Any, scenario: str, seed: int
                ) -> dict[str, Any]:
    """One scored episode (a job of :mod:`affenv.util.execution`): ``policy`` (a
    :class:`ModelRef` or a picklable policy) in a fresh residual env of ``env_kwargs`` on
    ``scenario`` and ``seed``; the per-seed entry of
    :func:`agents.evaluation.evaluate_on_seeds`."""
    import gymnasium as gym
    import torch

    import affenv  # noqa: F401  (registers the IDs)
    from agents.evaluation import run_scored_episode

    torch.set_num_threads(1)
    kwargs = {k: v for k, v in env_kwargs.items() if k not in ("scenario", "record")}
    env = gym.make("affenv/ArmWallResidual-v0", scenario=scenario, record=True, **kwargs)
    try:
        return run_scored_episode(env, load_policy(policy), int(seed))
    finally:
        env.close()


def compare(agents: dict[str, tuple[Any, dict[str, Any]]], presets: list[str],
            seeds: list[int], *, constant_gain: bool = True, progress: bool = True,
            execution: Any = None, store: Path | None = None) -> dict[str, Any]:
    """Score the base, the constant-gain correction and ``agents`` (label -> ``(model or
    ModelRef, env kwargs)``) on ``seeds`` of each preset (``"nominal"``: its one
    deterministic episode, seed 0), one job per episode on ``execution``
    (:class:`affenv.util.execution.Execution`; default: serially here; ``store``: folder of
    the finished jobs, for resume). The base runs in the env of the first agent. Returns
    ``{preset: {method: {"per_seed", "summary", "paired", ...}}}``."""
    from affenv.util.execution import Execution, Job, run_jobs
    from affenv.util.statistics import aggregate
    from agents.constant_gain import constant_gain_env_kwargs, constant_gain_policy
    from agents.evaluation import SUMMARY_KEYS

    constant_kwargs = constant_gain_env_kwargs() if constant_gain else None
    base_kwargs, zero = base_reference(next(iter(agents.values()), (None, {}))[1])
    methods: dict[str, tuple[dict[str, Any], Any]] = {BASE: (base_kwargs, zero)}
    if constant_kwargs is not None:
        methods[CONSTANT] = (constant_kwargs, constant_gain_policy())
    methods.update({label: (kwargs, model) for label, (model, kwargs) in agents.items()})
    plan = {preset: [0] if preset == "nominal" else list(seeds) for preset in presets}
    jobs = [Job(f"{preset}|{label}|seed{seed}", episode_job,
                {"env_kwargs": kwargs, "policy": policy, "scenario": preset, "seed": seed})
            for preset, preset_seeds in plan.items()
            for label, (kwargs, policy) in methods.items() for seed in preset_seeds]
    done = run_jobs(jobs, execution or Execution(progress=progress), store=store,
                    desc="affenv-eval-residual")
    out: dict[str, Any] = {}
    for preset, preset_seeds in plan.items():
        rows: dict[str, Any] = {}
        for label in methods:
            per_seed = [done[f"{preset}|{label}|seed{seed}"] for seed in preset_seeds]
            rows[label] = {"per_seed": per_seed, "summary": aggregate(per_seed, SUMMARY_KEYS)}
        add_paired(rows)
        out[preset] = rows
    return out


def _parser() -> argparse.ArgumentParser:
    from affenv.util.reporting import parse_seeds

    p = argparse.ArgumentParser(prog="affenv-eval-residual", description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("runs", nargs="*", type=Path, help="run folders written by affenv-train")
    p.add_argument("--pretrained", nargs="+", default=[],
                   help="shipped agents (agents.pretrained.names())")
    p.add_argument("--scenario", nargs="+", default=list(PRESET_NAMES), choices=PRESET_NAMES,
                   help="scenario presets to score on")
    p.add_argument("--seeds", type=parse_seeds, default=list(TEST_SEEDS),
                   help='held-out scenario seeds, e.g. "10000-10019" (>= 10000)')
    p.add_argument("--out", type=Path, default=None,
                   help="folder for results.json, results.md and learning curves")
    p.add_argument("--json", type=Path, default=None, help="also write the results here")
    p.add_argument("--models", nargs="+", choices=sorted(MODEL_FILES), default=["last"],
                   help="which saved model of each run folder to score")
    p.add_argument("--no-constant-gain", action="store_true",
                   help="leave out the constant-gain correction")
    p.add_argument("--no-progress", action="store_true")
    ex.add_arguments(p)
    return p


def _agents_to_score(p: argparse.ArgumentParser, args: argparse.Namespace
                     ) -> tuple[dict[str, tuple[Any, dict[str, Any]]], list[Path]]:
    """The shipped agents and run folders named on the command line, each checked to load
    here (a bad name is a usage error, not a worker's failure)."""
    agents: dict[str, tuple[Any, dict[str, Any]]] = {}
    run_dirs: list[Path] = []
    try:
        from agents import pretrained

        for name in args.pretrained:
            ref = ModelRef("pretrained", name)
            load_policy(ref)
            agents[f"{name} (shipped)"] = (ref, pretrained.config(name)["env_kwargs"])
        for run_dir in args.runs:
            for which in args.models:
                ref = ModelRef("run", str(run_dir.resolve()), which)  # for any worker
                load_policy(ref)
                cfg = json.loads((run_dir / "config.json").read_text())
                kind = "from scratch" if cfg["no_base"] else "residual"
                agents[f"{cfg['algo'].upper()} {kind}, {which} ({run_dir.name})"] = (
                    ref, cfg["env_kwargs"])
            run_dirs.append(run_dir)
    except (FileNotFoundError, ValueError, LookupError) as err:
        p.error(str(err))
    return agents, run_dirs


def main(argv: list[str] | None = None) -> int:
    import torch

    torch.set_num_threads(1)
    p = _parser()
    args = p.parse_args(argv)
    execution = ex.from_args(p, args, progress=not args.no_progress)
    if any(s < 10_000 for s in args.seeds):
        p.error("--seeds must be >= 10000 (seeds below are used for training)")
    for path, flag in ((args.out, "--out"), (args.json, "--json")):
        if path is not None and flag == "--out" and path.exists() and not path.is_dir():
            p.error(f"--out {path} exists and is not a folder")
        if path is not None and flag == "--json" and path.is_dir():
            p.error(f"--json {path} is a folder; give a file name")
    agents, run_dirs = _agents_to_score(p, args)
    if not agents and args.no_constant_gain:
        p.error("nothing to compare: give run folders or --pretrained, or keep the "
                "constant-gain correction")
    store = (args.out / ex.JOBS_FOLDER if args.out is not None
             else args.json.with_name(args.json.stem + ".jobs") if args.json is not None
             else None)
    if args.resume and store is None:
        p.error("--resume needs --out or --json (where the finished jobs are kept)")
    start = time.perf_counter()
    try:
        results = compare(agents, args.scenario, args.seeds,
                          constant_gain=not args.no_constant_gain, execution=execution,
                          store=store)
    except (ex.SweepError, KeyboardInterrupt) as err:
        return ex.report_stopped("affenv-eval-residual", err, store)
    meta = {"seeds": args.seeds, "presets": args.scenario,
            "eval_seconds": time.perf_counter() - start, "made_by": provenance()}
    text = "".join(f"\n### scenario `{preset}`\n\n" + results_table(rows)
                   for preset, rows in results.items()) + f"\nMade by {provenance()}.\n"
    payload = json.dumps(jsonable({"meta": meta, "results": results}), indent=1) + "\n"
    print(text)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.md").write_text(text)
        (args.out / "results.json").write_text(payload)
        curves = validation_curves(run_dirs)
        if curves:
            (args.out / "learning_curve.md").write_text(learning_curve_table(curves))
        print(f"wrote {args.out}/")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(payload)
        print(f"wrote {args.json}")
    if store is not None:
        ex.clear_store(store)
    print(f"{meta['eval_seconds']:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
