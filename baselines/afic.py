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

from affenv.parts.observation import Observation
from baselines.adaptive import AdaptiveFuzzyConfig, FuzzyTerms, ObservableState
from baselines.common import (
    AxisValue,
    Controller,
    Gain,
    action_bound_from_env,
    as_gain,
    axes_of,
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


class AFIC(ObservableState, Controller):
    """Adaptive fuzzy backstepping impedance controller (reconstruction of [17]).

    :meth:`internal_state` exposes ``g_hat`` (the gravity estimate, N), ``z1`` (m) and
    ``z2`` (m/s) of the last call.
    """

    name = "AFIC"
    STATE_KEYS = ("g_hat", "z1", "z2")

    def __init__(self, config: AFICConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or AFICConfig()
        self.k1 = as_gain("k1", self.config.k1)
        self.k2 = as_gain("k2", self.config.k2)
        (self.basis_d, self.basis_c, self.basis_g), self.model = self.config.build(self.dt)
        self.terms = FuzzyTerms((self.basis_d, self.basis_c, self.basis_g), self.model)
        self._gains = tuple(zip(self.k1.tolist(), self.k2.tolist(), strict=True))  # per axis

    @classmethod
    def from_env(cls, env: Any, config: AFICConfig | None = None) -> AFIC:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _allocate(self, n: int) -> None:
        self.model.allocate(n)

    def _reset_rows(self, mask: np.ndarray) -> None:
        self.model.reset_rows(mask)

    def _check_state(self) -> None:
        if not self.model.finite():
            m = self.model
            check_finite_state(self.name, W_D=m.w_d, W_C=m.w_c, W_G=m.w_g)

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        ff = self.config.force_feedforward
        z1 = [a.x - a.x_r for a in axes]
        alpha = [-k1 * z + a.xdot_r for a, z, (k1, _) in zip(axes, z1, self._gains, strict=True)]
        alpha_dot = [-k1 * (a.xdot - a.xdot_r) + a.xddot_r
                     for a, (k1, _) in zip(axes, self._gains, strict=True)]
        z2 = [a.xdot - al for a, al in zip(axes, alpha, strict=True)]
        est, g_hat = self.terms.step([a.x for a in axes], [a.xdot for a in axes], alpha,
                                     alpha_dot, z2)
        tau = [-k2 * w + ff * a.tau_e + e - z
               for a, z, w, e, (_, k2) in zip(axes, z1, z2, axes_of(est, self._n == 1),
                                              self._gains, strict=True)]
        self._diagnostics = {"alpha": alpha, "alpha_dot": alpha_dot, "z1": z1, "z2": z2,
                             "g_hat": g_hat}
        return tau
