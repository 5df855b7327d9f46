"""Gymnasium conventions for every registered ID: checkers, types, seeding, pickling,
vector modes, rendering and bad input."""

import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import affenv
from affenv.parts.observation import OBSERVATION_SIZE, unpack_observation

ENV_IDS = affenv.ENV_IDS


def make(env_id, **kwargs):
    return gym.make(env_id, **kwargs)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_gymnasium_check_env(env_id):
    env = make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # unbounded obs / unnormalised action
        gym_check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        sb3_check_env(env.unwrapped, warn=False)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_types_and_info(env_id):
    env = make(env_id)
    obs, info = env.reset(seed=1)
    # Base environments use the 22-float layout; residual ones their own (tests/test_agents.py)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    residual = "Residual" in env_id
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert type(reward) is float and type(terminated) is bool and type(truncated) is bool
    for key in ("q", "qdot", "x", "xdot", "x_r", "xdot_r", "tau_e", "tau", "torque"):
        assert info[key].dtype == np.float64 and info[key].shape == (2,), key
    assert isinstance(info["in_contact"], bool) and isinstance(info["saturated"], bool)
    assert np.isclose(reward, info["reward_tracking"] + info["reward_effort"])
    if not residual:
        assert obs.shape == (OBSERVATION_SIZE,)
        fields = unpack_observation(obs)
        np.testing.assert_allclose(fields.x, info["x"], atol=1e-6)
        np.testing.assert_allclose(fields.q, info["q"], atol=1e-6)


