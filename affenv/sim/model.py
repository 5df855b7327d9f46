"""Analytic model of the planar two-link arm: kinematics and rigid-body dynamics.

This module is the one place for the arm's kinematics and dynamics. It is *not* the
simulator (that is pymunk, see :mod:`affenv.sim.world`); it serves inverse kinematics for the
start state, the tests that check pymunk against the equations of motion, and
model-based controllers (the ``Oracle`` baseline).

Conventions (the paper's Section V):

- The arm moves in the vertical x-y plane, base at the origin, gravity along -y.
- ``q1`` is the angle of link 1 from the +x axis, ``q2`` the angle of link 2 relative to
  link 1, both in rad, counter-clockwise positive.
- ``x`` is the end-effector position in the base frame, in m.
- Joint-space model: ``D*(q) qdd + C*(q, qd) qd + G*(q) = torque`` (N m).
- Cartesian model (paper eq. (1)): ``D(x) xdd + C(x, xd) xd + G(x) = tau - tau_e`` with
  ``D = J^-T D* J^-1``, ``C = J^-T (C* - D* J^-1 Jdot) J^-1``, ``G = J^-T G*`` (N).

The paper prints two misprints in D*_11 and G*_1 (see ``docs/reproduction.md``); the
standard Lagrangian model with inertias about the centroids is used here.

Every array function broadcasts over leading batch dimensions: ``q`` of shape ``(..., 2)``
gives matrices of shape ``(..., 2, 2)``. :func:`kinematics_scalar` is a plain-float twin of
:func:`forward_kinematics` and :func:`jacobian` for the simulator's hot path, and
:func:`cartesian_inverse_dynamics` one of :func:`cartesian_dynamics` for the model-based
controller (small numpy arrays cost several microseconds per call); tests keep each twin in
agreement with the array form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from affenv.util.validation import check_number

FloatArray = NDArray[np.float64]

STANDARD_GRAVITY = 9.81


def _pair(name: str, value: ArrayLike, *, minimum: float, strict: bool) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        arr = np.array([float(arr), float(arr)])
    if arr.shape != (2,):
        raise ValueError(f"{name} must be a scalar or a pair (link 1, link 2), got {value!r}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {value!r}")
    bad = arr <= minimum if strict else arr < minimum
    if np.any(bad):
        op = ">" if strict else ">="
        raise ValueError(f"{name} must be {op} {minimum} for each link, got {value!r}")
    return float(arr[0]), float(arr[1])


@dataclass(frozen=True)
class ArmParameters:
    """Physical parameters of the two-link arm (defaults: the paper's Section V).

    Attributes:
        link_lengths: (l1, l2) in m.
        link_masses: (m1, m2) in kg.
        link_inertias: (I1, I2) in kg m^2, about each link's centroid.
        link_centroids: (lc1, lc2) in m, distance from the link's proximal joint to its
            centroid along the link; ``None`` puts each centroid at mid-link.
        payload_mass: point mass at the end-effector in kg (0 for none).
        joint_viscous_friction: (b1, b2) in N m s/rad, torque ``-b * qdot`` at each joint.
        joint_coulomb_friction: (f1, f2) in N m, the magnitude of the dry friction torque
            at each joint (simulated in pymunk; not part of the analytic model).
        gravity: gravitational acceleration along -y in m/s^2.
    """

    link_lengths: tuple[float, float] = (1.0, 1.0)
    link_masses: tuple[float, float] = (1.0, 1.0)
    link_inertias: tuple[float, float] = (0.25, 0.25)
    link_centroids: tuple[float, float] | None = None
    payload_mass: float = 0.0
    joint_viscous_friction: tuple[float, float] = (0.0, 0.0)
    joint_coulomb_friction: tuple[float, float] = (0.0, 0.0)
    gravity: float = STANDARD_GRAVITY
    # Derived, filled in __post_init__.
    _derived: dict[str, float] = field(default_factory=dict, init=False, repr=False,
                                       compare=False)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "link_lengths", _pair("link_lengths", self.link_lengths, minimum=0.0,
                                         strict=True))
        set_(self, "link_masses", _pair("link_masses", self.link_masses, minimum=0.0,
                                        strict=True))
        set_(self, "link_inertias", _pair("link_inertias", self.link_inertias, minimum=0.0,
                                          strict=True))
        if self.link_centroids is None:
            set_(self, "link_centroids", (self.link_lengths[0] / 2, self.link_lengths[1] / 2))
        else:
            centroids = _pair("link_centroids", self.link_centroids, minimum=0.0, strict=False)
            for i, (lc, ll) in enumerate(zip(centroids, self.link_lengths, strict=True)):
                if lc > ll:
                    raise ValueError(
                        f"link_centroids[{i}] must lie on the link, in [0, {ll}] m, got {lc}"
                    )
            set_(self, "link_centroids", centroids)
        set_(self, "joint_viscous_friction",
             _pair("joint_viscous_friction", self.joint_viscous_friction, minimum=0.0,
                   strict=False))
        set_(self, "joint_coulomb_friction",
             _pair("joint_coulomb_friction", self.joint_coulomb_friction, minimum=0.0,
                   strict=False))
        set_(self, "payload_mass",
             check_number("payload_mass", self.payload_mass, nonnegative=True, unit="kg"))
        set_(self, "gravity", check_number("gravity", self.gravity, nonnegative=True,
                                           unit="m/s^2"))
        # Link 2 with the payload folded in: one rigid body with combined mass, centroid
        # and inertia about that centroid (parallel-axis theorem).
        l2 = self.link_lengths[1]
        m2, lc2 = self.link_masses[1], self.link_centroids[1]
        mp = self.payload_mass
        m2_eff = m2 + mp
        lc2_eff = (m2 * lc2 + mp * l2) / m2_eff
        inertia2_eff = self.link_inertias[1] + m2 * (lc2 - lc2_eff) ** 2 + mp * (l2 - lc2_eff) ** 2
        self._derived.update(m2=m2_eff, lc2=lc2_eff, I2=inertia2_eff)

    @property
    def reach(self) -> float:
        """Largest distance of the end-effector from the base, l1 + l2, in m."""
        return self.link_lengths[0] + self.link_lengths[1]

    @property
    def link2_effective(self) -> tuple[float, float, float]:
        """(mass kg, centroid distance m, inertia kg m^2) of link 2 with the payload."""
        d = self._derived
        return d["m2"], d["lc2"], d["I2"]

    @property
    def total_mass(self) -> float:
        """Mass of both links and the payload, in kg."""
        return self.link_masses[0] + self.link_masses[1] + self.payload_mass


@dataclass(frozen=True)
class ArmParameterColumns:
    """The parameters of several arms as columns ``(n,)``: what the per-axis functions
    (:func:`cartesian_inverse_dynamics`) read of an :class:`ArmParameters`, so that a batch
    of arms with different plants runs the same elementwise arithmetic."""

    link_lengths: tuple[np.ndarray, np.ndarray]
    link_masses: tuple[np.ndarray, np.ndarray]
    link_centroids: tuple[np.ndarray, np.ndarray]
    link_inertias: tuple[np.ndarray, np.ndarray]
    link2_effective: tuple[np.ndarray, np.ndarray, np.ndarray]
    joint_viscous_friction: tuple[np.ndarray, np.ndarray]
    gravity: np.ndarray

    @classmethod
    def stack(cls, arms: list[ArmParameters] | tuple[ArmParameters, ...]
              ) -> ArmParameterColumns:
        """The columns of ``arms`` (one row per arm, in order)."""
        def pair(name: str, size: int = 2) -> tuple[np.ndarray, ...]:
            return tuple(np.array([getattr(a, name)[i] for a in arms]) for i in range(size))

        return cls(link_lengths=pair("link_lengths"), link_masses=pair("link_masses"),
                   link_centroids=pair("link_centroids"), link_inertias=pair("link_inertias"),
                   link2_effective=pair("link2_effective", 3),
                   joint_viscous_friction=pair("joint_viscous_friction"),
                   gravity=np.array([a.gravity for a in arms]))


# --------------------------------------------------------------------------------------
# Kinematics
# --------------------------------------------------------------------------------------


def forward_kinematics(q: ArrayLike, params: ArmParameters) -> FloatArray:
    """End-effector position ``x`` (m, base frame) for joint angles ``q`` (rad)."""
    q = np.asarray(q, dtype=float)
    l1, l2 = params.link_lengths
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    return np.stack([l1 * np.cos(q1) + l2 * np.cos(q12), l1 * np.sin(q1) + l2 * np.sin(q12)],
                    axis=-1)


def elbow_position(q: ArrayLike, params: ArmParameters) -> FloatArray:
    """Position of the elbow joint (m, base frame)."""
    q = np.asarray(q, dtype=float)
    l1 = params.link_lengths[0]
    return np.stack([l1 * np.cos(q[..., 0]), l1 * np.sin(q[..., 0])], axis=-1)


def jacobian(q: ArrayLike, params: ArmParameters) -> FloatArray:
    """Jacobian ``J = dx/dq`` (m/rad), shape ``(..., 2, 2)``."""
    q = np.asarray(q, dtype=float)
    l1, l2 = params.link_lengths
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
    row0 = np.stack([-l1 * s1 - l2 * s12, -l2 * s12], axis=-1)
    row1 = np.stack([l1 * c1 + l2 * c12, l2 * c12], axis=-1)
    return np.stack([row0, row1], axis=-2)


def jacobian_dot(q: ArrayLike, dq: ArrayLike, params: ArmParameters) -> FloatArray:
    """Time derivative of the Jacobian (m/(rad s)), shape ``(..., 2, 2)``."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    l1, l2 = params.link_lengths
    q1, q12 = q[..., 0], q[..., 0] + q[..., 1]
    w1, w12 = dq[..., 0], dq[..., 0] + dq[..., 1]
    s1, c1, s12, c12 = np.sin(q1), np.cos(q1), np.sin(q12), np.cos(q12)
    row0 = np.stack([-l1 * c1 * w1 - l2 * c12 * w12, -l2 * c12 * w12], axis=-1)
    row1 = np.stack([-l1 * s1 * w1 - l2 * s12 * w12, -l2 * s12 * w12], axis=-1)
    return np.stack([row0, row1], axis=-2)


def inverse_kinematics(x: ArrayLike, params: ArmParameters, elbow_sign: int = -1) -> FloatArray:
    """Joint angles (rad) that put the end-effector at ``x`` (m).

    Args:
        x: target position, shape ``(..., 2)``.
        params: arm parameters.
        elbow_sign: the branch, the sign of ``q2``. -1 (default) is the branch of the paper's
            printed ``q(0) = (pi/2, -pi/2)``; for targets left of the wall it keeps the elbow
            on the base side of the wall.

    Raises:
        ValueError: if a target is outside the annulus the arm can reach, or
            ``elbow_sign`` is not -1 or +1.
    """
    if elbow_sign not in (-1, 1):
        raise ValueError(f"elbow_sign must be -1 or +1, got {elbow_sign!r}")
    x = np.asarray(x, dtype=float)
    l1, l2 = params.link_lengths
    r2 = np.sum(x**2, axis=-1)
    cos_q2 = (r2 - l1**2 - l2**2) / (2 * l1 * l2)
    if np.any(np.abs(cos_q2) > 1.0 + 1e-12) or not np.all(np.isfinite(cos_q2)):
        raise ValueError(
            f"target {x.tolist()} is out of reach: its distance from the base must lie in "
            f"[{abs(l1 - l2)}, {l1 + l2}] m"
        )
    cos_q2 = np.clip(cos_q2, -1.0, 1.0)
    q2 = elbow_sign * np.arccos(cos_q2)
    q1 = np.arctan2(x[..., 1], x[..., 0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    q1 = (q1 + np.pi) % (2 * np.pi) - np.pi
    return np.stack([q1, q2], axis=-1)


def kinematics_scalar(
    q1: float, q2: float, dq1: float, dq2: float, l1: float, l2: float
) -> tuple[float, float, float, float, float, float, float, float]:
    """Plain-float position, velocity and Jacobian of the end-effector.

    Returns ``(x, y, xdot, ydot, J11, J12, J21, J22)`` in m, m/s and m/rad; the same
    quantities as :func:`forward_kinematics` and :func:`jacobian` for one arm.
    """
    q12 = q1 + q2
    c1, s1 = math.cos(q1), math.sin(q1)
    c12, s12 = math.cos(q12), math.sin(q12)
    j11 = -l1 * s1 - l2 * s12
    j12 = -l2 * s12
    j21 = l1 * c1 + l2 * c12
    j22 = l2 * c12
    return (
        l1 * c1 + l2 * c12,
        l1 * s1 + l2 * s12,
        j11 * dq1 + j12 * dq2,
        j21 * dq1 + j22 * dq2,
        j11,
        j12,
        j21,
        j22,
    )


# --------------------------------------------------------------------------------------
# Joint-space dynamics
# --------------------------------------------------------------------------------------


def joint_inertia(q: ArrayLike, params: ArmParameters) -> FloatArray:
    """Joint-space inertia matrix ``D*(q)`` (kg m^2), shape ``(..., 2, 2)``."""
    q = np.asarray(q, dtype=float)
    l1 = params.link_lengths[0]
    m1, lc1, inertia1 = params.link_masses[0], params.link_centroids[0], params.link_inertias[0]
    m2, lc2, inertia2 = params.link2_effective
    c2 = np.cos(q[..., 1])
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + inertia1 + inertia2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + inertia2
    d22 = np.full_like(c2, m2 * lc2**2 + inertia2)
    return np.stack([np.stack([d11, d12], -1), np.stack([d12, d22], -1)], -2)


def joint_coriolis(q: ArrayLike, dq: ArrayLike, params: ArmParameters) -> FloatArray:
    """Centripetal and Coriolis matrix ``C*(q, qd)`` (kg m^2/s), shape ``(..., 2, 2)``.

    This is the Christoffel form, for which ``dD*/dt - 2 C*`` is skew-symmetric.
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    l1 = params.link_lengths[0]
    m2, lc2, _ = params.link2_effective
    h = m2 * l1 * lc2 * np.sin(q[..., 1])
    dq1, dq2 = dq[..., 0], dq[..., 1]
    row0 = np.stack([-h * dq2, -h * (dq1 + dq2)], -1)
    row1 = np.stack([h * dq1, np.zeros_like(h)], -1)
    return np.stack([row0, row1], -2)


def joint_gravity(q: ArrayLike, params: ArmParameters) -> FloatArray:
    """Gravity torque vector ``G*(q)`` (N m), shape ``(..., 2)``."""
    q = np.asarray(q, dtype=float)
    l1, g = params.link_lengths[0], params.gravity
    m1, lc1 = params.link_masses[0], params.link_centroids[0]
    m2, lc2, _ = params.link2_effective
    c1, c12 = np.cos(q[..., 0]), np.cos(q[..., 0] + q[..., 1])
    g2 = m2 * lc2 * g * c12
    return np.stack([(m1 * lc1 + m2 * l1) * g * c1 + g2, g2], -1)


def forward_dynamics(
    q: ArrayLike,
    dq: ArrayLike,
    torque: ArrayLike,
    params: ArmParameters,
    external_force: ArrayLike | None = None,
) -> FloatArray:
    """Joint accelerations (rad/s^2) of the rigid-body model.

    ``D* qdd = torque - C* qd - G* - b qd + J^T f_ext``, where ``b`` is the viscous joint
    friction and ``f_ext`` (N, base frame) a force applied *to* the end-effector. Coulomb
    friction is not modelled here.
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    rhs = (
        np.asarray(torque, dtype=float)
        - np.einsum("...ij,...j->...i", joint_coriolis(q, dq, params), dq)
        - joint_gravity(q, params)
        - np.asarray(params.joint_viscous_friction) * dq
    )
    if external_force is not None:
        rhs = rhs + np.einsum("...ji,...j->...i", jacobian(q, params), external_force)
    return np.linalg.solve(joint_inertia(q, params), rhs[..., None])[..., 0]


def rk4_step(
    q: ArrayLike,
    dq: ArrayLike,
    torque: ArrayLike,
    dt: float,
    params: ArmParameters,
) -> tuple[FloatArray, FloatArray]:
    """One classical Runge-Kutta step of the joint-space model with constant ``torque``."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)

    def f(qa: FloatArray, dqa: FloatArray) -> tuple[FloatArray, FloatArray]:
        return dqa, forward_dynamics(qa, dqa, torque, params)

    k1q, k1v = f(q, dq)
    k2q, k2v = f(q + 0.5 * dt * k1q, dq + 0.5 * dt * k1v)
    k3q, k3v = f(q + 0.5 * dt * k2q, dq + 0.5 * dt * k2v)
    k4q, k4v = f(q + dt * k3q, dq + dt * k3v)
    return (
        q + dt / 6 * (k1q + 2 * k2q + 2 * k3q + k4q),
        dq + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v),
    )


def total_energy(q: ArrayLike, dq: ArrayLike, params: ArmParameters) -> FloatArray:
    """Kinetic plus gravitational potential energy (J), zero potential at y = 0."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    kinetic = 0.5 * np.einsum("...i,...ij,...j->...", dq, joint_inertia(q, params), dq)
    l1, g = params.link_lengths[0], params.gravity
    m1, lc1 = params.link_masses[0], params.link_centroids[0]
    m2, lc2, _ = params.link2_effective
    y1 = lc1 * np.sin(q[..., 0])
    y2 = l1 * np.sin(q[..., 0]) + lc2 * np.sin(q[..., 0] + q[..., 1])
    return kinetic + g * (m1 * y1 + m2 * y2)


# --------------------------------------------------------------------------------------
# Cartesian dynamics (paper eq. (1))
# --------------------------------------------------------------------------------------


def cartesian_dynamics(
    q: ArrayLike, dq: ArrayLike, params: ArmParameters
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The paper's Cartesian ``D`` (kg), ``C`` (kg/s) and ``G`` (N) at joint state (q, qd).

    Singular where ``J`` is (``q2`` = 0 or pi); callers keep the arm away from there.
    """
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    jac = jacobian(q, params)
    jac_inv = np.linalg.inv(jac)
    jac_inv_t = np.swapaxes(jac_inv, -1, -2)
    d_joint = joint_inertia(q, params)
    d_cart = jac_inv_t @ d_joint @ jac_inv
    c_cart = jac_inv_t @ (joint_coriolis(q, dq, params) - d_joint @ jac_inv
                          @ jacobian_dot(q, dq, params)) @ jac_inv
    g_cart = np.einsum("...ij,...j->...i", jac_inv_t, joint_gravity(q, params))
    return d_cart, c_cart, g_cart


def _cos_sin(angle: Any) -> tuple[Any, Any]:
    """``(cos, sin)`` of a float (``math``) or of an array (numpy)."""
    if type(angle) is float:
        return math.cos(angle), math.sin(angle)
    return np.cos(angle), np.sin(angle)


def cartesian_inverse_dynamics(
    q: tuple[Any, Any], qdot: tuple[Any, Any], xdot: tuple[Any, Any],
    xddot: tuple[Any, Any], params: ArmParameters, *, viscous_friction: bool = True,
) -> tuple[Any, Any]:
    """The Cartesian force (N, base frame) ``D xddot + C xdot + G`` of the paper's eq. (1)
    that gives the end-effector the acceleration ``xddot`` (m/s^2), plus ``J^-T b qdot``
    (the viscous joint friction) with ``viscous_friction``.

    The per-axis twin of :func:`cartesian_dynamics`: each argument is a pair (axis or joint 1,
    axis or joint 2) of floats (one arm, plain-float arithmetic) or of columns ``(n,)`` (a
    batch, the same arithmetic elementwise). ``q``, ``qdot`` in rad and rad/s; ``xdot`` in
    m/s is used as measured (it need not equal ``J qdot``). It is evaluated in joint space,
    ``tau = J^-T (D* (J^-1 xddot - J^-1 Jdot J^-1 xdot) + C* J^-1 xdot + G* + b qdot)``,
    which equals ``D xddot + C xdot + G + J^-T b qdot`` with the matrices of
    :func:`cartesian_dynamics` (a test checks both forms). Singular where ``J`` is.
    """
    l1, l2 = params.link_lengths
    m1, lc1, inertia1 = params.link_masses[0], params.link_centroids[0], params.link_inertias[0]
    m2, lc2, inertia2 = params.link2_effective
    q1, q2 = q
    dq1, dq2 = qdot
    c1, s1 = _cos_sin(q1)
    c12, s12 = _cos_sin(q1 + q2)
    c2, s2 = _cos_sin(q2)
    j11, j12 = -l1 * s1 - l2 * s12, -l2 * s12
    j21, j22 = l1 * c1 + l2 * c12, l2 * c12
    det = j11 * j22 - j12 * j21
    # joint rates implied by xdot, and J^-1 xddot
    w1, w2 = (j22 * xdot[0] - j12 * xdot[1]) / det, (j11 * xdot[1] - j21 * xdot[0]) / det
    u1, u2 = (j22 * xddot[0] - j12 * xddot[1]) / det, (j11 * xddot[1] - j21 * xddot[0]) / det
    # Jdot (at the measured joint rates) times w, mapped back through J^-1
    r1, r12 = dq1, dq1 + dq2
    jd1 = (-l1 * c1 * r1 - l2 * c12 * r12) * w1 - l2 * c12 * r12 * w2
    jd2 = (-l1 * s1 * r1 - l2 * s12 * r12) * w1 - l2 * s12 * r12 * w2
    a1 = u1 - (j22 * jd1 - j12 * jd2) / det
    a2 = u2 - (j11 * jd2 - j21 * jd1) / det
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + inertia1 + inertia2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + inertia2
    d22 = m2 * lc2**2 + inertia2
    h = m2 * l1 * lc2 * s2  # the Christoffel C* of joint_coriolis
    g2 = m2 * lc2 * params.gravity * c12
    g1 = (m1 * lc1 + m2 * l1) * params.gravity * c1 + g2
    t1 = d11 * a1 + d12 * a2 - h * dq2 * w1 - h * (dq1 + dq2) * w2 + g1
    t2 = d12 * a1 + d22 * a2 + h * dq1 * w1 + g2
    if viscous_friction:
        b1, b2 = params.joint_viscous_friction
        t1, t2 = t1 + b1 * dq1, t2 + b2 * dq2
    return (j22 * t1 - j21 * t2) / det, (j11 * t2 - j12 * t1) / det
