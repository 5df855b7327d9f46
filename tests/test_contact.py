"""Force sensor, wall models, the impedance reference and the simulated human."""

import gymnasium as gym
import numpy as np
import pytest

from affenv.parts.human import HumanProfile, Push, SustainedForce, Tremor, sample_human_profile
from affenv.parts.impedance import ImpedanceReference, TargetImpedance
from affenv.parts.trajectories import Circle, FigureEight, FixedPoint
from affenv.sim.model import cartesian_dynamics


def hold_against_wall(env, push, seconds=2.0, y_hold=0.8):
    """Command a constant push into the wall plus exact gravity compensation and a soft
    PD along y; return the sensor readings (N) and tip x positions (m) over time."""
    params = env.unwrapped.arm_params
    obs, info = env.reset(options={"start_position": (0.78, y_hold)})
    readings, xs = [], []
    for _ in range(round(seconds / env.unwrapped.dt)):
        _, _, g_cart = cartesian_dynamics(info["q"], info["qdot"], params)
        force = g_cart + np.array([push, 200.0 * (y_hold - info["x"][1]) - 30.0 * info["xdot"][1]])
        _, _, _, _, info = env.step(force.astype(np.float32))
        readings.append(info["tau_e"])
        xs.append(info["x"][0])
    return np.array(readings), np.array(xs)


@pytest.mark.parametrize("push", [10.0, 40.0])
def test_rigid_wall_static_push_read_within_one_percent(push):
    env = gym.make("affenv/ArmWall-v0", wall="rigid", trajectory="fixed_point")
    readings, xs = hold_against_wall(env, push)
    settled = readings[-500:]
    assert abs(settled[:, 0].mean() - push) < 0.01 * push
    assert np.abs(settled[:, 1]).max() < 0.01 * push  # frictionless wall: no tangential force
    assert abs(xs[-1] - 0.8) < 1e-3  # the tip rests on the wall surface


@pytest.mark.parametrize("stiffness", [2000.0, 20000.0])
def test_compliant_wall_static_push_read_within_one_percent(stiffness):
    env = gym.make("affenv/ArmWall-v0", wall="compliant", wall_stiffness=stiffness,
                   wall_damping=40.0, trajectory="fixed_point")
    push = 25.0
    readings, xs = hold_against_wall(env, push)
    assert abs(readings[-500:, 0].mean() - push) < 0.01 * push
    # Hooke's law: the penetration is push / stiffness.
    assert abs((xs[-1] - 0.8) - push / stiffness) < 0.02 * push / stiffness


@pytest.mark.parametrize("wall", ["rigid", "compliant"])
def test_in_contact_flag_follows_the_wall(wall):
    env = gym.make("affenv/ArmWall-v0", wall=wall, trajectory="fixed_point")
    env.reset(options={"start_position": (0.75, 0.8)})
    *_, info = env.step(np.zeros(2, np.float32))
    assert not info["in_contact"] and np.all(info["tau_e"] == 0)
    readings, _ = hold_against_wall(env, 20.0, seconds=0.5)
    assert env.unwrapped._info()["in_contact"] and readings[-1, 0] > 0


def test_rigid_impact_spike_is_reported_then_settles():
    """Rigid impact: one step delivers the impulse m v (the reading peaks), then settles."""
    env = gym.make("affenv/ArmWall-v0", wall="rigid", trajectory="fixed_point")
    readings, _ = hold_against_wall(env, 20.0, seconds=1.0)
    assert readings[:, 0].max() > 20.0
    assert abs(readings[-100:, 0].mean() - 20.0) < 0.2


def test_free_space_reference_equals_desired_exactly():
    env = gym.make("affenv/ArmFree-v0")
    env.reset(seed=0)
    for _ in range(500):
        *_, info = env.step(np.array([5.0, 20.0], np.float32))
        assert np.array_equal(info["x_r"], info["x_d"])
        assert np.array_equal(info["xdot_r"], info["xdot_d"])


