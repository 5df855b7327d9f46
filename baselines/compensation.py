"""Error-compensation signal of the command filter, paper eq. (12).

    xi1_dot = -K1 xi1 + xi2 + (x_1c - alpha) - h1 sign(xi1),   xi1(0) = 0,

with ``xi2_dot = 0`` and ``xi2(0) = 0`` as the paper chooses (so ``xi2 = 0`` and ``v2 = z2``).
``xi1`` is in m, ``x_1c - alpha`` in m/s (the filter's tracking error), ``K1`` in 1/s and ``h1``
in m/s. Explicit Euler, ``sign(0) = 0``; with ``h1 > 0`` the Euler iterate chatters around 0
with amplitude ``h1 dt`` once ``|x_1c - alpha| < h1``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def compensation_rate(xi1: ArrayLike, filter_error: ArrayLike, k1: ArrayLike, h1: float,
                      xi2: ArrayLike | float = 0.0) -> FloatArray:
    """``xi1_dot`` of eq. (12) in m/s; arrays broadcast, ``k1`` per axis (1/s)."""
    xi1 = np.asarray(xi1, dtype=float)
    return -np.asarray(k1) * xi1 + np.asarray(xi2) + np.asarray(filter_error) \
        - h1 * np.sign(xi1)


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
        self.xi1 = np.zeros((0, self.k1.size))

    def allocate(self, n: int) -> None:
        """``xi1 = 0`` for ``n`` rows."""
        self.xi1 = np.zeros((n, self.k1.size))

    def reset_rows(self, mask: ArrayLike) -> None:
        """``xi1 = 0`` for the rows of a boolean mask."""
        self.xi1[np.asarray(mask, dtype=bool)] = 0.0

    def advance(self, filter_error: ArrayLike) -> None:
        """One Euler step with ``filter_error = x_1c - alpha``, shape ``(n, dim)``."""
        self.xi1 = self.xi1 + self.dt * compensation_rate(self.xi1, filter_error, self.k1,
                                                          self.h1)
