"""Oracle: computed-torque impedance tracking with the *true* arm model (not in the paper).

    tau = D (xddot_r - Kv (xdot - xdot_r) - Kp (x - x_r)) + C xdot + G + tau_e + J^-T b qdot,

with ``D, C, G`` of :func:`affenv.model.cartesian_dynamics` at the measured ``q, qdot`` and
``b`` the true viscous joint friction (zero by default; Coulomb friction is not compensated).
With an exact model the tracking error obeys ``e'' + Kv e' + Kp e = 0``; the defaults put both
poles at ``-wn = -30`` rad/s (``Kp = wn^2``, ``Kv = 2 wn``). It is the upper reference for what
model knowledge buys; it is the only controller that reads ``env.unwrapped.arm_params``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from affenv.model import ArmParameters, cartesian_dynamics, jacobian
from affenv.observation import Observation
from baselines.common import (
    AxisValue,
    Controller,
    action_bound_from_env,
    axes_of,
    dt_from_env,
    env_attribute,
    rows_of,
)


@dataclass(frozen=True)
class OracleConfig:
    """``wn``: natural frequency of the error dynamics (rad/s); ``zeta``: damping ratio."""

    wn: float = 30.0
    zeta: float = 1.0
    compensate_friction: bool = True


class Oracle(Controller):
    """Computed-torque controller with the true :class:`~affenv.model.ArmParameters`."""

    name = "Oracle"

    def __init__(self, config: OracleConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None,
                 params: ArmParameters | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or OracleConfig()
        if not (self.config.wn > 0 and self.config.zeta >= 0):
            raise ValueError(f"need wn > 0 and zeta >= 0, got {self.config!r}")
        self.params = params if params is not None else ArmParameters()
        self.kp = self.config.wn**2
        self.kv = 2.0 * self.config.zeta * self.config.wn
        self._friction = np.asarray(self.params.joint_viscous_friction, dtype=float)
        self._compensate_friction = bool(self.config.compensate_friction
                                         and np.any(self._friction))

    @classmethod
    def from_env(cls, env: Any, config: OracleConfig | None = None) -> Oracle:
        """Controller with ``dt``, the force bound and the true arm parameters of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env),
                   params=env_attribute(env, "arm_params"))

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        kp, kv = self.kp, self.kv
        q, qdot = rows_of([a.q for a in axes]), rows_of([a.qdot for a in axes])
        d, c, g = cartesian_dynamics(q, qdot, self.params)
        acc = rows_of([a.xddot_r - kv * (a.xdot - a.xdot_r) - kp * (a.x - a.x_r) for a in axes])
        xdot = rows_of([a.xdot for a in axes])
        tau = (d @ acc[:, :, None] + c @ xdot[:, :, None])[:, :, 0] + g
        tau += rows_of([a.tau_e for a in axes])
        if self._compensate_friction:
            joint_torque = self._friction * qdot
            jac_t = np.swapaxes(jacobian(q, self.params), -1, -2)
            tau = tau + np.linalg.solve(jac_t, joint_torque[..., None])[..., 0]
        return axes_of(tau, self._n == 1)
