"""Oracle: computed-torque impedance tracking with a known arm model (not in the paper).

    tau = D (xddot_r - Kv (xdot - xdot_r) - Kp (x - x_r)) + C xdot + G + tau_e + J^-T b qdot,

with ``D, C, G`` of :func:`affenv.sim.model.cartesian_dynamics` at the measured ``q, qdot`` and
``b`` the true viscous joint friction (zero by default; Coulomb friction is not compensated).
With an exact model the tracking error obeys ``e'' + Kv e' + Kp e = 0``; the defaults put both
poles at ``-wn = -30`` rad/s (``Kp = wn^2``, ``Kv = 2 wn``).

What it knows (``OracleConfig.model``):

- ``"nominal"`` (``Oracle``, ``CT-tuned``): the environment's nominal arm
  (``env.unwrapped.arm_params``), not the scenario's perturbations: what a control engineer
  with a good CAD model has;
- ``"true"`` (``Oracle-true-plant``, the top of protocol v2's headline): the episode's true
  plant (``env.unwrapped.plant_params``: payload, link masses and inertias, viscous friction
  as the scenario drew them), read at every episode start (in a vector env, each row's:
  :class:`affenv.sim.model.ArmParameterColumns`). It still sees the noisy, delayed sensors and
  does not compensate Coulomb friction: it is a privileged reference, not a bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from affenv.parts.observation import Observation
from affenv.sim.model import ArmParameterColumns, ArmParameters, cartesian_inverse_dynamics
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
    #: ``"nominal"``: the env's nominal arm model; ``"true"``: the episode's true plant
    model: str = "nominal"


class Oracle(Controller):
    """Computed-torque controller with the true :class:`~affenv.sim.model.ArmParameters`."""

    name = "Oracle"

    def __init__(self, config: OracleConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None,
                 params: ArmParameters | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or OracleConfig()
        if not (self.config.wn > 0 and self.config.zeta >= 0):
            raise ValueError(f"need wn > 0 and zeta >= 0, got {self.config!r}")
        if self.config.model not in ("nominal", "true"):
            raise ValueError(f"OracleConfig.model must be 'nominal' or 'true', got "
                             f"{self.config.model!r}")
        self.kp = self.config.wn**2
        self.kv = 2.0 * self.config.zeta * self.config.wn
        self._set_params(params if params is not None else ArmParameters())
        #: the environment whose true plant a ``model="true"`` oracle reads at episode starts
        self._plant_env: Any = None

    def _set_params(self, params: ArmParameters | ArmParameterColumns) -> None:
        self.params = params
        self._compensate_friction = bool(
            self.config.compensate_friction
            and any(np.any(b) for b in self.params.joint_viscous_friction))

    @classmethod
    def from_env(cls, env: Any, config: OracleConfig | None = None) -> Oracle:
        """Controller with ``dt``, the force bound and the arm model of ``env`` that
        ``config.model`` names (``"true"``: a single env, whose plant is read anew at every
        episode start)."""
        oracle = cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env),
                     params=env_attribute(env, "arm_params"))
        if oracle.config.model == "true":
            unwrapped = getattr(env, "unwrapped", None)
            if not (hasattr(unwrapped, "plant_params") or hasattr(unwrapped, "get_attr")):
                raise ValueError("OracleConfig(model='true') reads the true plant of an "
                                 "affenv environment or of each row of its vector env, got "
                                 f"{type(env).__name__}")
            oracle._plant_env = unwrapped
        return oracle

    def _plants(self) -> ArmParameters | ArmParameterColumns:
        """The current episode's true plant (one env) or each row's (a vector env)."""
        env = self._plant_env
        if hasattr(env, "plant_params"):
            return env.plant_params
        plants = env.get_attr("plant_params")
        # one row runs the plain-float arithmetic (Controller.predict): no columns then
        return plants[0] if len(plants) == 1 else ArmParameterColumns.stack(plants)

    def predict(self, observation: ArrayLike, state: Any = None,
                episode_start: ArrayLike | None = None, deterministic: bool = True):
        if self._plant_env is not None and (episode_start is None
                                            or bool(np.any(episode_start))):
            self._set_params(self._plants())  # this episode's plant (each row's)
        return super().predict(observation, state, episode_start, deterministic)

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
