"""The headroom of a gain-setting residual: constant gains tuned per episode, under protocol v2.

    python studies/headroom.py                        # results/headroom/ (about 25 min, 2 cores)
    python studies/headroom.py --trials 4 --seeds 21000-21001 --presets hard --out /tmp/h

A residual that sets the impedance correction's gains once per episode can do no better
than the gains tuned for that one episode knowing its scenario. This study tunes them so:
for each task and preset, one optuna TPE study per validation seed (the search space of
:data:`agents.constant_gain.SEARCH_SPACE`; the first trials are the globally tuned
``ConstantGains-v2`` and the untuned prior, so the per-episode optimum is never worse than
either), each trial one protocol-v2 episode of that seed. It also scores, on the same seeds,
AFFTCFIC (the base), ``ConstantGains-v2`` and the three TD3-from-scratch agents of round 2.

The studies of one preset advance together: each round asks every study for a trial and runs
the trials as the rows of one vectorised residual env, in which a constant action sets each
row's gains (the env is centred on the prior with spans that cover the search space).

Writes ``OUT/episodes.json`` (every method's v2 record per seed, the per-episode optimum's
gains and its trials) and ``OUT/summary.json`` (the table of docs/headroom.md).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from affenv.benchmark.methods import Method
from affenv.benchmark.protocol import V2, score_rollout
from affenv.benchmark.scoring import episode_environment, score_batch
from affenv.util.reporting import jsonable, parse_seeds
from affenv.util.statistics import paired_ratio

TASKS = ("affenv/ArmWall-v0", "affenv/ArmHuman-v0")
PRESETS = ("easy", "medium", "hard", "train")
#: validation seeds of the study: above the protocol's 10000-10099 and apart from the
#: 20000-20049 that round 3 selects models on
SEEDS = tuple(range(21000, 21020))
#: the round-2 agents that learned from scratch (one per training seed)
SCRATCH = ("td3-scratch-60k-seed0", "td3-scratch-60k-seed1", "td3-scratch-60k-seed2")
#: the centre and spans of the probe env: the action a in [-1, 1]^6 sets
#: K_p = 1000 + 1000 a, K_d = 50 + 50 a, f_ff = 30 a, which covers SEARCH_SPACE exactly
PROBE = {"kp": [1000.0, 1000.0], "kd": [50.0, 50.0], "feedforward": [0.0, 0.0],
         "kp_span": 1000.0, "kd_span": 50.0, "feedforward_span": 30.0}


def action_of(gains: dict[str, Any]) -> np.ndarray:
    """The probe env's constant action that sets ``gains`` (kp, kd, feedforward per axis)."""
    return np.concatenate([(np.asarray(gains["kp"]) - 1000.0) / 1000.0,
                           (np.asarray(gains["kd"]) - 50.0) / 50.0,
                           np.asarray(gains["feedforward"]) / 30.0]).astype(np.float32)


def probe_env(task: str, preset: str, n: int) -> gym.vector.VectorEnv:
    """The probe: ``n`` rows of the task's vectorised residual env under protocol v2, in
    which a constant action (:func:`action_of`) sets a row's gains."""
    from agents.methods import _residual_env

    method = Method("probe", lambda env: None,
                    lambda t: _residual_env({"residual": "impedance", "impedance": PROBE}, t))
    env_id, kwargs = episode_environment(method, task, preset, V2)
    return gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def reset_rows(venv: gym.vector.VectorEnv,
               rows: list[tuple[int, dict[str, Any] | None, Any]]) -> list[dict[str, Any]]:
    """Reset row ``i`` of ``venv`` to the protocol episode of ``rows[i] = (task_seed,
    scenario or None, ...)`` (that scenario pinned, if one is given), one row at a time, so
    that each row has its own reset options; the reset ``info`` of each."""
    infos = []
    n = venv.num_envs
    for i, (seed, scenario, *_) in enumerate(rows):
        options: dict[str, Any] = {"task_seed": [seed] * n, "reset_mask": np.arange(n) == i}
        if scenario is not None:
            options["scenario"] = scenario
        infos.append(venv.reset(seed=[seed] * n, options=options)[1])
    return infos


def probe_records(task: str, preset: str,
                  rows: list[tuple[int, dict[str, Any] | None, dict[str, Any]]],
                  method: str = "probe", batch: int = 20) -> list[dict[str, Any]]:
    """The v2 records of episodes ``(task_seed, scenario or None, gains)``: the protocol
    episode of ``task_seed`` (with that scenario pinned, if one is given) under constant
    ``gains``, ``batch`` episodes at a time as the rows of one probe env."""
    records: list[dict[str, Any]] = []
    for start in range(0, len(rows), batch):
        chunk = rows[start:start + batch]
        n = len(chunk)
        venv = probe_env(task, preset, n)
        try:
            reset_rows(venv, chunk)
            actions = np.stack([action_of(g) for _, _, g in chunk])
            done = np.zeros(n, dtype=bool)
            rollouts: list[Any] = [None] * n
            while not done.all():
                _, _, terminated, truncated, _ = venv.step(actions)
                for i in np.flatnonzero((terminated | truncated) & ~done).tolist():
                    rollouts[i] = venv.unwrapped.physics_rollout(i)
                    done[i] = True
            impedance = venv.unwrapped.get_attr("target_impedance")[0]
        finally:
            venv.close()
        records += [score_rollout(r, impedance, method=method, task=task, preset=preset,
                                  seed=row[0], protocol=V2).as_dict()
                    for r, row in zip(rollouts, chunk, strict=True)]
    return records


