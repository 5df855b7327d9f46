"""AFIC: adaptive fuzzy impedance control, the comparison method of the paper's reference [17].

[17]'s law is not printed in the paper; it is reconstructed as the paper's own backstepping
design *without* the finite-time terms (``S1``, ``S2``, ``K_r``, ``h1``) and *without* the command
filter, the virtual control's derivative being computed exactly from the measurements:

    z1 = x - x_r,                 alpha = -K1 z1 + xdot_r,
    alpha_dot = -K1 (xdot - xdot_r) + xddot_r,     z2 = xdot - alpha,
    tau = -K2 z2 + tau_e + Dhat alpha_dot + Chat alpha + Ghat - z1,

with the FLS estimates and updating laws (17)-(19) in which ``x_1c -> alpha``,
``xdot_1c -> alpha_dot`` and ``v2 = z2``; FLS inputs ``Z_D = [x, xdot, alpha, alpha_dot]``,
``Z_C = [x, xdot, alpha]``, ``Z_G = [x, xdot]``. Paper gains: ``K1 = diag(6, 6)`` 1/s,
``K2 = diag(8, 8)`` N s/m, ``Gamma = 20``, ``sigma = 0.01``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from affenv.observation import Observation
from baselines.adaptive import AdaptiveFuzzyConfig
from baselines.common import (
    Controller,
    FloatArray,
    Gain,
    action_bound_from_env,
    as_gain,
    check_finite_state,
    dt_from_env,
)


@dataclass(frozen=True)
class AFICConfig(AdaptiveFuzzyConfig):
    """AFIC gains (plus the FLS fields of :class:`~baselines.adaptive.AdaptiveFuzzyConfig`).

    Attributes:
        k1: ``K1``, 1/s (per axis).
        k2: ``K2``, N s/m (per axis).
    """

    k1: Gain = 6.0
    k2: Gain = 8.0


class AFIC(Controller):
    """Adaptive fuzzy backstepping impedance controller (reconstruction of [17])."""

    name = "AFIC"

    def __init__(self, config: AFICConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or AFICConfig()
        self.k1 = as_gain("k1", self.config.k1)
        self.k2 = as_gain("k2", self.config.k2)
        (self.basis_d, self.basis_c, self.basis_g), self.model = self.config.build(self.dt)
        #: signals of the last call (for plots), each of shape (n, 2)
        self.last: dict[str, FloatArray] = {}

    @classmethod
    def from_env(cls, env: Any, config: AFICConfig | None = None) -> AFIC:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _allocate(self, n: int) -> None:
        self.model.allocate(n)

    def _reset_rows(self, mask: np.ndarray) -> None:
        self.model.reset_rows(mask)

    def _check_state(self) -> None:
        m = self.model
        check_finite_state(self.name, W_D=m.w_d, W_C=m.w_c, W_G=m.w_g)

    def _act(self, obs: Observation) -> FloatArray:
        z1 = obs.x - obs.x_r
        alpha = -self.k1 * z1 + obs.xdot_r
        alpha_dot = -self.k1 * (obs.xdot - obs.xdot_r) + obs.xddot_r
        z2 = obs.xdot - alpha
        phi_d = self.basis_d(np.concatenate([obs.x, obs.xdot, alpha, alpha_dot], axis=-1))
        phi_c = self.basis_c(np.concatenate([obs.x, obs.xdot, alpha], axis=-1))
        phi_g = self.basis_g(np.concatenate([obs.x, obs.xdot], axis=-1))
        d_hat, c_hat, g_hat = self.model.estimates(phi_d, phi_c, phi_g)
        tau = (-self.k2 * z2 + self.config.force_feedforward * obs.tau_e
               + np.einsum("nij,nj->ni", d_hat, alpha_dot)
               + np.einsum("nij,nj->ni", c_hat, alpha) + g_hat - z1)
        self.last = {"alpha": alpha, "alpha_dot": alpha_dot, "z1": z1, "z2": z2, "g_hat": g_hat}
        self.model.advance(phi_d, phi_c, phi_g, alpha_dot, alpha, z2)
        return tau
