"""A user's own impedance controller, scored under the benchmark protocol.

    affenv-eval --protocol --methods examples/my_impedance_controller.py:GravityCompensatedPD \
        PD --out scores/

PD tracking of the impedance reference x_r with the contact force fed forward and the
arm's gravity compensated with the *nominal* model (controllers never read the scenario's
true plant). Anything with ``from_env(env)`` and SB3's ``predict`` works the same way.

**The fast path.** ``acts_on_batches = True`` tells the scorer that ``from_env`` also takes
the task's vector env (``gym.make_vec``) and that ``predict`` takes a batch of observations
``(n, 22)`` with a per-row ``episode_start``: a preset's seeds then run side by side in one
vector env, as the built-in controllers do (the same records as one episode per job; without
the attribute each episode is a job of its own, about ten times slower per episode).
"""

import numpy as np

from affenv.parts.observation import unpack_observation
from affenv.sim.model import cartesian_inverse_dynamics


class GravityCompensatedPD:
    #: from_env takes a vector env too, predict a batch (n, 22): scored in batches
    acts_on_batches = True

    def __init__(self, params, bound, kp=800.0, kd=200.0):
        self.params, self.bound, self.kp, self.kd = params, bound, kp, kd

    @classmethod
    def from_env(cls, env):
        """Gains in N/m and N s/m; the nominal arm and the force bound (N) of ``env``, one
        env or a vector env (whose rows share them)."""
        vector = hasattr(env, "single_action_space")
        params = env.get_attr("arm_params")[0] if vector else env.unwrapped.arm_params
        space = env.single_action_space if vector else env.action_space
        return cls(params, space.high)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        o = unpack_observation(observation)  # fields of shape (2,) or (n, 2)
        q, qdot = o.q.T, o.qdot.T  # (joint 1, joint 2), floats or columns
        # the Cartesian gravity force (N, base frame): D xddot + C xdot + G at rest
        gravity = np.stack(cartesian_inverse_dynamics(q, qdot, (0.0, 0.0), (0.0, 0.0),
                                                      self.params, viscous_friction=False),
                           axis=-1)
        force = (-self.kp * (o.x - o.x_r) - self.kd * (o.xdot - o.xdot_r)
                 + gravity + o.tau_e)
        return np.clip(force, -self.bound, self.bound).astype(np.float32), state
