"""The analytic model: kinematics, dynamics identities, and pymunk against it."""

import numpy as np
import pytest

from affenv.sim.model import (
    ArmParameters,
    cartesian_dynamics,
    cartesian_inverse_dynamics,
    forward_dynamics,
    forward_kinematics,
    inverse_kinematics,
    jacobian,
    jacobian_dot,
    joint_coriolis,
    joint_inertia,
    kinematics_scalar,
    rk4_step,
    total_energy,
)
from affenv.sim.world import ArmWorld

PARAMS = [ArmParameters(), ArmParameters(link_lengths=(0.8, 0.6), link_masses=(2.0, 0.7),
                                         link_inertias=(0.1, 0.05), link_centroids=(0.3, 0.2),
                                         payload_mass=0.5)]
rng = np.random.default_rng(0)
STATES = [(rng.uniform(-3, 3, 2), rng.uniform(-2, 2, 2)) for _ in range(5)]


@pytest.mark.parametrize("params", PARAMS)
def test_jacobian_matches_finite_differences(params):
    for q, dq in STATES:
        h = 1e-6
        num = np.column_stack([(forward_kinematics(q + h * e, params)
                                - forward_kinematics(q - h * e, params)) / (2 * h)
                               for e in np.eye(2)])
        np.testing.assert_allclose(jacobian(q, params), num, atol=1e-8)
        num_dot = (jacobian(q + h * dq, params) - jacobian(q - h * dq, params)) / (2 * h)
        np.testing.assert_allclose(jacobian_dot(q, dq, params), num_dot, atol=1e-7)


def test_scalar_kinematics_agree_with_array_kinematics():
    params = PARAMS[1]
    l1, l2 = params.link_lengths
    for q, dq in STATES:
        x, y, vx, vy, j11, j12, j21, j22 = kinematics_scalar(*q, *dq, l1, l2)
        np.testing.assert_allclose((x, y), forward_kinematics(q, params), atol=1e-14)
        np.testing.assert_allclose(((j11, j12), (j21, j22)), jacobian(q, params), atol=1e-14)
        np.testing.assert_allclose((vx, vy), jacobian(q, params) @ dq, atol=1e-14)


@pytest.mark.parametrize("viscous", [False, True])
def test_cartesian_inverse_dynamics_agrees_with_the_matrices(viscous):
    """The per-axis twin against D xdd + C xd + G (+ J^-T b qd) of cartesian_dynamics, for
    one arm in floats and for a batch in columns (the same values)."""
    params = ArmParameters(link_lengths=(0.8, 0.6), link_masses=(2.0, 0.7),
                           link_inertias=(0.1, 0.05), link_centroids=(0.3, 0.2),
                           payload_mass=0.5, joint_viscous_friction=(0.4, 0.3))
    q = np.column_stack([rng.uniform(-3, 3, 6), rng.uniform(0.3, 2.8, 6)])  # off singularity
    dq, xdot, xdd = (rng.uniform(-2, 2, (6, 2)) for _ in range(3))
    d, c, g = cartesian_dynamics(q, dq, params)
    expected = np.einsum("nij,nj->ni", d, xdd) + np.einsum("nij,nj->ni", c, xdot) + g
    if viscous:
        friction = np.asarray(params.joint_viscous_friction) * dq
        expected += np.linalg.solve(np.swapaxes(jacobian(q, params), -1, -2),
                                    friction[..., None])[..., 0]
    batch = cartesian_inverse_dynamics(tuple(q.T), tuple(dq.T), tuple(xdot.T), tuple(xdd.T),
                                       params, viscous_friction=viscous)
    np.testing.assert_allclose(np.column_stack(batch), expected, rtol=1e-10, atol=1e-10)
    for i in range(6):
        single = cartesian_inverse_dynamics(*(tuple(a[i].tolist()) for a in (q, dq, xdot, xdd)),
                                            params, viscous_friction=viscous)
        assert all(type(v) is float for v in single)
        assert single == (batch[0][i], batch[1][i])


@pytest.mark.parametrize("elbow_sign", [-1, 1])
def test_inverse_kinematics_round_trip(elbow_sign):
    params = ArmParameters()
    targets = np.array([[0.4, 1.0], [0.8, 0.7], [0.5, 0.5], [-0.3, 1.5]])
    q = inverse_kinematics(targets, params, elbow_sign)
    np.testing.assert_allclose(forward_kinematics(q, params), targets, atol=1e-12)
    assert np.all(np.sign(q[:, 1]) == elbow_sign)
    with pytest.raises(ValueError, match="out of reach"):
        inverse_kinematics([2.5, 0.0], params)


def test_paper_start_state_branch():
    """The paper's q(0) = (pi/2, -pi/2) is inconsistent with x(0) = (0.4, 1.0)."""
    params = ArmParameters()
    np.testing.assert_allclose(forward_kinematics([np.pi / 2, -np.pi / 2], params), [1.0, 1.0],
                               atol=1e-12)
    q0 = inverse_kinematics([0.4, 1.0], params, -1)
    np.testing.assert_allclose(q0, [2.1924, -2.0042], atol=1e-4)


