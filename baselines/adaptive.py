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

Fused form (how the controllers evaluate it): the three terms of (16) are linear in one weight
array ``W`` of shape ``(n, 2, F)``, ``F = 2 l_D + 2 l_C + l_G``,

    Dhat s_D + Chat s_C + Ghat = W f,    f = [phi_D (x) s_D, phi_C (x) s_C, phi_G],

and (17)-(19) are one law, ``dW/dt = -Gamma (sigma W + v2 (x) f)`` (:func:`weight_rate`).
``W_D``, ``W_C`` and ``W_G`` are views into ``W``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


def matrix_estimate(weights: FloatArray, phi: FloatArray) -> FloatArray:
    """``Mhat[n, k, j] = sum_s phi[n, s] W[n, k, s, j]``, shape ``(n, 2, 2)``."""
    return np.einsum("nksj,ns->nkj", weights, phi)


def vector_estimate(weights: FloatArray, phi: FloatArray) -> FloatArray:
    """``ghat[n, k] = sum_s phi[n, s] W[n, k, s]``, shape ``(n, 2)``."""
    return np.einsum("nks,ns->nk", weights, phi)


def weight_rate(weights: FloatArray, features: FloatArray, v2: FloatArray, gamma: float,
                sigma: float) -> FloatArray:
    """``dW/dt = -gamma (sigma W + v2 (x) f)`` for an estimate ``W f``, the law of (17)-(19).

    Args:
        weights: ``W``, shape ``(n, 2, F)``.
        features: ``f``, shape ``(n, F)``.
        v2: error ``(n, 2)`` in m/s.
    """
    drive = v2[:, :, None] * features[:, None, :]
    drive += sigma * weights
    drive *= -gamma
    return drive


def matrix_weight_rate(weights: FloatArray, phi: FloatArray, signal: FloatArray,
                       v2: FloatArray, gamma: float, sigma: float) -> FloatArray:
    """``dW/dt`` of (17)/(18): ``-gamma (sigma W + phi (x) signal v2)``, shape of ``weights``."""
    n = weights.shape[0]
    features = (phi[:, :, None] * signal[:, None, :]).reshape(n, -1)
    return weight_rate(weights.reshape(n, 2, -1), features, v2, gamma, sigma).reshape(
        weights.shape)


def vector_weight_rate(weights: FloatArray, phi: FloatArray, v2: FloatArray, gamma: float,
                       sigma: float) -> FloatArray:
    """``dW/dt`` of (19): ``-gamma (sigma W + phi v2)``, shape of ``weights``."""
    return weight_rate(weights, phi, v2, gamma, sigma)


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

    def features(self, phi_d: FloatArray, phi_c: FloatArray, phi_g: FloatArray,
                 s_d: FloatArray, s_c: FloatArray) -> FloatArray:
        """``f = [phi_D (x) s_D, phi_C (x) s_C, phi_G]``, shape ``(n, F)``."""
        n = phi_g.shape[0]
        return np.concatenate([(phi_d[:, :, None] * s_d[:, None, :]).reshape(n, -1),
                               (phi_c[:, :, None] * s_c[:, None, :]).reshape(n, -1), phi_g],
                              axis=1)

    def estimates(self, phi_d: FloatArray, phi_c: FloatArray,
                  phi_g: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Dhat (n,2,2) kg, Chat (n,2,2) kg/s, Ghat (n,2) N)``."""
        return (matrix_estimate(self.w_d, phi_d), matrix_estimate(self.w_c, phi_c),
                vector_estimate(self.w_g, phi_g))

    def advance_features(self, features: FloatArray, v2: FloatArray) -> None:
        """One Euler step of (17)-(19) in the fused form, in place."""
        self.weights += self.dt * weight_rate(self.weights, features, v2, self.gamma,
                                              self.sigma)

    def advance(self, phi_d: FloatArray, phi_c: FloatArray, phi_g: FloatArray,
                s_d: FloatArray, s_c: FloatArray, v2: FloatArray) -> None:
        """One Euler step of (17)-(19) with signals ``s_D``, ``s_C`` and error ``v2``."""
        self.advance_features(self.features(phi_d, phi_c, phi_g, s_d, s_c), v2)

    def finite(self) -> bool:
        """True if every weight is finite (a finite sum proves it; else check each weight)."""
        return math.isfinite(np.add.reduce(self.weights, axis=None)) or bool(
            np.isfinite(self.weights).all())


class FuzzyTerms:
    """The FLS terms of the control law, ``Dhat s_D + Chat s_C + Ghat``, and their update.

    For the paper's FLS inputs ``Z_D = [x, xdot, s_C, s_D]``, ``Z_C = [x, xdot, s_C]``,
    ``Z_G = [x, xdot]`` (each a pair of axes; AFFTCFIC: ``s_C = x_1c``, ``s_D = xdot_1c``; AFIC:
    ``alpha`` and ``alpha_dot``). The three bases are evaluated together
    (:class:`~baselines.fuzzy.LineBasisBank`) and the estimate is the fused ``W f``.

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
        # f[:, k] = phi[:, basis, rule] * z1[:, column] with z1 = [Z_D, 1]: s_C = Z_D[4:6],
        # s_D = Z_D[6:8]; Ghat has no signal (column 8, the constant 1).
        rules = np.arange(l_d)
        d_index = np.stack([0 * l_d + rules, 0 * l_d + rules], axis=1).reshape(-1)
        c_index = np.stack([1 * l_d + rules, 1 * l_d + rules], axis=1).reshape(-1)
        self._phi_index = np.concatenate([d_index, c_index, 2 * l_d + rules])
        self._signal_index = np.concatenate([np.tile([6, 7], l_d), np.tile([4, 5], l_d),
                                             np.full(l_d, 8)])
        self._g = model.slices[2]
        self._features: FloatArray | None = None

    def estimate(self, x: Sequence[AxisValue], xdot: Sequence[AxisValue],
                 s_c: Sequence[AxisValue], s_d: Sequence[AxisValue], one: AxisValue
                 ) -> tuple[FloatArray, FloatArray]:
        """``(Dhat s_D + Chat s_C + Ghat, Ghat)``, each ``(n, 2)`` in N, from per-axis values.

        ``one`` is ``1.0`` for float inputs or ``ones(n)`` for columns. Keeps the features
        for :meth:`advance`.
        """
        z1 = rows_of([*x, *xdot, *s_c, *s_d, one])
        phi = self.bank(z1[:, :8])
        f = phi.reshape(z1.shape[0], -1)[:, self._phi_index]
        f *= z1[:, self._signal_index]
        self._features = f
        terms = self.model.weights * f[:, None, :]  # (n, 2, F)
        return np.add.reduce(terms, -1), np.add.reduce(terms[:, :, self._g], -1)

    def advance(self, v2: Sequence[AxisValue]) -> None:
        """One step of the updating laws with the features of the last :meth:`estimate`."""
        self.model.advance_features(self._features, rows_of(v2))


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
