"""Adaptive fuzzy estimates of D, C, G and their updating laws, paper eq. (16)-(19).

Weights (``n`` batch rows, ``l`` rules, Cartesian dimension 2):

- ``W_D`` of shape ``(n, 2, l, 2)``: ``Dhat[k, j] = sum_s phi_D[s] W_D[k, s, j]`` (kg),
- ``W_C`` of shape ``(n, 2, l, 2)``: ``Chat[k, j] = sum_s phi_C[s] W_C[k, s, j]`` (kg/s),
- ``W_G`` of shape ``(n, 2, l)``:    ``Ghat[k]    = sum_s phi_G[s] W_G[k, s]`` (N),

so ``W_D[k]`` is the paper's ``theta_Dk`` (one weight column per output ``j`` of row ``k``).
Updating laws with sigma-modification (``Gamma``, ``sigma`` scalars: the paper's
``diag(20, 20)`` and ``diag(0.01, 0.01)`` act as scalars):

    dW_Dk/dt = -Gamma (sigma W_Dk + outer(phi_D, s_D) v2k),      s_D = xdot_1c  (17)
    dW_Ck/dt = -Gamma (sigma W_Ck + outer(phi_C, s_C) v2k),      s_C = x_1c     (18)
    dW_Gk/dt = -Gamma (sigma W_Gk + phi_G v2k),                                   (19)

``v2`` in m/s. The sign makes ``Vdot`` lose the cross term ``v2^T (Dhat - D) s_D`` of the
closed loop when ``Dhat s_D`` enters the force with a plus sign, as in (16).

Fused form (the only one implemented): the three terms of (16) are linear in one weight
array ``W`` of shape ``(n, 2, F)``, ``F = 2 l_D + 2 l_C + l_G``,

    Dhat s_D + Chat s_C + Ghat = W f,    f = [phi_D (x) s_D, phi_C (x) s_C, phi_G],

and (17)-(19) are one law per weight, ``dW/dt = -Gamma (sigma W + v2 f)``
(:func:`baselines.laws.weight_rate`). ``W_D``, ``W_C`` and ``W_G`` are views into ``W``. The
arithmetic (bases, features, estimate, Euler step) is compiled, in :mod:`baselines.laws`;
``tests/test_reference_laws.py`` compares it with the per-equation sums written from the paper.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines import laws
from baselines.common import AxisValue, rows_of
from baselines.fuzzy import (
    ACCELERATION_SIGNAL,
    POSITION_SIGNAL,
    VELOCITY_SIGNAL,
    FuzzyBasis,
    LineBasisBank,
    LineFuzzyBasis,
    default_rule_bases,
)

FloatArray = NDArray[np.float64]


class ObservableState:
    """Mixin for controllers whose internal adaptive state a learner may observe.

    ``STATE_KEYS`` names signals of the last :meth:`predict` call; :meth:`internal_state`
    returns them as ``name -> array (n, 2)`` (x and y axis), the values that produced the
    last command. Units are those of the controller's docstring.
    """

    STATE_KEYS: tuple[str, ...] = ()

    def internal_state(self) -> dict[str, NDArray[np.float64]]:
        """The named internal signals of the last call, each of shape ``(n, 2)``."""
        diagnostics = self._diagnostics
        if not diagnostics:
            raise RuntimeError(f"{type(self).__name__}.internal_state() needs a predict() call "
                               f"first")
        out = {}
        for key in self.STATE_KEYS:
            value = diagnostics[key]  # per-axis values, or already rows (n, 2)
            out[key] = (np.array(value, dtype=float).reshape(-1, 2)
                        if isinstance(value, np.ndarray) else rows_of(value))
        return out


class AdaptiveFuzzyModel:
    """The three FLS weight sets of one controller, for ``n`` independent rows.

    Args:
        n_rules: ``(l_D, l_C, l_G)``.
        gamma: adaptation gain ``Gamma`` (> 0).
        sigma: leakage ``sigma`` (>= 0).
        dt: Euler step in s.
        initial: ``(W_D0, W_C0, W_G0)`` broadcastable to ``(2, l, 2)``, ``(2, l, 2)``,
            ``(2, l)``; zeros (the literal reading) if ``None``.
    """

    def __init__(self, n_rules: tuple[int, int, int], gamma: float, sigma: float, dt: float,
                 initial: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None) -> None:
        if not (np.isfinite(gamma) and gamma > 0):
            raise ValueError(f"gamma must be finite and > 0, got {gamma!r}")
        if not (np.isfinite(sigma) and sigma >= 0):
            raise ValueError(f"sigma must be finite and >= 0, got {sigma!r}")
        self.gamma, self.sigma, self.dt = float(gamma), float(sigma), float(dt)
        ld, lc, lg = self.n_rules = tuple(int(v) for v in n_rules)
        shapes = ((2, ld, 2), (2, lc, 2), (2, lg))
        if initial is None:
            initial = (0.0, 0.0, 0.0)
        self._initial = tuple(np.broadcast_to(np.asarray(w, dtype=float), s).copy()
                              for w, s in zip(initial, shapes, strict=True))
        #: slices of W_D, W_C, W_G in the fused feature axis
        self.slices = (slice(0, 2 * ld), slice(2 * ld, 2 * ld + 2 * lc),
                       slice(2 * ld + 2 * lc, 2 * ld + 2 * lc + lg))
        self.n_features = 2 * ld + 2 * lc + lg
        self._initial_fused = np.concatenate([w.reshape(2, -1) for w in self._initial], axis=1)
        self.allocate(0)

    def allocate(self, n: int) -> None:
        """Initial weights for ``n`` rows."""
        #: the fused weights ``W``, shape ``(n, 2, F)``
        self.weights = np.repeat(self._initial_fused[None], n, axis=0)

    def reset_rows(self, mask: ArrayLike) -> None:
        """Initial weights for the rows of a boolean mask."""
        self.weights[np.asarray(mask, dtype=bool)] = self._initial_fused

    def _view(self, k: int) -> FloatArray:
        n = self.weights.shape[0]
        return self.weights[:, :, self.slices[k]].reshape(n, *self._initial[k].shape)

    def _assign(self, k: int, value: ArrayLike) -> None:
        self._view(k)[...] = value

    w_d = property(lambda self: self._view(0), lambda self, v: self._assign(0, v),
                   doc="``W_D``, shape ``(n, 2, l_D, 2)`` (a view into ``weights``).")
    w_c = property(lambda self: self._view(1), lambda self, v: self._assign(1, v),
                   doc="``W_C``, shape ``(n, 2, l_C, 2)`` (a view into ``weights``).")
    w_g = property(lambda self: self._view(2), lambda self, v: self._assign(2, v),
                   doc="``W_G``, shape ``(n, 2, l_G)`` (a view into ``weights``).")

    def finite(self) -> bool:
        """True if every weight is finite (a finite sum proves it; else check each weight)."""
        return math.isfinite(np.add.reduce(self.weights, axis=None)) or bool(
            np.isfinite(self.weights).all())


class FuzzyTerms:
    """The FLS terms of the control law, ``Dhat s_D + Chat s_C + Ghat``, and their update.

    For the paper's FLS inputs ``Z_D = [x, xdot, s_C, s_D]``, ``Z_C = [x, xdot, s_C]``,
    ``Z_G = [x, xdot]`` (each a pair of axes; AFFTCFIC: ``s_C = x_1c``, ``s_D = xdot_1c``; AFIC:
    ``alpha`` and ``alpha_dot``). The three bases are evaluated together
    (:class:`~baselines.fuzzy.LineBasisBank`) and the estimate is the fused ``W f``, both by
    the compiled kernels of :mod:`baselines.laws`.

    Args:
        bases: ``(basis_D, basis_C, basis_G)`` of dimensions 8, 6, 4.
        model: the weights.
    """

    def __init__(self, bases: Sequence[LineFuzzyBasis], model: AdaptiveFuzzyModel) -> None:
        if [b.dim for b in bases] != [8, 6, 4]:
            raise ValueError(f"FLS inputs must have dimensions 8, 6, 4, got "
                             f"{[b.dim for b in bases]}")
        self.bank = LineBasisBank(bases)
        self.model = model
        l_d, l_c, l_g = model.n_rules
        if not l_d == l_c == l_g == bases[0].n_rules:
            raise ValueError("the weights and the bases disagree on the number of rules")
        self._kernels = laws.compiled()

    def step(self, x: Sequence[AxisValue], xdot: Sequence[AxisValue],
             s_c: Sequence[AxisValue], s_d: Sequence[AxisValue], v2: Sequence[AxisValue]
             ) -> tuple[FloatArray, FloatArray]:
        """``(Dhat s_D + Chat s_C + Ghat, Ghat)``, each ``(n, 2)`` in N, at the current
        weights; then one Euler step of (17)-(19) driven by the error ``v2`` (m/s).

        Every argument is a pair of per-axis values (floats, or columns ``(n,)``).
        """
        model = self.model
        z = rows_of([*x, *xdot, *s_c, *s_d])
        phi = np.empty((z.shape[0], 3, self.bank.n_rules))
        out = np.empty((z.shape[0], 4))
        self._kernels.fuzzy_terms(z, self.bank.table, phi, model.weights,
                                  rows_of([*s_d, *s_c, *v2]), model.gamma, model.sigma,
                                  model.dt, out)
        return out[:, :2], out[:, 2:]


# --------------------------------------------------------------------------------------
# Configuration shared by the two adaptive fuzzy controllers
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AdaptiveFuzzyConfig:
    """FLS rule base and updating-law parameters (shared by AFIC and AFFTCFIC).

    Attributes:
        gamma: adaptation gain ``Gamma`` of (17)-(19) (paper: 20).
        sigma: sigma-modification leakage (paper: 0.01).
        n_rules: rules per FLS, ``l`` (not in the paper; 5, see :mod:`baselines.fuzzy`).
        width_factor: Gaussian width relative to the rule spacing (not in the paper; 1).
        position: (offset, half-range) of the position inputs in m.
        velocity: (offset, half-range) of the velocity-like inputs (x2, x_1c) in m/s.
        acceleration: (offset, half-range) of the acceleration-like input xdot_1c in m/s^2.
        initial_weights: ``(W_D0, W_C0, W_G0)`` broadcastable to ``(2, l, 2)``, ``(2, l, 2)``,
            ``(2, l)``; ``None`` = all zero (the literal reading: nothing known of the model).
        force_feedforward: gain on the measured contact force ``tau_e`` in the control law
            (the paper: 1, exact cancellation of ``-tau_e`` in eq. (1)).
    """

    gamma: float = 20.0
    sigma: float = 0.01
    n_rules: int = 5
    width_factor: float = 1.0
    position: tuple[float, float] = POSITION_SIGNAL
    velocity: tuple[float, float] = VELOCITY_SIGNAL
    acceleration: tuple[float, float] = ACCELERATION_SIGNAL
    initial_weights: tuple[ArrayLike, ArrayLike, ArrayLike] | None = None
    force_feedforward: float = 1.0

    def build(self, dt: float) -> tuple[tuple[FuzzyBasis, FuzzyBasis, FuzzyBasis],
                                        AdaptiveFuzzyModel]:
        """The rule bases ``(basis_D, basis_C, basis_G)`` and the weight model."""
        bases = default_rule_bases(self.n_rules, self.width_factor, self.position,
                                   self.velocity, self.acceleration)
        model = AdaptiveFuzzyModel(tuple(b.n_rules for b in bases), self.gamma,  # type: ignore
                                   self.sigma, dt, self.initial_weights)
        return bases, model
