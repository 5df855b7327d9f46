"""Residual training speed: ``affenv-train``'s TD3 on one env against ``--n-envs N`` (issue 24).

Times ``model.learn`` of the round-1 impedance residual (``agents/hyperparams/
td3_impedance.yaml``) for ``--steps`` agent steps after ``--warmup`` steps of the prior
(the replay buffer's start), once on ``make_vec_env`` of one residual env (every shipped
run) and once on the vectorised residual env with ``--n-envs`` envs and the rescaled
schedule (:func:`agents.train.per_env_schedule`: the same gradient updates per agent step,
or ``--update-ratio`` updates per agent step), alternating repeat by repeat; prints the
median agent steps per second of each and their ratio, and writes them to ``--json``.

    python studies/bench_training.py --n-envs 4 --steps 3000 --repeats 3
    python studies/bench_training.py --n-envs 4 --update-ratio 0.5   # half the updates
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path
from typing import Any


def _rate(n_envs: int, steps: int, warmup: int, update_ratio: float | None = None) -> float:
    import torch

    from agents.train import (
        load_hyperparams,
        make_model,
        per_env_schedule,
        run_env_kwargs,
        training_env,
    )

    torch.set_num_threads(1)
    hp = per_env_schedule(load_hyperparams("td3", "agents/hyperparams/td3_impedance.yaml"),
                          n_envs, update_ratio)
    hp["algorithm"]["learning_starts"] = warmup
    kwargs = run_env_kwargs(hp, {}, False)
    env = training_env(kwargs, n_envs, seed=0)
    model = make_model("td3", env, hp, seed=0)
    model.learn(total_timesteps=warmup)  # the prior's transitions, no update yet
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, reset_num_timesteps=False)
    rate = steps / (time.perf_counter() - t0)
    env.close()
    return rate


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n-envs", type=int, default=4)
    parser.add_argument("--steps", type=int, default=3000, help="timed agent steps")
    parser.add_argument("--warmup", type=int, default=1000, help="agent steps before timing")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--update-ratio", type=float, default=None,
                        help="gradient updates per agent step of the --n-envs arm (default: "
                             "one env's, 1 for TD3; the one-env arm always keeps the file's)")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    rates: dict[str, list[float]] = {"one_env": [], f"n_envs_{args.n_envs}": []}
    for k in range(args.repeats):
        order = [1, args.n_envs] if k % 2 == 0 else [args.n_envs, 1]
        for n in order:
            key = "one_env" if n == 1 else f"n_envs_{args.n_envs}"
            rates[key].append(_rate(n, args.steps, args.warmup,
                                     None if n == 1 else args.update_ratio))
            print(f"repeat {k}: {key} {rates[key][-1]:.1f} agent steps/s", flush=True)
    medians = {key: statistics.median(v) for key, v in rates.items()}
    out = {"machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
           "load": os.getloadavg(), "steps": args.steps, "warmup": args.warmup,
           "update_ratio": args.update_ratio,
           "rates": rates, "medians": medians,
           "ratio": medians[f"n_envs_{args.n_envs}"] / medians["one_env"]}
    print(json.dumps(out, indent=2))
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2) + "\n")
    return out


if __name__ == "__main__":
    main()
