"""Round 3 (issue 35): where a method loses to a reference, episode by episode.

    python studies/round3_tails.py ppo-mix-seed0 ppo-mix-seed1 ppo-mix-seed2 \
        --reference ConstantGains-v2 --presets train hard

From the shipped protocol-v2 records (no episode is run again; only each seed's scenario is
drawn, by a reset of the task env): per preset of the wall, the share of seeds each method
wins against the reference, how much of the summed log cost ratio its worst five episodes
carry, the Spearman correlation of its log ratio with each drawn scenario parameter, and the
reference's worst-ratio episodes of the first method with their cost components, peak
contact force and scenario, each beside the other methods' ratios on the same seed.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np
from scipy.stats import spearmanr

import affenv  # noqa: F401  (registers the IDs)
from affenv.benchmark.leaderboard import shipped
from affenv.benchmark.protocol import V2

TASK = "affenv/ArmWall-v0"
#: the scenario parameters a row shows (the wall's and the delays: where the tails are)
SHOWN = ("wall_stiffness", "wall_damping", "wall_x", "payload_mass", "input_delay",
         "sensor_delay")


def preset_report(methods: list[str], reference: str, preset: str, worst: int) -> None:
    records = {(r.method, r.seed): r for r in shipped("v2")
               if r.task == TASK and r.preset == preset}
    seeds = sorted(s for (m, s) in records if m == methods[0])
    env = gym.make(TASK, **V2.env_kwargs(preset))
    scenarios = {s: env.reset(seed=s)[1]["scenario"] for s in seeds}
    env.close()
    ratio = {m: np.array([records[(m, s)].cost / records[(reference, s)].cost for s in seeds])
             for m in methods}
    print(f"\n## The wall's `{preset}`, against {reference} ({len(seeds)} seeds)\n")
    print("| method | seeds won | geometric-mean ratio | log-ratio sum: worst 5 / all |")
    print("|---|---|---|---|")
    for m in methods:
        logs = np.log(ratio[m])
        print(f"| {m} | {np.mean(logs < 0):.2f} | {np.exp(logs.mean()):.3f} | "
              f"{np.sort(logs)[-5:].sum():.2f} / {logs.sum():.2f} |")
    # the drawn numbers (a parameter some draws leave at None, the env's, is left out)
    keys = [k for k in scenarios[seeds[0]]
            if all(isinstance(scenarios[s][k], (int, float)) for s in seeds)
            and len({scenarios[s][k] for s in seeds}) > 3]
    print("\n| scenario parameter | Spearman rho with the log ratio, per method |")
    print("|---|---|")
    for k in keys:
        values = [scenarios[s][k] for s in seeds]
        rhos = ", ".join(f"{spearmanr(values, np.log(ratio[m]))[0]:+.2f}" for m in methods)
        print(f"| {k} | {rhos} |")
    first = methods[0]
    print(f"\n| seed | ratio {first} (others) | {first}: free, impact, peak force | "
          f"{reference}: free, impact, peak force | " + ", ".join(SHOWN) + " |")
    print("|---|---|---|---|---|")
    for i in np.argsort(ratio[first])[-worst:][::-1]:
        s = seeds[i]
        a, b, sc = records[(first, s)], records[(reference, s)], scenarios[s]
        others = ", ".join(f"{ratio[m][i]:.2f}" for m in methods[1:])
        print(f"| {s} | {ratio[first][i]:.1f} ({others}) | {a.cost_free:.2f}, "
              f"{a.cost_impact:.2f}, {a.peak_contact_force:.0f} N | {b.cost_free:.2f}, "
              f"{b.cost_impact:.2f}, {b.peak_contact_force:.0f} N | "
              + ", ".join(f"{sc[k]:.3g}" for k in SHOWN) + " |")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("methods", nargs="+", help="methods on the shipped v2 leaderboard")
    p.add_argument("--reference", default="ConstantGains-v2")
    p.add_argument("--presets", nargs="+", default=["train", "medium", "hard"])
    p.add_argument("--worst", type=int, default=5, help="episodes listed per preset")
    args = p.parse_args(argv)
    for preset in args.presets:
        preset_report(args.methods, args.reference, preset, args.worst)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
