"""Reliability soak: one simulated hour (3.6 million physics steps) under a scenario preset.

Runs a controller on ``affenv/ArmWall-v0`` with ``duration=3600`` and checks that every
observation stays finite, that resident memory stays flat (sampled every simulated
minute), and that the episode ends with an explained result (truncation at the hour, or
``info["failure"]`` with its reason). Statistics are accumulated online, so the soak
itself holds no growing history::

    python scripts/soak.py --scenario hard --controller AFFTCFIC --json docs/soak.json
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import affenv  # noqa: F401
from baselines import CONTROLLERS


def rss_mib() -> float:
    """Current resident set size in MiB (Linux ``/proc``; peak RSS elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        return pages * resource.getpagesize() / 2**20
    except OSError:
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scenario", default="hard")
    parser.add_argument("--controller", default="AFFTCFIC", choices=sorted(CONTROLLERS))
    parser.add_argument("--seconds", type=float, default=3600.0, help="simulated seconds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)

    env = gym.make("affenv/ArmWall-v0", scenario=args.scenario, duration=args.seconds)
    controller = CONTROLLERS[args.controller].from_env(env)
    obs, info = env.reset(seed=args.seed)
    steps_per_minute = round(60.0 / env.unwrapped.dt)
    total = round(args.seconds / env.unwrapped.dt)
    memory = [rss_mib()]
    sq_err, max_err, peak_force, non_finite, steps = 0.0, 0.0, 0.0, 0, 0
    start = time.perf_counter()
    end_reason = "running"
    bar = tqdm(total=total, unit="step", mininterval=2.0)
    while True:
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        steps += 1
        if not np.all(np.isfinite(obs)):
            non_finite += 1
        err = math.hypot(*(info["x"] - info["x_r"]))
        sq_err += err * err
        max_err = max(max_err, err)
        peak_force = max(peak_force, math.hypot(*info["tau_e"]))
        if steps % steps_per_minute == 0:
            memory.append(rss_mib())
            bar.update(steps_per_minute)
        if terminated:
            end_reason = f"terminated: {info['failure']}"
            break
        if truncated:
            end_reason = f"truncated at t = {info['t']:.1f} s (the episode's duration)"
            break
    bar.close()
    wall = time.perf_counter() - start
    growth = memory[-1] - memory[1] if len(memory) > 2 else 0.0
    report = {
        "controller": args.controller,
        "scenario_preset": args.scenario,
        "scenario": env.unwrapped.scenario.as_dict(),
        "seed": args.seed,
        "physics_steps": steps,
        "simulated_s": steps * env.unwrapped.dt,
        "wall_s": wall,
        "end": end_reason,
        "non_finite_observations": non_finite,
        "rms_error_m": math.sqrt(sq_err / max(steps, 1)),
        "max_error_m": max_err,
        "peak_contact_force_n": peak_force,
        "rss_mib_start": memory[0],
        "rss_mib_after_1_min": memory[1] if len(memory) > 1 else memory[0],
        "rss_mib_end": memory[-1],
        "rss_growth_after_first_minute_mib": growth,
        "rss_samples_mib": memory,
    }
    text = json.dumps(report, indent=1)
    print(text)
    if args.json:
        args.json.write_text(text + "\n")
    return 0 if non_finite == 0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
