"""The target impedance (paper eq. (3)) and the reference it generates.

``M_d e_ddot + B_d e_dot + K_d e = tau_e`` with ``e = x_d - x_r``: the measured contact
force ``tau_e`` (N) pushes the commanded trajectory ``x_r`` away from the desired one
``x_d`` like a mass-spring-damper. In free space ``tau_e = 0`` and ``x_r = x_d`` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _as_matrix(name: str, value: ArrayLike) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        arr = np.eye(2) * float(arr)
    elif arr.shape == (2,):
        arr = np.diag(arr)
    if arr.shape != (2, 2) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a finite scalar, diagonal pair or 2x2 matrix, "
                         f"got {value!r}")
    return arr


@dataclass(frozen=True)
class TargetImpedance:
    """Target mass (kg), damping (N s/m) and stiffness (N/m), each a 2x2 matrix.

    Accepts scalars or diagonal pairs. Defaults: the paper's diag(1, 1), diag(15, 15),
    diag(60, 60). The mass must be symmetric positive definite; damping and stiffness
    positive semi-definite.
    """

    mass: NDArray[np.float64] = field(default_factory=lambda: np.diag([1.0, 1.0]))
    damping: NDArray[np.float64] = field(default_factory=lambda: np.diag([15.0, 15.0]))
    stiffness: NDArray[np.float64] = field(default_factory=lambda: np.diag([60.0, 60.0]))

    def __post_init__(self) -> None:
        for name in ("mass", "damping", "stiffness"):
            matrix = _as_matrix(f"target impedance {name}", getattr(self, name))
            matrix.setflags(write=False)
            object.__setattr__(self, name, matrix)
        if not np.allclose(self.mass, self.mass.T) or np.min(np.linalg.eigvalsh(self.mass)) <= 0:
            raise ValueError(f"target impedance mass must be symmetric positive definite, "
                             f"got {self.mass.tolist()}")
        for name in ("damping", "stiffness"):
            m = getattr(self, name)
            if np.min(np.linalg.eigvalsh(0.5 * (m + m.T))) < 0:
                raise ValueError(f"target impedance {name} must be positive semi-definite, "
                                 f"got {m.tolist()}")
        stacked = np.stack([self.mass, self.damping, self.stiffness])
        stacked.setflags(write=False)
        object.__setattr__(self, "_stacked", stacked)

    @property
    def stacked(self) -> NDArray[np.float64]:
        """``M_d``, ``B_d`` and ``K_d`` stacked, shape ``(3, 2, 2)`` (read-only), as the
        compiled cost takes them (:func:`affenv.parts.cost.physics_step_cost`)."""
        return self._stacked

    def residual(self, xddot_d: ArrayLike, xdot_d: ArrayLike, x_d: ArrayLike,
                 xddot: ArrayLike, xdot: ArrayLike, x: ArrayLike,
                 tau_e: ArrayLike) -> NDArray[np.float64]:
        """How far the arm is from behaving like the target impedance, in N:
        ``M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` (arrays of last
        axis 2 that broadcast; :func:`affenv.parts.cost.impedance_force_error`, as the cost
        computes it)."""
        arrays = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64)
                                       for v in (xddot_d, xdot_d, x_d, xddot, xdot, x, tau_e)))
        shape = arrays[0].shape
        if not shape or shape[-1] != 2:
            raise ValueError(f"the residual's arguments must have a last axis of 2, got "
                             f"shape {shape}")
        from affenv.parts.cost import residual_rows  # compiled: numba loads on first use

        rows = [np.ascontiguousarray(a.reshape(-1, 2)) for a in arrays]
        out = np.empty_like(rows[0])
        residual_rows(*rows, self._stacked, out)
        return out.reshape(shape)


def offset_step(e0: float, e1: float, de0: float, de1: float, tau0: float, tau1: float,
                inverse_mass: Any, damping: Any, stiffness: Any, dt: float
                ) -> tuple[float, float, float, float, float, float]:
    """One semi-implicit Euler step of eq. (3) for the offset ``e = x_d - x_r`` (m) and its
    rate (m/s) under the measured force ``tau`` (N): ``(e, de, dde)`` after it, x and y
    each. ``inverse_mass`` (``M_d^-1``), ``damping`` and ``stiffness``: four floats each,
    row-major. The single env calls it as it is; the batched vector env compiles it."""
    b, k, a = damping, stiffness, inverse_mass
    f0 = tau0 - (b[0] * de0 + b[1] * de1) - (k[0] * e0 + k[1] * e1)
    f1 = tau1 - (b[2] * de0 + b[3] * de1) - (k[2] * e0 + k[3] * e1)
    dde0 = a[0] * f0 + a[1] * f1
    dde1 = a[2] * f0 + a[3] * f1
    de0 = de0 + dt * dde0
    de1 = de1 + dt * dde1
    return e0 + dt * de0, e1 + dt * de1, de0, de1, dde0, dde1


def reference_of(x_d: Any, xdot_d: Any, xddot_d: Any, e: Any, de: Any, dde: Any
                 ) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
    """``(x_r, xdot_r, xddot_r)``: the desired state (m, m/s, m/s^2; pairs) less the offset
    ``(e, de, dde)`` (pairs). The single env calls it as it is (tuples); the batched vector
    env compiles it (array views)."""
    return ((x_d[0] - e[0], x_d[1] - e[1]), (xdot_d[0] - de[0], xdot_d[1] - de[1]),
            (xddot_d[0] - dde[0], xddot_d[1] - dde[1]))


class ImpedanceReference:
    """Integrates eq. (3) for the offset ``e = x_d - x_r`` with semi-implicit Euler.

    Plain floats on the hot path; the matrices are unpacked once.
    """

    def __init__(self, impedance: TargetImpedance) -> None:
        self.impedance = impedance
        inv_mass = np.linalg.inv(impedance.mass)
        self._a = inv_mass.ravel().tolist()
        self._b = impedance.damping.ravel().tolist()
        self._k = impedance.stiffness.ravel().tolist()
        self.reset()

    @property
    def coefficients(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """``M_d^-1``, ``B_d`` and ``K_d``, each row-major as four floats, as :meth:`step`
        uses them."""
        return tuple(self._a), tuple(self._b), tuple(self._k)

    @property
    def offset(self) -> tuple[tuple[float, float], tuple[float, float], tuple[float, float]]:
        """``(e, de, dde)``: the offset ``x_d - x_r`` (m) and its rates."""
        return self.e, self.de, self.dde

    def reset(self) -> None:
        """Zero offset: the reference starts on the desired trajectory."""
        # Tuples, not lists: this runs every physics step and tuples are cheaper to build.
        self.e = (0.0, 0.0)
        self.de = (0.0, 0.0)
        self.dde = (0.0, 0.0)

    def step(self, tau_e: tuple[float, float] | list[float], dt: float) -> None:
        """Advance the offset by ``dt`` (s) under the measured force ``tau_e`` (N)."""
        (e0, e1), (de0, de1) = self.e, self.de
        e0, e1, de0, de1, dde0, dde1 = offset_step(e0, e1, de0, de1, tau_e[0], tau_e[1],
                                                   self._a, self._b, self._k, dt)
        self.e = (e0, e1)
        self.de = (de0, de1)
        self.dde = (dde0, dde1)

    def reference(self, x_d, xdot_d, xddot_d):
        """``(x_r, xdot_r, xddot_r)`` from the desired state and the current offset
        (:func:`reference_of`)."""
        return reference_of(x_d, xdot_d, xddot_d, self.e, self.de, self.dde)
