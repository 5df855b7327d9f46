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

from numpy.typing import ArrayLike

from affenv.model import ArmParameters, cartesian_inverse_dynamics
from affenv.observation import Observation
from baselines.common import (
    AxisValue,
    Controller,
    action_bound_from_env,
    dt_from_env,
    env_attribute,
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
        self._compensate_friction = bool(self.config.compensate_friction
                                         and any(self.params.joint_viscous_friction))

    @classmethod
    def from_env(cls, env: Any, config: OracleConfig | None = None) -> Oracle:
        """Controller with ``dt``, the force bound and the true arm parameters of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env),
                   params=env_attribute(env, "arm_params"))

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        # per axis, plain floats for one env and columns for a batch: the same arithmetic
        kp, kv = self.kp, self.kv
        ax, ay = axes
        acc = (ax.xddot_r - kv * (ax.xdot - ax.xdot_r) - kp * (ax.x - ax.x_r),
               ay.xddot_r - kv * (ay.xdot - ay.xdot_r) - kp * (ay.x - ay.x_r))
        fx, fy = cartesian_inverse_dynamics((ax.q, ay.q), (ax.qdot, ay.qdot),
                                            (ax.xdot, ay.xdot), acc, self.params,
                                            viscous_friction=self._compensate_friction)
        return [fx + ax.tau_e, fy + ay.tau_e]