def probe_costs(task: str, preset: str, seeds: list[int], gains: list[dict[str, Any]]
                ) -> list[dict[str, Any]]:
    """The v2 records of one episode per seed, row ``i`` with the constant ``gains[i]``."""
    return probe_records(task, preset, [(s, None, g) for s, g in zip(seeds, gains, strict=True)],
                         method="per-episode gains", batch=len(seeds))


def tune_per_episode(task: str, preset: str, seeds: list[int], trials: int,
                     global_gains: dict[str, Any], sampler_seed: int) -> list[dict[str, Any]]:
    """The per-episode optimum of each seed: its best record, gains and trial values."""
    import optuna

    from agents.constant_gain import PRIOR, SEARCH_SPACE

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [(f"{key}_{axis}", field, k) for key, field in (("kp", "kp"), ("kd", "kd"),
                                                             ("ff", "feedforward"))
             for k, axis in enumerate("xy")]
    studies = [optuna.create_study(direction="minimize",
                                   sampler=optuna.samplers.TPESampler(seed=sampler_seed + i))
               for i in range(len(seeds))]
    for study in studies:
        for start in (global_gains, PRIOR):
            study.enqueue_trial({name: float(start[field][k]) for name, field, k in names})
    best: list[dict[str, Any] | None] = [None] * len(seeds)
    for _ in range(trials):
        asked = [study.ask() for study in studies]
        gains = []
        for trial in asked:
            values = {name: trial.suggest_float(name, *SEARCH_SPACE[field])
                      for name, field, _ in names}
            gains.append({field: [values[f"{key}_x"], values[f"{key}_y"]]
                          for key, field in (("kp", "kp"), ("kd", "kd"),
                                             ("ff", "feedforward"))})
        records = probe_costs(task, preset, seeds, gains)
        pairs = zip(studies, asked, records, strict=True)
        for i, (study, trial, record) in enumerate(pairs):
            study.tell(trial, record["cost"])
            if best[i] is None or record["cost"] < best[i]["record"]["cost"]:
                best[i] = {"record": record, "gains": gains[i]}
    for i, study in enumerate(studies):
        best[i]["trial_costs"] = [t.value for t in study.trials]
    return best  # type: ignore[return-value]


def ceiling_costs(entry: dict[str, Any]) -> np.ndarray:
    """Per seed of one task and preset's ``entry``, the per-episode optimum's cost. The
    global gains are its first trial; through the probe's float32 action they may cost a few
    1e-5 more than in their own env, so the ceiling takes the lower of the two."""
    return np.minimum([b["record"]["cost"] for b in entry["optimum"]],
                      [r["cost"] for r in entry["methods"]["ConstantGains-v2"]])


def summarise(episodes: dict[str, Any]) -> list[dict[str, Any]]:
    """Per task and preset: geometric means, ratios and the share of the headroom open."""
    rows = []
    for key, entry in episodes.items():
        task, preset = key.split("|")
        cost = {name: np.array([r["cost"] for r in recs])
                for name, recs in entry["methods"].items()}
        cost["per-episode gains"] = ceiling_costs(entry)
        gmean = {name: float(np.exp(np.mean(np.log(v)))) for name, v in cost.items()}
        ceiling = cost["per-episode gains"]
        constant = cost["ConstantGains-v2"]
        ratio = paired_ratio(constant, ceiling)
        scratch = {name: gmean[name] for name in SCRATCH}
        best_scratch = min(scratch, key=scratch.get)
        gap = math.log(gmean["ConstantGains-v2"]) - math.log(gmean["per-episode gains"])
        rows.append({
            "task": task, "preset": preset, "seeds": len(ceiling), "geometric_mean": gmean,
            "mean": {name: float(np.mean(v)) for name, v in cost.items()},
            "constant_over_ceiling": ratio,
            "best_scratch": best_scratch,
            "scratch_over_ceiling": float(gmean[best_scratch] / gmean["per-episode gains"]),
            "log_gap_constant_to_ceiling": gap,
            "failures": {name: int(sum(r["failure"] for r in recs))
                         for name, recs in entry["methods"].items()},
            "per_episode_failures": int(sum(b["record"]["failure"] for b in entry["optimum"])),
        })
    return rows


