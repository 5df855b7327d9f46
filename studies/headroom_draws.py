"""The headroom on fresh draws: which part of it a policy could reach, which part is luck.

    python studies/headroom_draws.py                    # results/headroom_draws/ (~25 min)
    python studies/headroom_draws.py --part ceiling --presets hard --draws 1 --out /tmp/d

The headroom study (``studies/headroom.py``) tuned the impedance correction's gains for each
episode on that episode itself: its scenario *and* its noise draws (sensor noise, the start
offset and, on ArmHuman, the human's pushes), which no policy can know. This study keeps each
episode's scenario (the ``Scenario`` its seed drew, pinned through ``reset(options=
{"scenario": ...})``) and draws everything else afresh (``task_seed`` = seed + 100000 k,
k = 1..draws). Three parts:

- ``ceiling``: on the headroom study's 20 seeds per task and preset, the per-episode gains
  (read from ``docs/residual_round3/headroom_episodes.json.gz``), the global
  ``ConstantGains-v2`` gains and zero gains (AFFTCFIC alone) on the fresh draws. The
  per-episode gains tuned on one draw and scored on others are a pessimistic estimate of
  the per-scenario optimum, as the same gains scored on their own draw are an optimistic
  one: the headroom of a policy that knows its scenario lies between the two.
- ``lottery``: on 100 new seeds per wall preset (22000-22099), how much the bar's tail
  statistic (the mean of the worst 10 % of episode costs) of the constant gains moves when
  only the noise is drawn again, and when the gains are jittered by +-1 %. A comparison
  of worst-10 % means on one draw of 100 seeds can tell two controllers apart only where
  they differ by more than that spread.
- ``tails``: any methods of the protocol (``--methods``: ``ConstantGains-v2``, a shipped
  agent, a run's ``selected`` folder) on the lottery's seeds of one wall preset, their own
  draw and ``draws`` fresh ones, so that the worst 10 % is compared over 100 x (1 + draws)
  paired episodes instead of 100.

Every episode is one row of the vectorised residual env of ``studies/headroom.py`` (the
probe, a constant action per row), scored by protocol v2's ``score_rollout``.
"""

from __future__ import annotations

import argparse
import gzip
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from headroom import ceiling_costs, probe_records  # noqa: E402

from affenv.benchmark.protocol import V2  # noqa: E402
from affenv.util.reporting import jsonable  # noqa: E402
from affenv.util.statistics import cvar, paired_ratio  # noqa: E402

TASKS = ("affenv/ArmWall-v0", "affenv/ArmHuman-v0")
PRESETS = ("easy", "medium", "hard", "train")
HEADROOM = Path(__file__).resolve().parents[1] / "docs/residual_round3/headroom_episodes.json.gz"
#: the lottery's seeds: used by no other study, training or protocol
LOTTERY_SEEDS = tuple(range(22000, 22100))
#: a fresh draw k of seed s resets with task_seed s + DRAW_STRIDE k and the scenario pinned
DRAW_STRIDE = 100_000
ZERO_GAINS = {"kp": [0.0, 0.0], "kd": [0.0, 0.0], "feedforward": [0.0, 0.0]}


def scenarios_of(task: str, preset: str, seeds: list[int]) -> list[dict[str, Any]]:
    """The scenario (as a dict of parameters) that the protocol episode of each seed draws."""
    env = gym.make(task, **V2.env_kwargs(preset))
    try:
        return [env.reset(seed=int(s))[1]["scenario"] for s in seeds]
    finally:
        env.close()


