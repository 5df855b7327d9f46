"""Issue 34: what one arm costs on each path, single and batched (why the single envs keep
their own loop over the shared parts instead of being one row of the batched code).

    python studies/one_row_paths.py --repeats 5 --steps 2000

Each pair is timed in alternation, repeat by repeat, in this one process, and the medians
are printed with their ratio (batched path / single path). Three pairs, each for one arm:

- the world: :class:`affenv.sim.world.ArmWorld` against
  :class:`affenv.sim.batch_world.BatchArmWorld` with one arm (a physics step and the joint
  state read after it; compliant wall);
- the arm env: ``affenv/ArmWall-v0``'s ``step`` (random actions) against
  :class:`affenv.envs.batched.BatchedGroup` of one env (``advance``: no observation or
  ``info`` built, so the batched side is favoured);
- the residual env: ``affenv/ArmWallResidual-v0`` (impedance correction, ``train``
  scenarios) against :class:`agents.residual_vector.ArmResidualVectorEnv` with one row, on
  the batched world and on the per-env group (:class:`affenv.envs.groups.EnvGroup`).
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401  (registers the IDs)
from affenv.envs.batched import BatchedGroup
from affenv.envs.groups import EnvGroup
from affenv.sim.batch_world import BatchArmWorld
from affenv.sim.model import ArmParameters
from affenv.sim.world import ArmWorld, WallParameters
from agents.residual_vector import ArmResidualVectorEnv


def _timed(step: Callable[[int], None], steps: int) -> float:
    start = time.perf_counter()
    for k in range(steps):
        step(k)
    return (time.perf_counter() - start) / steps * 1e6


def world_pair() -> dict[str, Callable[[int], None]]:
    params, wall = ArmParameters(), WallParameters(model="compliant")
    single = ArmWorld(params, wall, 1e-3)
    single.set_joint_state((0.3, 1.2), (0.0, 0.0))
    batch = BatchArmWorld([params], [wall], 1e-3)
    batch.set_arm(0, params, wall, (0.3, 1.2), (0.0, 0.0))
    tip, tips, torques = (0.5, 0.7, 0.0, 0.0), np.array([[0.5, 0.7, 0.0, 0.0]]), np.ones((1, 2))

    def one(k: int) -> None:
        single.step(1.0, 1.0, None, tip)
        single.joint_state()

    def batched(k: int) -> None:
        batch.step(torques, tips)
        batch.joint_state()

    return {"ArmWorld": one, "BatchArmWorld, 1 arm": batched}


def env_pair(steps: int) -> dict[str, Callable[[int], None]]:
    env = gym.make("affenv/ArmWall-v0").unwrapped
    env.reset(seed=0)
    group = BatchedGroup([gym.make("affenv/ArmWall-v0").unwrapped])
    group.reset([0], None, None)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 2)) * env.action_space.high
    active = np.ones(1, dtype=bool)

    def one(k: int) -> None:
        _, _, terminated, truncated, _ = env.step(actions[k].astype(np.float32))
        if terminated or truncated:
            env.reset()

    def batched(k: int) -> None:
        batch = group.advance(actions[k][None], active)
        if batch.terminations[0] or batch.truncations[0]:
            group.reset([None], None, None)

    return {"ArmWall-v0 step": one, "BatchedGroup, 1 env": batched}


def residual_pair(steps: int) -> dict[str, Callable[[int], None]]:
    kwargs = {"residual": "impedance", "scenario": "train"}
    single = gym.make("affenv/ArmWallResidual-v0", **kwargs).unwrapped
    on_world = ArmResidualVectorEnv(1, task="wall", **kwargs)
    on_group = ArmResidualVectorEnv(1, task="wall", **kwargs)
    on_group.group = EnvGroup([env.inner for env in on_group.envs])
    for env in (single, on_world, on_group):
        env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, 6)).astype(np.float32)

    def one(k: int) -> None:
        _, _, terminated, truncated, _ = single.step(actions[k])
        if terminated or truncated:
            single.reset()

    return {"ArmWallResidual-v0 step": one,
            "vectorised, 1 row, batched world": lambda k: on_world.step(actions[k][None]),
            "vectorised, 1 row, EnvGroup": lambda k: on_group.step(actions[k][None])}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=2000, help="steps per repeat (the "
                        "residual env's: a tenth, each is 20 physics steps)")
    args = parser.parse_args()
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}; "
          f"medians of {args.repeats} alternating repeats")
    for pairs, steps, unit in ((world_pair(), args.steps, "us per physics step"),
                               (env_pair(args.steps), args.steps, "us per env step"),
                               (residual_pair(args.steps // 10), args.steps // 10,
                                "us per agent step")):
        times: dict[str, list[float]] = {name: [] for name in pairs}
        for step in pairs.values():
            _timed(step, max(steps // 10, 5))  # warm up (and compile)
        for _ in range(args.repeats):
            for name, step in pairs.items():
                times[name].append(_timed(step, steps))
        medians = {name: statistics.median(t) for name, t in times.items()}
        first = next(iter(medians.values()))
        for name, value in medians.items():
            print(f"  {name:38s} {value:9.1f} {unit}  ({value / first:.2f}x)")


if __name__ == "__main__":
    main()
