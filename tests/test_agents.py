"""Residual RL: the residual map, the agents' initialisation and warm-up, save/load,
seeding, the training CLI (fast), and a slow learning test with a negative control."""

import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from affenv.envs.arm_wall import ArmWallEnv
from affenv.envs.rollout import run_episode
from agents.algorithms import (
    ResidualCrossQ,
    ResidualPPO,
    ResidualSAC,
    ResidualTD3,
    ZeroInitCrossQPolicy,
    ZeroInitSACPolicy,
)
from agents.evaluation import (
    TEST_SEEDS,
    TRAIN_SEED_LIMIT,
    VALIDATION_SEEDS,
    base_kwargs_of,
    evaluate_on_seeds,
    paired_comparison,
    rollout_cost,
    run_scored_episode,
)
from agents.policies import ConstantPolicy, ZeroPolicy
from agents.residual_env import ArmResidualEnv, ImpedanceCorrection
from baselines import CONTROLLERS

torch.set_num_threads(1)
SHORT = {"duration": 1.0}


def run_residual(env, policy, seed=None):
    obs, _ = env.reset(seed=seed)
    rewards = []
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(rewards), info


def inner_seed(seed):
    """The seed the residual env passes to its base env's reset (no scenario draw)."""
    rng, _ = seeding.np_random(seed)
    return int(rng.integers(2**31 - 1))


# ------------------------------------------------------------------ the residual map
@pytest.mark.parametrize("env_id, base_cls, base", [
    ("affenv/ArmWallResidual-v0", ArmWallEnv, "AFFTCFIC"),
    ("affenv/ArmWallResidual-v0", ArmWallEnv, "PD"),
    ("affenv/ArmHumanResidual-v0", None, "AFFTCFIC"),
])
def test_zero_residual_reproduces_base_bit_for_bit(env_id, base_cls, base):
    kwargs = {"duration": 2.0, "start_noise": 0.02}
    env = gym.make(env_id, record=True, base=base, **kwargs)
    run_residual(env, ZeroPolicy(), seed=5)
    ours = env.unwrapped.physics_rollout()
    if base_cls is None:
        from affenv.envs.arm_human import ArmHumanEnv as base_cls
    plain = base_cls(**kwargs)
    ref = run_episode(plain, CONTROLLERS[base].from_env(plain), seed=inner_seed(5))
    assert len(ref.t) == len(ours.t) == 2001
    for key in ("x", "xdot", "x_r", "tau_e", "tau", "torque", "q", "qdot"):
        assert np.array_equal(ours[key], ref[key]), key
    assert np.array_equal(ours.t, ref.t)


def test_zero_residual_identity_under_a_scenario_preset():
    kwargs = {"duration": 1.0, "scenario": "hard"}
    env = gym.make("affenv/ArmWallResidual-v0", record=True, **kwargs)
    run_residual(env, ZeroPolicy(), seed=3)
    plain = ArmWallEnv(**kwargs)
    ref = run_episode(plain, CONTROLLERS["AFFTCFIC"].from_env(plain), seed=inner_seed(3))
    assert np.array_equal(env.unwrapped.physics_rollout()["x"], ref["x"])
    assert env.unwrapped.inner.scenario.payload_mass > 0  # the preset was drawn


def test_residual_is_scaled_held_and_added():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, residual_scale=0.2,
                   force_bound=50.0, **SHORT)
    a = np.array([0.5, -0.25], np.float32)
    run_residual(env, ConstantPolicy(a), seed=0)
    r = env.unwrapped.physics_rollout()
    expected = a.astype(float) * 0.2 * 50.0
    np.testing.assert_array_equal(r.diagnostics["residual"], np.tile(expected, (1000, 1)))
    # no saturation here: the applied force is base + residual, exactly
    np.testing.assert_array_equal(r["tau"][1:], r.diagnostics["base_command"] + expected)


def test_each_agent_step_reports_its_peak_contact_force():
    """info["peak_contact_force"]: the largest true |tau_e| (N) of the agent step's physics
    steps, what training-time safety counts."""
    env = gym.make("affenv/ArmWallResidual-v0", record=True, scenario="hard", duration=2.0)
    env.reset(seed=3)
    peaks, done = [], False
    while not done:
        *_, terminated, truncated, info = env.step(np.ones(2, dtype=np.float32))
        peaks.append(info["peak_contact_force"])
        done = terminated or truncated
    tau_e = env.unwrapped.physics_rollout()["tau_e"][1:]
    n = env.unwrapped.n_inner
    expected = np.hypot(tau_e[:, 0], tau_e[:, 1])[: len(peaks) * n].reshape(-1, n).max(axis=1)
    np.testing.assert_allclose(peaks, expected, rtol=1e-15)
    assert max(peaks) > 0


def test_residual_held_between_agent_steps_and_agent_rate():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, agent_dt=0.01, **SHORT)
    assert env.unwrapped.n_inner == 10 and env.unwrapped.episode_steps == 100
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(100):
        *_, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    assert truncated
    res = env.unwrapped.physics_rollout().diagnostics["residual"].reshape(100, 10, 2)
    assert np.all(res == res[:, :1])  # constant within each agent step
    assert not np.all(res[1:, 0] == res[:-1, 0])
    with pytest.raises(ValueError, match="multiple"):
        gym.make("affenv/ArmWallResidual-v0", agent_dt=0.0125)


def test_action_and_sum_are_clipped():
    # max_force 15 N: the base command (gravity, impact) and the residual exceed it.
    env = gym.make("affenv/ArmWallResidual-v0", record=True, max_force=15.0,
                   residual_scale=0.3, force_bound=100.0, **SHORT)
    run_residual(env, ConstantPolicy([3.0, -7.0]), seed=0)  # clipped to (1, -1)
    r = env.unwrapped.physics_rollout()
    np.testing.assert_array_equal(r.diagnostics["residual"][0] + r.diagnostics["base_command"][0],
                                  r["tau"][1])  # residual reported as applied - base
    applied = r["tau"][1:]
    assert np.max(np.abs(applied)) <= 15.0
    raw = r.diagnostics["base_command"] + np.array([30.0, -30.0])
    np.testing.assert_array_equal(applied, np.clip(raw, -15.0, 15.0))
    assert np.any(np.abs(raw) > 15.0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))


def test_info_cost_is_the_evaluation_cost_and_reward_its_clipped_negative():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, duration=3.0)
    m = run_scored_episode(env, ZeroPolicy(), seed=0)
    cost = rollout_cost(env.unwrapped.physics_rollout(), env.unwrapped)
    assert m["cost"] == pytest.approx(cost["cost_tracking"] + cost["cost_force"], rel=1e-9)
    assert m["residual_share"] == 0.0 and m["cost_force"] > 0  # contact from t = 2.1 s
    # the start offset costs far more than cost_clip per physics step: the reward is
    # clipped there, the evaluation cost is not
    env1 = gym.make("affenv/ArmWallResidual-v0", cost_clip=5.0, **SHORT)
    env1.reset(seed=0)
    _, reward, *_, info = env1.step(np.zeros(2, np.float32))
    assert info["cost"] > 5.0 and -5.0 <= reward < 0
    assert info["cost"] == pytest.approx(info["cost_tracking"] + info["cost_force"])
    # a constant residual pays its size penalty on top
    env2 = gym.make("affenv/ArmWallResidual-v0", record=True, residual_weight=0.5,
                    change_weight=0.0, **SHORT)
    rewards, info = run_residual(env2, ConstantPolicy([0.2, 0.0]), seed=0)
    assert info["reward_effort"] == pytest.approx(-0.5 * 0.04)
    assert rewards[-1] == pytest.approx(info["reward_tracking"] + info["reward_effort"])
    assert info["cost"] == pytest.approx(info["cost_tracking"] + info["cost_force"] + 0.02)