def ceiling_part(tasks: list[str], presets: list[str], draws: int) -> dict[str, Any]:
    """Per task and preset: the per-episode gains, the global gains and zero gains on
    ``draws`` fresh draws of each headroom seed's scenario (cost arrays seeds x draws)."""
    headroom = json.loads(gzip.open(HEADROOM).read())
    global_gains = headroom["global_gains"]
    out: dict[str, Any] = {}
    for task in tasks:
        for preset in presets:
            t0 = time.perf_counter()
            entry = headroom["episodes"][f"{task}|{preset}"]
            seeds = [r["seed"] for r in entry["methods"]["ConstantGains-v2"]]
            scenarios = scenarios_of(task, preset, seeds)
            methods = {"per-episode gains": [o["gains"] for o in entry["optimum"]],
                       "ConstantGains-v2": [global_gains] * len(seeds),
                       "AFFTCFIC (zero gains)": [ZERO_GAINS] * len(seeds)}
            rows = [(s + DRAW_STRIDE * k, sc, gains)
                    for name, gains_list in methods.items()
                    for s, sc, gains in zip(seeds, scenarios, gains_list, strict=True)
                    for k in range(1, draws + 1)]
            records = probe_records(task, preset, rows)
            per = len(seeds) * draws
            cost = np.array([r["cost"] for r in records]).reshape(len(methods), len(seeds),
                                                                  draws)
            own = {"per-episode gains": ceiling_costs(entry).tolist(),
                   "ConstantGains-v2": [r["cost"] for r in entry["methods"]["ConstantGains-v2"]],
                   "AFFTCFIC (zero gains)": [r["cost"] for r in entry["methods"]["AFFTCFIC"]]}
            out[f"{task}|{preset}"] = {
                "seeds": seeds, "draws": draws,
                "fresh": {name: cost[j].tolist() for j, name in enumerate(methods)},
                "own_draw": own,
                "failures": {name: int(sum(r["failure"] for r in records[j * per:(j + 1) * per]))
                             for j, name in enumerate(methods)},
            }
            print(f"ceiling {task} {preset}: {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def lottery_part(presets: list[str], draws: int, jitters: int, jitter: float
                 ) -> dict[str, Any]:
    """Per wall preset: the constant gains on LOTTERY_SEEDS, their own draw and ``draws``
    fresh ones, and ``jitters`` copies of the gains jittered by +-``jitter`` (relative,
    each gain its own uniform factor) on the own draw."""
    from agents.constant_gain import GAINS_FILE_V2, constant_gain_env_kwargs, load_constant_gains

    task = "affenv/ArmWall-v0"
    gains = constant_gain_env_kwargs(load_constant_gains(GAINS_FILE_V2))["impedance"]
    rng = np.random.default_rng(0)
    out: dict[str, Any] = {}
    seeds = list(LOTTERY_SEEDS)
    for preset in presets:
        t0 = time.perf_counter()
        scenarios = scenarios_of(task, preset, seeds)
        jittered = [{k: (np.asarray(v) * (1 + jitter * rng.uniform(-1, 1, 2))).tolist()
                     for k, v in gains.items()} for _ in range(jitters)]
        rows = [(s, None, gains) for s in seeds]
        rows += [(s + DRAW_STRIDE * k, sc, gains) for k in range(1, draws + 1)
                 for s, sc in zip(seeds, scenarios, strict=True)]
        rows += [(s, None, g) for g in jittered for s in seeds]
        cost = np.array([r["cost"] for r in probe_records(task, preset, rows)])
        n = len(seeds)
        out[preset] = {"seeds": seeds, "own_draw": cost[:n].tolist(),
                       "fresh": cost[n:n * (1 + draws)].reshape(draws, n).tolist(),
                       "jittered": cost[n * (1 + draws):].reshape(jitters, n).tolist(),
                       "jittered_gains": jittered}
        print(f"lottery {preset}: {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def _method_chunk(method: str, task: str, preset: str,
                  rows: list[tuple[int, dict[str, Any] | None]]) -> list[float]:
    """The v2 costs of ``method`` on episodes ``(task_seed, scenario or None)`` (a job)."""
    from affenv.benchmark.scoring import score_episode

    return [score_episode(method, task, preset, seed, "v2", scenario=scenario)["cost"]
            for seed, scenario in rows]


