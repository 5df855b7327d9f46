"""AFFTCFIC: the paper's adaptive fuzzy finite-time command-filtered impedance controller.

Per step, with ``sig(v)^beta = |v|^beta sign(v)`` (:func:`baselines.common.signed_power`):

    z1 = x - x_r,   v1 = z1 - xi1,
    alpha = -K1 z1 + xdot_r - S1 sig(v1)^beta                                       (11)
    (x_1c, xdot_1c) = Levant(alpha)                                                  (7)
    z2 = xdot - x_1c,   v2 = z2   (xi2 = 0)
    tau = -K2 z2 + tau_e + Dhat xdot_1c + Chat x_1c + Ghat - v1
          - S2 sig(v2)^beta - K_r sign(v2)                                           (16)

then one Euler step of the filter (7), the compensation signal (12) and the updating laws
(17)-(19). FLS inputs ``Z_D = [x, xdot, x_1c, xdot_1c]``, ``Z_C = [x, xdot, x_1c]``,
``Z_G = [x, xdot]``.

Paper gains: ``K1 = diag(6, 6)`` 1/s, ``K2 = diag(8, 8)`` N s/m, ``S1 = diag(2, 2)``
(m^(1-beta)/s), ``S2 = diag(2, 2)`` (N (s/m)^beta), ``beta = 0.6`` (printed gamma), ``h1 = 1``
m/s, ``R1 = 20``, ``R2 = 0.6``, ``Gamma = 20``, ``sigma = 0.01``. ``K_r`` is not given: 0.1 N
(small, so that the discontinuous term chatters by at most 0.1 N; Remark 2 itself warns that a
large ``K_r`` chatters).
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
    signed_power,
)
from baselines.compensation import CompensationSignal
from baselines.levant import LevantDifferentiator, Output


@dataclass(frozen=True)
class AFFTCFICConfig(AdaptiveFuzzyConfig):
    """AFFTCFIC gains (plus the FLS fields of :class:`~baselines.adaptive.AdaptiveFuzzyConfig`).

    Attributes:
        k1: ``K1``, 1/s.  k2: ``K2``, N s/m.  s1: ``S1``.  s2: ``S2``.  (per axis)
        beta: finite-time exponent, ``0 < beta < 1`` (the paper's gamma = 0.6).
        h1: compensation-signal gain of (12), m/s.
        kr: ``K_r`` of (16), N (per axis); not given in the paper.
        r1, r2: Levant differentiator gains ``R1``, ``R2`` of (7).
        differentiator_output: ``"iota1"`` (Lemma 4, default) or ``"phi2"`` (literal text).
    """

    k1: Gain = 6.0
    k2: Gain = 8.0
    s1: Gain = 2.0
    s2: Gain = 2.0
    beta: float = 0.6
    h1: float = 1.0
    kr: Gain = 0.1
    r1: float = 20.0
    r2: float = 0.6
    differentiator_output: Output = "iota1"


class AFFTCFIC(Controller):
    """The paper's controller, eq. (7), (11), (12), (16)-(19)."""

    name = "AFFTCFIC"

    def __init__(self, config: AFFTCFICConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None) -> None:
        super().__init__(dt, action_bound)
        cfg = self.config = config or AFFTCFICConfig()
        self.k1 = as_gain("k1", cfg.k1)
        self.k2 = as_gain("k2", cfg.k2)
        self.s1 = as_gain("s1", cfg.s1)
        self.s2 = as_gain("s2", cfg.s2)
        self.kr = as_gain("kr", cfg.kr)
        if not 0.0 < cfg.beta <= 1.0:
            raise ValueError(f"beta must lie in (0, 1], got {cfg.beta!r}")
        self.beta = float(cfg.beta)
        (self.basis_d, self.basis_c, self.basis_g), self.model = cfg.build(self.dt)
        self.filter = LevantDifferentiator(cfg.r1, cfg.r2, self.dt, 2, cfg.differentiator_output)
        self.compensation = CompensationSignal(self.k1, cfg.h1, self.dt)
        #: signals of the last call (for plots such as the paper's Fig. 8), shape (n, 2)
        self.last: dict[str, FloatArray] = {}

    @classmethod
    def from_env(cls, env: Any, config: AFFTCFICConfig | None = None) -> AFFTCFIC:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _allocate(self, n: int) -> None:
        self.model.allocate(n)
        self.filter.allocate(n)
        self.compensation.allocate(n)

    def _reset_rows(self, mask: np.ndarray) -> None:
        self.model.reset_rows(mask)
        self.filter.reset_rows(mask)
        self.compensation.reset_rows(mask)

    def _check_state(self) -> None:
        m = self.model
        check_finite_state(self.name, W_D=m.w_d, W_C=m.w_c, W_G=m.w_g, phi1=self.filter.phi1,
                           phi2=self.filter.phi2, xi1=self.compensation.xi1)

    def _act(self, obs: Observation) -> FloatArray:
        z1 = obs.x - obs.x_r
        v1 = z1 - self.compensation.xi1
        alpha = -self.k1 * z1 + obs.xdot_r - self.s1 * signed_power(v1, self.beta)
        x1c, x1c_dot, iota1 = self.filter.outputs(alpha)
        z2 = obs.xdot - x1c
        v2 = z2
        phi_d = self.basis_d(np.concatenate([obs.x, obs.xdot, x1c, x1c_dot], axis=-1))
        phi_c = self.basis_c(np.concatenate([obs.x, obs.xdot, x1c], axis=-1))
        phi_g = self.basis_g(np.concatenate([obs.x, obs.xdot], axis=-1))
        d_hat, c_hat, g_hat = self.model.estimates(phi_d, phi_c, phi_g)
        tau = (-self.k2 * z2 + self.config.force_feedforward * obs.tau_e
               + np.einsum("nij,nj->ni", d_hat, x1c_dot)
               + np.einsum("nij,nj->ni", c_hat, x1c) + g_hat - v1
               - self.s2 * signed_power(v2, self.beta) - self.kr * np.sign(v2))
        self.last = {"alpha": alpha, "x_1c": x1c, "xdot_1c": x1c_dot, "xi1": self.compensation.xi1,
                     "z1": z1, "v1": v1, "z2": z2, "g_hat": g_hat}
        self.filter.advance(iota1)
        self.compensation.advance(x1c - alpha)
        self.model.advance(phi_d, phi_c, phi_g, x1c_dot, x1c, v2)
        return tau
