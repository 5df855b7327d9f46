"""A gymnasium vector env as a stable-baselines3 ``VecEnv``.

SB3's off-policy and on-policy algorithms step a ``VecEnv``: same-step autoreset (a done
row's observation is already its next episode's, the last one in
``info["terminal_observation"]``), a list of per-env ``info`` dicts with
``info["TimeLimit.truncated"]``, float32 rewards. :class:`GymnasiumVecEnv` gives that from a
gymnasium vector env with next-step autoreset and ``options["reset_mask"]`` (the
vectorised residual env, :mod:`agents.residual_vector`), resetting the done rows right
after their last step, as SB3's ``DummyVecEnv`` resets its envs; it also adds the
``info["episode"]`` statistics of SB3's ``Monitor`` (return, length, wall time), which
``make_vec_env`` wraps every env in. So an agent trained on it sees what it would see on
``make_vec_env`` of the single envs (a test trains both and compares the weights).

SB3 has no adapter of its own for gymnasium's vector envs (its ``VecEnv`` predates them),
hence this one.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv


class GymnasiumVecEnv(VecEnv):
    """``venv`` (a gymnasium ``VectorEnv``, next-step autoreset) as an SB3 ``VecEnv``."""

    def __init__(self, venv: Any) -> None:
        self.venv = venv
        super().__init__(venv.num_envs, venv.single_observation_space,
                         venv.single_action_space)
        n = venv.num_envs
        self._actions: np.ndarray | None = None
        self._returns = np.zeros(n)
        self._lengths = np.zeros(n, dtype=np.int64)
        self._start = time.time()

    def reset(self) -> np.ndarray:
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        options = self._options[0] if self._options and self._options[0] else None
        obs, info = self.venv.reset(seed=seeds, options=options)
        self.reset_infos = _rows(info, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        self._returns[:] = 0.0
        self._lengths[:] = 0
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = actions

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        obs, rewards, terminated, truncated, info = self.venv.step(self._actions)
        self._returns += rewards  # in float64, as Monitor sums them
        rewards = rewards.astype(np.float32)  # DummyVecEnv's reward buffer is float32
        dones = terminated | truncated
        infos = _rows(info, self.num_envs)
        self._lengths += 1
        for i in np.flatnonzero(dones).tolist():
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            infos[i]["terminal_observation"] = obs[i].copy()
            infos[i]["episode"] = {"r": round(float(self._returns[i]), 6),
                                   "l": int(self._lengths[i]),
                                   "t": round(time.time() - self._start, 6)}
            self._returns[i], self._lengths[i] = 0.0, 0
        for i in np.flatnonzero(~dones).tolist():
            infos[i]["TimeLimit.truncated"] = False
        if dones.any():
            reset_obs, reset_info = self.venv.reset(options={"reset_mask": dones})
            obs = obs.copy()
            obs[dones] = reset_obs[dones]
            for i, row in enumerate(_rows(reset_info, self.num_envs)):
                if dones[i]:
                    self.reset_infos[i] = row
        return obs, rewards, dones, infos

    def close(self) -> None:
        self.venv.close()

    def _indices(self, indices: Any) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        values = self.venv.get_attr(attr_name)
        return [values[i] for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        raise NotImplementedError("set_attr: the batch holds each episode's state; set the "
                                  "attribute through the env's constructor kwargs")

    def env_method(self, method_name: str, *method_args: Any, indices: Any = None,
                   **method_kwargs: Any) -> list[Any]:
        values = self.venv.call(method_name, *method_args, **method_kwargs)
        return [values[i] for i in self._indices(indices)]

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        return [False for _ in self._indices(indices)]


def _rows(info: dict[str, Any], n: int) -> list[dict[str, Any]]:
    """A gymnasium vector info (arrays with ``_key`` masks) as one dict per row."""
    rows: list[dict[str, Any]] = [{} for _ in range(n)]
    for key, value in info.items():
        if key.startswith("_"):
            continue
        mask = info.get(f"_{key}")
        nested = _rows(value, n) if isinstance(value, dict) else None
        for i in range(n):
            if mask is None or mask[i]:
                rows[i][key] = nested[i] if nested is not None else value[i]
    return rows
