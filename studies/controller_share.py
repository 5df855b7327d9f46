"""How much of each workload of issue 12's table is the controller, and how much the env.

Times, in one process and alternating (median of ``--repeats``), per env step:

- the closed loop: AFFTCFIC's ``predict`` on recorded observations, the ``gym.make`` step of
  ArmWall-v0 alone, and the two together;
- the residual env (``gym.make("affenv/ArmWallResidual-v0")``, zero action) with AFFTCFIC
  inside and with ``base=None`` (no controller), per physics step;
- 64 envs of the native vector env: the batched ``predict`` on recorded ``(64, 22)``
  observations and the vector ``step`` alone.

Run: ``python studies/controller_share.py`` (about a minute).
"""

from __future__ import annotations

import argparse
import statistics
import time

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401  (registers the environments)
from baselines import AFFTCFIC


def _per_call(func, calls: int) -> float:
    t0 = time.perf_counter()
    func()
    return (time.perf_counter() - t0) / calls * 1e6


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=5000, help="env steps per repeat")
    args = parser.parse_args(argv)
    steps = args.steps
    env = gym.make("affenv/ArmWall-v0")
    ctrl = AFFTCFIC.from_env(env)
    obs, _ = env.reset(seed=0)
    observations, actions = [], []
    for _ in range(steps):
        action, _ = ctrl.predict(obs)
        observations.append(obs)
        actions.append(action)
        obs, *_ = env.step(action)

    def predict_only() -> None:
        ctrl.reset()
        for o in observations:
            ctrl.predict(o)

    def step_only() -> None:
        env.reset(seed=0)
        for a in actions:
            env.step(a)

    def closed_loop() -> None:
        o, _ = env.reset(seed=0)
        ctrl.reset()
        for _ in range(steps):
            a, _ = ctrl.predict(o)
            o, *_ = env.step(a)

    residual = {base: gym.make("affenv/ArmWallResidual-v0", base=base)
                for base in ("AFFTCFIC", None)}
    zero = np.zeros(2, dtype=np.float32)

    def residual_run(base):
        def run() -> None:
            e = residual[base]
            e.reset(seed=0)
            for _ in range(steps // e.unwrapped.n_inner):
                e.step(zero)
        return run

    n_envs, vsteps = 64, max(10, steps // 25)
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=n_envs)
    batch = AFFTCFIC.from_env(envs)
    vobs, _ = envs.reset(seed=0)
    vobservations, vactions = [], []
    for _ in range(vsteps):
        action, _ = batch.predict(vobs)
        vobservations.append(vobs)
        vactions.append(action)
        vobs, *_ = envs.step(action)

    def batch_predict() -> None:
        batch.reset()
        for o in vobservations:
            batch.predict(o)

    def vector_step() -> None:
        envs.reset(seed=0)
        for a in vactions:
            envs.step(a)

    cases = {
        "closed loop: AFFTCFIC predict (one env)": (predict_only, steps),
        "closed loop: ArmWall-v0 gym.make step": (step_only, steps),
        "closed loop: both": (closed_loop, steps),
        "residual env, AFFTCFIC inside, per physics step": (residual_run("AFFTCFIC"), steps),
        "residual env, base=None, per physics step": (residual_run(None), steps),
        "native 64 envs: batched predict, per vector step": (batch_predict, vsteps),
        "native 64 envs: vector step, per vector step": (vector_step, vsteps),
    }
    times: dict[str, list[float]] = {name: [] for name in cases}
    for func, _ in cases.values():
        func()  # warm-up
    for _ in range(args.repeats):
        for name, (func, calls) in cases.items():
            times[name].append(_per_call(func, calls))
    for name, values in times.items():
        print(f"{name}: {statistics.median(values):.1f} us "
              f"(repeats {', '.join(f'{v:.1f}' for v in values)})")


if __name__ == "__main__":
    main()
