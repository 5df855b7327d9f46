"""The native vector env returns what gymnasium's SyncVectorEnv returns, faster."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import affenv
from affenv.envs.vector import ArmVectorEnv
from baselines import AFFTCFIC, PD


def _equal_info(a: dict, b: dict, path: str = "info") -> None:
    assert sorted(a) == sorted(b), f"{path}: keys differ: {sorted(set(a) ^ set(b))}"
    for key in a:
        va, vb = a[key], b[key]
        if isinstance(va, dict):
            _equal_info(va, vb, f"{path}[{key!r}]")
            continue
        assert type(va) is type(vb), f"{path}[{key!r}]: {type(va)} vs {type(vb)}"
        assert va.dtype == vb.dtype and va.shape == vb.shape, f"{path}[{key!r}]"
        mask = a.get(f"_{key}") if not key.startswith("_") else None
        if mask is not None and va.dtype != object:
            # Rows outside the mask are unspecified; SyncVectorEnv leaves zeros there.
            np.testing.assert_array_equal(va[mask], vb[mask], err_msg=f"{path}[{key!r}]")
        else:
            assert [repr(v) for v in va] == [repr(v) for v in vb], f"{path}[{key!r}]"


def _rollout(envs, controller, steps: int, seed: int):
    obs, info = envs.reset(seed=seed)
    out = [(obs, info)]
    controller.reset()
    for _ in range(steps):
        action, _ = controller.predict(obs)
        obs, reward, terminated, truncated, info = envs.step(action)
        out.append((obs, reward, terminated, truncated, info))
    return out


@pytest.mark.parametrize("env_id,kwargs", [
    ("affenv/ArmWall-v0", {}),
    ("affenv/ArmWall-v0", {"scenario": "hard", "wall": "rigid"}),
    ("affenv/ArmHuman-v0", {"frame_skip": 2}),
    ("affenv/ArmFree-v0", {"action_mode": "joint_torque", "max_force": 50.0}),
])
def test_vector_env_equals_sync_vector_env(env_id, kwargs):
    """Same observations, rewards, flags and info (keys, masks, values) through autoresets."""
    kwargs = dict(kwargs, duration=0.05)  # 50 steps: several autoresets in 120 steps
    native = gym.make_vec(env_id, num_envs=3, **kwargs)
    sync = gym.make_vec(env_id, num_envs=3, vectorization_mode="sync", **kwargs)
    assert isinstance(native.unwrapped, ArmVectorEnv)
    controller = PD.from_env(gym.make(env_id, **kwargs))
    if kwargs.get("action_mode") == "joint_torque":
        controller = _ConstantTorque()
    a = _rollout(native, controller, 120, seed=5)
    b = _rollout(sync, controller, 120, seed=5)
    _equal_info(a[0][1], b[0][1])
    np.testing.assert_array_equal(a[0][0], b[0][0])
    resets = 0
    for step_a, step_b in zip(a[1:], b[1:], strict=True):
        for x, y in zip(step_a[:4], step_b[:4], strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape
            np.testing.assert_array_equal(x, y)
        _equal_info(step_a[4], step_b[4])
        resets += int(np.sum(step_a[4].get("_scenario", np.zeros(3, dtype=bool))))
    assert resets >= 6  # the autoreset path was exercised
    native.close()
    sync.close()


class _ConstantTorque:
    def reset(self) -> None:
        pass

    def predict(self, obs):
        return np.tile(np.float32([3.0, -1.0]), (len(obs), 1)), None


def test_vector_env_failure_matches_sync():
    """A diverging sub-environment ends with the same reason and observation as in sync."""
    kwargs = {"action_mode": "joint_torque", "torque_limit": 1e4, "duration": 0.2}
    native = gym.make_vec("affenv/ArmFree-v0", num_envs=2, **kwargs)
    sync = gym.make_vec("affenv/ArmFree-v0", num_envs=2, vectorization_mode="sync", **kwargs)
    actions = np.float32([[0.0, 0.0], [5e3, -5e3]])
    for envs in (native, sync):
        envs.reset(seed=0)
    for _ in range(60):
        out_a = native.step(actions)
        out_b = sync.step(actions)
        for x, y in zip(out_a[:4], out_b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        _equal_info(out_a[4], out_b[4])
        if out_a[2][1]:
            assert "joint speed" in out_a[4]["failure"][1]
            break
    else:
        pytest.fail("the pushed arm never diverged")


def test_vector_env_reset_mask_and_seeds():
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=3, start_noise=0.05)
    obs, _ = envs.reset(seed=[1, 2, 3])
    again, info = envs.reset(seed=[None, 2, None],
                             options={"reset_mask": np.array([False, True, False])})
    np.testing.assert_array_equal(obs, again)
    assert info["_x"].tolist() == [False, True, False]
    single = gym.make("affenv/ArmWall-v0", start_noise=0.05)
    np.testing.assert_array_equal(single.reset(seed=2)[0], obs[1])
    with pytest.raises(ValueError, match="reset_mask"):
        envs.reset(options={"reset_mask": np.zeros(3, dtype=bool)})
    with pytest.raises(ValueError, match="actions must have shape"):
        envs.step(np.zeros((2, 2)))


def test_vector_env_bad_arguments():
    with pytest.raises(ValueError, match="num_envs"):
        ArmVectorEnv(0)
    with pytest.raises(ValueError, match="num_workers"):
        ArmVectorEnv(2, num_workers=3)
    with pytest.raises(ValueError, match="wall_x"):
        ArmVectorEnv(2, wall_x=5.0)
    from agents.residual_env import ArmWallResidualEnv

    with pytest.raises(ValueError, match="env_class"):
        ArmVectorEnv(2, env_class=ArmWallResidualEnv)


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_vector_env_workers_match_one_process():
    """Two worker processes give the same results as one process (same seeds per env)."""
    kwargs = {"duration": 0.03, "scenario": "medium"}
    one = affenv.envs.vector.ArmVectorEnv(4, **kwargs)
    two = affenv.envs.vector.ArmVectorEnv(4, num_workers=2, **kwargs)
    try:
        controller = AFFTCFIC(dt=1e-3, action_bound=np.full(2, 1000.0))
        a = _rollout(one, controller, 70, seed=11)
        b = _rollout(two, controller, 70, seed=11)
        _equal_info(a[0][1], b[0][1])
        for step_a, step_b in zip(a[1:], b[1:], strict=True):
            for x, y in zip(step_a[:4], step_b[:4], strict=True):
                np.testing.assert_array_equal(x, y)
            _equal_info(step_a[4], step_b[4])
    finally:
        one.close()
        two.close()


def test_vector_env_render_rgb_array():
    """Frames (with the x_d and x_r traces) equal the single environment's."""
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=2, render_mode="rgb_array")
    single = gym.make("affenv/ArmWall-v0", render_mode="rgb_array")
    envs.reset(seed=0)
    single.reset(seed=0)
    action = np.float32([5.0, 20.0])
    for _ in range(300):
        envs.step(np.tile(action, (2, 1)))
        single.step(action)
    frames = envs.render()
    assert len(frames) == 2 and frames[0].ndim == 3 and frames[0].dtype == np.uint8
    np.testing.assert_array_equal(frames[1], single.render())
    assert len(envs.unwrapped.envs[0].traces[0]) == len(single.unwrapped.traces[0]) > 10
    envs.close()


