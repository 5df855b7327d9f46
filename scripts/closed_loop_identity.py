"""Save closed loops of the baselines in float64 and compare them bit for bit after a change.

For a change that must not move any number (a speed-up), run before the change::

    python scripts/closed_loop_identity.py --save /tmp/before.npz

and after it::

    python scripts/closed_loop_identity.py --compare /tmp/before.npz

Recorded per step: the float32 action, the observation and every diagnostic of ``last``
(float64), for each controller of :data:`baselines.CONTROLLERS` on the default wall (10 s),
AFFTCFIC on the rigid wall (half feed-forward), with the literal ``phi2`` derivative, AFFTCFIC
and AFIC with random initial weights, per-axis gains and an episode restart, the batched
AFFTCFIC and AFIC on 6 native vector envs (3 s, restarts), and the residual env with the zero
action (300 agent steps). ``--compare`` prints every array that differs, its largest
difference and the first step where it does, and exits 1 if any does. About a minute.
(``tests/data/reference_trajectories.npz`` is the tolerance-checked reference of the tests;
this is the stricter, local check.)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401  (registers the environments)
from baselines import AFFTCFIC, AFIC, CONTROLLERS, AFFTCFICConfig, AFICConfig


def _single(data: dict, tag: str, env, ctrl, steps: int, reset_at: tuple[int, ...] = ()) -> None:
    obs, _ = env.reset(seed=0)
    acts, observations, lasts = [], [], {}
    for k in range(steps):
        action, _ = ctrl.predict(obs, episode_start=np.array([k == 0 or k in reset_at]))
        acts.append(action)
        observations.append(obs)
        for key, value in ctrl.last.items():
            lasts.setdefault(key, []).append(np.array(value, dtype=float))
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    data[f"{tag}/act"], data[f"{tag}/obs"] = np.array(acts), np.array(observations)
    for key, values in lasts.items():
        data[f"{tag}/last/{key}"] = np.array(values)


def record() -> dict[str, np.ndarray]:
    """The closed loops listed in the module docstring, ``name -> array``."""
    data: dict[str, np.ndarray] = {}
    rng = np.random.default_rng(5)
    initial = (rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5)))
    for name in CONTROLLERS:
        env = gym.make("affenv/ArmWall-v0")
        _single(data, name, env, CONTROLLERS[name].from_env(env), 10_000)
    env = gym.make("affenv/ArmWall-v0", wall="rigid")
    _single(data, "AFFTCFIC_rigid_ff05", env,
            AFFTCFIC.from_env(env, AFFTCFICConfig(force_feedforward=0.5)), 10_000)
    env = gym.make("affenv/ArmWall-v0")
    _single(data, "AFFTCFIC_phi2", env,
            AFFTCFIC.from_env(env, AFFTCFICConfig(differentiator_output="phi2")), 3000)
    _single(data, "AFFTCFIC_init", env, AFFTCFIC.from_env(env, AFFTCFICConfig(
        initial_weights=initial, k1=(5.0, 7.0), kr=(0.2, 0.0))), 5000, reset_at=(1500,))
    _single(data, "AFIC_init", env, AFIC.from_env(env, AFICConfig(initial_weights=initial)),
            5000, reset_at=(1500,))
    for name, cls in (("AFFTCFIC", AFFTCFIC), ("AFIC", AFIC)):
        envs = gym.make_vec("affenv/ArmWall-v0", num_envs=6)
        ctrl = cls.from_env(envs)
        obs, _ = envs.reset(seed=0)
        acts, lasts = [], {}
        for k in range(3000):
            start = np.zeros(6, dtype=bool)
            start[k % 6] = k % 700 == 699
            action, _ = ctrl.predict(obs, episode_start=start)
            acts.append(action)
            for key, value in ctrl.last.items():
                lasts.setdefault(key, []).append(np.array(value, dtype=float))
            obs, *_ = envs.step(action)
        data[f"batch_{name}/act"] = np.array(acts)
        for key, values in lasts.items():
            data[f"batch_{name}/last/{key}"] = np.array(values)
    env = gym.make("affenv/ArmWallResidual-v0")
    obs, _ = env.reset(seed=0)
    observations, rewards = [obs], []
    for _ in range(300):
        obs, reward, terminated, truncated, _ = env.step(
            np.zeros(env.action_space.shape, dtype=np.float32))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            break
    data["residual/obs"], data["residual/rew"] = np.array(observations), np.array(rewards)
    return data


def compare(saved: dict[str, np.ndarray], fresh: dict[str, np.ndarray]) -> int:
    """Print the differences; the number of arrays that are not identical."""
    bad = 0
    for key in sorted(saved):
        if key not in fresh or saved[key].shape != fresh[key].shape:
            print(f"{key}: missing or of another shape")
            bad += 1
            continue
        if not np.array_equal(saved[key], fresh[key]):
            diff = np.abs(saved[key].astype(float) - fresh[key].astype(float))
            per_step = diff.reshape(len(diff), -1).max(axis=1)
            print(f"{key}: largest difference {diff.max():.3g}, from step "
                  f"{int(np.argmax(per_step > 0))}")
            bad += 1
    print(f"{len(saved) - bad} of {len(saved)} arrays identical")
    return bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--save", type=Path, help="record and write the closed loops here")
    group.add_argument("--compare", type=Path, help="record and compare with this file")
    args = parser.parse_args(argv)
    fresh = record()
    if args.save:
        np.savez_compressed(args.save, **fresh)
        print(f"{len(fresh)} arrays written to {args.save}")
        return 0
    with np.load(args.compare) as saved:
        return 1 if compare(dict(saved), fresh) else 0


if __name__ == "__main__":
    sys.exit(main())
