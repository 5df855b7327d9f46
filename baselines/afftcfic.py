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
from baselines.adaptive import AdaptiveFuzzyConfig, FuzzyTerms, ObservableState
from baselines.common import (
    AxisValue,
    Controller,
    Gain,
    action_bound_from_env,
    all_finite,
    as_gain,
    axes_of,
    check_finite_state,
    dt_from_env,
    sign,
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


class AFFTCFIC(ObservableState, Controller):
    """The paper's controller, eq. (7), (11), (12), (16)-(19).

    :meth:`internal_state` exposes ``g_hat`` (the gravity estimate ``Ghat``, N), ``xi1``
    (the compensation signal of (12), m), ``v1`` (the compensated error, m) and ``z2`` (the
    velocity error against the filtered command, m/s) of the last call.
    """

    name = "AFFTCFIC"
    STATE_KEYS = ("g_hat", "xi1", "v1", "z2")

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
        self.terms = FuzzyTerms((self.basis_d, self.basis_c, self.basis_g), self.model)
        # per-axis gains (k1, k2, s1, s2, kr) as floats
        self._gains = tuple(zip(*(g.tolist() for g in (self.k1, self.k2, self.s1, self.s2,
                                                       self.kr)), strict=True))
        self._one: AxisValue = 1.0

    @classmethod
    def from_env(cls, env: Any, config: AFFTCFICConfig | None = None) -> AFFTCFIC:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _allocate(self, n: int) -> None:
        self.model.allocate(n)
        self.filter.allocate(n, scalar=n == 1)
        self.compensation.allocate(n, scalar=n == 1)
        self._one = 1.0 if n == 1 else np.ones(n)

    def _reset_rows(self, mask: np.ndarray) -> None:
        self.model.reset_rows(mask)
        self.filter.reset_rows(mask)
        self.compensation.reset_rows(mask)

    def _check_state(self) -> None:
        lev, comp = self.filter, self.compensation
        if not (all_finite(*lev._phi1, *lev._phi2, *comp.xi1_axes) and self.model.finite()):
            m = self.model
            check_finite_state(self.name, W_D=m.w_d, W_C=m.w_c, W_G=m.w_g, phi1=lev.phi1,
                               phi2=lev.phi2, xi1=comp.xi1)

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        beta, ff, scalar = self.beta, self.config.force_feedforward, self._n == 1
        xi1 = self.compensation.xi1_axes
        z1 = [a.x - a.x_r for a in axes]
        v1 = [z - xi for z, xi in zip(z1, xi1, strict=True)]
        alpha = [-k1 * z + a.xdot_r - s1 * signed_power(v, beta)
                 for a, z, v, (k1, _, s1, _, _) in zip(axes, z1, v1, self._gains, strict=True)]
        x1c, x1c_dot, iota1 = self.filter.outputs_axes(alpha)
        z2 = [a.xdot - c for a, c in zip(axes, x1c, strict=True)]
        v2 = z2
        est, g_hat = self.terms.estimate([a.x for a in axes], [a.xdot for a in axes], x1c,
                                         x1c_dot, self._one)
        tau = [-k2 * z + ff * a.tau_e + e - v - s2 * signed_power(w, beta) - kr * sign(w)
               for a, z, e, v, w, (_, k2, _, s2, kr)
               in zip(axes, z2, axes_of(est, scalar), v1, v2, self._gains, strict=True)]
        self._diagnostics = {"alpha": alpha, "x_1c": x1c, "xdot_1c": x1c_dot, "xi1": xi1,
                             "z1": z1, "v1": v1, "z2": z2, "g_hat": g_hat}
        self.filter.advance_axes(iota1)
        self.compensation.advance_axes([c - al for c, al in zip(x1c, alpha, strict=True)])
        self.terms.advance(v2)
        return tau
