"""Tune the constant-gain correction (the non-learning reference of docs/residual.md).

    python studies/tune_constant_gains.py           # writes agents/pretrained/constant_gains.json
    python studies/tune_constant_gains.py --protocol v2   # ... constant_gains_v2.json
    python studies/tune_constant_gains.py --trials 10 --seeds 0-3 --out /tmp/gains.json

Seeded (optuna TPE, --sampler-seed), on training seeds of scenario="train" (below 10000, so
never a held-out test or validation seed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from affenv.benchmark.protocol import get_protocol
from affenv.util.reporting import jsonable, parse_seeds
from agents.constant_gain import GAINS_FILE, GAINS_FILE_V2, tune


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--seeds", type=parse_seeds, default=list(range(0, 12)),
                   help="training scenario seeds (below 10000)")
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--sampler-seed", type=int, default=0)
    p.add_argument("--protocol", default="v1", choices=["v1", "v2"],
                   help="the task env's start and actuation: v1's defaults or v2's")
    p.add_argument("--out", type=Path, default=None,
                   help="default: agents/pretrained/constant_gains[_v2].json")
    args = p.parse_args(argv)
    args.out = args.out or (GAINS_FILE if args.protocol == "v1" else GAINS_FILE_V2)
    protocol = get_protocol(args.protocol)
    task_kwargs = {k: v for k, v in protocol.env_kwargs("train").items()
                   if k not in ("scenario", "duration", "dt")}
    if any(s >= 10_000 for s in args.seeds):
        p.error("--seeds must lie below 10000 (held-out seeds start there)")
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    result = tune(args.seeds, n_trials=args.trials, sampler_seed=args.sampler_seed,
                  progress=True, task_kwargs=task_kwargs)
    result["command"] = ("python studies/tune_constant_gains.py --seeds "
                         f"{args.seeds[0]}-{args.seeds[-1]} --trials {args.trials} "
                         f"--sampler-seed {args.sampler_seed} --protocol {args.protocol}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(jsonable(result), indent=1) + "\n")
    print(f"best mean cost {result['objective']:.3f} (prior {result['prior_objective']:.3f}): "
          f"kp {result['kp']}, kd {result['kd']}, f_ff {result['feedforward']}; "
          f"{result['tune_seconds']:.0f} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