def test_start_state_is_the_paper_cartesian_start():
    env = make("affenv/ArmWall-v0")
    obs, info = env.reset(seed=0)
    np.testing.assert_allclose(info["x"], [0.4, 1.0], atol=1e-12)
    np.testing.assert_allclose(info["xdot"], [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(info["x_d"], [0.5, 0.7], atol=1e-12)
    assert info["q"][1] < 0  # the stated elbow branch


def test_reset_options_set_joint_state():
    env = make("affenv/ArmFree-v0")
    _, info = env.reset(options={"q": [0.5, 1.0], "qdot": [0.2, -0.1]})
    np.testing.assert_allclose(info["q"], [0.5, 1.0], atol=1e-12)
    np.testing.assert_allclose(info["qdot"], [0.2, -0.1], atol=1e-12)
    with pytest.raises(ValueError, match="unknown reset options"):
        env.reset(options={"qq": [0, 0]})


def test_dt_and_frame_skip():
    env = make("affenv/ArmFree-v0", dt=5e-4, frame_skip=4, duration=0.1)
    assert env.unwrapped.dt == pytest.approx(2e-3)
    env.reset(seed=0)
    steps, truncated = 0, False
    while not truncated:
        *_, terminated, truncated, info = env.step(np.zeros(2, np.float32))
        steps += 1
    assert steps == 50 and info["t"] == pytest.approx(0.1)


def test_truncation_after_paper_duration():
    env = make("affenv/ArmFree-v0", frame_skip=100)
    env.reset(seed=0)
    count, truncated = 0, False
    while not truncated:
        *_, truncated, info = env.step(np.zeros(2, np.float32))
        count += 1
    assert count == 100 and info["t"] == pytest.approx(10.0)


def rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, *_ = env.step(a)
        out.append(obs)
    return np.array(out)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_same_actions_bit_identical(env_id):
    actions = np.random.default_rng(3).uniform(-40, 40, size=(1500, 2)).astype(np.float32)
    kwargs = {"start_noise": 0.02}
    a = rollout(make(env_id, **kwargs), actions, seed=7)
    b = rollout(make(env_id, **kwargs), actions, seed=7)
    assert np.array_equal(a, b)
    c = rollout(make(env_id, **kwargs), actions, seed=8)
    assert not np.array_equal(a, c)  # the seed drives the start (and the human)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_pickle_round_trip(env_id):
    env = make(env_id, render_mode="rgb_array").unwrapped
    env.reset(seed=2)
    env.render()
    clone = pickle.loads(pickle.dumps(env))
    # 0.3 simulated seconds, whatever the environment's step; a residual env's action is
    # in [-1, 1], a base env's in newtons.
    n_steps = max(1, round(0.3 / env.dt))
    value = 15.0 if env.action_space.high[0] > 1.0 else 0.3
    actions = np.full((n_steps, 2), value, dtype=np.float32)
    # Pickled at reset, before any contact: the clone replays the original exactly.
    for a in actions:
        o1, r1, *_ = env.step(a)
        o2, r2, *_ = clone.step(a)
    np.testing.assert_array_equal(o1, o2)
    # Mid-run pickles are exact too (rebuilt from the reset and replayed: pymunk does not
    # pickle its solver's warm start).
    clone = pickle.loads(pickle.dumps(env))
    for a in actions:
        o1, *_ = env.step(a)
        o2, *_ = clone.step(a)
    np.testing.assert_array_equal(o1, o2)
    assert clone.render().shape == (500, 500, 3)


@pytest.mark.parametrize("mode", ["sync", "async", "vector_entry_point", None])
def test_make_vec(mode):
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=2, vectorization_mode=mode)
    try:
        obs, info = envs.reset(seed=[0, 1])
        assert obs.shape == (2, OBSERVATION_SIZE) and obs.dtype == np.float32
        for _ in range(20):
            obs, reward, terminated, truncated, info = envs.step(np.zeros((2, 2), np.float32))
        assert reward.shape == (2,) and np.all(np.isfinite(obs))
        np.testing.assert_array_equal(obs[0], obs[1])  # no start noise: same start
    finally:
        envs.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array(env_id):
    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(200):
        env.step(np.array([30.0, 0.0], np.float32))
    frame = env.render()
    assert frame.shape == (500, 500, 3) and frame.dtype == np.uint8
    assert frame.std() > 5 and not np.array_equal(first, frame)
    env.close()


@pytest.mark.parametrize("wall", ["rigid", "compliant"])
def test_render_wall_and_force_arrow_visible(wall):
    from affenv.sim.model import cartesian_dynamics

    env = make("affenv/ArmWall-v0", wall=wall, render_mode="rgb_array", trajectory="fixed_point")
    _, info = env.reset(options={"start_position": (0.75, 0.8)})
    for _ in range(300):  # push into the wall, gravity compensated
        _, _, gravity = cartesian_dynamics(info["q"], info["qdot"], env.unwrapped.arm_params)
        hold_y = 200.0 * (0.8 - info["x"][1]) - 30.0 * info["xdot"][1]
        *_, info = env.step((gravity + [40.0, hold_y]).astype(np.float32))
    assert info["tau_e"][0] > 30.0
    frame = env.render()
    red = (frame[..., 0] > 200) & (frame[..., 1] < 60) & (frame[..., 2] < 60)
    grey = np.all(frame == 120, axis=-1)
    assert red.sum() > 20 and grey.sum() > 1000


def test_render_human_headless():
    env = make("affenv/ArmFree-v0", render_mode="human", duration=0.05)
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))
    assert env.render() is None
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_action_raises_and_leaves_state(env_id, bad):
    env = make(env_id).unwrapped
    env.reset(seed=0)
    env.step(np.array([5.0, 5.0], np.float32))
    # the base envs' values, or the residual envs' observation
    state = env.state_values if hasattr(env, "state_values") else env._observation
    before = np.array(state())
    t_before = env.time
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([bad, 0.0], np.float32))
    np.testing.assert_array_equal(np.array(state()), before)
    assert env.time == t_before


def test_wrong_action_shape_raises():
    env = make("affenv/ArmWall-v0").unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2,\)"):
        env.step(np.zeros(3))


