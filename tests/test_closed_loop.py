"""Closed-loop checks of the baselines on the paper's 10 s scenario (default ArmWall-v0:
the circle against the compliant 5000 N/m wall, dt = 1e-3).

Bounds are measured figures (docs/reproduction.md, seed 0) with a stated margin: 1.5x the
measured RMS error after 2 s and peak contact force, for a drift in the numerics or a
library update, never enough to hide a broken controller (AFIC's error is twice
AFFTCFIC's, a lost controller's is tens of centimetres).
"""

import gymnasium as gym
import numpy as np
import pytest

from affenv.benchmark.metrics import episode_metrics
from affenv.envs.rollout import run_episode
from baselines import AFFTCFIC, AFIC, CONTROLLERS, AFFTCFICConfig

MARGIN = 1.5
# controller: (RMS e_x after 2 s, RMS e_y after 2 s, peak |tau_e|) measured, m and N.
MEASURED = {
    "PD": (6.25e-3, 5.35e-3, 12.1),
    "AFIC": (30.1e-3, 19.9e-3, 25.0),
    "AFFTCFIC": (14.2e-3, 3.77e-3, 79.6),
    "Oracle": (0.0198e-3, 0.00412e-3, 11.0),
}

# Not marked slow: the seven runs take about 10 s, and they belong in the quick loop (the
# mutation check, tools/mutation_check.py, runs only that).


@pytest.mark.parametrize("name", list(MEASURED))
def test_paper_scenario_within_measured_bounds(name):
    env = gym.make("affenv/ArmWall-v0")
    rollout = run_episode(env, CONTROLLERS[name].from_env(env), seed=0)
    m = episode_metrics(rollout, env.unwrapped.target_impedance)
    assert rollout.failure is None
    assert rollout.t[-1] == pytest.approx(10.0)
    # The circle really meets the wall (measured: 34 % of the run in contact for PD, AFIC
    # and the Oracle; 6.4 % for AFFTCFIC, which bounces off the wall instead of following it).
    assert m["contact_fraction"] > 0.04
    ex, ey, peak = MEASURED[name]
    assert m["rms_error_x_after_2s"] < MARGIN * ex
    assert m["rms_error_y_after_2s"] < MARGIN * ey
    assert m["peak_contact_force"] < MARGIN * peak


def test_afftcfic_without_finite_time_terms_approaches_afic():
    """S1 = S2 = K_r = h1 = 0 and a fast differentiator leave AFFTCFIC's backstepping with
    the filtered alpha in place of AFIC's exact one: the trajectories nearly coincide
    (measured 2.7 mm RMS apart), unlike the paper's AFFTCFIC (46 mm)."""
    env = gym.make("affenv/ArmWall-v0")
    x_afic = run_episode(env, AFIC.from_env(env), seed=0)["x"]

    def distance(config):
        x = run_episode(env, AFFTCFIC.from_env(env, config), seed=0)["x"]
        return float(np.sqrt(np.mean(np.sum((x - x_afic) ** 2, axis=1))))

    reduced = distance(AFFTCFICConfig(s1=0.0, s2=0.0, kr=0.0, h1=0.0, r1=50.0, r2=5.0))
    paper = distance(AFFTCFICConfig())
    assert reduced < 5e-3
    assert reduced < 0.2 * paper


def test_paper_gains_fail_at_rigid_wall_and_reduced_feedforward_fixes_it():
    """The documented finding: the paper's +tau_e feed-forward with the one-step impact
    readings of a rigid wall loses the task; half the feed-forward tracks within 1 cm."""
    env = gym.make("affenv/ArmWall-v0", wall="rigid")
    paper = episode_metrics(run_episode(env, AFFTCFIC.from_env(env), seed=0),
                            env.unwrapped.target_impedance)
    half = episode_metrics(
        run_episode(env, AFFTCFIC.from_env(env, AFFTCFICConfig(force_feedforward=0.5)),
                    seed=0), env.unwrapped.target_impedance)
    assert paper["max_error_x_after_2s"] > 0.1
    assert half["rms_error_x_after_2s"] < 0.01 and half["rms_error_y_after_2s"] < 0.01