def tails_part(methods: list[str], preset: str, draws: int, workers: int) -> dict[str, Any]:
    """Per method: the v2 costs (draws + 1, seeds) on LOTTERY_SEEDS of the wall's
    ``preset``, row 0 their own draw, row k the fresh draw k of the same scenarios."""
    from concurrent.futures import ProcessPoolExecutor

    task = "affenv/ArmWall-v0"
    seeds = list(LOTTERY_SEEDS)
    scenarios = scenarios_of(task, preset, seeds)
    rows = [(s, None) for s in seeds] + [(s + DRAW_STRIDE * k, sc) for k in range(1, draws + 1)
                                         for s, sc in zip(seeds, scenarios, strict=True)]
    chunks = [rows[i:i + 25] for i in range(0, len(rows), 25)]
    out: dict[str, Any] = {"preset": preset, "seeds": seeds, "costs": {}}
    with ProcessPoolExecutor(workers) as pool:
        for method in methods:
            t0 = time.perf_counter()
            costs = [c for part in pool.map(_method_chunk, [method] * len(chunks),
                                            [task] * len(chunks), [preset] * len(chunks),
                                            chunks) for c in part]
            out["costs"][method] = np.reshape(costs, (draws + 1, len(seeds))).tolist()
            print(f"tails {method} {preset}: {time.perf_counter() - t0:.0f} s", flush=True)
    return out


def _gmean(values: Any) -> float:
    return float(np.exp(np.mean(np.log(np.asarray(values, dtype=float)))))