@pytest.mark.parametrize("kwargs, name", [
    ({"dt": 0.0}, "dt"), ({"dt": -1e-3}, "dt"), ({"dt": 0.1}, "dt"),
    ({"frame_skip": 0}, "frame_skip"), ({"wall_x": 2.5}, "wall_x"),
    ({"wall_x": 0.3}, "start_position"), ({"wall": "sponge"}, "wall"),
    ({"wall_stiffness": -5.0, "wall": "compliant"}, "wall_stiffness"),
    ({"wall_damping": -1.0}, "wall_damping"), ({"action_mode": "velocity"}, "action_mode"),
    ({"arm_params": {"link_masses": (-1.0, 1.0)}}, "link_masses"),
    ({"payload_mass": -0.5}, "payload_mass"), ({"max_force": 0.0}, "max_force"),
    ({"torque_limit": float("nan")}, "torque_limit"), ({"duration": -1.0}, "duration"),
    ({"trajectory": "spiral"}, "trajectory"), ({"target_mass": (-1.0, 1.0)}, "mass"),
    ({"render_mode": "ascii"}, "render_mode"), ({"elbow_sign": 0}, "elbow_sign"),
    ({"start_position": (-2.5, 0.0)}, "start_position.*out of reach"),
])
def test_invalid_kwargs_raise_naming_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("affenv/ArmWall-v0", **kwargs)


def test_one_validation_helper_names_the_parameter_its_range_and_unit():
    from affenv.util.validation import check_number, check_range
    from baselines import AFFTCFIC, AFFTCFICConfig

    with pytest.raises(ValueError, match=r"wall_stiffness must be > 0 N/m and finite, got -5"):
        gym.make("affenv/ArmWall-v0", wall="compliant", wall_stiffness=-5.0)
    with pytest.raises(ValueError, match=r"gravity must be >= 0 m/s\^2 and finite"):
        gym.make("affenv/ArmWall-v0", arm_params={"gravity": -9.81})
    with pytest.raises(ValueError, match=r"beta must lie in \(0, 1\], got 1.5"):
        AFFTCFIC(AFFTCFICConfig(beta=1.5), dt=1e-3)
    assert check_range("beta", 1.0, 0.0, 1.0, low_open=True) == 1.0
    with pytest.raises(ValueError, match=r"n must be an integer in \[1, 20\], got 2.0"):
        check_range("n", 2.0, 1, 20, integer=True)
    for bad in ("0.5", True, None, float("nan")):  # no strings, bools or NaN in a range
        with pytest.raises(ValueError, match=r"x must lie in \[0, inf\]"):
            check_range("x", bad, 0.0)
    assert check_number("m", "2.5", positive=True, unit="kg") == 2.5
    with pytest.raises(ValueError, match="m must be a number"):
        check_number("m", "heavy")


def test_free_env_rejects_wall_kwargs():
    with pytest.raises(ValueError, match="wall_x"):
        gym.make("affenv/ArmFree-v0", wall_x=0.7)


def test_divergence_terminates_with_reason_and_finite_observation():
    env = make("affenv/ArmFree-v0", action_mode="joint_torque", torque_limit=1e6)
    env.reset(seed=0)
    terminated = False
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.array([1e6, -1e6], np.float32))
        if terminated:
            break
    assert terminated and info["failure"]
    assert np.all(np.isfinite(obs)) and np.isfinite(reward)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(2, np.float32))


def test_saturation_reported():
    env = make("affenv/ArmWall-v0", torque_limit=5.0)
    env.reset(seed=0)
    *_, info = env.step(np.array([100.0, 100.0], np.float32))
    assert info["saturated"] and np.all(np.abs(info["torque"]) <= 5.0)
    *_, info = env.step(np.array([0.1, 0.1], np.float32))
    assert not info["saturated"]


def test_cartesian_force_is_mapped_with_jacobian_transpose():
    from affenv.sim.model import jacobian

    env = make("affenv/ArmFree-v0")
    _, info = env.reset(seed=0)
    jac = jacobian(info["q"], env.unwrapped.arm_params)
    force = np.array([12.0, -7.0], np.float32)
    *_, info = env.step(force)
    np.testing.assert_allclose(info["torque"], jac.T @ force, rtol=1e-6)
    np.testing.assert_allclose(info["tau"], force, rtol=1e-6)


def test_joint_torque_mode_reports_equivalent_force():
    env = make("affenv/ArmFree-v0", action_mode="joint_torque")
    _, info = env.reset(seed=0)
    q0 = info["q"]
    *_, info = env.step(np.array([3.0, 1.0], np.float32))
    from affenv.sim.model import jacobian

    jac = jacobian(q0, env.unwrapped.arm_params)
    np.testing.assert_allclose(jac.T @ info["tau"], [3.0, 1.0], rtol=1e-6)