def test_base_only_is_the_base_whatever_the_action():
    ref = gym.make("affenv/ArmWallResidual-v0", record=True, duration=2.0, scenario="medium")
    run_residual(ref, ZeroPolicy(), seed=4)
    for residual, action in (("force", [0.7, -0.3]), ("impedance", [0.5] * 6)):
        env = gym.make("affenv/ArmWallResidual-v0", record=True, duration=2.0,
                       scenario="medium", residual=residual, base_only=True)
        rewards, info = run_residual(env, ConstantPolicy(action), seed=4)
        a, b = env.unwrapped.physics_rollout(), ref.unwrapped.physics_rollout()
        assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["tau"], b["tau"])
        assert np.all(a.diagnostics["residual"] == 0) and info["reward_effort"] == 0
        assert run_scored_episode(env, ConstantPolicy(action), seed=4)["cost"] == \
            run_scored_episode(ref, ZeroPolicy(), seed=4)["cost"]


def test_impedance_correction_at_the_physics_rate():
    imp = ImpedanceCorrection(kp=(1500.0, 600.0), kd=(40.0, 60.0), feedforward=(2.0, -1.0),
                              kp_span=1000.0, kd_span=50.0, feedforward_span=10.0,
                              correction_bound=25.0)
    a = np.array([0.2, -0.8, 0.5, -1.0, -0.5, 0.1], np.float32)
    kp, kd, ff = imp.gains(a.astype(float))
    np.testing.assert_allclose(kp, [1700.0, 0.0], atol=1e-4)  # clipped at zero
    np.testing.assert_allclose(kd, [65.0, 10.0])
    np.testing.assert_allclose(ff, [-3.0, 0.0], atol=1e-6)
    zero = ImpedanceCorrection().gains(np.zeros(6))
    assert [z.tolist() for z in zero] == [[1000.0, 1000.0], [50.0, 50.0], [0.0, 0.0]]
    env = gym.make("affenv/ArmWallResidual-v0", record=True, residual="impedance",
                   impedance=imp, duration=3.0)
    assert env.action_space.shape == (6,)
    run_residual(env, ConstantPolicy(a), seed=0)
    r = env.unwrapped.physics_rollout()
    # the correction of physics step k uses the state observed (float32) after step k - 1
    def seen(key):
        return r[key][:-1].astype(np.float32).astype(float)

    expected = kp * (seen("x_r") - seen("x")) + kd * (seen("xdot_r") - seen("xdot")) + ff
    expected = np.clip(expected, -25.0, 25.0)
    np.testing.assert_allclose(r.diagnostics["residual"], expected, rtol=1e-12, atol=1e-12)
    assert np.any(np.abs(expected) == 25.0)  # the bound was reached
    mid = r.diagnostics["residual"][1000:1020, 0]  # one agent step, unsaturated
    assert np.all(np.abs(mid) < 25.0) and len(np.unique(mid)) == 20  # per physics step
    with pytest.raises(ValueError, match="kp must"):
        ImpedanceCorrection(kp=(-10.0, 1.0))


def test_each_action_space_says_what_an_action_means():
    """The action-space classes: the correction per physics step (N), the effort terms'
    vector and what info reports, for a state with x_r - x = (0.01, 0.05) m and
    xdot_r - xdot = (0.1, 0) m/s; the residual env picks the class its kwargs name."""
    from affenv.parts.observation import FIELD_SLICES, OBSERVATION_SIZE
    from agents.action_spaces import (
        ForceOnConstantGains,
        ForceResidual,
        ImpedanceGains,
        NoCorrection,
    )
    from agents.residual_env import ResidualSettings

    obs = np.zeros(OBSERVATION_SIZE)
    obs[FIELD_SLICES["x"]] = (0.5, 0.6)
    obs[FIELD_SLICES["x_r"]] = (0.51, 0.65)
    obs[FIELD_SLICES["xdot_r"]] = (0.1, 0.0)
    a = np.array([0.5, -1.0])

    step = ForceResidual(bound=30.0).begin(a)
    assert step.correction(obs).tolist() == [15.0, -30.0]
    assert step.correction(obs).tolist() == [15.0, -30.0]  # held
    assert step.effort(2).tolist() == a.tolist()

    gains = ImpedanceCorrection(kp=(100.0, 200.0), kd=(10.0, 20.0), feedforward=(1.0, -1.0),
                                correction_bound=5.0)
    space = ImpedanceGains(gains)
    assert space.size == 6 and space.pulls_to_centre
    step = space.begin(np.zeros(6))
    # x: 100 * 0.01 + 10 * 0.1 + 1 = 3 N; y: 200 * 0.05 - 1 = 9 N, clipped to 5 N
    np.testing.assert_allclose(step.correction(obs), [3.0, 5.0])
    np.testing.assert_allclose(step.correction(obs), [3.0, 5.0])
    np.testing.assert_allclose(step.effort(2), [0.6, 1.0])
    info = step.info(2, np.zeros(2))
    np.testing.assert_allclose(info["residual"], [3.0, 5.0])
    assert info["kp"].tolist() == [100.0, 200.0]

    on_gains = ForceOnConstantGains(gains, bound=30.0)
    assert on_gains.size == 2 and on_gains.effort_size == 4
    step = on_gains.begin(a)
    np.testing.assert_allclose(step.correction(obs), [18.0, -25.0])
    np.testing.assert_allclose(step.effort(1), [0.6, 1.0, 0.5, -1.0])
    np.testing.assert_allclose(step.info(1, np.zeros(2))["residual"], [18.0, -25.0])

    step = NoCorrection(6).begin(np.ones(6))
    assert step.correction(obs).tolist() == [0.0, 0.0] and step.effort(1).tolist() == [0, 0]

    for kwargs, kind in (({}, ForceResidual), ({"residual": "impedance"}, ImpedanceGains),
                         ({"constant_correction": {"kp": [1.0, 1.0]}}, ForceOnConstantGains),
                         ({"residual": "impedance", "base_only": True}, NoCorrection)):
        env = gym.make("affenv/ArmWallResidual-v0", **kwargs).unwrapped
        assert isinstance(env.actions, kind), kwargs
        assert env.action_space.shape == (env.actions.size,)
    assert gym.make("affenv/ArmWallResidual-v0").unwrapped.actions.bound == 30.0
    with pytest.raises(ValueError, match="deflection_scale"):
        ResidualSettings(deflection_scale=0.0)


def test_force_on_constant_gains_zero_action_is_the_constant_reference():
    imp = {"kp": [1500.0, 900.0], "kd": [20.0, 60.0], "feedforward": [3.0, -2.0]}
    kwargs = {"record": True, "duration": 2.0, "scenario": "medium"}
    ref = gym.make("affenv/ArmWallResidual-v0", residual="impedance", impedance=imp, **kwargs)
    env = gym.make("affenv/ArmWallResidual-v0", residual="force", residual_scale=1.0,
                   constant_correction=imp, **kwargs)
    assert env.action_space.shape == (2,)
    assert run_scored_episode(env, ZeroPolicy(), seed=3)["cost"] == \
        run_scored_episode(ref, ZeroPolicy(6), seed=3)["cost"]
    a, b = env.unwrapped.physics_rollout(), ref.unwrapped.physics_rollout()
    assert np.array_equal(a["x"], b["x"]) and np.array_equal(a["tau"], b["tau"])
    # a learned force rides on top of the correction (nominal plant: the observed state is
    # the true one), and base_only removes both
    env = gym.make("affenv/ArmWallResidual-v0", residual="force", residual_scale=1.0,
                   constant_correction=imp, record=True, duration=2.0)
    run_residual(env, ConstantPolicy([0.5, -0.25]), seed=3)
    r = env.unwrapped.physics_rollout()
    seen = {key: r[key][:-1].astype(np.float32).astype(float)
            for key in ("x", "x_r", "xdot", "xdot_r")}
    correction = np.clip(np.multiply(imp["kp"], seen["x_r"] - seen["x"])
                         + np.multiply(imp["kd"], seen["xdot_r"] - seen["xdot"])
                         + imp["feedforward"], -30.0, 30.0)
    wanted = correction + [50.0, -25.0]
    free = np.abs(r.diagnostics["base_command"] + wanted) < env.unwrapped.max_force  # unclipped
    assert free.mean() > 0.5
    np.testing.assert_allclose(r.diagnostics["residual"][free], wanted[free], atol=1e-9)
    alone = gym.make("affenv/ArmWallResidual-v0", residual="force", base_only=True,
                     constant_correction=imp, **kwargs)
    run_residual(alone, ConstantPolicy([0.5, -0.25]), seed=3)
    assert np.all(alone.unwrapped.physics_rollout().diagnostics["residual"] == 0)
    with pytest.raises(ValueError, match="constant_correction needs residual='force'"):
        gym.make("affenv/ArmWallResidual-v0", residual="impedance", constant_correction=imp)
    with pytest.raises(ValueError, match="constant_correction needs a base"):
        gym.make("affenv/ArmWallResidual-v0", base=None, constant_correction=imp)


