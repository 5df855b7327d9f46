"""Tune the constant-gain correction (the non-learning reference of docs/residual.md).

    python scripts/tune_constant_gains.py           # writes agents/pretrained/constant_gains.json
    python scripts/tune_constant_gains.py --trials 10 --seeds 0-3 --out /tmp/gains.json

Seeded (optuna TPE, --sampler-seed), on training seeds of scenario="train" (below 10000, so
never a held-out test or validation seed).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from affenv.reporting import jsonable, parse_seeds
from agents.constant_gain import GAINS_FILE, tune


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[1],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--seeds", type=parse_seeds, default=list(range(0, 12)),
                   help="training scenario seeds (below 10000)")
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--sampler-seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=GAINS_FILE)
    args = p.parse_args(argv)
    if any(s >= 10_000 for s in args.seeds):
        p.error("--seeds must lie below 10000 (held-out seeds start there)")
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    result = tune(args.seeds, n_trials=args.trials, sampler_seed=args.sampler_seed,
                  progress=True)
    result["command"] = ("python scripts/tune_constant_gains.py --seeds "
                         f"{args.seeds[0]}-{args.seeds[-1]} --trials {args.trials} "
                         f"--sampler-seed {args.sampler_seed}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(jsonable(result), indent=1) + "\n")
    print(f"best mean cost {result['objective']:.3f} (prior {result['prior_objective']:.3f}): "
          f"kp {result['kp']}, kd {result['kd']}, f_ff {result['feedforward']}; "
          f"{result['tune_seconds']:.0f} s; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