def report(result: dict[str, Any]) -> str:
    """The markdown tables of ``result`` (either part may be missing)."""
    lines: list[str] = []
    if "ceiling" in result:
        lines += ["| task | preset | AFFTCFIC, fresh draws | constant gains, fresh draws | "
                  "per-episode gains, own draw | "
                  "per-episode gains, fresh draws | constant / ceiling, own draw [95 %] | "
                  "constant / ceiling, fresh draws [95 %] | gap open, own / fresh |",
                  "|" + "---|" * 9]
        # The bar's tail statistic: how far below the constant gains' worst 10 % could gains
        # that know the episode bring it? (On 20 seeds the worst 10 % is two episodes.)
        tails = ["| task | preset | worst 10 %: constant gains, own draw | per-episode gains, "
                 "own draw | ceiling / constant | constant gains, fresh draws (each) | "
                 "per-episode gains, fresh draws (each) | ceiling / constant, fresh draws "
                 "(each) |",
                 "|" + "---|" * 8]
        for key, entry in result["ceiling"].items():
            task, preset = key.split("|")
            fresh = {k: np.asarray(v) for k, v in entry["fresh"].items()}
            own = {k: np.asarray(v) for k, v in entry["own_draw"].items()}
            # per seed, the geometric mean over its fresh draws: the draws of one scenario
            # are not independent pairs
            per_seed = {k: np.exp(np.log(v).mean(axis=1)) for k, v in fresh.items()}
            g_fresh = {k: _gmean(v) for k, v in per_seed.items()}
            g_own = {k: _gmean(v) for k, v in own.items()}
            r_own = paired_ratio(own["ConstantGains-v2"], own["per-episode gains"])
            r_fresh = paired_ratio(per_seed["ConstantGains-v2"], per_seed["per-episode gains"])

            def share(g: dict[str, float]) -> float:
                base, const, ceil = (math.log(g[k]) for k in (
                    "AFFTCFIC (zero gains)", "ConstantGains-v2", "per-episode gains"))
                return 100 * (const - ceil) / (base - ceil)

            lines.append(
                f"| {task.split('/')[-1]} | {preset} | {g_fresh['AFFTCFIC (zero gains)']:.3f} | "
                f"{g_fresh['ConstantGains-v2']:.3f} | {g_own['per-episode gains']:.3f} | "
                f"{g_fresh['per-episode gains']:.3f} | {r_own['ratio']:.3f} "
                f"[{r_own['low']:.3f}, {r_own['high']:.3f}] | {r_fresh['ratio']:.3f} "
                f"[{r_fresh['low']:.3f}, {r_fresh['high']:.3f}] | "
                f"{share(g_own):.1f} % / {share(g_fresh):.1f} % |")
            const_own, ceil_own = (cvar(own[k]) for k in ("ConstantGains-v2", "per-episode gains"))
            const_fresh = [cvar(c) for c in fresh["ConstantGains-v2"].T]
            ceil_fresh = [cvar(c) for c in fresh["per-episode gains"].T]
            shares = [p / c for p, c in zip(ceil_fresh, const_fresh, strict=True)]
            tails.append(
                f"| {task.split('/')[-1]} | {preset} | {const_own:.3f} | {ceil_own:.3f} | "
                f"{ceil_own / const_own:.3f} | {', '.join(f'{c:.3f}' for c in const_fresh)} | "
                f"{', '.join(f'{c:.3f}' for c in ceil_fresh)} | "
                f"{', '.join(f'{s:.3f}' for s in shares)} |")
        lines += ["", *tails, ""]
    if "lottery" in result:
        lines += ["| wall preset | worst 10 %: own draw | fresh draws (each) | "
                  "gains jittered +-1 % (each) | geometric mean: own draw | fresh draws | "
                  "jittered | seeds whose cost spans 10x over the draws |",
                  "|" + "---|" * 8]
        for preset, entry in result["lottery"].items():
            own = np.asarray(entry["own_draw"])
            fresh = np.asarray(entry["fresh"])
            jit = np.asarray(entry["jittered"])
            every = np.vstack([own[None], fresh])
            spans = int(np.sum(every.max(axis=0) / every.min(axis=0) > 10))
            lines.append(
                f"| {preset} | {cvar(own):.2f} | {', '.join(f'{cvar(c):.2f}' for c in fresh)} | "
                f"{', '.join(f'{cvar(c):.2f}' for c in jit)} | {_gmean(own):.3f} | "
                f"{', '.join(f'{_gmean(c):.3f}' for c in fresh)} | "
                f"{', '.join(f'{_gmean(c):.3f}' for c in jit)} | {spans} of {own.size} |")
        lines.append("")
    if "tails" in result:
        entry = result["tails"]
        costs = {k: np.asarray(v) for k, v in entry["costs"].items()}
        ref = costs.get("ConstantGains-v2")
        lines += [f"Wall `{entry['preset']}`, seeds {entry['seeds'][0]}-{entry['seeds'][-1]}, "
                  f"own draw and {len(next(iter(costs.values()))) - 1} fresh ones:", "",
                  "| method | worst 10 % per draw | worst 10 %, all draws pooled | "
                  "geometric mean per draw | ratio to the constant gains, all draws [95 %] |",
                  "|---|---|---|---|---|"]
        for name, c in costs.items():
            if ref is not None:
                # per seed, the geometric mean of the ratio over its draws
                r = paired_ratio(np.exp(np.log(c).mean(axis=0)), np.exp(np.log(ref).mean(axis=0)))
                ratio = f"{r['ratio']:.3f} [{r['low']:.3f}, {r['high']:.3f}]"
            else:
                ratio = "-"
            shown = f"{Path(name).parent.name} (selected)" if "/" in name else name
            lines.append(f"| {shown} | {', '.join(f'{cvar(d):.1f}' for d in c)} | "
                         f"{cvar(c.ravel()):.1f} | {', '.join(f'{_gmean(d):.3f}' for d in c)} | "
                         f"{ratio} |")
        lines.append("")
    return "\n".join(lines)