def test_observation_layout_scales_and_ablation():
    env = gym.make("affenv/ArmWallResidual-v0", residual="impedance", duration=3.0)
    obs, info = env.reset(seed=0)
    names = env.unwrapped.observation_names()
    assert obs.shape == (len(names),) == env.observation_space.shape == (31,)
    assert obs.dtype == np.float32 and env.observation_space.contains(obs)
    o = dict(zip(names, obs.tolist(), strict=True))
    assert o["e_x"] == pytest.approx((info["x"][0] - info["x_r"][0]) / 0.02, abs=1e-4)
    assert o["base_y"] == pytest.approx(info["base_command"][1] / 100.0, abs=1e-6)
    assert (o["sin_t"], o["cos_t"], o["t_fraction"]) == (0.0, 1.0, 0.0)
    while not info["in_contact"]:  # into contact (from about t = 2.1 s)
        obs, _, _, _, info = env.step(np.zeros(6, np.float32))
    o = dict(zip(names, obs.tolist(), strict=True))
    assert o["tau_e_x"] == pytest.approx(info["tau_e"][0] / 40.0, rel=1e-5) != 0
    state = env.unwrapped.controller.internal_state()
    assert o["g_hat_y"] == pytest.approx(state["g_hat"][0, 1], rel=1e-5) != 0
    assert o["xi1_x"] == pytest.approx(state["xi1"][0, 0] / 0.01, rel=1e-5)
    assert o["t_fraction"] == pytest.approx(info["t"] / 3.0, rel=1e-6) and info["t"] > 2
    assert np.all(np.abs(obs) <= 10.0)
    small = gym.make("affenv/ArmWallResidual-v0", observe_base_command=False,
                     observe_base_state=False, observe_phase=False, **SHORT)
    assert small.reset(seed=0)[0].shape == (14,)  # 12 state entries + the previous action
    pd = gym.make("affenv/ArmWallResidual-v0", base="PD", **SHORT)  # PD has no state
    assert pd.reset(seed=0)[0].shape == (19,)


def test_observed_history_holds_the_previous_agent_steps_force_and_velocity():
    """``observe_history=3``: lag j holds the force reading and velocity entries (the same
    scales as the present's) of the observation j agent steps back; at an episode's start
    every lag holds the start's."""
    env = gym.make("affenv/ArmWallResidual-v0", residual="impedance", observe_history=3,
                   scenario="hard", **SHORT)
    names = env.unwrapped.observation_names()
    first = names.index("tau_e_x_lag1")
    assert names[first:first + 4] == ("tau_e_x_lag1", "tau_e_y_lag1", "xdot_x_lag1",
                                      "xdot_y_lag1")
    assert names[first + 11] == "xdot_y_lag3" and names[first + 12] == "prev_action_0"
    assert len(names) == len(set(names)) == 12 + 3 + 2 + 8 + 12 + 6
    present = ("tau_e_x", "tau_e_y", "xdot_x", "xdot_y")

    def entries(obs, lag=0):
        o = dict(zip(names, obs.tolist(), strict=True))
        return [o[name if lag == 0 else f"{name}_lag{lag}"] for name in present]

    obs, _ = env.reset(seed=3)
    seen = [obs]
    assert all(entries(obs, lag) == entries(obs) for lag in (1, 2, 3))
    rng = np.random.default_rng(0)
    moved = False
    for _ in range(8):
        obs, *_ = env.step(rng.uniform(-1, 1, 6).astype(np.float32))
        seen.insert(0, obs)
        for lag in (1, 2, 3):
            assert entries(obs, lag) == entries(seen[min(lag, len(seen) - 1)])
        moved |= entries(obs, 1) != entries(obs, 2)
    assert moved
    with pytest.raises(ValueError, match=r"observe_history must be an integer in \[0, 50\]"):
        gym.make("affenv/ArmWallResidual-v0", observe_history=-1)
    with pytest.raises(ValueError, match="observe_history"):
        gym.make("affenv/ArmWallResidual-v0", observe_history=2.5)


def test_no_base_means_the_action_is_the_command():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, base=None, residual_scale=1.0,
                   **SHORT)
    run_residual(env, ConstantPolicy([0.1, 0.3]), seed=0)
    r = env.unwrapped.physics_rollout()
    np.testing.assert_array_equal(r.diagnostics["base_command"], 0.0)
    expected = np.float32([0.1, 0.3]).astype(float) * 100.0
    np.testing.assert_array_equal(r["tau"][1:], np.tile(expected, (1000, 1)))


def test_failure_terminates_with_penalty_larger_than_any_remaining_cost():
    env = gym.make("affenv/ArmWallResidual-v0", base=None, residual_scale=500.0,
                   max_force=1e5, torque_limit=1e5, duration=2.0)
    rewards, info = run_residual(env, ConstantPolicy([1.0, -1.0]), seed=0)
    assert "joint speed" in info["failure"] and len(rewards) == 1
    # every agent step of the episode at the largest cost: training reward and evaluation
    assert rewards[-1] <= -50.0 * 100 and info["cost"] >= 100.0 * 100
    with pytest.raises(RuntimeError, match="failed"):
        env.step(np.zeros(2, np.float32))


def test_invalid_kwargs_raise():
    for kwargs, match in [({"frame_skip": 2}, "frame_skip"), ({"base": "nope"}, "base"),
                          ({"scenarios": "x"}, "scenario="), ({"residual_scale": 0}, "residual"),
                          ({"residual": "torque"}, "residual"), ({"cost_clip": 0}, "cost_clip"),
                          ({"scenario": "impossible"}, "scenario"),
                          ({"impedance": {"correction_bound": -1}}, "correction_bound")]:
        with pytest.raises(ValueError, match=match):
            gym.make("affenv/ArmWallResidual-v0", **kwargs)


