"""Rewards and costs from worked examples: every term recomputed by hand in the test from
the documented definition and the step's ``info``, never through the code under test
(``physics_step_cost``, ``TargetImpedance.residual``, the environments' own sums).

Base environments (``affenv/ArmWall-v0``, ``envs/_docs.py``):
``reward = -(tracking_weight |x - x_r|^2 + effort_weight |tau|^2)``, ``tau`` the applied
Cartesian force. Residual environment (``residual="force"``, default), per agent step:
``cost_tracking`` = mean over its physics steps of ``|x - x_r|^2 / error_scale^2``;
``cost_force`` = mean of ``in_contact |r|^2 / force_scale^2`` with
``r = M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` and ``xdd`` the backward
difference of ``xdot`` over ``dt``; ``reward_effort = -(residual_weight |a|^2 +
change_weight |a - a_prev|^2)``; the applied residual is ``residual_scale * force_bound * a``.
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import PD

# the paper's target impedance (Section V), the environments' default
M_D, B_D, K_D = 1.0, 15.0, 60.0


def test_base_reward_first_step_is_the_paper_start_error():
    """After the first step (t = 1 ms, no contact so x_r = x_d) the arm has moved by
    micrometres from x(0) = (0.4, 1.0) m and x_d = (0.7 - 0.2 cos t, 0.7 + 0.2 sin t):
    |x - x_r|^2 = (0.1 - 2e-8)^2 + (0.3 - 2e-4)^2 = 0.09988 m^2, tracking -24.970 at
    250 per m^2; the effort of (30, -40) N at 1e-4 per N^2 is -0.25."""
    env = gym.make("affenv/ArmWall-v0", tracking_weight=250.0, effort_weight=1e-4)
    env.reset(seed=0)
    _, reward, _, _, info = env.step(np.array([30.0, -40.0], np.float32))
    t = 1e-3
    by_hand = -250.0 * ((0.4 - 0.7 + 0.2 * math.cos(t)) ** 2 + (1.0 - 0.7 - 0.2 * math.sin(t)) ** 2)
    assert by_hand == pytest.approx(-24.970, abs=1e-3)
    assert info["reward_tracking"] == pytest.approx(by_hand, rel=2e-4)
    assert info["reward_effort"] == pytest.approx(-0.25, rel=1e-12)
    assert reward == pytest.approx(info["reward_tracking"] - 0.25, rel=1e-12)


def test_base_reward_terms_by_hand_through_contact():
    """Every step of a PD run to t = 2.6 s (the wall is met at 2.09 s), then a saturated
    action: both terms recomputed from ``info``'s x, x_r and the force sent."""
    w_track, w_effort = 250.0, 1e-4
    env = gym.make("affenv/ArmWall-v0", tracking_weight=w_track, effort_weight=w_effort)
    controller = PD.from_env(env)
    obs, _ = env.reset(seed=0)
    contact = 0
    y_share = 0.0
    for _ in range(2600):
        action, _ = controller.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        assert not (terminated or truncated)
        ex = info["x"][0] - info["x_r"][0]
        ey = info["x"][1] - info["x_r"][1]
        fx, fy = float(action[0]), float(action[1])  # |action| < max_force = 1000 N
        tracking = -w_track * (ex * ex + ey * ey)
        effort = -w_effort * (fx * fx + fy * fy)
        assert info["reward_tracking"] == pytest.approx(tracking, rel=1e-12, abs=1e-300)
        assert info["reward_effort"] == pytest.approx(effort, rel=1e-12, abs=1e-300)
        assert reward == pytest.approx(tracking + effort, rel=1e-12, abs=1e-300)
        contact += bool(info["in_contact"])
        y_share = max(y_share, ey * ey / (ex * ex + ey * ey + 1e-300))
    assert contact > 300
    assert y_share > 0.5  # the y error matters in this run


def test_base_effort_penalises_the_applied_force():
    """Beyond max_force (here 100 N) the force applied, and penalised, is the bound."""
    env = gym.make("affenv/ArmWall-v0", max_force=100.0, effort_weight=1e-4)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([150.0, -200.0], np.float32))
    np.testing.assert_array_equal(info["tau"], [100.0, -100.0])
    assert info["reward_effort"] == pytest.approx(-1e-4 * 2e4, rel=1e-12)


def _action(k: int) -> np.ndarray:
    """A varying residual: zero before the wall (agent steps < 100, t < 2 s), then a
    pattern whose size and change both differ from step to step."""
    if k < 100:
        return np.zeros(2, np.float32)
    return np.array([0.4 * math.sin(0.7 * k), -0.3 * math.cos(1.3 * k) + 0.1], np.float32)


