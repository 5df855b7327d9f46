"""The baselines against the real environment: SB3 evaluate_policy and a short closed loop."""

from __future__ import annotations

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")
affenv = pytest.importorskip("affenv")
pytest.importorskip("affenv.envs")
evaluation = pytest.importorskip("stable_baselines3.common.evaluation")

from baselines import CONTROLLERS, Oracle  # noqa: E402


def _make_env(**kwargs):
    try:
        return gym.make("affenv/ArmWall-v0", **kwargs)
    except gym.error.Error as exc:  # the environment is not registered yet
        pytest.skip(f"affenv/ArmWall-v0 unavailable: {exc}")


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_evaluate_policy_runs(name):
    env = _make_env(duration=0.3)
    ctrl = CONTROLLERS[name].from_env(env)
    assert ctrl.dt == pytest.approx(env.unwrapped.dt)
    np.testing.assert_allclose(ctrl.action_bound, env.action_space.high)
    mean, std = evaluation.evaluate_policy(ctrl, env, n_eval_episodes=2, warn=False)
    assert np.isfinite(mean) and np.isfinite(std)


def test_oracle_tracks_reference_in_free_space():
    env = _make_env(duration=1.5)
    ctrl = Oracle.from_env(env)
    assert ctrl.params == env.unwrapped.arm_params
    obs, info = env.reset(seed=0)
    errors = []
    for _ in range(1500):
        action, _ = ctrl.predict(obs)
        obs, _, term, trunc, info = env.step(action)
        errors.append(np.abs(obs[0:2] - obs[4:6]))
        if term or trunc:
            break
    assert info.get("failure") is None
    assert np.max(errors[-500:]) < 2e-3  # 1 s after the start transient, before the wall