def test_pickle_mid_run_clone_stays_close():
    env = gym.make("affenv/ArmWallResidual-v0").unwrapped
    env.reset(seed=2)
    for _ in range(100):
        env.step(np.array([0.3, 0.1], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(15):  # 0.3 s, as the base env's pickle test
        o1, *_ = env.step(np.array([0.3, 0.1], np.float32))
        o2, *_ = clone.step(np.array([0.3, 0.1], np.float32))
    np.testing.assert_allclose(o1, o2, atol=1e-3)


# ------------------------------------------------------------------ scenarios
def test_training_distribution_is_drawn_from_the_seed():
    env = gym.make("affenv/ArmWallResidual-v0", scenario="train", **SHORT)
    draws = [env.reset(seed=s)[1]["scenario"] for s in (10_000, 10_000, 10_001)]
    assert draws[0] == draws[1] != draws[2]
    inner = env.unwrapped.inner
    assert inner.plant_params.payload_mass == draws[2]["payload_mass"]
    assert inner.scenario.wall_stiffness == draws[2]["wall_stiffness"]
    # the mixture meets every graded preset: torque limits of medium (<= 400) and hard
    limits = [env.reset(seed=s)[1]["scenario"]["torque_limit"] for s in range(40)]
    assert {None} < set(limits) | {None} and max(x or 0 for x in limits) > 200
    nominal = gym.make("affenv/ArmWallResidual-v0", scenario="nominal", **SHORT)
    _, info = nominal.reset(seed=1)
    assert info["scenario"]["payload_mass"] == 0 and info["scenario"]["wall_x"] is None


@pytest.mark.parametrize("bad", [{"payload_mass": -1}, {"nonexistent": 1},
                                 {"wall_stiffness": -100}])
def test_rejected_pinned_scenario_is_rejected_every_time(bad):
    """Issue 10, item 1: the second reset with the same bad scenario used to be accepted."""
    env = gym.make("affenv/ArmWallResidual-v0", **SHORT).unwrapped
    env.reset(seed=0)
    for _ in range(2):
        with pytest.raises(ValueError, match="scenario"):
            env.reset(seed=0, options={"scenario": bad})
    _, info = env.reset(seed=0)
    assert info["scenario"]["payload_mass"] == 0 and env.inner.plant_params.payload_mass == 0


def test_residual_reset_takes_the_base_envs_scenario_options():
    env = gym.make("affenv/ArmWallResidual-v0", **SHORT).unwrapped
    _, info = env.reset(seed=0, options={"scenario": {"sensor_delay": 0.002,
                                                      "payload_mass": 0.5}})
    assert info["scenario"]["sensor_delay"] == 0.002
    assert env.inner.plant_params.payload_mass == 0.5
    with pytest.raises(ValueError, match="options\\['scenario'\\]"):
        env.reset(seed=0, options={"scenario": "hard"})
    with pytest.raises(ValueError, match="complex|real"):
        env.step(np.array([1j, 0.0]))
    with pytest.raises(ValueError, match="real numbers"):
        env.step(["a", "b"])


def test_held_out_seeds_are_disjoint_from_training():
    assert min(TEST_SEEDS) >= TRAIN_SEED_LIMIT and min(VALIDATION_SEEDS) >= TRAIN_SEED_LIMIT
    assert not set(TEST_SEEDS) & set(VALIDATION_SEEDS)
    from agents.train import train

    with pytest.raises(ValueError, match="below"):
        train("sac", seed=TRAIN_SEED_LIMIT, final_eval=False)
    # round 3 selects models on 50 or more validation seeds; asking for more than there are
    # is an error naming the setting, never a silent cut
    assert len(VALIDATION_SEEDS) >= 50
    from agents.train import load_hyperparams

    hp = load_hyperparams("ppo")
    hp["run"]["n_eval_episodes"] = len(VALIDATION_SEEDS) + 1
    with pytest.raises(ValueError, match=r"n_eval_episodes must be an integer in \[1, 100\]"):
        train("ppo", hyperparams=hp, final_eval=False)


def test_validation_callback_scores_the_evaluation_cost_on_fixed_seeds(tmp_path):
    from agents.callbacks import ValidationCostCallback, episode_cost

    env = gym.make("affenv/ArmWallResidual-v0", scenario="train", **SHORT)
    model = short_sac(learning_starts=20)
    callback = ValidationCostCallback(env, [20_000, 20_001], eval_freq=40,
                                      log_path=tmp_path / "eval", best_model_save_path=tmp_path)
    model.learn(40, callback=callback)
    evals = np.load(tmp_path / "eval" / "evaluations.npz")
    assert evals["timesteps"].tolist() == [0, 40]  # the start, then every eval_freq calls
    # the logged start is the zero action's summed evaluation cost on those seeds
    zero = [episode_cost(env, ZeroPolicy(), s)[0] for s in (20_000, 20_001)]
    np.testing.assert_allclose(-evals["results"][0], zero)
    assert (tmp_path / "best_model.zip").exists()


def test_validation_side_by_side_gives_each_episodes_own_cost():
    """The validation's episodes run side by side in the vectorised residual env, the
    policy asked row by row: every seed's summed cost bit-equal to its single episode's
    (an untrained SAC's nonzero actions, the ``hard`` preset)."""
    from agents.callbacks import episode_cost, validation_costs

    env = gym.make("affenv/ArmWallResidual-v0", scenario="hard", duration=0.4)
    model = short_sac(learning_starts=20)
    seeds = [20_000, 20_001, 20_002]
    alone = [episode_cost(env, model, s)[0] for s in seeds]
    assert validation_costs(env, model, seeds) == alone
    assert validation_costs(env, model, seeds) == alone  # the kept vector env, again
    assert len(set(alone)) == 3 and all(c > 0 for c in alone)
    unmade = ArmResidualEnv(scenario="hard", duration=0.4)  # not made by gym.make: no spec
    assert validation_costs(unmade, model, seeds) == [episode_cost(unmade, model, s)[0]
                                                      for s in seeds]


@pytest.mark.slow  # a short training run; no mutation is killed only here
def test_asynchronous_validation_matches_the_synchronous_one(tmp_path):
    from agents.callbacks import ValidationCostCallback

    out = {}
    for mode in ("sync", "async"):
        env = gym.make("affenv/ArmWallResidual-v0", scenario="train", duration=0.4)
        model = short_sac(learning_starts=20)
        callback = ValidationCostCallback(env, [20_000, 20_001], eval_freq=30,
                                          log_path=tmp_path / mode / "eval",
                                          best_model_save_path=tmp_path / mode,
                                          asynchronous=mode == "async")
        model.learn(100, callback=callback)
        best = ResidualSAC.load(tmp_path / mode / "best_model.zip", device="cpu")
        out[mode] = (np.load(tmp_path / mode / "eval" / "evaluations.npz"),
                     model.policy.state_dict(), best.policy.state_dict())
    (sync_evals, sync_last, sync_best), (async_evals, async_last, async_best) = out.values()
    assert sync_evals["timesteps"].tolist() == [0, 30, 60, 90] == \
        async_evals["timesteps"].tolist()
    assert np.array_equal(sync_evals["results"], async_evals["results"])
    assert len(np.unique(sync_evals["results"][:, 0])) > 1  # the policy did change
    for key in sync_last:  # validation did not disturb training, and picked the same model
        assert torch.equal(sync_last[key], async_last[key])
        assert torch.equal(sync_best[key], async_best[key])
    assert not (tmp_path / "async" / "snapshots").exists()
    with pytest.raises(ValueError, match="env.spec"):
        ValidationCostCallback(ArmResidualEnv(), [1], 10, tmp_path, tmp_path,
                               asynchronous=True)


# ------------------------------------------------------------------ agents
def obs_batch(n=16, size=27):
    return np.random.default_rng(0).normal(size=(n, size)).astype(np.float32)


@pytest.mark.parametrize("cls", [ResidualSAC, ResidualTD3, ResidualPPO, ResidualCrossQ])
def test_actor_starts_at_zero(cls):
    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    kwargs = {"policy_kwargs": {"net_arch": [16, 16]}, "seed": 0, "device": "cpu"}
    if cls is ResidualCrossQ:  # and its exploration starts at exp(log_std_init)
        kwargs["policy_kwargs"]["log_std_init"] = -1.5
    if cls is ResidualPPO:
        kwargs["n_steps"] = 64
    model = cls(env=env, **kwargs)
    action, _ = model.predict(obs_batch(), deterministic=True)
    assert np.array_equal(action, np.zeros_like(action))
    if cls is ResidualTD3:
        with torch.no_grad():
            target = model.policy.actor_target(torch.as_tensor(obs_batch())).numpy()
        assert np.array_equal(target, np.zeros_like(target))
    if cls is ResidualCrossQ:
        model.policy.set_training_mode(False)
        with torch.no_grad():
            mean, log_std, _ = model.actor.get_action_dist_params(torch.as_tensor(obs_batch()))
        assert torch.all(mean == 0) and torch.all(log_std == -1.5)


def test_crossq_warms_up_on_the_prior_keeps_the_actor_still_and_round_trips(tmp_path):
    """ResidualCrossQ: the warm-up's transitions are the zero action (the prior's), the
    actor does not move during ``actor_burn_in`` while the critic learns, and save/load
    keeps the class and the policy."""
    env = gym.make("affenv/ArmWallResidual-v0", duration=0.4)
    model = ResidualCrossQ(env=env, seed=0, device="cpu", learning_starts=20, actor_burn_in=40,
                           batch_size=16, policy_kwargs={"net_arch": [16, 16]})
    actor0 = [p.detach().clone() for p in model.actor.parameters()]
    critic0 = [p.detach().clone() for p in model.critic.parameters()]

    def same(before, now):
        return all(torch.equal(a, b) for a, b in zip(before, now, strict=True))

    model.learn(60)
    assert np.all(model.replay_buffer.actions[:20] == 0)
    assert np.all(model.replay_buffer.actions[20:60] != 0)  # samples after the warm-up
    assert same(actor0, model.actor.parameters())
    assert not same(critic0, model.critic.parameters())
    model.learn(40, reset_num_timesteps=False)  # past the burn-in: the actor moves
    assert not same(actor0, model.actor.parameters())
    model.save(tmp_path / "m.zip")
    loaded = ResidualCrossQ.load(tmp_path / "m.zip", device="cpu")
    assert isinstance(loaded.policy, ZeroInitCrossQPolicy) and loaded.actor_burn_in == 40
    obs = obs_batch()
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  loaded.predict(obs, deterministic=True)[0])


def short_sac(seed=0, zero_warmup=True, learning_starts=60, **kwargs):
    env = gym.make("affenv/ArmWallResidual-v0", duration=0.4)
    return ResidualSAC(env=env, seed=seed, device="cpu", learning_starts=learning_starts,
                       batch_size=32, train_freq=4, gradient_steps=1, zero_warmup=zero_warmup,
                       policy_kwargs={"net_arch": [16, 16]}, **kwargs)


def test_warmup_collects_zero_residual():
    model = short_sac().learn(60)
    actions = model.replay_buffer.actions[: model.replay_buffer.pos]
    assert actions.shape[0] == 60 and np.all(actions == 0)
    uniform = short_sac(zero_warmup=False).learn(60)
    assert np.abs(uniform.replay_buffer.actions[:60]).mean() > 0.2
    after = short_sac(learning_starts=20).learn(60)
    acts = after.replay_buffer.actions[:60]
    assert np.all(acts[:20] == 0) and np.all(acts[20:] != 0)  # SAC samples after warm-up


def test_save_load_round_trip(tmp_path):
    model = short_sac(learning_starts=20).learn(80)
    model.save(tmp_path / "m.zip")
    loaded = ResidualSAC.load(tmp_path / "m.zip", device="cpu")
    assert isinstance(loaded.policy, ZeroInitSACPolicy) and loaded.zero_warmup
    obs = obs_batch()
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  loaded.predict(obs, deterministic=True)[0])
    assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 0  # it moved