def test_reference_integrates_target_impedance_step_response():
    """A constant force F on M e'' + B e' + K e = F: e(t) matches the analytic response."""
    impedance = TargetImpedance((1.0, 2.0), (15.0, 10.0), (60.0, 100.0))
    ref = ImpedanceReference(impedance)
    dt, force = 1e-4, np.array([6.0, -4.0])
    t = np.arange(1, 20001) * dt
    e = []
    for _ in t:
        ref.step(force, dt)
        e.append(ref.e)
    e = np.array(e)
    for axis in range(2):
        m, b, k = (np.diag(getattr(impedance, n))[axis] for n in ("mass", "damping", "stiffness"))
        wn, zeta = np.sqrt(k / m), b / (2 * np.sqrt(k * m))
        wd = wn * np.sqrt(1 - zeta**2)
        exact = force[axis] / k * (1 - np.exp(-zeta * wn * t) * (
            np.cos(wd * t) + zeta / np.sqrt(1 - zeta**2) * np.sin(wd * t)))
        np.testing.assert_allclose(e[:, axis], exact, atol=2e-3 * abs(force[axis] / k))


@pytest.mark.parametrize("wall", ["rigid", "compliant"])
def test_env_reference_yields_to_wall_force(wall):
    """In contact, x_d - x_r follows eq. (3) driven by the sensor reading."""
    env = gym.make("affenv/ArmWall-v0", wall=wall, trajectory="fixed_point")
    readings, _ = hold_against_wall(env, 30.0, seconds=3.0)
    info = env.unwrapped._info()
    # Steady state of eq. (3): K_d (x_d - x_r) = tau_e.
    offset = info["x_d"] - info["x_r"]
    np.testing.assert_allclose(60.0 * offset[0], readings[-1, 0], rtol=1e-2)


def test_target_impedance_validation_and_residual():
    with pytest.raises(ValueError, match="mass"):
        TargetImpedance(mass=(0.0, 1.0))
    with pytest.raises(ValueError, match="stiffness"):
        TargetImpedance(stiffness=(-1.0, 1.0))
    imp = TargetImpedance()
    r = imp.residual([0, 0], [0, 0], [0.1, 0.0], [0, 0], [0, 0], [0.0, 0.0], [6.0, 0.0])
    np.testing.assert_allclose(r, [0.0, 0.0])


@pytest.mark.parametrize("trajectory", [Circle(), FigureEight(), FixedPoint()])
def test_trajectory_derivatives(trajectory):
    h = 1e-5
    for t in np.linspace(0, 10, 7):
        x0, v0, a0 = trajectory(t)
        xp, vp, _ = trajectory(t + h)
        xm, vm, _ = trajectory(t - h)
        np.testing.assert_allclose(v0, (np.array(xp) - xm) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(a0, (np.array(vp) - vm) / (2 * h), atol=1e-6)


def test_paper_circle():
    x, v, _ = Circle()(0.0)
    np.testing.assert_allclose(x, (0.5, 0.7), atol=1e-15)
    np.testing.assert_allclose(v, (0.0, 0.2), atol=1e-15)


def test_human_sensor_reads_applied_force():
    profile = HumanProfile((Push(0.1, 0.2, (30.0, -10.0)),))
    env = gym.make("affenv/ArmHuman-v0")
    env.reset(seed=0, options={"human_profile": profile})
    for k in range(400):
        *_, info = env.step(np.zeros(2, np.float32))
        applied = np.array(profile(k * 1e-3))
        np.testing.assert_allclose(info["tau_e"], -applied, atol=1e-12)
    assert info["in_contact"] is False


def test_human_push_moves_arm_and_reference():
    profile = HumanProfile((SustainedForce(0.0, 0.1, 1.0, (20.0, 0.0)),))
    env = gym.make("affenv/ArmHuman-v0", trajectory="fixed_point")
    env.reset(seed=0, options={"human_profile": profile})
    for _ in range(800):
        *_, info = env.step(np.zeros(2, np.float32))
    # Pushed towards +x: the reference yields towards +x too (tau_e = -f_human < 0).
    assert info["x_r"][0] > info["x_d"][0] + 0.1


def test_human_profiles_drawn_from_seed():
    rng_a, rng_b = np.random.default_rng(5), np.random.default_rng(5)
    a = sample_human_profile(rng_a, 10.0)
    assert a == sample_human_profile(rng_b, 10.0)
    assert a != sample_human_profile(np.random.default_rng(6), 10.0)
    kinds = {type(e) for seed in range(30)
             for e in sample_human_profile(np.random.default_rng(seed), 10.0).events}
    assert kinds == {Push, SustainedForce, Tremor}
    env = gym.make("affenv/ArmHuman-v0")
    _, info0 = env.reset(seed=11)
    _, info1 = env.reset(seed=11)
    assert info0["human_profile"] == info1["human_profile"]
    with pytest.raises(ValueError, match="human_events"):
        gym.make("affenv/ArmHuman-v0", human_events=("slap",))
