"""The vectorised residual env returns what SyncVectorEnv of residual envs returns."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import affenv  # noqa: F401
from agents.residual_env import ArmResidualEnv
from agents.residual_vector import ArmResidualVectorEnv
from baselines.afftcfic import AFFTCFICConfig


def _equal_info(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b), sorted(set(a) ^ set(b))
    for key, vb in b.items():
        va = a[key]
        if isinstance(vb, dict):
            _equal_info(va, vb)
            continue
        assert type(va) is type(vb) and va.dtype == vb.dtype and va.shape == vb.shape, key
        mask = b.get(f"_{key}") if not key.startswith("_") else None
        if vb.dtype == object:
            assert [repr(v) for v in va] == [repr(v) for v in vb], key
        else:
            rows = mask if mask is not None else slice(None)
            np.testing.assert_array_equal(va[rows], vb[rows], err_msg=key)


def _compare(env_id: str, kwargs: dict, steps: int, scale: float = 1.0,
             envs: tuple | None = None) -> tuple[int, int]:
    """Random actions on both (or on the pair ``envs``, native and sync); every output bit
    for bit; (resets, failures) seen."""
    n = 3
    if envs is None:
        envs = (gym.make_vec(env_id, num_envs=n, **kwargs),
                gym.make_vec(env_id, num_envs=n, vectorization_mode="sync", **kwargs))
    native, sync = envs
    assert isinstance(native.unwrapped, ArmResidualVectorEnv)
    a, b = native.reset(seed=7), sync.reset(seed=7)
    np.testing.assert_array_equal(a[0], b[0])
    _equal_info(a[1], b[1])
    rng = np.random.default_rng(1)
    resets = failures = 0
    size = native.single_action_space.shape[0]
    for _ in range(steps):
        action = (scale * rng.uniform(-1, 1, size=(n, size))).astype(np.float32)
        a, b = native.step(action), sync.step(action)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape
            np.testing.assert_array_equal(x, y)
        _equal_info(a[4], b[4])
        resets += int(np.sum(b[4].get("_scenario", np.zeros(n, dtype=bool))))
        failures += int(np.sum(b[2]))
    native.close()
    sync.close()
    return resets, failures


@pytest.mark.parametrize("env_id,kwargs", [
    ("affenv/ArmWallResidual-v0", {"scenario": "hard"}),
    ("affenv/ArmWallResidual-v0", {"residual": "impedance", "scenario": "train"}),
    ("affenv/ArmWallResidual-v0", {"constant_correction": {"kp": (1500.0, 1500.0)},
                                   "residual_scale": 1.0, "scenario": "medium"}),
    ("affenv/ArmHumanResidual-v0", {"scenario": "hard", "residual": "impedance",
                                    "observe_history": 3}),
    ("affenv/ArmWallResidual-v0", {"base": None, "residual_scale": 1.0}),
])
def test_vectorised_residual_env_equals_sync(env_id, kwargs):
    """One batched world and one batched AFFTCFIC: the single envs' numbers through
    autoresets (0.2 s episodes: 10 agent steps)."""
    resets, _ = _compare(env_id, dict(kwargs, duration=0.2), steps=25)
    assert resets >= 3


def test_a_mixture_of_tasks_in_one_batch_equals_each_tasks_single_env():
    """``task=("wall", "human")``: the sub-environments alternate the tasks (wall, human,
    wall), one batched world and one batched AFFTCFIC step both, and each row returns its
    own task's single env's numbers through autoresets."""
    kwargs = {"residual": "impedance", "scenario": "train", "duration": 0.2,
              "observe_history": 2}
    native = ArmResidualVectorEnv(3, task=("wall", "human"), **kwargs)
    assert native.tasks == ("wall", "human", "wall")
    sync = gym.vector.SyncVectorEnv(
        [lambda t=t: ArmResidualEnv(task=t, **kwargs) for t in native.tasks])
    resets, _ = _compare("", {}, steps=25, envs=(native, sync))
    assert resets >= 3
    with pytest.raises(ValueError, match="non-empty"):
        ArmResidualVectorEnv(2, task=())


def test_vectorised_residual_env_failures_equal_sync():
    """Plant failures (a 5 kN residual from scratch) and base failures (an adaptation gain
    that makes AFFTCFIC diverge) end the same rows at the same steps with the same
    reasons; the other rows, in the same world and the same batched controller, go on."""
    _, plant = _compare("affenv/ArmWallResidual-v0",
                        {"base": None, "force_bound": 5000.0, "residual_scale": 1.0,
                         "max_force": 5000.0, "duration": 0.3}, steps=30)
    _, base = _compare("affenv/ArmWallResidual-v0",
                       {"base_config": AFFTCFICConfig(gamma=1e8), "force_bound": 3000.0,
                        "residual_scale": 1.0, "max_force": 5000.0, "duration": 0.3},
                       steps=30)
    assert plant >= 2 and base >= 2


def test_vectorised_residual_env_scope():
    with pytest.raises(ValueError, match="render"):
        gym.make_vec("affenv/ArmWallResidual-v0", num_envs=2, render_mode="rgb_array")
    with pytest.raises(ValueError, match="rigid.*vectorization_mode='sync'"):
        gym.make_vec("affenv/ArmWallResidual-v0", num_envs=2, wall="rigid")
    with pytest.raises(ValueError, match="compiled law"):
        gym.make_vec("affenv/ArmWallResidual-v0", num_envs=2, base="PD")
    envs = gym.make_vec("affenv/ArmWallResidual-v0", num_envs=2)
    envs.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        envs.step(np.zeros((3, 2)))
    with pytest.raises(ValueError, match=r"rows \[1\]"):
        envs.step(np.array([[0.0, 0.0], [np.nan, 0.0]]))


def test_per_env_schedule_keeps_or_sets_the_updates_per_agent_step():
    from agents.train import load_hyperparams, per_env_schedule

    hp = load_hyperparams("td3", "agents/hyperparams/td3_impedance.yaml")  # 4 and 4
    def schedule(n_envs, ratio=None):
        algorithm = per_env_schedule(hp, n_envs, ratio)["algorithm"]
        return algorithm["train_freq"], algorithm["gradient_steps"]

    assert [schedule(1), schedule(2), schedule(4), schedule(8)] == [(4, 4), (2, 4), (1, 4),
                                                                    (1, 8)]
    assert [schedule(4, 0.5), schedule(1, 0.5), schedule(2, 0.25)] == [(1, 2), (4, 2), (2, 1)]
    assert schedule(10, 0.1) == (1, 1)  # a decimal ratio, not its binary float
    with pytest.raises(ValueError, match="whole number"):
        schedule(3, 0.5)
    with pytest.raises(ValueError, match="update_ratio must be > 0"):
        schedule(4, 0.0)


def test_training_on_the_vectorised_env_equals_training_on_make_vec_env():
    """TD3 on GymnasiumVecEnv(vectorised residual env) and on SB3's make_vec_env of the
    single envs (DummyVecEnv + Monitor), same seeds: the same transitions, so the same
    weights after learning through several autoresets."""
    import torch
    from stable_baselines3.common.env_util import make_vec_env

    from agents.sb3_vec import GymnasiumVecEnv
    from agents.train import ENV_ID, load_hyperparams, make_model, per_env_schedule

    torch.set_num_threads(1)
    kwargs = {"duration": 0.2, "scenario": "train", "residual": "impedance"}
    hp = per_env_schedule(load_hyperparams("td3", "agents/hyperparams/td3_impedance.yaml"), 2)
    hp["algorithm"].update(learning_starts=20, batch_size=16, buffer_size=1000,
                           policy_kwargs={"net_arch": [8, 8]})
    assert (hp["algorithm"]["train_freq"], hp["algorithm"]["gradient_steps"]) == (2, 4)
    weights = []
    for env in (make_vec_env(ENV_ID, n_envs=2, seed=3, env_kwargs=kwargs),
                GymnasiumVecEnv(gym.make_vec(ENV_ID, num_envs=2, **kwargs))):
        env.seed(3)
        model = make_model("td3", env, hp, seed=3)
        model.learn(total_timesteps=60)
        weights.append([p.detach().clone() for p in model.policy.parameters()])
        env.close()
    for a, b in zip(*weights, strict=True):
        assert torch.equal(a, b)
