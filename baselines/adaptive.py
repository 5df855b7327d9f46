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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.fuzzy import (
    ACCELERATION_SIGNAL,
    POSITION_SIGNAL,
    VELOCITY_SIGNAL,
    FuzzyBasis,
    default_rule_bases,
)

FloatArray = NDArray[np.float64]


def matrix_estimate(weights: FloatArray, phi: FloatArray) -> FloatArray:
    """``Mhat[n, k, j] = sum_s phi[n, s] W[n, k, s, j]``, shape ``(n, 2, 2)``."""
    return np.einsum("nksj,ns->nkj", weights, phi)


def vector_estimate(weights: FloatArray, phi: FloatArray) -> FloatArray:
    """``ghat[n, k] = sum_s phi[n, s] W[n, k, s]``, shape ``(n, 2)``."""
    return np.einsum("nks,ns->nk", weights, phi)


def matrix_weight_rate(weights: FloatArray, phi: FloatArray, signal: FloatArray,
                       v2: FloatArray, gamma: float, sigma: float) -> FloatArray:
    """``dW/dt`` of (17)/(18): ``-gamma (sigma W + phi (x) signal v2)``, shape of ``weights``."""
    drive = phi[:, None, :, None] * signal[:, None, None, :] * v2[:, :, None, None]
    return -gamma * (sigma * weights + drive)


def vector_weight_rate(weights: FloatArray, phi: FloatArray, v2: FloatArray, gamma: float,
                       sigma: float) -> FloatArray:
    """``dW/dt`` of (19): ``-gamma (sigma W + phi v2)``, shape of ``weights``."""
    return -gamma * (sigma * weights + phi[:, None, :] * v2[:, :, None])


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
        ld, lc, lg = n_rules
        shapes = ((2, ld, 2), (2, lc, 2), (2, lg))
        if initial is None:
            initial = (0.0, 0.0, 0.0)
        self._initial = tuple(np.broadcast_to(np.asarray(w, dtype=float), s).copy()
                              for w, s in zip(initial, shapes, strict=True))
        self.w_d = np.zeros((0, *shapes[0]))
        self.w_c = np.zeros((0, *shapes[1]))
        self.w_g = np.zeros((0, *shapes[2]))

    def allocate(self, n: int) -> None:
        """Initial weights for ``n`` rows."""
        self.w_d = np.repeat(self._initial[0][None], n, axis=0)
        self.w_c = np.repeat(self._initial[1][None], n, axis=0)
        self.w_g = np.repeat(self._initial[2][None], n, axis=0)

    def reset_rows(self, mask: ArrayLike) -> None:
        """Initial weights for the rows of a boolean mask."""
        mask = np.asarray(mask, dtype=bool)
        self.w_d[mask] = self._initial[0]
        self.w_c[mask] = self._initial[1]
        self.w_g[mask] = self._initial[2]

    def estimates(self, phi_d: FloatArray, phi_c: FloatArray,
                  phi_g: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """``(Dhat (n,2,2) kg, Chat (n,2,2) kg/s, Ghat (n,2) N)``."""
        return (matrix_estimate(self.w_d, phi_d), matrix_estimate(self.w_c, phi_c),
                vector_estimate(self.w_g, phi_g))

    def advance(self, phi_d: FloatArray, phi_c: FloatArray, phi_g: FloatArray,
                s_d: FloatArray, s_c: FloatArray, v2: FloatArray) -> None:
        """One Euler step of (17)-(19) with signals ``s_D``, ``s_C`` and error ``v2``."""
        g, s, dt = self.gamma, self.sigma, self.dt
        self.w_d = self.w_d + dt * matrix_weight_rate(self.w_d, phi_d, s_d, v2, g, s)
        self.w_c = self.w_c + dt * matrix_weight_rate(self.w_c, phi_c, s_c, v2, g, s)
        self.w_g = self.w_g + dt * vector_weight_rate(self.w_g, phi_g, v2, g, s)

    def finite(self) -> bool:
        """True if every weight is finite."""
        return bool(np.all(np.isfinite(self.w_d)) and np.all(np.isfinite(self.w_c))
                    and np.all(np.isfinite(self.w_g)))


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