def test_same_seed_same_weights():
    def weights(seed):
        m = short_sac(seed=seed, learning_starts=20).learn(80)
        return torch.cat([p.detach().flatten() for p in m.policy.parameters()]).numpy()

    a, b, c = weights(1), weights(1), weights(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ------------------------------------------------------------------ training CLI
def test_hyperparameter_files_build_every_algorithm():
    from agents.train import load_hyperparams, make_model

    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    for algo, cls in (("sac", ResidualSAC), ("td3", ResidualTD3), ("ppo", ResidualPPO),
                      ("crossq", ResidualCrossQ)):
        hp = load_hyperparams(algo)
        assert hp["run"]["total_timesteps"] > 0
        model = make_model(algo, env, hp, seed=0)
        assert isinstance(model, cls)
        assert model.policy.net_arch in ([64, 64], {"pi": [64, 64], "vf": [64, 64]}) or \
            list(getattr(model.policy, "net_arch", [64, 64])) == [64, 64]


def test_a_linear_schedule_reaches_the_optimiser_and_bad_strings_name_the_parameter():
    """``learning_rate: lin_<start>`` (rl-baselines3-zoo's spelling): the optimiser's rate
    falls linearly from ``start`` to 0 with SB3's progress; a string that is not that
    spelling is a ValueError naming the hyperparameter."""
    from stable_baselines3.common.logger import configure as configure_logger

    from agents.train import load_hyperparams, make_model

    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    hp = load_hyperparams("ppo")
    hp["algorithm"].update(learning_rate="lin_2e-4", clip_range="lin_0.2")
    model = make_model("ppo", env, hp, seed=0)
    model.set_logger(configure_logger(None, []))
    for remaining, rate in ((1.0, 2e-4), (0.25, 5e-5)):
        model._current_progress_remaining = remaining
        model._update_learning_rate(model.policy.optimizer)
        assert model.policy.optimizer.param_groups[0]["lr"] == pytest.approx(rate)
        assert model.clip_range(remaining) == pytest.approx(0.2 * remaining)
    for bad in ("lin_fast", "cos_1e-4", "lin_-1e-4", "lin_inf", "lin_nan"):
        hp["algorithm"]["learning_rate"] = bad
        with pytest.raises(ValueError, match=r"learning_rate: expected .*lin_<start>"):
            make_model("ppo", env, hp, seed=0)


@pytest.mark.slow  # a short training run; no mutation is killed only here
def test_train_on_a_mixture_of_tasks_validates_and_tests_on_each(tmp_path):
    """``run.tasks: [wall, human]``: the training envs alternate the tasks in one vectorised
    residual env, validation scores every seed on each task (the best model by the
    geometric mean cost, ``run.selection``), and the report tests each."""
    from agents.train import load_hyperparams, train

    hp = load_hyperparams("ppo")
    hp["run"].update(eval_freq=40, n_eval_episodes=2, checkpoint_freq=1000, n_envs=2,
                     tasks=["wall", "human"], async_validation=False, selection="geometric")
    hp["algorithm"].update(n_steps=20, batch_size=20, n_epochs=1)
    report = train("ppo", out=tmp_path, name="mix", hyperparams=hp, total_timesteps=80,
                   env_kwargs={"duration": 0.4}, progress_bar=False, n_test=1)
    assert sorted(report["tasks"]) == ["human", "wall"]
    for part in report["tasks"].values():
        assert part["paired_cost"]["n"] == 1
    config = json.loads((tmp_path / "mix" / "config.json").read_text())
    assert config["tasks"] == ["wall", "human"]
    assert config["env_config"]["task"] == "wall"
    evals = np.load(tmp_path / "mix" / "eval" / "evaluations.npz")
    assert evals["tasks"].tolist() == ["wall", "human"]
    assert evals["results"].shape == (3, 4)  # the start, 40 and 80 steps; 2 tasks x 2 seeds
    wall, human = -evals["results"][0, :2], -evals["results"][0, 2:]
    assert not np.array_equal(wall, human)  # each task's own episodes
    assert (tmp_path / "mix" / "best" / "best_model.zip").exists()
    # run.validation_scenario: selection validates on it, not on the training scenario
    starts = {}
    for name, validation in (("same", None), ("nominal", "nominal"), ("hard", "hard")):
        run = {**hp["run"], **({} if validation is None else
                               {"validation_scenario": validation})}
        train("ppo", out=tmp_path, name=name, hyperparams={**hp, "run": run},
              total_timesteps=40, env_kwargs={"duration": 0.4, "scenario": ["nominal"]},
              progress_bar=False, n_test=1)
        starts[name] = np.load(tmp_path / name / "eval" / "evaluations.npz")["results"][0]
        config = json.loads((tmp_path / name / "config.json").read_text())
        assert config["validation_scenario"] == (validation or ["nominal"])
    np.testing.assert_array_equal(starts["same"], starts["nominal"])
    assert not np.array_equal(starts["same"], starts["hard"])
    for bad, match in ((dict(tasks=["wall", "wall"]), "distinct"),
                       (dict(tasks=["sea"]), "distinct"),
                       (dict(tasks=["wall", "human"], n_envs=1), "n_envs >= 2"),
                       (dict(selection="median"), "run.selection must be")):
        with pytest.raises(ValueError, match=match):
            train("ppo", out=tmp_path, name="bad", total_timesteps=80,
                  hyperparams={**hp, "run": {**hp["run"], **bad}})


def test_train_writes_run_folder(tmp_path):
    from agents.train import load_hyperparams, main

    hp = load_hyperparams("sac")
    hp["run"].update(eval_freq=40, n_eval_episodes=1, checkpoint_freq=40)
    hp["algorithm"].update(learning_starts=20, batch_size=16, buffer_size=1000)
    path = tmp_path / "hp.yaml"
    import yaml

    path.write_text(yaml.safe_dump(hp))
    assert main(["--algo", "sac", "--hyperparams", str(path), "--timesteps", "80",
                 "--out", str(tmp_path), "--name", "r", "--no-progress", "--n-test", "1",
                 "--env-kwargs", json.dumps({"duration": 0.4})]) == 0
    run = tmp_path / "r"
    for name in ("model.zip", "config.json", "versions.json", "report.json",
                 "eval/evaluations.npz", "training_episodes.csv"):
        assert (run / name).exists(), name
    report = json.loads((run / "report.json").read_text())
    assert report["total_timesteps"] == 80 and report["paired_cost"]["n"] == 1
    # training-time safety: 0.4 s episodes are 20 agent steps, so 4 finished episodes
    import csv

    episodes = list(csv.DictReader((run / "training_episodes.csv").open()))
    safety = report["training_safety"]
    assert safety["episodes"] == len(episodes) == 4
    assert [int(e["agent_steps"]) for e in episodes] == [20] * 4
    assert safety["failures"] == sum(e["failure"] == "True" for e in episodes)
    assert safety["peak_contact_force"] == max(float(e["peak_contact_force"]) for e in episodes)
    assert safety["total_training_cost"] == pytest.approx(sum(float(e["cost"]) for e in episodes))
    # the budget in CPU time: training here, validation in its (asynchronous) worker
    assert report["train_cpu_seconds"] > 0 and report["validation_cpu_seconds"] > 0
    config = json.loads((run / "config.json").read_text())
    assert config["hyperparams"]["algorithm"]["learning_starts"] == 20
    assert json.loads((run / "versions.json").read_text())["stable-baselines3"]
    evals = np.load(run / "eval" / "evaluations.npz")
    assert evals["results"].shape == (3, 1)  # at the start (the prior), 40 and 80 steps
    # a rerun into the same folder is refused (it would mix two runs), unless --overwrite
    with pytest.raises(SystemExit):
        main(["--algo", "sac", "--hyperparams", str(path), "--timesteps", "80", "--out",
              str(tmp_path), "--name", "r", "--no-progress", "--no-final-eval"])
    assert (run / "best" / "best_model.zip").exists()
    # affenv-eval-residual on the same run: base, constant gains and agent, same seed
    from agents.compare import main as compare_main

    out = tmp_path / "cmp"
    assert compare_main([str(run), "--seeds", "10000", "--scenario", "train", "nominal",
                         "--out", str(out), "--no-progress", "--models", "last", "best",
                         "--json", str(tmp_path / "r.json")]) == 0
    table = (out / "results.md").read_text()
    assert "AFFTCFIC alone" in table and "constant-gain" in table and "best (r)" in table
    results = json.loads((tmp_path / "r.json").read_text())
    assert results["meta"]["seeds"] == [10000]
    train_rows = results["results"]["train"]
    assert len(train_rows) == 4 and all(len(v["per_seed"]) == 1 for v in train_rows.values())
    assert (out / "learning_curve.md").exists()


def test_cli_misuse_is_refused_with_the_parameter_named(tmp_path, capsys):
    from agents.compare import main as compare_main
    from agents.train import main

    for argv, match in [(["--n-test", "50"], "--n-test"),
                        (["--hyperparams", str(tmp_path / "missing.yaml")], "missing.yaml"),
                        (["--env-kwargs", "[1]"], "--env-kwargs"),
                        (["--env-kwargs", '{"nope": 1}', "--timesteps", "10"], "'nope'"),
                        (["--env-kwargs", '{"residual_scale": -1}'], "residual_scale"),
                        (["--env-kwargs", '{"nope": 1}', "--seeds", "0-1"], "'nope'"),
                        (["--timesteps", "0"], "--timesteps must be an integer in [1, inf]"),
                        (["--timesteps", "-5", "--seeds", "0-1"], "--timesteps")]:
        with pytest.raises(SystemExit):
            main(argv + ["--out", str(tmp_path), "--no-progress"])
        assert match in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # nothing was created
    for argv, match in [([str(tmp_path / "nope")], "not a run folder"),
                        (["--seeds", "5"], "--seeds"),
                        (["--pretrained", "no-such-agent"], "no-such-agent")]:
        with pytest.raises(SystemExit):
            compare_main(argv + ["--no-progress"])
        assert match in capsys.readouterr().err


def test_paired_comparison():
    a = [{"seed": i, "cost": 1.0 + 0.1 * i} for i in range(4)]
    b = [{"seed": i, "cost": 2.0} for i in range(4)]
    pc = paired_comparison(a, b)
    assert pc["win_rate"] == 1.0 and pc["mean_diff"] == pytest.approx(-0.85) and pc["n"] == 4


# ------------------------------------------------------------------ learning (slow)
LEARN_SEEDS = TEST_SEEDS[:10]


def small_impedance_residual():
    """The shipped impedance-residual configuration (td3_impedance.yaml), small: 4 s
    episodes, a shorter warm-up and burn-in, a faster actor."""
    from agents.train import load_hyperparams, resolve_env_kwargs

    hp = load_hyperparams("td3", Path(__file__).parents[1] / "agents" / "hyperparams"
                          / "td3_impedance.yaml")
    kwargs = resolve_env_kwargs({**hp["env"], "duration": 4.0, "scenario": "train"})
    hp["algorithm"].update(learning_starts=500, actor_burn_in=1500,
                           actor_learning_rate=1e-4, buffer_size=20_000)
    return hp, kwargs


def improves_on_base(policy, kwargs, base_results):
    """The check: on held-out seeds, the paired cost difference against the base is
    negative with its whole 95 % interval, and the nominal scenario is not worse."""
    res = evaluate_on_seeds(kwargs, policy, LEARN_SEEDS)
    pc = paired_comparison(res["per_seed"], base_results["per_seed"])
    nominal = evaluate_on_seeds(kwargs, policy, [0], scenario="nominal")["per_seed"][0]
    base_nominal = evaluate_on_seeds(base_kwargs_of(kwargs), ZeroPolicy(6), [0],
                                     scenario="nominal")["per_seed"][0]
    ok = pc["mean_diff"] + pc["ci95"] < 0 and nominal["cost"] <= base_nominal["cost"]
    return ok, pc, res


@pytest.mark.slow
@pytest.mark.timeout(900)
def test_small_impedance_residual_improves_on_base_and_negative_control_fails():
    """Residual TD3 on the impedance space (small) beats AFFTCFIC on held-out seeds; the
    same training with the reward's sign flipped (it learns to raise the cost) fails the
    same check, so the check measures what was learned."""
    from gymnasium.wrappers import TransformReward

    from agents.train import make_model

    hp, kwargs = small_impedance_residual()
    base = evaluate_on_seeds(base_kwargs_of(kwargs), ZeroPolicy(6), LEARN_SEEDS)
    control_env = TransformReward(gym.make("affenv/ArmWallResidual-v0", **kwargs),
                                  lambda r: -r)
    control = make_model("td3", control_env, hp, seed=0).learn(6_000)
    ok, pc, _ = improves_on_base(control, kwargs, base)
    assert not ok, f"negative control passed the check: {pc}"
    model = make_model("td3", gym.make("affenv/ArmWallResidual-v0", **kwargs), hp, seed=0)
    model.learn(6_000)
    ok, pc, _ = improves_on_base(model, kwargs, base)
    assert ok, f"no measured improvement over the base: {pc}"


# ------------------------------------------------------------------ shipped agents
def test_shipped_agents_load_and_rebuild_their_env():
    from agents import pretrained

    names = pretrained.names()
    assert pretrained.recommended() in names
    model, make_env = pretrained.load()
    cfg = pretrained.config(pretrained.recommended())
    env = make_env(duration=1.0)
    assert env.unwrapped.config()["residual"] == cfg["env_kwargs"]["residual"]
    assert env.observation_space == model.observation_space
    assert env.action_space == model.action_space
    for preset in ("train", "nominal", "easy", "medium", "hard"):
        obs, info = make_env(scenario=preset, duration=0.2).reset(seed=10_000)
        action, _ = model.predict(obs, deterministic=True)
        assert action.shape == env.action_space.shape and np.all(np.abs(action) <= 1)
    alone = make_env(scenario="hard", base_only=True, duration=0.2)
    assert alone.unwrapped.base_only
    with pytest.raises(ValueError, match="no shipped agent"):
        pretrained.load("no-such-agent")
    for name in names:  # small, and no replay buffer
        folder = pretrained.PRETRAINED_DIR / name
        assert (folder / "model.zip").stat().st_size < 2_000_000
        assert not list(folder.glob("*replay*"))


def test_shipped_agent_info_says_what_each_agent_is():
    from agents import pretrained

    infos = [pretrained.info(name) for name in pretrained.names()]
    assert [i.name for i in infos if i.recommended] == [pretrained.recommended()]
    for i in infos:
        cfg = pretrained.config(i.name)
        scratch = cfg["env_kwargs"].get("base", "AFFTCFIC") is None
        assert (i.kind, i.base) == (("scratch", None) if scratch else ("residual", "AFFTCFIC"))
        assert i.residual == cfg["env_kwargs"]["residual"]
        assert i.action_space.startswith({"impedance": "ImpedanceGains",
                                          "force": "Force"}[i.residual])
        assert ("constant_correction" in cfg["env_kwargs"]) == i.action_space.startswith(
            "ForceOnConstantGains")
        assert i.training_seed == cfg["training_seed"]
        assert 0 < i.selected_at_step <= i.agent_steps == cfg["total_timesteps"]
        assert set(i.tasks) <= {"wall", "human"} and i.selection in ("mean", "geometric")
        assert i.validation_cost > 0
        spec = cfg.get("train_scenario", "train")  # agents shipped before it: "train"
        assert i.train_scenario == (tuple(spec) if isinstance(spec, list) else spec)
        assert isinstance(i.train_scenario, (str, tuple))
    with pytest.raises(ValueError, match="no shipped agent"):
        pretrained.info("no-such-agent")


def test_constant_gain_file_is_tuned_and_is_the_zero_action_of_its_env():
    from agents.constant_gain import constant_gain_env_kwargs, load_constant_gains

    gains = load_constant_gains()
    assert gains["objective"] <= gains["prior_objective"] and gains["n_trials"] >= 10
    assert all(s < TRAIN_SEED_LIMIT for s in gains["seeds"])
    env = gym.make("affenv/ArmWallResidual-v0", **constant_gain_env_kwargs(), **SHORT)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(6, np.float32))
    np.testing.assert_allclose(info["kp"], gains["kp"])
    np.testing.assert_allclose(info["kd"], gains["kd"])
    np.testing.assert_allclose(info["feedforward"], gains["feedforward"])


