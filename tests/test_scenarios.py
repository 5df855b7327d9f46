"""Scenarios: seeded presets, pinned scenarios, the physical effect of each perturbation,
and rejection of invalid values."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

from affenv.parts.scenarios import PRESETS, Scenario
from affenv.sim.model import ArmParameters, cartesian_dynamics, joint_gravity, rk4_step

WALL = "affenv/ArmWall-v0"


def zero_rollout(env, seed, steps=300):
    obs, info = env.reset(seed=seed)
    out = [obs]
    for _ in range(steps):
        obs, *_ = env.step(np.array([5.0, 30.0], np.float32))
        out.append(obs)
    return np.array(out), info


@pytest.mark.parametrize("preset", sorted(PRESETS))
@pytest.mark.parametrize("env_id", ["affenv/ArmWall-v0", "affenv/ArmHuman-v0"])
def test_preset_is_determined_by_seed(preset, env_id):
    a, info_a = zero_rollout(gym.make(env_id, scenario=preset), seed=4)
    b, info_b = zero_rollout(gym.make(env_id, scenario=preset), seed=4)
    assert np.array_equal(a, b) and info_a["scenario"] == info_b["scenario"]
    if preset != "nominal":
        _, info_c = zero_rollout(gym.make(env_id, scenario=preset), seed=5, steps=1)
        assert info_c["scenario"] != info_a["scenario"]


def test_presets_are_graded():
    rng = np.random.default_rng(0)
    payload = {name: np.mean([PRESETS[name].sample(rng, 0.8).payload_mass for _ in range(200)])
               for name in ("nominal", "easy", "medium", "hard")}
    assert payload["nominal"] == 0 < payload["easy"] < payload["medium"] < payload["hard"]


def test_pinned_scenario_and_info():
    env = gym.make(WALL, scenario="hard")
    _, info = env.reset(seed=0, options={"scenario": {"payload_mass": 1.5}})
    assert info["scenario"]["payload_mass"] == 1.5 and info["scenario"]["force_noise"] == 0.0
    assert env.unwrapped.plant_params.payload_mass == 1.5
    assert env.unwrapped.arm_params.payload_mass == 0.0  # the nominal belief is unchanged
    _, info = env.reset(seed=0)
    assert info["scenario"]["payload_mass"] != 1.5  # back to drawing from the preset


@pytest.mark.parametrize("scenario", [
    Scenario(payload_mass=1.2), Scenario(link_mass_scale=1.6), Scenario(link_inertia_scale=0.6),
    Scenario(joint_viscous_friction=2.0),
])
def test_plant_perturbation_follows_the_model_of_the_perturbed_arm(scenario):
    """The simulated arm moves like the analytic model with the scenario's parameters,
    and measurably unlike the nominal arm."""
    env = gym.make("affenv/ArmFree-v0", action_mode="joint_torque")
    _, info = env.reset(options={"scenario": scenario, "qdot": [1.0, -1.0]})
    q, dq = info["q"].copy(), info["qdot"].copy()
    torque = np.array([15.0, 4.0])
    q_true, dq_true, q_nom, dq_nom = q, dq, q, dq
    plant, nominal = scenario.plant(ArmParameters()), ArmParameters()
    for _ in range(300):
        *_, info = env.step(torque.astype(np.float32))
        q_true, dq_true = rk4_step(q_true, dq_true, torque, 1e-3, plant)
        q_nom, dq_nom = rk4_step(q_nom, dq_nom, torque, 1e-3, nominal)
    assert np.max(np.abs(info["q"] - q_true)) < 0.2 * np.max(np.abs(q_nom - q_true))


def test_coulomb_friction_holds_a_small_torque():
    arm = {"gravity": 0.0}
    env = gym.make("affenv/ArmFree-v0", arm_params=arm, action_mode="joint_torque")
    for friction, should_move in ((0.0, True), (1.0, False)):
        _, info = env.reset(options={"scenario": {"joint_coulomb_friction": friction}})
        q0 = info["q"].copy()
        for _ in range(200):
            *_, info = env.step(np.array([0.5, 0.3], np.float32))
        moved = np.max(np.abs(info["q"] - q0)) > 1e-3
        assert moved == should_move


def hold_push(env, push, steps=1500, options=None):
    _, info = env.reset(options={"start_position": (0.76, 0.8), **(options or {})})
    readings, truths = [], []
    params = env.unwrapped.plant_params
    for _ in range(steps):
        _, _, g = cartesian_dynamics(info["q"], info["qdot"], params)
        f = g + [push, 200.0 * (0.8 - info["x"][1]) - 30.0 * info["xdot"][1]]
        obs, _, _, _, info = env.step(f.astype(np.float32))
        readings.append(obs[16:18])
        truths.append(info["tau_e"])
    return np.array(readings[-500:]), np.array(truths[-500:]), info


def test_force_noise_is_bounded_and_bias_offsets():
    env = gym.make(WALL, trajectory="fixed_point")
    readings, truths, info = hold_push(
        env, 20.0, options={"scenario": {"force_noise": 2.0, "force_bias": (1.0, -0.5)}})
    err = readings - truths
    assert np.all(np.abs(err - [1.0, -0.5]) <= 2.0 + 1e-4)
    np.testing.assert_allclose(err.mean(axis=0), [1.0, -0.5], atol=0.25)
    assert err.std(axis=0).min() > 0.9  # uniform on [-2, 2]: std 1.15
    np.testing.assert_allclose(info["tau_e_measured"], readings[-1], atol=1e-5)


def test_joint_noise_and_sensor_delay():
    env = gym.make("affenv/ArmFree-v0")
    obs, info = env.reset(options={"scenario": {"joint_position_noise": 1e-3}})
    diffs = []
    for _ in range(200):
        obs, *_, info = env.step(np.array([0.0, 20.0], np.float32))
        diffs.append(obs[18:20] - info["q"])
    diffs = np.abs(np.array(diffs))
    assert diffs.max() <= 1e-3 + 1e-6 and diffs.mean() > 2e-4

    delay = 5
    obs, info = env.reset(options={"scenario": {"sensor_delay": delay * 1e-3}})
    true_q = [info["q"]]
    for k in range(100):
        obs, *_, info = env.step(np.array([0.0, 20.0], np.float32))
        true_q.append(info["q"])
        if k >= delay:
            np.testing.assert_allclose(obs[18:20], true_q[-1 - delay], atol=1e-6)


def test_input_delay_applies_commands_later():
    env = gym.make("affenv/ArmFree-v0", action_mode="joint_torque")
    env.reset(options={"scenario": {"input_delay": 3e-3}})
    applied = []
    commands = [np.array([k, -k], np.float32) for k in range(1, 11)]
    for c in commands:
        *_, info = env.step(c)
        applied.append(info["torque"])
    np.testing.assert_array_equal(applied[:3], 0.0)
    np.testing.assert_array_equal(applied[3:], commands[:7])


def test_scenario_torque_limit_saturates():
    env = gym.make(WALL)
    env.reset(options={"scenario": {"torque_limit": 10.0}})
    *_, info = env.step(np.array([200.0, 200.0], np.float32))
    assert info["saturated"] and np.max(np.abs(info["torque"])) <= 10.0


@pytest.mark.parametrize("stiffness", [2000.0, 30000.0])
def test_wall_stiffness_and_position(stiffness):
    env = gym.make(WALL, trajectory="fixed_point")
    _, truths, info = hold_push(env, 20.0, options={"scenario": {
        "wall_stiffness": stiffness, "wall_x": 0.78}})
    assert abs(truths[:, 0].mean() - 20.0) < 0.2
    assert abs((info["x"][0] - 0.78) - 20.0 / stiffness) < 0.05 * 20.0 / stiffness


def test_wall_friction_resists_sliding():
    """Pushed into the wall and up along it, the end-effector slides; the tangential
    reading is mu times the normal one (the force on the wall points along the motion)."""
    env = gym.make(WALL, trajectory="fixed_point")
    for mu in (0.0, 0.3):
        _, info = env.reset(options={"start_position": (0.76, 0.7),
                                     "scenario": {"wall_friction": mu}})
        ratios = []
        for _ in range(300):
            _, _, g = cartesian_dynamics(info["q"], info["qdot"], env.unwrapped.plant_params)
            *_, info = env.step((g + [20.0, 10.0]).astype(np.float32))
            if info["in_contact"] and info["xdot"][1] > 0.01:
                ratios.append(info["tau_e"][1] / info["tau_e"][0])
        assert len(ratios) > 50
        assert abs(np.median(ratios) - mu) < 0.02


def test_human_force_scale():
    env = gym.make("affenv/ArmHuman-v0")
    _, a = env.reset(seed=3, options={"scenario": {"human_force_scale": 1.0}})
    profile_a = env.unwrapped._human
    env.reset(seed=3, options={"scenario": {"human_force_scale": 2.0}})
    profile_b = env.unwrapped._human
    fa = np.array([profile_a(t) for t in np.linspace(0, 10, 2001)])
    fb = np.array([profile_b(t) for t in np.linspace(0, 10, 2001)])
    np.testing.assert_allclose(fb, 2.0 * fa, rtol=1e-9)


@pytest.mark.parametrize("field, bad", [
    ("payload_mass", -0.1), ("payload_mass", 9.0), ("link_mass_scale", 0.1),
    ("link_inertia_scale", float("nan")), ("joint_viscous_friction", -1.0),
    ("joint_coulomb_friction", 10.0), ("force_noise", -1.0), ("force_bias", (0.0, 50.0)),
    ("joint_position_noise", 1.0), ("joint_velocity_noise", -0.1), ("sensor_delay", 0.5),
    ("input_delay", -0.001), ("torque_limit", 0.0), ("wall_x", 3.0),
    ("wall_stiffness", 1.0), ("wall_damping", -1.0), ("wall_friction", 5.0),
    ("human_force_scale", -2.0),
])
def test_invalid_scenario_values_rejected(field, bad):
    with pytest.raises(ValueError, match=field):
        Scenario(**{field: bad})
    env = gym.make(WALL)
    with pytest.raises(ValueError, match=field):
        env.reset(options={"scenario": {field: bad}})


def test_unknown_scenario_and_preset_rejected():
    with pytest.raises(ValueError, match="unknown scenario parameters"):
        Scenario.from_dict({"payload": 1.0})
    with pytest.raises(ValueError, match="scenario must be one of"):
        gym.make(WALL, scenario="brutal")


def test_a_list_of_preset_names_is_a_mixture_weighted_by_repetition():
    from affenv.parts.scenarios import ScenarioMixture, make_distribution

    mixture = make_distribution(["nominal", "hard", "hard"])
    assert isinstance(mixture, ScenarioMixture) and mixture.name == "nominal,hard,hard"
    assert mixture.components == (PRESETS["nominal"], PRESETS["hard"], PRESETS["hard"])
    env = gym.make(WALL, scenario=("nominal", "hard", "hard"))
    payloads = [env.reset(seed=s)[1]["scenario"]["payload_mass"] for s in range(600)]
    nominal_share = np.mean(np.array(payloads) == 0.0)  # hard draws a payload > 0
    assert abs(nominal_share - 1 / 3) < 0.06  # 3.1 standard errors of 600 draws
    for bad in ([], ["train"], ["brutal"], [1], ["hard", None]):
        with pytest.raises(ValueError, match="a mixture is a non-empty sequence of preset"):
            gym.make(WALL, scenario=bad)


def test_every_scenario_field_is_validated_and_documented():
    doc = Scenario.__doc__
    for f in dataclasses.fields(Scenario):
        assert f.name in doc


def test_payload_sags_under_nominal_gravity_compensation():
    """A payload the controller does not know: nominal gravity compensation no longer
    holds the arm (the mismatch adaptive control exists for)."""
    env = gym.make("affenv/ArmFree-v0", action_mode="joint_torque")
    sag = {}
    for payload in (0.0, 1.0):
        _, info = env.reset(options={"scenario": {"payload_mass": payload}})
        y0 = info["x"][1]
        for _ in range(300):
            g = joint_gravity(info["q"], ArmParameters())
            *_, info = env.step(g.astype(np.float32))
        sag[payload] = y0 - info["x"][1]
    assert abs(sag[0.0]) < 1e-3 and sag[1.0] > 0.05


@pytest.mark.parametrize("env_id", ["affenv/ArmWall-v0", "affenv/ArmFree-v0",
                                    "affenv/ArmHuman-v0"])
def test_checkers_pass_under_the_hard_preset(env_id):
    import warnings

    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id, scenario="hard")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)


def test_drawn_scenarios_are_pinned():
    """Every field of the scenario that each preset and ``train`` draws for a few seeds, on
    both tasks, exactly as in tests/data/pinned_scenarios.json (tools/pin_scenarios.py):
    a change to how a preset draws (the order, the shape of a draw, the mixture's pick)
    moves every robustness, residual and protocol number and must fail here."""
    import importlib
    import json

    pin = importlib.import_module("tools.pin_scenarios")
    stored = json.loads(pin.PATH.read_text())
    drawn = pin.drawn_scenarios()
    assert pin.differences(stored, drawn) == []
    assert drawn == stored  # nothing missing either way
    # the file pins what the draws depend on: every distribution, both tasks, all fields
    from affenv.parts.scenarios import DISTRIBUTIONS, Scenario

    for task in pin.TASKS:
        assert set(stored[task]) == set(DISTRIBUTIONS)
        for by_seed in stored[task].values():
            assert all(set(s) == {f.name for f in dataclasses.fields(Scenario)}
                       for s in by_seed.values())


def test_an_episodes_sensor_noise_is_drawn_at_reset_and_steps_draw_nothing():
    """The documented order (``ArmContactEnv.sensor_noise``): a full episode's rows at reset,
    none while stepping, more only when asked past the episode, continuing the sequence."""
    env = gym.make("affenv/ArmWall-v0", scenario="hard", duration=0.5).unwrapped
    env.reset(seed=3)
    noise = env.sensor_noise()
    assert noise.shape == (1 + 500, 6) and np.all(np.abs(noise) <= 1.0)
    drawn = env.np_random.bit_generator.state
    for _ in range(500):
        env.step(np.zeros(2))
    assert env.np_random.bit_generator.state == drawn
    replay = gym.make("affenv/ArmWall-v0", scenario="hard", duration=0.5).unwrapped
    replay.reset(seed=3)
    more = replay.sensor_noise(len(noise) + 4)
    assert more.shape == (len(noise) + 5, 6) and np.array_equal(more[:len(noise)], noise)
    nominal = gym.make("affenv/ArmWall-v0").unwrapped
    nominal.reset(seed=3)
    assert nominal.sensor_noise() is None
