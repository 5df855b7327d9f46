"""The paper's PD baseline (Section V, A): ``tau = -K1 z1 - K2 z2``.

``z1 = x - x_r`` (m), ``z2 = xdot - xdot_r`` (m/s); ``K1 = diag(800, 800)`` N/m and
``K2 = diag(200, 200)`` N s/m. Taken literally: no gravity compensation, no contact-force
feed-forward, so the arm sags under gravity by about ``|G| / K1`` (a few cm).

What a control engineer adds first (``PDConfig(gravity_compensation=True,
force_feedforward=True)``, the ``PD-tuned`` variant with gains tuned on training seeds):
``tau = -K1 z1 - K2 z2 + G(q) + tau_e``, with ``G`` the Cartesian gravity force of the
*nominal* arm model (N, base frame; the controller never reads the scenario's true plant)
and ``tau_e`` the measured contact force fed forward.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from affenv.parts.observation import Observation
from affenv.sim.model import ArmParameters, cartesian_inverse_dynamics
from baselines.common import (
    AxisValue,
    Controller,
    Gain,
    action_bound_from_env,
    as_gain,
    dt_from_env,
    env_attribute,
)


@dataclass(frozen=True)
class PDConfig:
    """Gains of the PD law. ``k1``: stiffness in N/m; ``k2``: damping in N s/m (per axis)."""

    k1: Gain = 800.0
    k2: Gain = 200.0
    #: add the nominal model's Cartesian gravity force G(q) (N)
    gravity_compensation: bool = False
    #: add the measured contact force tau_e (N)
    force_feedforward: bool = False


class PD(Controller):
    """Stateless PD tracking of the impedance reference ``x_r``."""

    name = "PD"

    def __init__(self, config: PDConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None,
                 params: ArmParameters | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or PDConfig()
        #: the nominal arm model of the gravity compensation
        self.params = params if params is not None else ArmParameters()
        self._gravity = bool(self.config.gravity_compensation)
        self._feedforward = bool(self.config.force_feedforward)
        self.k1 = as_gain("k1", self.config.k1)
        self.k2 = as_gain("k2", self.config.k2)
        self._gains = tuple(zip(self.k1.tolist(), self.k2.tolist(), strict=True))  # per axis

    @classmethod
    def from_env(cls, env: Any, config: PDConfig | None = None) -> PD:
        """Controller with ``dt``, the force bound and the nominal arm model of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env),
                   params=env_attribute(env, "arm_params"))

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        force = [-k1 * (a.x - a.x_r) - k2 * (a.xdot - a.xdot_r)
                 for a, (k1, k2) in zip(axes, self._gains, strict=True)]
        ax, ay = axes
        if self._gravity:
            # D xddot + C xdot + G at rest is G alone (no friction term)
            gx, gy = cartesian_inverse_dynamics((ax.q, ay.q), (ax.qdot, ay.qdot), (0.0, 0.0),
                                                (0.0, 0.0), self.params,
                                                viscous_friction=False)
            force = [force[0] + gx, force[1] + gy]
        if self._feedforward:
            force = [force[0] + ax.tau_e, force[1] + ay.tau_e]
        return force