def test_learning_curve_numbers(tmp_path):
    """Mean curve over seeds, area under it, the budget at which it reaches a reference,
    and the figure, on curves whose answers are known."""
    from agents.learning_curves import (
        area_under_curve,
        budget_to_reach,
        mean_curve,
        plot_learning_curves,
        validation_curve,
    )

    steps = np.array([0, 10_000, 20_000, 30_000])
    runs = [(steps, np.array([4.0, 2.0, 1.0, 1.0])), (steps, np.array([6.0, 4.0, 3.0, 1.0]))]
    at, mean, half = mean_curve(runs)
    assert mean.tolist() == [5.0, 3.0, 2.0, 1.0] and half[-1] == 0 and half[0] > 0
    # trapezoids: (5+3)/2 + (3+2)/2 + (2+1)/2 = 8, over 3 intervals of 10,000 steps
    assert area_under_curve(at, mean, 30_000) == pytest.approx(8 / 3)
    # cut at 15,000 steps: the curve there is 2.5 -> ((5+3)/2 * 1e4 + (3+2.5)/2 * 5e3) / 1.5e4
    assert area_under_curve(at, mean, 15_000) == pytest.approx((4e4 + 1.375e4) / 1.5e4)
    assert budget_to_reach(at, mean, 2.0) == 20_000 and budget_to_reach(at, mean, 0.5) is None
    with pytest.raises(ValueError, match="different agent steps"):
        mean_curve([runs[0], (steps + 1, runs[1][1])])
    with pytest.raises(ValueError, match="reach the budget"):
        area_under_curve(at, mean, 40_000)
    run = tmp_path / "run"
    (run / "eval").mkdir(parents=True)
    np.savez(run / "eval" / "evaluations.npz", timesteps=steps,
             results=-np.array([[400.0, 600.0], [200, 400], [100, 300], [100, 100]]),
             ep_lengths=np.full((4, 2), 100))
    assert validation_curve(run)[1].tolist() == [5.0, 3.0, 2.0, 1.0]
    path = plot_learning_curves({"a": runs}, {"constant gains": 1.5}, tmp_path / "lc.png")
    assert path.stat().st_size > 10_000
    with pytest.raises(FileNotFoundError, match="evaluations.npz"):
        validation_curve(tmp_path)


