"""AFFTCFIC: the paper's adaptive fuzzy finite-time command-filtered impedance controller.

Per step, with ``sig(v)^beta = |v|^beta sign(v)`` (:func:`baselines.common.signed_power`)::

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
from numpy.typing import ArrayLike, NDArray

from affenv.util.validation import check_range
from baselines import laws
from baselines.adaptive import AdaptiveFuzzyConfig, FuzzyTerms, ObservableState
from baselines.common import (
    Controller,
    Gain,
    action_bound_from_env,
    as_gain,
    check_finite_state,
    dt_from_env,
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

    The law runs compiled (:func:`baselines.laws.afftcfic`, through
    :func:`baselines.laws.compiled`), row by
    row, on one environment or a batch; a batch row gives exactly the numbers of a single
    environment. The state of every row (filter, compensation signal, diagnostics) is one row
    of :attr:`state` (columns
    ``baselines.laws.S_*``), the weights are ``self.model.weights``.

    :meth:`internal_state` exposes ``g_hat`` (the gravity estimate ``Ghat``, N), ``xi1``
    (the compensation signal of (12), m), ``v1`` (the compensated error, m) and ``z2`` (the
    velocity error against the filtered command, m/s) of the last call.
    """

    name = "AFFTCFIC"
    STATE_KEYS = ("g_hat", "xi1", "v1", "z2")
    _compiled = True

    def __init__(self, config: AFFTCFICConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None) -> None:
        super().__init__(dt, action_bound)
        cfg = self.config = config or AFFTCFICConfig()
        self.k1 = as_gain("k1", cfg.k1)
        self.k2 = as_gain("k2", cfg.k2)
        self.s1 = as_gain("s1", cfg.s1)
        self.s2 = as_gain("s2", cfg.s2)
        self.kr = as_gain("kr", cfg.kr)
        self.beta = check_range("beta", cfg.beta, 0.0, 1.0, low_open=True)
        (self.basis_d, self.basis_c, self.basis_g), self.model = cfg.build(self.dt)
        # The blocks check and hold the filter's and the compensation's parameters; their
        # state for this controller is kept in `state` by the compiled law.
        levant = LevantDifferentiator(cfg.r1, cfg.r2, self.dt, 2, cfg.differentiator_output)
        compensation = CompensationSignal(self.k1, cfg.h1, self.dt)
        self.terms = FuzzyTerms((self.basis_d, self.basis_c, self.basis_g), self.model)
        p = np.zeros(laws.P_SIZE)
        for offset, gain in ((laws.P_K1, compensation.k1), (laws.P_K2, self.k2),
                             (laws.P_S1, self.s1), (laws.P_S2, self.s2), (laws.P_KR, self.kr)):
            p[offset:offset + 2] = gain
        if self.action_bound is not None:
            p[laws.P_BOUND:laws.P_BOUND + 2] = self.action_bound
            p[laws.P_HAS_BOUND] = 1.0
        p[laws.P_BETA], p[laws.P_H1] = self.beta, compensation.h1
        p[laws.P_R1], p[laws.P_R2], p[laws.P_DT] = levant.r1, levant.r2, levant.dt
        p[laws.P_FF] = cfg.force_feedforward
        p[laws.P_GAMMA], p[laws.P_SIGMA] = self.model.gamma, self.model.sigma
        p[laws.P_IOTA1] = 1.0 if levant.output == "iota1" else 0.0
        #: the parameter vector of the compiled law (offsets ``baselines.laws.P_*``)
        self.parameters = p
        self._table = self.terms.bank.table
        self._kernels = laws.compiled()
        self._allocate(0)

    @classmethod
    def from_env(cls, env: Any, config: AFFTCFICConfig | None = None) -> AFFTCFIC:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _allocate(self, n: int) -> None:
        self.model.allocate(n)
        #: one row of state per environment (columns ``baselines.laws.S_*``)
        self.state = np.zeros((n, laws.S_SIZE))
        self.state[:, laws.S_FRESH] = 1.0
        self._log_mu = np.empty((n, 3, self.terms.bank.n_rules))
        self._views = self._diagnostic_views()

    def _diagnostic_views(self) -> dict[str, NDArray[np.float64]]:
        """``name -> (n, 2)`` views of the diagnostic columns of :attr:`state`."""
        first = laws.S_DIAGNOSTICS
        return {key: self.state[:, first + 2 * k:first + 2 * k + 2]
                for k, key in enumerate(laws.AFFTCFIC_DIAGNOSTICS)}

    def __getstate__(self) -> dict[str, Any]:
        # views into `state` would unpickle as copies, and the compiled kernels are the module's
        state = self.__dict__.copy()
        state.pop("_views")
        state.pop("_kernels")
        state["_diagnostics_set"] = bool(state.pop("_diagnostics"))
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        had_diagnostics = state.pop("_diagnostics_set")
        self.__dict__.update(state)
        self._kernels = laws.compiled()
        self._views = self._diagnostic_views()
        self._diagnostics = self._views if had_diagnostics else {}

    def row_state(self, rows: Any) -> tuple[NDArray[np.float64], ...]:
        """Copies of rows' laws state and fuzzy weights (see :meth:`Controller.row_state`)."""
        return self.state[rows].copy(), self.model.weights[rows].copy()

    def set_row_state(self, rows: Any, state: tuple[NDArray[np.float64], ...]) -> None:
        self.state[rows], self.model.weights[rows] = state

    def _reset_rows(self, mask: np.ndarray) -> None:
        self.model.reset_rows(mask)
        self.state[mask] = 0.0
        self.state[mask, laws.S_FRESH] = 1.0

    def _state_error(self) -> None:
        s, m = self.state, self.model
        check_finite_state(self.name, W_D=m.w_d, W_C=m.w_c, W_G=m.w_g,
                           phi1=s[:, laws.S_PHI1:laws.S_PHI1 + 2],
                           phi2=s[:, laws.S_PHI2:laws.S_PHI2 + 2],
                           xi1=s[:, laws.S_XI1:laws.S_XI1 + 2])

    def _act_rows(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """The compiled law on observations ``(n, 22)``: the clipped float32 force ``(n, 2)``."""
        action = np.empty((obs.shape[0], 2), dtype=np.float32)
        status = self._kernels.afftcfic(obs, self.parameters, self.state, self._table,
                                        self._log_mu, self.model.weights, action)
        if status & laws.OBSERVATION_NOT_FINITE:
            raise ValueError(f"{self.name}: observation contains non-finite values: {obs!r}")
        self._diagnostics = self._views
        if status:
            if status & laws.FORCE_NOT_FINITE:
                tau = self.state[:, laws.S_TAU:laws.S_TAU + 2]
                raise FloatingPointError(f"{self.name}: control law produced a non-finite force "
                                         f"{tau!r} for observation {obs!r}")
            self._state_error()
        return action
