"""The per-physics-step cost of target impedance tracking: its one definition.

:func:`physics_step_cost` is one compiled function of one sample: the impedance residual
``M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` (:func:`impedance_force_error`)
and the tracking and force terms that every cost in the package charges. It runs looped over
the samples of a recorded trace (:func:`trace_costs`: the protocol, the metrics, the residual
evaluation) and over the rows of the residual envs' steps
(:func:`add_row_costs`: the residual envs, one row or many): the same arithmetic everywhere.
The environments themselves do not import this module (numba loads only with it).

Every compiled caller of :func:`physics_step_cost` is in this file: numba's on-disk cache of a
function is invalidated by edits to its own source file only, not to the files of the
functions it calls.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

# compiled lazily at the first call and cached on disk; error_model="numpy": a division by
# zero gives inf or NaN, as float arithmetic does
_jit = njit(cache=True, error_model="numpy")


@_jit
def impedance_force_error(dde0, dde1, de0, de1, e0, e1, tau_e0, tau_e1, impedance):
    """``M_d dde + B_d de + K_d e - tau_e`` (N) for the offsets ``dde = xdd_d - xdd``,
    ``de = xd_d - xd``, ``e = x_d - x`` and the force ``tau_e`` (``impedance``: ``M_d``,
    ``B_d``, ``K_d`` stacked, ``(3, 2, 2)``): the one expression of the residual."""
    m, b, k = impedance[0], impedance[1], impedance[2]
    r0 = ((dde0 * m[0, 0] + dde1 * m[0, 1]) + (de0 * b[0, 0] + de1 * b[0, 1])
          + (e0 * k[0, 0] + e1 * k[0, 1])) - tau_e0
    r1 = ((dde0 * m[1, 0] + dde1 * m[1, 1]) + (de0 * b[1, 0] + de1 * b[1, 1])
          + (e0 * k[1, 0] + e1 * k[1, 1])) - tau_e1
    return r0, r1


@_jit
def residual_rows(xddot_d, xdot_d, x_d, xddot, xdot, x, tau_e, impedance, out
                   ):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        out[i, 0], out[i, 1] = impedance_force_error(
            xddot_d[i, 0] - xddot[i, 0], xddot_d[i, 1] - xddot[i, 1],
            xdot_d[i, 0] - xdot[i, 0], xdot_d[i, 1] - xdot[i, 1],
            x_d[i, 0] - x[i, 0], x_d[i, 1] - x[i, 1], tau_e[i, 0], tau_e[i, 1], impedance)


@_jit
def physics_step_cost(x0, x1, x_r0, x_r1, x_d0, x_d1, xdot_d0, xdot_d1, xddot_d0, xddot_d1,
                      xdot0, xdot1, xdot_prev0, xdot_prev1, tau_e0, tau_e1, in_contact,
                      impedance, dt, error_scale, force_scale):
    """One physics step's impedance residual and cost terms, the one definition of both.

    The end-effector's acceleration is the backward difference ``(xdot - xdot_prev) / dt``
    of its velocity (m/s; causal, so that an online cost charges it at the step where it
    happens). The residual (N) is ``r = M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x)
    - tau_e`` (``impedance`` stacks ``M_d``, ``B_d``, ``K_d``: shape ``(3, 2, 2)``), the
    tracking term ``|x - x_r|^2 / error_scale^2`` and the force term, in contact,
    ``|r|^2 / force_scale^2``. Returns ``(r_x, r_y, tracking, force)``.
    """
    xddot0, xddot1 = (xdot0 - xdot_prev0) / dt, (xdot1 - xdot_prev1) / dt
    r0, r1 = impedance_force_error(xddot_d0 - xddot0, xddot_d1 - xddot1, xdot_d0 - xdot0,
                                   xdot_d1 - xdot1, x_d0 - x0, x_d1 - x1, tau_e0, tau_e1,
                                   impedance)
    ex, ey = x0 - x_r0, x1 - x_r1
    tracking = (ex * ex + ey * ey) / (error_scale * error_scale)
    force = ((r0 * r0 + r1 * r1) if in_contact else 0.0) / (force_scale * force_scale)
    return r0, r1, tracking, force


@_jit
def _trace_costs(x, x_r, x_d, xdot_d, xddot_d, xdot, tau_e, in_contact, impedance, dt,
                 error_scale, force_scale, residual, tracking, force):  # pragma: no cover
    for i in range(1, x.shape[0]):
        r0, r1, tracking[i - 1], force[i - 1] = physics_step_cost(
            x[i, 0], x[i, 1], x_r[i, 0], x_r[i, 1], x_d[i, 0], x_d[i, 1], xdot_d[i, 0],
            xdot_d[i, 1], xddot_d[i, 0], xddot_d[i, 1], xdot[i, 0], xdot[i, 1],
            xdot[i - 1, 0], xdot[i - 1, 1], tau_e[i, 0], tau_e[i, 1], in_contact[i],
            impedance, dt, error_scale, force_scale)
        residual[i - 1, 0], residual[i - 1, 1] = r0, r1


def trace_costs(signals: dict[str, np.ndarray], impedance: NDArray[np.float64], dt: float,
                error_scale: float = 1.0, force_scale: float = 1.0
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`physics_step_cost` for samples ``1`` to ``n - 1`` of a trace recorded every ``dt``
    s (``signals``: ``x``, ``x_r``, ``x_d``, ``xdot_d``, ``xddot_d``, ``xdot``, ``tau_e``
    of shape ``(n, 2)`` and ``in_contact`` ``(n,)``; ``impedance``: ``M_d``, ``B_d``, ``K_d``
    stacked, :attr:`affenv.parts.impedance.TargetImpedance.stacked`): the residual
    ``(n - 1, 2)`` (N) and the tracking and force terms ``(n - 1,)``."""
    n = len(signals["x"])
    residual = np.empty((max(n - 1, 0), 2))
    tracking, force = np.empty(max(n - 1, 0)), np.empty(max(n - 1, 0))
    arrays = [np.ascontiguousarray(signals[key], dtype=np.float64)
              for key in ("x", "x_r", "x_d", "xdot_d", "xddot_d", "xdot", "tau_e")]
    _trace_costs(*arrays, np.ascontiguousarray(signals["in_contact"], dtype=np.bool_),
                 np.ascontiguousarray(impedance, dtype=np.float64), float(dt),
                 float(error_scale), float(force_scale), residual, tracking, force)
    return residual, tracking, force