def figure(result: dict[str, Any], path: Path) -> None:
    """The spread of the worst-10 % mean: the constant gains per draw and jitter for each
    wall preset (left), and each method of the tails part per draw and pooled (right)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [k for k in ("lottery", "tails") if k in result]
    # the tails panel widens with its methods (0.35 in each), so that their names stay legible
    widths = [5.5 if k == "lottery" else max(5.5, 0.35 * len(result["tails"]["costs"]))
              for k in panels]
    fig, axes = plt.subplots(1, len(panels), figsize=(sum(widths), 4.8), squeeze=False,
                             width_ratios=widths)
    for ax, panel in zip(axes[0], panels, strict=True):
        if panel == "lottery":
            groups = {f"CG, {preset}": (np.vstack([[e["own_draw"]], e["fresh"]]),
                                        np.asarray(e["jittered"]))
                      for preset, e in result["lottery"].items()}
            title = "constant gains, 100 seeds: draws (o) and +-1 % gains (x)"
        else:
            groups = {Path(name).parent.name if "/" in name else name: (np.asarray(c), None)
                      for name, c in result["tails"]["costs"].items()}
            title = (f"wall `{result['tails']['preset']}`, 100 seeds: each draw (o), "
                     "all draws pooled (bar)")
        for k, (per_draw, jittered) in enumerate(groups.values()):
            ax.plot([k] * len(per_draw), [cvar(d) for d in per_draw], "o", color="tab:blue",
                    alpha=0.7)
            if jittered is not None:
                ax.plot([k + 0.15] * len(jittered), [cvar(d) for d in jittered], "x",
                        color="tab:orange")
            if panel == "tails":
                ax.hlines(cvar(per_draw.ravel()), k - 0.3, k + 0.3, color="black")
        ax.set_xticks(range(len(groups)), list(groups), rotation=20 if len(groups) < 8 else 50,
                      ha="right", rotation_mode="anchor", fontsize=8)
        ax.set_yscale("log")
        ax.set_ylabel("mean of the worst 10 % of v2 episode costs")
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--part", nargs="+", choices=["ceiling", "lottery", "tails"],
                   default=["ceiling", "lottery"])
    p.add_argument("--methods", nargs="+", default=["ConstantGains-v2"],
                   help="the tails part's methods (specs of the protocol's --methods)")
    p.add_argument("--tail-preset", default="hard", choices=["medium", "hard", "train"],
                   help="the tails part's wall preset")
    p.add_argument("--workers", type=int, default=2, help="the tails part's processes")
    p.add_argument("--tasks", nargs="+", default=list(TASKS), choices=TASKS)
    p.add_argument("--presets", nargs="+", default=list(PRESETS), choices=PRESETS)
    p.add_argument("--draws", type=int, default=3, help="fresh draws per scenario")
    p.add_argument("--jitters", type=int, default=3, help="jittered copies of the gains")
    p.add_argument("--jitter", type=float, default=0.01, help="relative jitter of each gain")
    p.add_argument("--out", type=Path, default=Path("results/headroom_draws"))
    p.add_argument("--report", type=Path, default=None, metavar="RESULT",
                   help="only print the tables of a result.json (or .json.gz) and draw its "
                        "figure beside it")
    args = p.parse_args(argv)
    if args.report is not None:
        opener = gzip.open if args.report.suffix == ".gz" else open
        with opener(args.report, "rt") as f:
            result = json.load(f)
        print(report(result), end="")
        if "lottery" in result or "tails" in result:
            figure(result, args.report.parent / "tail_lottery.png")
        return 0
    for name in ("draws", "jitters"):
        if getattr(args, name) < 1:
            p.error(f"--{name} must be >= 1, got {getattr(args, name)}")
    if not 0 < args.jitter < 1:
        p.error(f"--jitter must be in (0, 1), got {args.jitter}")
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    result: dict[str, Any] = {"command": "python studies/headroom_draws.py " + " ".join(
        sys.argv[1:] if argv is None else argv), "protocol": "v2"}
    if "ceiling" in args.part:
        result["ceiling"] = ceiling_part(args.tasks, args.presets, args.draws)
    if "lottery" in args.part:
        wall = [p_ for p_ in args.presets if p_ != "easy"] or args.presets
        result["lottery"] = lottery_part(wall, args.draws, args.jitters, args.jitter)
    if "tails" in args.part:
        result["tails"] = tails_part(args.methods, args.tail_preset, args.draws, args.workers)
    result["seconds"] = time.perf_counter() - start
    (args.out / "result.json").write_text(json.dumps(jsonable(result)) + "\n")
    print(report(result), end="")
    if "lottery" in result or "tails" in result:
        figure(result, args.out / "tail_lottery.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
