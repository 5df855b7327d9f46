"""First-order Levant differentiator, the paper's command filter, eq. (7).

    phi1_dot = iota1,
    iota1    = -R1 |phi1 - alpha|^(1/2) sign(phi1 - alpha) + phi2,
    phi2_dot = -R2 sign(phi2 - iota1),

(the paper's ``Delta`` is written with ``alpha_r``; ``alpha`` is meant). ``phi1 = x_1c`` tracks
the input ``alpha``.

Which signal is the derivative ``xdot_1c``: the text calls ``phi2`` the derivative output, but
Lemma 4 states ``iota1 -> alpha_dot`` and the stability proof needs ``xdot_1c = d/dt x_1c``, which
is ``iota1`` by the first line of (7). ``iota1`` is used (``output="iota1"``, the default). With
the paper's ``R2 = 0.6`` the literal ``phi2`` can change by at most 0.6 units/s, far slower than
the virtual control's derivative, and using it as ``xdot_1c`` destabilises the closed loop;
``output="phi2"`` is kept only to reproduce that.

Initial state: ``phi1(0) = alpha(0)`` (no initial filter error, so ``x_1c(0) = alpha(0)`` and
``xi1`` starts undisturbed), ``phi2(0) = 0`` (no knowledge of ``alpha_dot(0)``; with
``output="iota1"`` this gives ``xdot_1c(0) = 0``). The state is initialised lazily at the first
input after a reset.

Integration: explicit Euler with the controller's period ``dt``; ``sign(0) = 0``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
Output = Literal["iota1", "phi2"]


class LevantDifferentiator:
    """Vectorised first-order Levant differentiator over ``(n_rows, dim)`` signals.

    Args:
        r1: gain ``R1`` of the square-root term (unit of ``alpha`` ^ 1/2 per s).
        r2: gain ``R2`` of the discontinuous term (unit of ``alpha`` per s^2).
        dt: Euler step in s.
        dim: signal dimension (2 for the planar arm).
        output: ``"iota1"`` (Lemma 4, default) or ``"phi2"`` (the text's literal reading).
    """

    def __init__(self, r1: float = 20.0, r2: float = 0.6, dt: float = 1e-3, dim: int = 2,
                 output: Output = "iota1") -> None:
        for name, value in (("r1", r1), ("r2", r2), ("dt", dt)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"Levant differentiator {name} must be finite and > 0, "
                                 f"got {value!r}")
        if output not in ("iota1", "phi2"):
            raise ValueError(f"output must be 'iota1' or 'phi2', got {output!r}")
        self.r1, self.r2, self.dt, self.dim, self.output = float(r1), float(r2), float(dt), dim, \
            output
        self.phi1 = np.zeros((0, dim))
        self.phi2 = np.zeros((0, dim))
        self.fresh = np.zeros(0, dtype=bool)

    def allocate(self, n: int) -> None:
        """Fresh state for ``n`` rows (initialised at their first input)."""
        self.phi1 = np.zeros((n, self.dim))
        self.phi2 = np.zeros((n, self.dim))
        self.fresh = np.ones(n, dtype=bool)

    def reset_rows(self, mask: ArrayLike) -> None:
        """Mark the rows of a boolean mask for re-initialisation at their next input."""
        mask = np.asarray(mask, dtype=bool)
        self.phi1[mask] = 0.0
        self.phi2[mask] = 0.0
        self.fresh[mask] = True

    def outputs(self, alpha: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Filter outputs for the current input, without advancing the state.

        Args:
            alpha: input, shape ``(n, dim)``.

        Returns:
            ``(x_1c, xdot_1c, iota1)``: the filtered signal ``phi1``, the derivative output
            chosen by ``output`` and ``iota1`` (needed by :meth:`advance`).
        """
        alpha = np.asarray(alpha, dtype=float)
        if alpha.shape != self.phi1.shape:
            raise ValueError(f"alpha must have shape {self.phi1.shape}, got {alpha.shape}")
        if self.fresh.any():
            self.phi1[self.fresh] = alpha[self.fresh]
            self.phi2[self.fresh] = 0.0
            self.fresh[:] = False
        err = self.phi1 - alpha
        iota1 = -self.r1 * np.sqrt(np.abs(err)) * np.sign(err) + self.phi2
        deriv = iota1 if self.output == "iota1" else self.phi2.copy()
        return self.phi1.copy(), deriv, iota1

    def advance(self, iota1: FloatArray) -> None:
        """One explicit-Euler step of ``dt`` with the ``iota1`` from :meth:`outputs`."""
        self.phi2 = self.phi2 - self.dt * self.r2 * np.sign(self.phi2 - iota1)
        self.phi1 = self.phi1 + self.dt * iota1

    def step(self, alpha: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``outputs`` then ``advance``: returns ``(x_1c, xdot_1c)`` at the current time."""
        x1c, deriv, iota1 = self.outputs(alpha)
        self.advance(iota1)
        return x1c, deriv