def test_the_prior_deviation_term_of_the_actor_loss():
    """prior_weight: q1_forward (TD3's actor loss only) is Q - w mean|Q| |a|^2, w annealed
    linearly from prior_weight once the actor learns; w = 0 leaves Q exactly."""
    from agents.algorithms import PriorRegularisedTD3Policy, ResidualTD3

    env = gym.make("affenv/ArmWallResidual-v0", duration=0.4)
    model = ResidualTD3(env=env, prior_weight=0.5, prior_anneal_steps=1000, learning_starts=100,
                        actor_burn_in=200, seed=0, device="cpu")
    assert isinstance(model.policy, PriorRegularisedTD3Policy)
    critic = model.critic
    obs = torch.as_tensor(np.stack([env.observation_space.sample() for _ in range(8)]))
    actions = torch.as_tensor(np.random.default_rng(0).uniform(-1, 1, (8, 2)), dtype=torch.float32)
    critic.prior_weight = 0.0
    q = critic.q1_forward(obs, actions)
    critic.prior_weight = 0.5
    expected = q - 0.5 * q.abs().mean() * (actions ** 2).sum(dim=1, keepdim=True)
    torch.testing.assert_close(critic.q1_forward(obs, actions), expected)
    for steps, weight in ((0, 0.5), (300, 0.5), (800, 0.25), (1300, 0.0), (5000, 0.0)):
        model.num_timesteps = steps
        assert model.current_prior_weight() == pytest.approx(weight), steps
    with pytest.raises(ValueError, match="prior_anneal_steps"):
        ResidualTD3(env=env, prior_weight=0.5)
    with pytest.raises(ValueError, match="prior_weight"):
        ResidualTD3(env=env, prior_weight=-1.0, prior_anneal_steps=10)
    assert type(ResidualTD3(env=env).policy).__name__ == "ZeroInitTD3Policy"


