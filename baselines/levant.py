"""First-order Levant differentiator, the paper's command filter, eq. (7)::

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

The law is written once, in :mod:`baselines.laws` (:func:`levant_iota1`,
:func:`levant_outputs`, :func:`levant_initial_state`, :func:`levant_advance`), on per-axis
values (floats or arrays); AFFTCFIC runs the same functions compiled, with its own state.
:class:`LevantDifferentiator`, the standalone block, keeps its state per axis: plain floats
when allocated with ``scalar=True`` (one row), otherwise an array ``(dim, n)`` whose
transpose is the public ``(n, dim)`` view.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.common import AxisValue, axes_of, rows_of
from baselines.laws import (  # noqa: F401  (levant_iota1 re-exported)
    levant_advance,
    levant_initial_state,
    levant_iota1,
    levant_outputs,
)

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
        self.allocate(0)

    def allocate(self, n: int, scalar: bool = False) -> None:
        """Fresh state for ``n`` rows (initialised at their first input).

        ``scalar=True`` (only for ``n == 1``) keeps the state as plain floats.
        """
        if scalar and n != 1:
            raise ValueError("scalar state needs n == 1")
        self._scalar = scalar
        self._pack = list if scalar else np.array
        if scalar:
            self._phi1: Any = [0.0] * self.dim
            self._phi2: Any = [0.0] * self.dim
            self._fresh: Any = True
        else:
            self._phi1 = np.zeros((self.dim, n))
            self._phi2 = np.zeros((self.dim, n))
            self._fresh = np.ones(n, dtype=bool)
        self._any_fresh = n > 0

    # (n, dim) views of the state, as the rest of the package sees it
    @property
    def phi1(self) -> FloatArray:
        """``phi1 = x_1c``, shape ``(n, dim)``."""
        return rows_of(self._phi1) if self._scalar else self._phi1.T

    @property
    def phi2(self) -> FloatArray:
        """``phi2``, shape ``(n, dim)``."""
        return rows_of(self._phi2) if self._scalar else self._phi2.T

    @property
    def fresh(self) -> NDArray[np.bool_]:
        """Rows to be initialised at their next input, shape ``(n,)``."""
        return np.array([self._fresh]) if self._scalar else self._fresh

    def reset_rows(self, mask: ArrayLike) -> None:
        """Mark the rows of a boolean mask for re-initialisation at their next input."""
        mask = np.asarray(mask, dtype=bool)
        if self._scalar:
            if mask.reshape(-1)[0]:
                self.allocate(1, scalar=True)
            return
        self._phi1 = np.where(mask, 0.0, self._phi1)
        self._phi2 = np.where(mask, 0.0, self._phi2)
        self._fresh = self._fresh | mask
        self._any_fresh = bool(self._fresh.any())

    def outputs_axes(self, alpha: Sequence[AxisValue]
                     ) -> tuple[list[AxisValue], list[AxisValue], list[AxisValue]]:
        """:meth:`outputs` on per-axis values (floats, or columns ``(n,)``)."""
        if self._any_fresh:
            start = [levant_initial_state(a) for a in alpha]
            if self._scalar:
                self._phi1 = [p1 for p1, _ in start]
                self._phi2 = [p2 for _, p2 in start]
            else:
                # per axis: a column (n,) or a float, as (dim, n) or (dim, 1)
                start1 = np.array([p1 for p1, _ in start]).reshape(self.dim, -1)
                start2 = np.array([p2 for _, p2 in start]).reshape(self.dim, -1)
                self._phi1 = np.where(self._fresh, start1, self._phi1)
                self._phi2 = np.where(self._fresh, start2, self._phi2)
            self._fresh = False if self._scalar else np.zeros_like(self._fresh)
            self._any_fresh = False
        out = [levant_outputs(p1, p2, a, self.r1, self.output == "iota1")
               for p1, p2, a in zip(self._phi1, self._phi2, alpha, strict=True)]
        return [o[0] for o in out], [o[1] for o in out], [o[2] for o in out]

    def advance_axes(self, iota1: Sequence[AxisValue]) -> None:
        """:meth:`advance` on per-axis values."""
        nxt = [levant_advance(p1, p2, i, self.r2, self.dt)
               for p1, p2, i in zip(self._phi1, self._phi2, iota1, strict=True)]
        self._phi1 = self._pack([p1 for p1, _ in nxt])
        self._phi2 = self._pack([p2 for _, p2 in nxt])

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
        out = self.outputs_axes(axes_of(alpha, self._scalar))
        return tuple(rows_of(v) for v in out)  # type: ignore[return-value]

    def advance(self, iota1: FloatArray) -> None:
        """One explicit-Euler step of ``dt`` with the ``iota1`` from :meth:`outputs`."""
        self.advance_axes(axes_of(np.asarray(iota1, dtype=float), self._scalar))

    def step(self, alpha: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``outputs`` then ``advance``: returns ``(x_1c, xdot_1c)`` at the current time."""
        x1c, deriv, iota1 = self.outputs(alpha)
        self.advance(iota1)
        return x1c, deriv