@pytest.mark.parametrize("params", PARAMS)
def test_coriolis_skew_symmetry(params):
    """Property 2 of the paper, in joint space: dD*/dt - 2 C* is skew-symmetric."""
    for q, dq in STATES:
        h = 1e-6
        d_dot = (joint_inertia(q + h * dq, params) - joint_inertia(q - h * dq, params)) / (2 * h)
        n = d_dot - 2 * joint_coriolis(q, dq, params)
        np.testing.assert_allclose(n + n.T, 0, atol=1e-7)


@pytest.mark.parametrize("params", PARAMS)
def test_cartesian_dynamics_consistent_with_joint_dynamics(params):
    """D xdd + C xd + G = J^-T torque, for the accelerations the joint model gives."""
    for q, dq in STATES:
        if abs(np.linalg.det(jacobian(q, params))) < 0.05:
            continue
        torque = rng.uniform(-5, 5, 2)
        ddq = forward_dynamics(q, dq, torque, params)
        jac = jacobian(q, params)
        xdot = jac @ dq
        xddot = jac @ ddq + jacobian_dot(q, dq, params) @ dq
        d_cart, c_cart, g_cart = cartesian_dynamics(q, dq, params)
        lhs = d_cart @ xddot + c_cart @ xdot + g_cart
        np.testing.assert_allclose(lhs, np.linalg.solve(jac.T, torque), atol=1e-9)


def test_batched_dynamics_match_single():
    params = PARAMS[1]
    q = np.array([s[0] for s in STATES])
    dq = np.array([s[1] for s in STATES])
    d_b, c_b, g_b = cartesian_dynamics(q, dq, params)
    for i in range(len(STATES)):
        d, c, g = cartesian_dynamics(q[i], dq[i], params)
        np.testing.assert_allclose(d_b[i], d, rtol=1e-12)
        np.testing.assert_allclose(c_b[i], c, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g_b[i], g, rtol=1e-12)


def test_rk4_conserves_energy():
    params = ArmParameters()
    q, dq = np.array([0.3, 1.2]), np.array([1.0, -2.0])
    e0 = total_energy(q, dq, params)
    for _ in range(2000):
        q, dq = rk4_step(q, dq, np.zeros(2), 1e-3, params)
    assert abs(total_energy(q, dq, params) - e0) < 1e-6 * max(1.0, abs(e0))


def _swing_error(params: ArmParameters, dt: float, seconds: float = 2.0) -> tuple[float, float]:
    """Largest joint-angle gap (rad) between pymunk and RK4 over a free swing, and the
    final pivot gap (m)."""
    world = ArmWorld(params, None, dt)
    q, dq = np.array([0.3, 1.2]), np.array([1.0, -2.0])
    world.set_joint_state(q, dq)
    worst = 0.0
    for _ in range(round(seconds / dt)):
        world.step(0.0, 0.0)
        q, dq = rk4_step(q, dq, np.zeros(2), dt, params)
        q1, q2, _, _ = world.joint_state()
        worst = max(worst, abs(q1 - q[0]), abs(q2 - q[1]))
    return worst, world.pivot_gap()


def test_pymunk_free_swing_matches_rk4():
    """A violent 2 s free swing of the paper's arm at dt = 1e-3 stays within 2e-2 rad of
    the analytic model (measured: 7.4e-3 rad, pivot gap 1.3e-6 m)."""
    worst, gap = _swing_error(ArmParameters(), 1e-3)
    assert worst < 2e-2
    assert gap < 5e-5


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_pymunk_swing_error_is_first_order_in_dt():
    """For a lighter arm with a payload the gap is larger (3.2e-2 rad at 1e-3 s) but halves
    with dt (1.6e-2 rad at 5e-4 s): pymunk's semi-implicit Euler, not a modelling error."""
    params = PARAMS[1]
    coarse, _ = _swing_error(params, 1e-3)
    fine, _ = _swing_error(params, 5e-4)
    assert fine < 0.6 * coarse
    assert fine < 2e-2


def test_pymunk_matches_model_with_torque_and_friction():
    """Constant torques and viscous friction: pymunk follows the analytic model."""
    params = ArmParameters(joint_viscous_friction=(0.5, 0.3), payload_mass=0.4)
    dt = 1e-3
    world = ArmWorld(params, None, dt)
    q, dq = np.array([0.5, -1.0]), np.zeros(2)
    world.set_joint_state(q, dq)
    torque = np.array([20.0, 5.0])
    worst = 0.0
    for _ in range(1000):
        world.step(*torque)
        q, dq = rk4_step(q, dq, torque, dt, params)
        worst = max(worst, np.max(np.abs(np.array(world.joint_state()[:2]) - q)))
    assert worst < 2e-2


@pytest.mark.parametrize("bad", [
    {"link_masses": (-1.0, 1.0)}, {"link_lengths": (0.0, 1.0)}, {"link_inertias": (1.0, -0.1)},
    {"payload_mass": -0.1}, {"link_centroids": (1.5, 0.5)}, {"gravity": float("nan")},
    {"joint_viscous_friction": (-1.0, 0.0)},
])
def test_invalid_arm_parameters_rejected(bad):
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name):
        ArmParameters(**bad)