def test_residual_cost_terms_by_hand_through_contact():
    error_scale, force_scale = 0.02, 40.0
    residual_weight, change_weight = 0.03, 0.05
    residual_scale, force_bound = 0.3, 100.0  # a residual of 30 N per unit action
    env = gym.make("affenv/ArmWallResidual-v0", record=True, agent_dt=0.02,
                   error_scale=error_scale, force_scale=force_scale,
                   residual_weight=residual_weight, change_weight=change_weight,
                   residual_scale=residual_scale, force_bound=force_bound)
    env.reset(seed=0)
    n_inner, dt = 20, 1e-3
    infos, actions = [], []
    for k in range(140):  # 2.8 s
        a = _action(k)
        _, _, terminated, truncated, info = env.step(a)
        assert not (terminated or truncated), info.get("failure")
        infos.append(info)
        actions.append(a.astype(np.float64))
    rollout = env.unwrapped.physics_rollout()
    x, x_r, xdot = rollout["x"], rollout["x_r"], rollout["xdot"]
    x_d, xdot_d, xddot_d = rollout["x_d"], rollout["xdot_d"], rollout["xddot_d"]
    tau_e, contact = rollout["tau_e"], rollout["in_contact"]
    assert len(rollout.t) == 140 * n_inner + 1  # the reset row, then one per physics step
    assert contact[2000:].sum() > 100  # the hand-computed force cost is exercised

    a_prev = np.zeros(2)
    force_costs = []
    for k, (info, a) in enumerate(zip(infos, actions, strict=True)):
        track = force = 0.0
        for i in range(k * n_inner + 1, (k + 1) * n_inner + 1):
            ex, ey = x[i] - x_r[i]
            track += (ex * ex + ey * ey) / error_scale**2
            if contact[i]:
                r = [M_D * (xddot_d[i, j] - (xdot[i, j] - xdot[i - 1, j]) / dt)
                     + B_D * (xdot_d[i, j] - xdot[i, j]) + K_D * (x_d[i, j] - x[i, j])
                     - tau_e[i, j] for j in range(2)]
                force += (r[0] * r[0] + r[1] * r[1]) / force_scale**2
            # the residual applied at this physics step: 30 N per unit action
            np.testing.assert_allclose(rollout.diagnostics["residual"][i - 1],
                                       residual_scale * force_bound * a, rtol=1e-12)
        assert info["cost_tracking"] == pytest.approx(track / n_inner, rel=1e-9), k
        assert info["cost_force"] == pytest.approx(force / n_inner, rel=1e-9, abs=1e-15), k
        change = a - a_prev
        effort = residual_weight * float(a @ a) + change_weight * float(change @ change)
        assert info["reward_effort"] == pytest.approx(-effort, rel=1e-12, abs=1e-300), k
        force_costs.append(force / n_inner)
        a_prev = a
    assert max(force_costs) > 0.01  # contact steps with a sizeable impedance residual


def test_step_outcome_by_hand():
    """The step's end, the one function of both paths: the reward and its reported terms,
    and which failure a step that had not failed gets."""
    from affenv.parts.task import step_outcome
    from affenv.sim.world import NONFINITE_OBSERVATION, NONFINITE_REWARD

    # a sound step: the sum, no failure; truncated at the duration within half a step
    assert step_outcome(False, True, -2.0, -0.5, 100.0, 1.0, 10.0, 1e-3) == (
        0, -2.5, -2.0, -0.5, False, False)
    assert step_outcome(False, True, -2.0, -0.5, 100.0, 9.9996, 10.0, 1e-3)[5] is True
    # the plant diverged: the finite penalty (1 m^2 of tracking error), no new failure
    assert step_outcome(True, False, -2.0, -0.5, 100.0, 1.0, 10.0, 1e-3) == (
        0, -100.0, -2.0, -0.5, True, False)
    # values not finite: that failure; non-finite terms reported finite
    assert step_outcome(False, False, math.nan, math.inf, 100.0, 1.0, 10.0, 1e-3) == (
        NONFINITE_OBSERVATION, -100.0, -100.0, 0.0, True, False)
    # finite values, the reward overflows: the reward's failure, never truncated
    assert step_outcome(False, True, -1e308, -1e308, 100.0, 10.0, 10.0, 1e-3) == (
        NONFINITE_REWARD, -100.0, -1e308, -1e308, True, False)


def test_held_command_clips_forces_only():
    from affenv.parts.actuators import held_command

    assert held_command(150.0, -20.0, True, 100.0) == (100.0, -20.0, True)
    assert held_command(50.0, -20.0, True, 100.0) == (50.0, -20.0, False)
    assert held_command(150.0, -20.0, False, 100.0) == (150.0, -20.0, False)  # torques