def report(summary: dict[str, Any]) -> str:
    """The markdown table of ``summary.json``: per task and preset, the geometric-mean v2
    cost of each method, the constant gains over the per-episode ceiling (paired ratio with
    its 95 % interval) and what share of the gap from AFFTCFIC to the ceiling the constant
    gains leave open."""
    lines = ["| task | preset | AFFTCFIC | constant gains | per-episode gains (ceiling) | "
             "constant / ceiling [95 %] | best TD3 from scratch | scratch / ceiling | "
             "gap left open by the constant gains |", "|" + "---|" * 9]
    for row in summary["rows"]:
        g = row["geometric_mean"]
        r = row["constant_over_ceiling"]
        base, constant, ceiling = (math.log(g["AFFTCFIC"]), math.log(g["ConstantGains-v2"]),
                                   math.log(g["per-episode gains"]))
        open_share = (constant - ceiling) / (base - ceiling) if base > ceiling else math.nan
        lines.append(
            f"| {row['task'].split('/')[-1]} | {row['preset']} | {g['AFFTCFIC']:.3f} | "
            f"{g['ConstantGains-v2']:.3f} | {g['per-episode gains']:.3f} | "
            f"{r['ratio']:.3f} [{r['low']:.3f}, {r['high']:.3f}] | "
            f"{g[row['best_scratch']]:.3f} ({row['best_scratch']}) | "
            f"{row['scratch_over_ceiling']:.2f} | {100 * open_share:.1f} % |")
    return "\n".join(lines) + "\n"


def figure(summary: dict[str, Any], path: Path) -> None:
    """Per preset, the geometric-mean cost of AFFTCFIC, the constant gains, the per-episode
    ceiling and the best TD3 from scratch (log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = summary["rows"]
    labels = [f"{r['task'].split('/')[-1].replace('-v0', '')}\n{r['preset']}" for r in rows]
    series = (("AFFTCFIC", "tab:blue"), ("ConstantGains-v2", "tab:orange"),
              ("per-episode gains", "tab:green"), ("best TD3 from scratch", "tab:red"))
    fig, ax = plt.subplots(figsize=(9, 4))
    width = 0.2
    for k, (name, color) in enumerate(series):
        values = [r["geometric_mean"][r["best_scratch"] if name.startswith("best") else name]
                  for r in rows]
        ax.bar(np.arange(len(rows)) + (k - 1.5) * width, values, width, label=name,
               color=color)
    ax.set_yscale("log")
    ax.set_xticks(np.arange(len(rows)), labels, fontsize=8)
    ax.set_ylabel("geometric-mean v2 cost (20 seeds)")
    ax.set_title("Headroom of a gain-setting residual on AFFTCFIC (protocol v2)")
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--seeds", type=parse_seeds, default=list(SEEDS))
    p.add_argument("--trials", type=int, default=40,
                   help="trials per episode, the two starting points included")
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    p.add_argument("--presets", nargs="+", default=list(PRESETS), choices=PRESETS)
    p.add_argument("--sampler-seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("results/headroom"))
    p.add_argument("--report", type=Path, default=None, metavar="SUMMARY",
                   help="only print the table of a summary.json and draw its figure beside it")
    args = p.parse_args(argv)
    if args.report is not None:
        summary = json.loads(args.report.read_text())
        print(report(summary), end="")
        figure(summary, args.report.with_name("headroom.png"))
        return 0
    if any(10_000 <= s < 10_100 for s in args.seeds):
        p.error("--seeds must avoid the protocol's held-out seeds 10000-10099")
    if args.trials < 2:
        p.error(f"--trials must be >= 2 (the two starting points), got {args.trials}")
    from agents.constant_gain import GAINS_FILE_V2, load_constant_gains

    global_gains = load_constant_gains(GAINS_FILE_V2)
    args.out.mkdir(parents=True, exist_ok=True)
    episodes: dict[str, Any] = {}
    start = time.perf_counter()
    for task in args.tasks:
        for preset in args.presets:
            t0 = time.perf_counter()
            methods = {name: score_batch(name, task, preset, args.seeds, "v2")
                       for name in ("AFFTCFIC", "ConstantGains-v2", *SCRATCH)}
            optimum = tune_per_episode(task, preset, args.seeds, args.trials, global_gains,
                                       args.sampler_seed)
            episodes[f"{task}|{preset}"] = {"methods": methods, "optimum": optimum}
            print(f"{task} {preset}: {time.perf_counter() - t0:.0f} s", flush=True)
    rows = summarise(episodes)
    command = ("python studies/headroom.py --seeds "
               f"{args.seeds[0]}-{args.seeds[-1]} --trials {args.trials} --tasks "
               f"{' '.join(args.tasks)} --presets {' '.join(args.presets)} "
               f"--sampler-seed {args.sampler_seed}")
    meta = {"command": command, "protocol": "v2", "seconds": time.perf_counter() - start,
            "global_gains": {k: global_gains[k] for k in ("kp", "kd", "feedforward")}}
    (args.out / "episodes.json").write_text(json.dumps(jsonable({**meta,
                                                                 "episodes": episodes})))
    summary = jsonable({**meta, "rows": rows})
    (args.out / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(report(summary), end="")
    figure(summary, args.out / "headroom.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