@_jit
def add_row_costs(values, columns, in_contact, running, t, startup_window, impedance, dt,
                  error_scale, force_scale, force_weight, cost_clip, xdot_prev, tracking,
                  force, clipped):  # pragma: no cover - compiled
    """One physics step's cost (:func:`physics_step_cost`) of each running row of
    ``values`` (rows whose ``columns`` are the first columns of ``x``, ``x_r``, ``x_d``,
    ``xdot_d``, ``xddot_d``, ``xdot`` and ``tau_e``: the true state), added to the row's sums
    of an agent step: ``tracking``, ``force`` and ``clipped``, ``min(tracking +
    force_weight * force, cost_clip)`` (NaN passes); a row whose time ``t`` (s) lies within
    ``startup_window`` s of the episode's start adds nothing (protocol v2's start-up rule).
    ``xdot_prev`` (m/s, ``(n, 2)``) is each row's velocity of the step before, moved on
    here. Both residual envs call it, the single one with one row."""
    cx, cr, cd, cvd, cad, cv, cf = (columns[0], columns[1], columns[2], columns[3],
                                    columns[4], columns[5], columns[6])
    for i in range(values.shape[0]):
        if not running[i]:
            continue
        v = values[i]
        _, _, track, forced = physics_step_cost(
            v[cx], v[cx + 1], v[cr], v[cr + 1], v[cd], v[cd + 1], v[cvd], v[cvd + 1],
            v[cad], v[cad + 1], v[cv], v[cv + 1], xdot_prev[i, 0], xdot_prev[i, 1],
            v[cf], v[cf + 1], in_contact[i] != 0, impedance, dt, error_scale, force_scale)
        xdot_prev[i, 0], xdot_prev[i, 1] = v[cv], v[cv + 1]
        if not t[i] > startup_window + 1e-12:  # the protocol's start-up window
            continue
        total = track + force_weight * forced
        tracking[i] += track
        force[i] += forced
        clipped[i] += total if (total < cost_clip or total != total) else cost_clip
