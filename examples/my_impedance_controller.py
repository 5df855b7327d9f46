"""A user's own impedance controller, scored under the benchmark protocol.

    affenv-eval --protocol v1 --methods examples/my_impedance_controller.py:GravityCompensatedPD \
        PD --out scores/

PD tracking of the impedance reference x_r with the contact force fed forward and the
arm's gravity compensated with the *nominal* model (controllers never read the scenario's
true plant). Anything with ``from_env(env)`` and SB3's ``predict`` works the same way.
"""

import numpy as np

from affenv.model import cartesian_dynamics
from affenv.observation import unpack_observation


class GravityCompensatedPD:
    def __init__(self, params, bound, kp=800.0, kd=200.0):
        self.params, self.bound, self.kp, self.kd = params, bound, kp, kd

    @classmethod
    def from_env(cls, env):
        """Gains in N/m and N s/m; the nominal arm and the force bound (N) of ``env``."""
        return cls(env.unwrapped.arm_params, env.action_space.high)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = unpack_observation(observation)
        _, _, gravity = cartesian_dynamics(o.q, o.qdot, self.params)  # N, base frame
        force = (-self.kp * (o.x - o.x_r) - self.kd * (o.xdot - o.xdot_r)
                 + gravity + o.tau_e)
        return np.clip(force, -self.bound, self.bound).astype(np.float32), state