def test_jump_start_lets_the_prior_act_first_in_each_training_episode():
    """jump_start_steps: the first h(t) agent steps of each training episode take the zero
    action (the prior, no exploration noise), h(t) moving back linearly to 0."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.noise import NormalActionNoise

    from agents.algorithms import ResidualTD3

    class Actions(BaseCallback):
        def __init__(self):
            super().__init__()
            self.rows = []  # (agent step of the episode, h at that time, action)
            self.step_in_episode = 0

        def _on_step(self):
            self.rows.append((self.step_in_episode, self.h, self.locals["actions"][0].copy()))
            self.step_in_episode = 0 if self.locals["dones"][0] else self.step_in_episode + 1
            return True

        def _on_rollout_start(self):
            self.h = self.model.current_jump_start()

    env = gym.make("affenv/ArmWallResidual-v0", duration=0.4)  # 20 agent steps
    model = ResidualTD3(env=env, jump_start_steps=10, jump_start_anneal=100, learning_starts=0,
                        train_freq=1, gradient_steps=0, seed=0, device="cpu",
                        action_noise=NormalActionNoise(np.zeros(2), np.full(2, 0.3)))
    callback = Actions()
    model.learn(120, callback=callback)
    assert model.current_jump_start() == 0
    prior = [a for k, h, a in callback.rows if k < h]
    learner = [a for k, h, a in callback.rows if k >= h]
    assert len(prior) > 20 and all(np.all(a == 0) for a in prior)
    assert all(np.any(a != 0) for a in learner)  # exploration noise on the learner's steps
    hs = [h for _, h, _ in callback.rows]
    assert hs[0] == 10 and hs[-1] <= 1 and hs == sorted(hs, reverse=True)


@pytest.mark.parametrize("path", sorted((Path(__file__).resolve().parents[1] / "agents"
                                         / "hyperparams").glob("*.yaml")), ids=lambda p: p.stem)
def test_every_hyperparameter_file_builds_its_env_and_model(path):
    """A configuration that would fail only when a long run starts fails here."""
    from agents.train import check_env_kwargs, load_hyperparams, make_model, run_env_kwargs

    algo = path.stem.split("_")[0]
    hp = load_hyperparams(algo, path)
    kwargs = run_env_kwargs(hp, None, False)
    check_env_kwargs(kwargs)
    env = gym.make("affenv/ArmWallResidual-v0", **kwargs)
    model = make_model(algo, env, hp, seed=0)
    assert model.action_space.shape == env.action_space.shape
    assert hp["run"]["total_timesteps"] >= 1


@pytest.mark.slow  # two short training runs
def test_round2_summary_of_run_folders(tmp_path):
    """studies/residual_round2.py on two tiny runs of two configurations: the tables, the
    figure and the JSON, with the references measured on the runs' validation seeds."""
    import importlib.util

    from agents.train import load_hyperparams, train

    root = Path(__file__).resolve().parents[1]
    for name, file in (("prior", "td3_prior_kept.yaml"), ("jump", "td3_jump_start.yaml")):
        hp = load_hyperparams("td3", root / "agents" / "hyperparams" / file)
        hp["run"].update(eval_freq=40, n_eval_episodes=1, async_validation=False)
        hp["algorithm"].update(learning_starts=20, batch_size=16, buffer_size=500,
                               actor_burn_in=0)
        train("td3", seed=0, out=tmp_path / "runs", name=f"{name}_seed0", hyperparams=hp,
              total_timesteps=80, env_kwargs={"duration": 0.4}, progress_bar=False,
              final_eval=False)
    round2 = importlib.import_module("studies.residual_round2")
    assert round2.main(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")]) == 0
    data = json.loads((tmp_path / "out" / "round2.json").read_text())
    assert set(data["configurations"]) == {"prior", "jump"}
    assert data["references"]["AFFTCFIC"] > 0 and data["references"]["constant gains"] > 0
    # the references are measured on the runs' own validation episodes (scenario included):
    # both designs start at their prior, the constant-gain correction, exactly
    from agents.learning_curves import validation_curve

    for name in ("prior", "jump"):
        steps, cost = validation_curve(tmp_path / "runs" / f"{name}_seed0")
        assert steps[0] == 0 and cost[0] == pytest.approx(data["references"]["constant gains"],
                                                          rel=1e-12)
    prior = data["configurations"]["prior"]
    assert prior["agent_steps"] == 80 and prior["training_episodes"] == 4
    table = (tmp_path / "out" / "round2.md").read_text()
    assert "| prior | 1 | 80 |" in table and "episodes above 100 N" in table
    assert (tmp_path / "out" / "learning_curves.png").stat().st_size > 10_000


@pytest.mark.slow  # two short trainings each (10-13 s loaded; 2 min with a validation worker)
@pytest.mark.parametrize(("algo", "asynchronous"), [("ppo", False), ("crossq", True)])
def test_an_interrupted_run_resumes_to_the_unbroken_runs_result(tmp_path, monkeypatch, algo,
                                                                asynchronous):
    """A run killed right after a saved training state (agents.resume) and resumed gives the
    unbroken run's weights, validation log and training-episode log, bit for bit: on-policy
    and off-policy (its replay buffer), on the vectorised mixture of both tasks, whose env
    the resume rebuilds by replaying the action log; with asynchronous validation, the
    snapshots still being scored at the save are scored again."""
    import agents.resume as saved
    from agents.train import load_hyperparams, train

    hp = load_hyperparams(algo)
    hp["run"].update(eval_freq=40, n_eval_episodes=1, checkpoint_freq=60, n_envs=2,
                     tasks=["wall", "human"], async_validation=asynchronous,
                     selection="geometric")
    if algo == "ppo":
        # a linear schedule: the resumed run must go on along the unbroken run's line
        hp["algorithm"].update(n_steps=10, batch_size=20, n_epochs=2,
                               learning_rate="lin_3e-4")
    else:
        hp["algorithm"].update(learning_starts=20, actor_burn_in=20, batch_size=16,
                               buffer_size=1000, train_freq=1, gradient_steps=2)
    hp["algorithm"]["policy_kwargs"] = {**hp["algorithm"]["policy_kwargs"], "net_arch": [16]}
    common = dict(hyperparams=hp, total_timesteps=160, env_kwargs={"duration": 0.4},
                  progress_bar=False, final_eval=False)
    train(algo, out=tmp_path, name="unbroken", **common)

    save = saved.TrainingStateCallback.save

    def save_then_die(self):
        save(self)
        raise KeyboardInterrupt  # killed right after its first saved state

    monkeypatch.setattr(saved.TrainingStateCallback, "save", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train(algo, out=tmp_path, name="broken", **common)
    monkeypatch.setattr(saved.TrainingStateCallback, "save", save)
    assert saved.has_state(tmp_path / "broken")
    report = train(algo, out=tmp_path, name="broken", resume=True, **common)
    assert 60 <= report["resumed_at"] < 160

    from agents.algorithms import ALGORITHMS

    a, b = (ALGORITHMS[algo].load(tmp_path / run / "model.zip", device="cpu")
            for run in ("unbroken", "broken"))
    assert a.num_timesteps == b.num_timesteps == 160
    for (key, x), (_, y) in zip(a.policy.state_dict().items(), b.policy.state_dict().items(),
                                strict=True):
        assert torch.equal(x, y), key
    for log in ("eval/evaluations.npz",):
        x, y = (np.load(tmp_path / run / log) for run in ("unbroken", "broken"))
        for key in ("timesteps", "results"):
            np.testing.assert_array_equal(x[key], y[key])
    assert (tmp_path / "unbroken" / "training_episodes.csv").read_text() == \
        (tmp_path / "broken" / "training_episodes.csv").read_text()
