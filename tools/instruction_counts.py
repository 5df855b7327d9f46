"""Instructions per step, counted by valgrind's callgrind: a speed A/B that load cannot move.

Wall-clock medians on a shared 2-core VM move by 5 to 10 % between runs of the same code,
more than the differences a refactor makes. The number of instructions a step executes is
deterministic (``PYTHONHASHSEED=0``, seeded actions), so two trees are compared exactly:

    python tools/instruction_counts.py                       # this tree
    python tools/instruction_counts.py --pythonpath /tmp/old  # another tree (an export)

Each case runs in its own process under ``valgrind --tool=callgrind``; ``zlib.crc32`` calls
mark the measured section (``--dump-before=crc32`` writes one profile part per marker), so
imports, construction and warm-up are not counted. Instructions are not time (cache misses
and branches differ), but for pure-Python code of the same shape they track it closely; quote
them beside wall-clock ratios, not instead. Needs valgrind (``apt install valgrind``) and is
slow (about 50x: some 40 s per case).

Cases (``--cases``): ``random`` (ArmWall-v0 through ``gym.make``, uniform actions of +-1000
N), ``small`` (the same at +-20 N, as ``affenv-bench``'s cases), ``pd`` (PD in closed loop,
``predict`` included), ``human`` (ArmHuman-v0, +-1000 N), ``vector64`` (the native vector
env, 64 envs, per env step), ``residual`` (ArmWallResidual-v0 with AFFTCFIC inside, zero
action, per physics step) and ``residual16`` (its vectorised env, ``gym.make_vec`` with 16
envs, zero action, per physics step of one env: the bench table's residual-vector row).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import zlib
from pathlib import Path

CASES = ("random", "small", "pd", "human", "vector64", "residual", "residual16")
#: (steps counted, steps per unit reported) of each case
_STEPS = {"random": (2000, 2000), "small": (2000, 2000), "pd": (2000, 2000),
          "human": (2000, 2000), "vector64": (40, 40 * 64), "residual": (20, 20 * 20),
          "residual16": (10, 10 * 20 * 16)}


def _workload(case: str) -> None:
    """Run ``case``'s measured section between two ``zlib.crc32`` markers."""
    import gymnasium as gym
    import numpy as np

    import affenv  # noqa: F401

    n, _ = _STEPS[case]
    rng = np.random.default_rng(0)
    if case == "vector64":
        from affenv.envs.vector import ArmVectorEnv

        venv = ArmVectorEnv(64)
        actions = rng.uniform(-1, 1, (n + 5, 64, 2)) * 1000
        venv.reset(seed=0)
        for k in range(5):
            venv.step(actions[k])
        zlib.crc32(b"start")
        for k in range(n):
            venv.step(actions[k + 5])
        zlib.crc32(b"end")
        return
    if case in ("residual", "residual16"):  # zero actions; the vector env's are a batch
        env = (gym.make_vec("affenv/ArmWallResidual-v0", num_envs=16) if case == "residual16"
               else gym.make("affenv/ArmWallResidual-v0").unwrapped)
        env.reset(seed=0)
        zero = np.zeros(env.action_space.shape, np.float32)
        for _ in range(3):
            env.step(zero)
        zlib.crc32(b"start")
        for _ in range(n):
            env.step(zero)
        zlib.crc32(b"end")
        return
    env = gym.make("affenv/ArmHuman-v0" if case == "human" else "affenv/ArmWall-v0")
    scale = 0.02 if case == "small" else 1.0
    actions = (rng.uniform(-1, 1, (n + 200, 2)) * env.action_space.high * scale
               ).astype(np.float32)
    obs, _ = env.reset(seed=0)
    policy = None
    if case == "pd":
        from baselines import PD

        policy = PD.from_env(env)
    for k in range(200):
        obs, *_ = env.step(policy.predict(obs)[0] if policy else actions[k])
    zlib.crc32(b"start")
    for k in range(n):
        obs, *_ = env.step(policy.predict(obs)[0] if policy else actions[k + 200])
    zlib.crc32(b"end")


def count(case: str, pythonpath: str | None) -> float:
    """Instructions per step (per env step; per physics step of one env for the residual
    cases)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        env = {**os.environ, "PYTHONHASHSEED": "0"}
        if pythonpath:
            env["PYTHONPATH"] = pythonpath
        cmd = ["valgrind", "--tool=callgrind", "--dump-before=crc32",
               f"--callgrind-out-file={out}", sys.executable, __file__, "--worker", case]
        proc = subprocess.run(cmd, capture_output=True, text=True, env=env,
                              cwd=pythonpath or None, check=False)
        if proc.returncode != 0:
            raise RuntimeError(f"case {case} failed:\n{proc.stderr[-2000:]}")
        # part 1: up to the start marker; part 2: the measured section
        part = Path(f"{out}.2").read_text().splitlines()
        total = next(int(line.split()[1]) for line in part if line.startswith("summary:"))
    return total / _STEPS[case][1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--pythonpath", default=None,
                        help="measure the tree at this path (its affenv and baselines)")
    parser.add_argument("--worker", choices=CASES, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _workload(args.worker)
        return 0
    for case in args.cases:
        print(f"{case:10s} {count(case, args.pythonpath):12,.0f} instructions per step",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
