"""Record a broad set of closed loops bit for bit, or compare them with a recording.

A refactoring that must not change behaviour is checked by recording before and comparing
after, on the same machine::

    python tools/closed_loop_snapshot.py --save /tmp/before.npz     # on the old code
    python tools/closed_loop_snapshot.py --compare /tmp/before.npz  # on the new code

Each loop stores, at every step, the observation, reward, termination, truncation and every
numeric ``info`` entry, as float64 (float32 observations are stored exactly). ``--compare``
reports, per loop and signal, whether the arrays are bit-identical (NaN equal to NaN) and
exits 1 if any differs. The loops: every controller on the compliant and the rigid wall;
AFFTCFIC on ArmHuman, on ArmFree and under the ``hard`` scenario (each controller); seeded
random joint torques with ``frame_skip=5``; the native vector env with autoresets (one and
two processes); the residual env in both residual modes, with ``constant_correction`` and
with the zero action. The controllers' inner signals are recorded too: the float32 action
and every diagnostic of ``last`` at every step for AFFTCFIC on the rigid wall with half
feed-forward, with the literal ``phi2`` derivative, AFFTCFIC and AFIC with random initial
weights, per-axis gains and an episode restart, and the batched AFFTCFIC and AFIC on 6
native vector envs with row restarts. About two minutes.
(``tests/data/reference_trajectories.npz`` is the tolerance-checked reference of the tests;
this is the stricter, local check.)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401  (registers the environments)
from baselines import AFFTCFIC, AFIC, CONTROLLERS, AFFTCFICConfig, AFICConfig

Signals = dict[str, np.ndarray]


def _append(rows: dict[str, list], obs: Any, reward: Any, terminated: Any, truncated: Any,
            info: dict[str, Any]) -> None:
    rows.setdefault("obs", []).append(np.asarray(obs, dtype=np.float64))
    rows.setdefault("reward", []).append(np.asarray(reward, dtype=np.float64))
    rows.setdefault("terminated", []).append(np.asarray(terminated, dtype=np.float64))
    rows.setdefault("truncated", []).append(np.asarray(truncated, dtype=np.float64))
    for key, value in sorted(info.items()):
        if key.startswith("_"):
            continue
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            continue
        rows.setdefault(f"info.{key}", []).append(arr)


def _stack(rows: dict[str, list]) -> Signals:
    out = {}
    for key, values in rows.items():
        shapes = {np.shape(v) for v in values}
        if len(shapes) == 1:
            out[key] = np.stack(values)
    return out


def controller_loop(env_id: str, name: str, seed: int = 0, **kwargs: Any) -> Signals:
    """One full episode of controller ``name`` in ``env_id(**kwargs)``."""
    env = gym.make(env_id, **kwargs)
    controller = CONTROLLERS[name].from_env(env)
    obs, info = env.reset(seed=seed)
    rows: dict[str, list] = {}
    _append(rows, obs, 0.0, False, False, info)
    start = np.array([True])
    while True:
        action, _ = controller.predict(obs, episode_start=start)
        start = np.array([False])
        obs, reward, terminated, truncated, info = env.step(action)
        _append(rows, obs, reward, terminated, truncated, info)
        if terminated or truncated:
            break
    env.close()
    return _stack(rows)


def random_loop(env_id: str, steps: int, scale: float, seed: int = 0,
                **kwargs: Any) -> Signals:
    """Seeded uniform random actions in ``[-scale, scale]`` (``scale=0``: the zero action),
    resetting at episode ends."""
    env = gym.make(env_id, **kwargs)
    rng = np.random.default_rng(seed)
    obs, info = env.reset(seed=seed)
    rows: dict[str, list] = {}
    _append(rows, obs, 0.0, False, False, info)
    for k in range(steps):
        action = rng.uniform(-scale, scale, size=env.action_space.shape)
        obs, reward, terminated, truncated, info = env.step(action)
        _append(rows, obs, reward, terminated, truncated, info)
        if terminated or truncated:
            obs, info = env.reset(seed=seed + k + 1)
            _append(rows, obs, 0.0, False, False, info)
    env.close()
    return _stack(rows)


def vector_loop(num_workers: int, steps: int = 700) -> Signals:
    """The native vector env, 3 ArmWall copies of 0.2 s, random forces: autoresets."""
    env = gym.make_vec("affenv/ArmWall-v0", num_envs=3, num_workers=num_workers,
                       duration=0.2, scenario="medium")
    rng = np.random.default_rng(1)
    obs, info = env.reset(seed=5)
    rows: dict[str, list] = {}
    _append(rows, obs, np.zeros(3), np.zeros(3), np.zeros(3), info)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-40, 40, (3, 2)))
        _append(rows, obs, reward, terminated, truncated, info)
    env.close()
    return _stack(rows)


def residual_loop(seed: int = 3, **kwargs: Any) -> Signals:
    """Two episodes of seeded random actions in ArmWallResidual (3 s each)."""
    return random_loop("affenv/ArmWallResidual-v0", steps=300, scale=1.0, seed=seed,
                       duration=3.0, **kwargs)


def _with_last(rows: dict[str, list], ctrl: Any) -> None:
    for key, value in ctrl.last.items():
        rows.setdefault(f"last/{key}", []).append(np.array(value, dtype=float))


def internals_loop(ctrl_of: Callable[[Any], Any], steps: int, reset_at: tuple[int, ...] = (),
                   **env_kwargs: Any) -> Signals:
    """``steps`` steps of ``ctrl_of(env)`` in ArmWall(``**env_kwargs``), seed 0: the
    observation, the float32 action and every diagnostic of the controller's ``last``;
    the controller restarts (``episode_start``) at the steps in ``reset_at``."""
    env = gym.make("affenv/ArmWall-v0", **env_kwargs)
    ctrl = ctrl_of(env)
    obs, _ = env.reset(seed=0)
    rows: dict[str, list] = {}
    for k in range(steps):
        action, _ = ctrl.predict(obs, episode_start=np.array([k == 0 or k in reset_at]))
        rows.setdefault("obs", []).append(np.asarray(obs, dtype=np.float64))
        rows.setdefault("act", []).append(np.asarray(action, dtype=np.float64))
        _with_last(rows, ctrl)
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    env.close()
    return _stack(rows)


def batched_loop(cls: Any, num_envs: int = 6, steps: int = 3000) -> Signals:
    """The batched controller ``cls`` on ``num_envs`` native vector envs, one row
    restarting every 700 steps (in turn): actions and diagnostics."""
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=num_envs)
    ctrl = cls.from_env(envs)
    obs, _ = envs.reset(seed=0)
    rows: dict[str, list] = {}
    for k in range(steps):
        start = np.zeros(num_envs, dtype=bool)
        start[k % num_envs] = k % 700 == 699
        action, _ = ctrl.predict(obs, episode_start=start)
        rows.setdefault("act", []).append(np.asarray(action, dtype=np.float64))
        _with_last(rows, ctrl)
        obs, *_ = envs.step(action)
    envs.close()
    return _stack(rows)


def _internals_loops() -> dict[str, Callable[[], Signals]]:
    rng = np.random.default_rng(5)
    initial = (rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5, 2)), rng.normal(size=(2, 5)))
    return {
        "internals/AFFTCFIC_rigid_ff05": lambda: internals_loop(
            lambda env: AFFTCFIC.from_env(env, AFFTCFICConfig(force_feedforward=0.5)),
            10_000, wall="rigid"),
        "internals/AFFTCFIC_phi2": lambda: internals_loop(
            lambda env: AFFTCFIC.from_env(env, AFFTCFICConfig(differentiator_output="phi2")),
            3000),
        "internals/AFFTCFIC_init_restart": lambda: internals_loop(
            lambda env: AFFTCFIC.from_env(env, AFFTCFICConfig(
                initial_weights=initial, k1=(5.0, 7.0), kr=(0.2, 0.0))), 5000,
            reset_at=(1500,)),
        "internals/AFIC_init_restart": lambda: internals_loop(
            lambda env: AFIC.from_env(env, AFICConfig(initial_weights=initial)), 5000,
            reset_at=(1500,)),
        "internals/batch_AFFTCFIC": lambda: batched_loop(AFFTCFIC),
        "internals/batch_AFIC": lambda: batched_loop(AFIC),
    }


def loops() -> dict[str, Callable[[], Signals]]:
    """Every recorded loop: name -> a function that runs it."""
    out: dict[str, Callable[[], Signals]] = {}
    for name in CONTROLLERS:
        for wall in ("compliant", "rigid"):
            out[f"{name}/{wall}"] = (lambda n=name, w=wall:
                                     controller_loop("affenv/ArmWall-v0", n, wall=w))
        out[f"{name}/hard"] = (lambda n=name: controller_loop(
            "affenv/ArmWall-v0", n, seed=7, scenario="hard"))
    out["AFFTCFIC/human"] = lambda: controller_loop("affenv/ArmHuman-v0", "AFFTCFIC", seed=2)
    out["AFFTCFIC/human_hard"] = lambda: controller_loop("affenv/ArmHuman-v0", "AFFTCFIC",
                                                         seed=4, scenario="hard")
    out["AFFTCFIC/free"] = lambda: controller_loop("affenv/ArmFree-v0", "AFFTCFIC", seed=1)
    out["random/joint_torque_frame_skip"] = lambda: random_loop(
        "affenv/ArmWall-v0", steps=3000, scale=30.0, action_mode="joint_torque",
        frame_skip=5, duration=2.0, scenario="medium")
    out["random/force_saturating"] = lambda: random_loop(
        "affenv/ArmWall-v0", steps=2000, scale=1500.0, max_force=800.0, torque_limit=300.0,
        duration=1.0, wall="rigid")
    out["vector/one_process"] = lambda: vector_loop(1)
    out["vector/two_processes"] = lambda: vector_loop(2)
    out["residual/force"] = lambda: residual_loop(residual="force")
    out["residual/impedance"] = lambda: residual_loop(residual="impedance")
    out["residual/constant_correction"] = lambda: residual_loop(
        residual="force", constant_correction={"kp": (800.0, 900.0), "kd": (40.0, 45.0)})
    out["residual/human_hard"] = lambda: random_loop(
        "affenv/ArmHumanResidual-v0", steps=200, scale=1.0, seed=9, duration=2.0,
        scenario="hard", residual="impedance")
    out["residual/zero_action"] = lambda: random_loop("affenv/ArmWallResidual-v0",
                                                      steps=300, scale=0.0)
    out.update(_internals_loops())
    return out


def record() -> dict[str, np.ndarray]:
    """Run every loop: ``"loop::signal" -> array``."""
    arrays = {}
    for name, run in loops().items():
        for signal, values in run().items():
            arrays[f"{name}::{signal}"] = values
        print(f"  {name}", flush=True)
    return arrays


#: Signals allowed to differ from a recording made before a stated change, with the largest
#: absolute difference allowed over whole episodes (in the signal's unit) and why. Every
#: other signal must be bit-identical.
TOLERANCES = {
    # The FLS sums in plain order (issue 34: numpy's pairwise order and OpenBLAS's fused
    # multiply-adds are no longer reproduced) move the reported Ghat estimate (N) in its
    # last bits; the force it feeds is float32 and came out bit-identical in every loop.
    "last/g_hat": 1e-14,
}


def compare(stored: dict[str, np.ndarray], fresh: dict[str, np.ndarray]) -> int:
    """Print the differences; the number of signals outside their tolerance (bit-identity
    unless :data:`TOLERANCES` names the signal)."""
    bad = within = 0
    for key in sorted(set(stored) | set(fresh)):
        if key not in stored or key not in fresh:
            print(f"MISSING {key} (stored: {key in stored}, fresh: {key in fresh})")
            bad += 1
            continue
        a, b = stored[key], fresh[key]
        if a.shape == b.shape and np.array_equal(a, b, equal_nan=True):
            continue
        if a.shape != b.shape:
            print(f"DIFFERS {key}: shape {a.shape} vs {b.shape}")
            bad += 1
            continue
        diff = float(np.nanmax(np.abs(a - b)))
        tolerance = TOLERANCES.get(key.split("::", 1)[1])
        if tolerance is not None and diff <= tolerance:
            print(f"within  {key}: {diff:.3g} <= {tolerance:g}")
            within += 1
        else:
            print(f"DIFFERS {key}: {diff:.3g}" + ("" if tolerance is None else
                                                   f" > {tolerance:g}"))
            bad += 1
    n_loops = len({k.split("::")[0] for k in stored})
    print(f"{len(stored)} signals of {n_loops} loops compared: "
          f"{len(stored) - within - bad} bit-identical, {within} within their tolerance, "
          f"{bad} outside")
    return bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--save", type=Path, help="record the loops into this .npz")
    mode.add_argument("--compare", type=Path, help="compare fresh loops with this .npz")
    args = parser.parse_args(argv)
    fresh = record()
    if args.save:
        np.savez_compressed(args.save, **fresh)
        print(f"wrote {args.save}: {len(fresh)} signals")
        return 0
    with np.load(args.compare) as data:
        stored = {k: data[k] for k in data.files}
    return 1 if compare(stored, fresh) else 0


if __name__ == "__main__":
    sys.exit(main())