def test_vector_env_float64_actions_and_masked_reset_match_sync():
    """Actions reach the sub-environments as given (float64 too); reset_mask as in Sync."""
    native = gym.make_vec("affenv/ArmWall-v0", num_envs=3, start_noise=0.05)
    sync = gym.make_vec("affenv/ArmWall-v0", num_envs=3, vectorization_mode="sync",
                        start_noise=0.05)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-30.0, 30.0, size=(40, 3, 2))  # float64
    mask = np.array([True, False, True])
    for envs in (native, sync):
        envs.reset(seed=[4, 5, 6])
    for k, action in enumerate(actions):
        if k == 20:
            a = native.reset(seed=[7, None, 8], options={"reset_mask": mask.copy()})
            b = sync.reset(seed=[7, None, 8], options={"reset_mask": mask.copy()})
            np.testing.assert_array_equal(a[0], b[0])
            _equal_info(a[1], b[1])
        out_a, out_b = native.step(action), sync.step(action)
        for x, y in zip(out_a[:4], out_b[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        _equal_info(out_a[4], out_b[4])


def test_vector_env_call_get_set_attr():
    envs = ArmVectorEnv(3, num_workers=2, duration=2.0)
    try:
        assert envs.get_attr("duration") == (2.0, 2.0, 2.0)
        envs.set_attr("duration", [1.0, 2.0, 3.0])
        assert envs.call("config")[2]["duration"] == 3.0
        assert envs.call("_start_joint_angles", (0.4, 1.0))[1] == envs.envs[0]._start_q
        with pytest.raises(ValueError, match="set_attr"):
            envs.set_attr("duration", [1.0])
    finally:
        envs.close()


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_vector_env_errors_keep_workers_in_step():
    """A bad action is refused before any env steps; a worker's error reaches the caller and
    the next step still gets its own results."""
    envs = ArmVectorEnv(4, num_workers=2)
    reference = ArmVectorEnv(4)
    try:
        envs.reset(seed=0)
        reference.reset(seed=0)
        bad = np.zeros((4, 2))
        bad[3, 0] = np.nan
        with pytest.raises(ValueError, match=r"rows \[3\]"):
            envs.step(bad)
        with pytest.raises(AttributeError):
            envs.call("no_such_attribute")
        a, b = envs.step(np.ones((4, 2))), reference.step(np.ones((4, 2)))
        np.testing.assert_array_equal(a[0], b[0])
        assert a[4]["t"].tolist() == [1e-3] * 4
    finally:
        envs.close()
        reference.close()
    envs.close()  # twice is fine
    with pytest.raises(ValueError, match="wall_x"):
        ArmVectorEnv(2, num_workers=2, wall_x=5.0)


def test_vector_env_non_finite_reward_keeps_the_observation():
    """A step whose state is finite but whose reward overflows terminates with that state."""
    kwargs = {"effort_weight": 1e306, "max_force": 1e4}
    native = gym.make_vec("affenv/ArmWall-v0", num_envs=2, **kwargs)
    sync = gym.make_vec("affenv/ArmWall-v0", num_envs=2, vectorization_mode="sync", **kwargs)
    action = np.full((2, 2), 5e3, dtype=np.float32)
    native.reset(seed=0)
    sync.reset(seed=0)
    a, b = native.step(action), sync.step(action)
    for x, y in zip(a[:4], b[:4], strict=True):
        np.testing.assert_array_equal(x, y)
    _equal_info(a[4], b[4])
    assert a[2].all() and a[4]["failure"][0] == "non-finite reward"
    assert not np.array_equal(a[0][0, 2:4], np.zeros(2))  # the new state, not the reset one


class _FailsInWorkers(affenv.envs.ArmWallEnv):
    """Builds in the main process, raises in a worker process."""

    def __init__(self, **kwargs):
        import multiprocessing

        if multiprocessing.parent_process() is not None:
            raise KeyError("boom in worker")
        super().__init__(**kwargs)


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_vector_env_worker_errors_at_construction_and_after_close():
    with pytest.raises(KeyError, match="boom in worker"):
        ArmVectorEnv(2, env_class=_FailsInWorkers, num_workers=2)
    import multiprocessing

    assert not multiprocessing.active_children()
    envs = ArmVectorEnv(2, num_workers=2)
    envs.set_attr("my_function", lambda t: 2 * t)  # needs cloudpickle to reach the worker
    assert envs.call("my_function", 1.0) == (2.0, 2.0)
    envs.close()
    with pytest.raises(RuntimeError, match="closed"):
        envs.step(np.zeros((2, 2)))
    single = ArmVectorEnv(2)
    single.close()
    with pytest.raises(RuntimeError, match="closed"):
        single.reset()


def _random_rollouts_equal(kwargs: dict, env_id: str, steps: int, scale: float,
                           seed: int = 11) -> tuple[int, int]:
    """The batched native vector env and SyncVectorEnv on the same random actions: every
    output equal, bit for bit, and the sub-environments' generators in the same state at the
    end; returns (autoresets, failures) seen."""
    native = gym.make_vec(env_id, num_envs=4, batched=True, **kwargs)
    sync = gym.make_vec(env_id, num_envs=4, vectorization_mode="sync", **kwargs)
    assert native.unwrapped.batched
    rng = np.random.default_rng(seed)
    a, b = native.reset(seed=seed), sync.reset(seed=seed)
    np.testing.assert_array_equal(a[0], b[0])
    _equal_info(a[1], b[1])
    resets = failures = 0
    for _ in range(steps):
        action = (scale * rng.uniform(-1, 1, size=(4, 2))).astype(np.float32)
        a, b = native.step(action), sync.step(action)
        for x, y in zip(a[:4], b[:4], strict=True):
            assert x.dtype == y.dtype and x.shape == y.shape
            np.testing.assert_array_equal(x, y)
        _equal_info(a[4], b[4])
        resets += int(np.sum(a[4].get("_scenario", np.zeros(4, dtype=bool))))
        failures += int(np.sum(a[2]))
    states = [g.bit_generator.state for g in native.unwrapped.get_attr("np_random")]
    assert states == [g.bit_generator.state for g in sync.get_attr("np_random")]
    native.close()
    sync.close()
    return resets, failures


@pytest.mark.parametrize("env_id,kwargs", [
    ("affenv/ArmWall-v0", {"scenario": "hard"}),
    ("affenv/ArmWall-v0", {"scenario": "train", "frame_skip": 3, "trajectory": "figure_eight"}),
    ("affenv/ArmHuman-v0", {"scenario": "hard", "frame_skip": 2}),
    ("affenv/ArmFree-v0", {"scenario": "medium", "trajectory": "fixed_point"}),
])
def test_batched_vector_env_equals_sync_through_autoresets(env_id, kwargs):
    """One pymunk space for all arms, compiled kernels around it: the same numbers as the
    single envs stepped one by one, sensor noise and delays, input delays, torque limits and
    the human's pushes included, through autoresets (the sensors' noise is drawn ahead and
    given back to each generator at the reset: its state is checked)."""
    resets, _ = _random_rollouts_equal(dict(kwargs, duration=0.12), env_id, steps=160,
                                       scale=300.0)
    assert resets >= 4


def test_batched_vector_env_failures_leave_the_other_arms_alone():
    """Arms that diverge (torques far beyond the joints' speed limit) fail as in sync and are
    parked; the others, in the same pymunk space, go on unchanged, through the failed
    arms' autoresets."""
    kwargs = {"action_mode": "joint_torque", "torque_limit": 5e3, "duration": 0.3}
    resets, failures = _random_rollouts_equal(kwargs, "affenv/ArmFree-v0", steps=320,
                                              scale=5e3)
    assert failures >= 2 and resets >= failures


def test_batched_vector_env_chosen_where_it_applies():
    assert gym.make_vec("affenv/ArmWall-v0", num_envs=2).unwrapped.batched
    assert gym.make_vec("affenv/ArmFree-v0", num_envs=2).unwrapped.batched
    for kwargs in ({"wall": "rigid"}, {"render_mode": "rgb_array"},
                   {"trajectory": lambda t: ((0.5, 0.5), (0.0, 0.0), (0.0, 0.0))}):
        envs = gym.make_vec("affenv/ArmWall-v0", num_envs=2, **kwargs)
        assert not envs.unwrapped.batched, kwargs
        with pytest.raises(ValueError, match="batched=True"):
            gym.make_vec("affenv/ArmWall-v0", num_envs=2, batched=True, **kwargs)
    assert not gym.make_vec("affenv/ArmWall-v0", num_envs=2, batched=False).unwrapped.batched
    with pytest.raises(ValueError, match="batched must be"):
        gym.make_vec("affenv/ArmWall-v0", num_envs=2, batched="yes")


def test_batched_vector_env_set_attr_reaches_the_kernels():
    """A weight set between steps changes the next reward, as in SyncVectorEnv."""
    native = gym.make_vec("affenv/ArmWall-v0", num_envs=2)
    sync = gym.make_vec("affenv/ArmWall-v0", num_envs=2, vectorization_mode="sync")
    action = np.full((2, 2), 20.0, dtype=np.float32)
    for envs in (native, sync):
        envs.reset(seed=1)
        envs.step(action)
        envs.unwrapped.set_attr("effort_weight", [1.0, 2.0]) if envs is native else \
            envs.set_attr("effort_weight", [1.0, 2.0])
    a, b = native.step(action), sync.step(action)
    np.testing.assert_array_equal(a[1], b[1])
    assert a[4]["reward_effort"][1] == 2 * a[4]["reward_effort"][0] != 0.0
