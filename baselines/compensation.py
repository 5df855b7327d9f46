"""Error-compensation signal of the command filter, paper eq. (12).

    xi1_dot = -K1 xi1 + xi2 + (x_1c - alpha) - h1 sign(xi1),   xi1(0) = 0,

with ``xi2_dot = 0`` and ``xi2(0) = 0`` as the paper chooses (so ``xi2 = 0`` and ``v2 = z2``).
``xi1`` is in m, ``x_1c - alpha`` in m/s (the filter's tracking error), ``K1`` in 1/s and ``h1``
in m/s. Explicit Euler, ``sign(0) = 0``; with ``h1 > 0`` the Euler iterate chatters around 0
with amplitude ``h1 dt`` once ``|x_1c - alpha| < h1``.

State per axis as in :mod:`baselines.levant`: plain floats with ``allocate(1, scalar=True)``,
otherwise an array ``(dim, n)`` whose transpose is the public ``xi1`` ``(n, dim)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines.common import AxisValue, axes_of, rows_of
from baselines.laws import compensation_rate  # the law, written once (re-exported)

FloatArray = NDArray[np.float64]


class CompensationSignal:
    """The state ``xi1`` of eq. (12) for ``n`` rows of ``dim`` axes.

    Args:
        k1: ``K1`` diagonal, shape ``(dim,)`` (1/s).
        h1: ``h1`` (m/s), >= 0.
        dt: Euler step in s.
    """

    def __init__(self, k1: ArrayLike, h1: float, dt: float) -> None:
        self.k1 = np.asarray(k1, dtype=float)
        self.h1 = float(h1)
        self.dt = float(dt)
        if self.h1 < 0 or not np.isfinite(self.h1):
            raise ValueError(f"h1 must be finite and >= 0, got {h1!r}")
        self._k1 = self.k1.reshape(-1).tolist()
        self.allocate(0)

    def allocate(self, n: int, scalar: bool = False) -> None:
        """``xi1 = 0`` for ``n`` rows (plain floats if ``scalar``, only for ``n == 1``)."""
        if scalar and n != 1:
            raise ValueError("scalar state needs n == 1")
        self._scalar = scalar
        self._pack = list if scalar else np.array
        self._xi1: Any = [0.0] * len(self._k1) if scalar else np.zeros((len(self._k1), n))

    @property
    def xi1(self) -> FloatArray:
        """``xi1`` in m, shape ``(n, dim)`` (a writable view unless the state is scalar)."""
        return rows_of(self._xi1) if self._scalar else self._xi1.T

    @property
    def xi1_axes(self) -> list[AxisValue]:
        """``xi1`` per axis (floats, or columns ``(n,)``)."""
        return list(self._xi1)

    def reset_rows(self, mask: ArrayLike) -> None:
        """``xi1 = 0`` for the rows of a boolean mask."""
        mask = np.asarray(mask, dtype=bool)
        if self._scalar:
            if mask.reshape(-1)[0]:
                self.allocate(1, scalar=True)
        else:
            self._xi1 = np.where(mask, 0.0, self._xi1)

    def advance_axes(self, filter_error: Sequence[AxisValue]) -> None:
        """:meth:`advance` on per-axis values."""
        dt, h1 = self.dt, self.h1
        self._xi1 = self._pack([
            xi + dt * compensation_rate(xi, e, k1, h1)
            for xi, e, k1 in zip(self._xi1, filter_error, self._k1, strict=True)])

    def advance(self, filter_error: ArrayLike) -> None:
        """One Euler step with ``filter_error = x_1c - alpha``, shape ``(n, dim)``."""
        self.advance_axes(axes_of(np.asarray(filter_error, dtype=float), self._scalar))
