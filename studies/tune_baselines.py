"""Tune the gains of the baselines a control engineer tries first, on training seeds.

    python studies/tune_baselines.py                      # PD-tuned and CT-tuned, protocol v2
    python studies/tune_baselines.py --variants PD-tuned --trials 10 --seeds 0-3 --out /tmp/t.json

Each variant gets the same budget: ``--trials`` optuna TPE trials (the untuned law first), each
scoring ``--seeds`` of both tasks' ``train`` preset under the protocol (see
:mod:`baselines.tuning`). Writes the runs' records (``docs/tuning/baselines_<protocol>.json``
by default); the gains found are then written into ``baselines.registry`` by hand,
with this file beside them.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

from affenv.util.reporting import jsonable, parse_seeds
from baselines.tuning import SEARCHES, tune

RECORDS = Path(__file__).resolve().parents[1] / "docs" / "tuning"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--variants", nargs="+", default=list(SEARCHES), choices=list(SEARCHES))
    p.add_argument("--protocol", default="v2")
    p.add_argument("--seeds", type=parse_seeds, default=list(range(0, 12)),
                   help="training seeds (below 10000)")
    p.add_argument("--trials", type=int, default=40)
    p.add_argument("--sampler-seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    if any(not 0 <= s < 10_000 for s in args.seeds):
        p.error("--seeds must lie in 0-9999 (held-out seeds start at 10000)")
    if args.trials < 1:
        p.error(f"--trials must be >= 1, got {args.trials}")
    out = args.out or RECORDS / f"baselines_{args.protocol}.json"
    results = {}
    for name in args.variants:
        result = tune(name, args.seeds, args.trials, args.protocol, args.sampler_seed,
                      progress=True)
        results[name] = result
        print(f"{name}: mean log cost {result['objective']:.3f} (untuned "
              f"{result['start_objective']:.3f}), {result['params']}, "
              f"{result['tune_seconds']:.0f} s", flush=True)
    given = sys.argv[1:] if argv is None else argv
    payload = {"command": "python studies/tune_baselines.py " + " ".join(given),
               "machine": f"{platform.processor() or platform.machine()}",
               "results": results}
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(jsonable(payload), indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
