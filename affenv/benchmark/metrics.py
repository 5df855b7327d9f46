"""Metrics of one episode: the one place that scores controllers and agents alike.

Statistics over seeds (means, intervals, paired differences, win rates) are in
:mod:`affenv.util.statistics`.

All errors are between the end-effector ``x`` and the impedance reference ``x_r`` (the
target of the task), in the base frame. Forces are the sensor's ``tau_e`` (N); the control
input is the Cartesian force ``tau`` applied (N).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from affenv.envs.rollout import Rollout
from affenv.parts.cost import trace_costs
from affenv.parts.impedance import TargetImpedance

SETTLE_TOLERANCE = 5e-3  # m
TRANSIENT = 2.0  # s, the "after 2 s" window
ONSET_WINDOW = 0.3  # s after first contact in which the onset peak is taken
SETTLED_WINDOW = 0.7  # s after the onset window over which the settled force is averaged
#: a contact that begins after at least this long (s) off the wall counts as an impact (a
#: tip that flickers on the surface for a step or two as it leaves does not)
IMPACT_GAP = 0.01


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(a)))) if a.size else math.nan


def _max(a: np.ndarray) -> float:
    return float(np.max(a)) if a.size else math.nan


def settling_time(t: np.ndarray, error_norm: np.ndarray, tolerance: float) -> float:
    """First time (s) after which ``error_norm`` stays below ``tolerance``; inf if never."""
    outside = np.nonzero(error_norm >= tolerance)[0]
    if outside.size == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < t.size else math.inf


def first_within(t: np.ndarray, error_norm: np.ndarray, tolerance: float) -> float:
    """First time (s) at which ``error_norm`` drops below ``tolerance``; inf if never."""
    idx = np.nonzero(error_norm < tolerance)[0]
    return float(t[idx[0]]) if idx.size else math.inf


def count_impacts(in_contact: np.ndarray, dt: float) -> int:
    """Number of times contact begins after at least :data:`IMPACT_GAP` s without contact
    (``in_contact`` sampled every ``dt`` s; a run that starts in contact counts one)."""
    contact = np.flatnonzero(np.asarray(in_contact, dtype=bool))
    if contact.size == 0:
        return 0
    gaps = np.diff(contact) - 1  # samples without contact between two contact samples
    return 1 + int(np.count_nonzero(gaps * dt >= IMPACT_GAP))


def contact_onset(t: np.ndarray, in_contact: np.ndarray) -> float | None:
    """Time (s) of the first contact sample, or ``None``."""
    idx = np.nonzero(in_contact)[0]
    return float(t[idx[0]]) if idx.size else None


def force_overshoot(t: np.ndarray, normal_force: np.ndarray, in_contact: np.ndarray) -> float:
    """Peak normal force in the first ``ONSET_WINDOW`` s of contact minus the mean over the
    following ``SETTLED_WINDOW`` s (N); NaN without contact."""
    onset = contact_onset(t, in_contact)
    if onset is None:
        return math.nan
    early = (t >= onset) & (t < onset + ONSET_WINDOW)
    later = (t >= onset + ONSET_WINDOW) & (t < onset + ONSET_WINDOW + SETTLED_WINDOW)
    later &= in_contact
    settled = float(np.mean(normal_force[later])) if later.any() else 0.0
    return float(np.max(normal_force[early])) - settled


def impedance_residual(rollout: Rollout, impedance: TargetImpedance) -> np.ndarray:
    """``M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` (N) for samples
    ``1`` to ``n - 1`` (shape ``(n - 1, 2)``), as the cost computes it
    (:func:`affenv.parts.cost.physics_step_cost`: the end-effector's acceleration is the
    backward difference of its velocity)."""
    return trace_costs(rollout.signals, impedance.stacked, rollout.dt)[0]


def trace_step_costs(rollout: Rollout, impedance: TargetImpedance, error_scale: float,
                     force_scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The tracking and force terms of :func:`affenv.parts.cost.physics_step_cost` for
    samples ``1`` to ``n - 1`` of a physics-rate trace: what a recorded episode is charged (the
    protocol's cost, the residual evaluation's terms)."""
    _, tracking, force = trace_costs(rollout.signals, impedance.stacked, rollout.dt, error_scale,
                                     force_scale)
    return tracking, force


def episode_metrics(rollout: Rollout, impedance: TargetImpedance) -> dict[str, Any]:
    """All metrics of one episode as plain floats (JSON-ready).

    Keys: ``rms_error_{x,y}``, ``max_error_{x,y}`` (m, whole run), the same with suffix
    ``_after_2s``, ``rms_error_after_2s`` (m, of ``|x - x_r|``), ``settling_time`` (s after
    which ``|x - x_r|`` stays inside 5 mm),
    ``first_within_5mm`` (s at which it first enters that band: convergence speed),
    ``peak_contact_force``, ``mean_contact_force`` (N, ``|tau_e|`` in contact),
    ``force_overshoot`` (N), ``rms_impedance_residual`` (N, norm, in contact),
    ``rms_control``, ``peak_control`` (N, ``|tau|``), ``saturation_count`` (steps),
    ``contact_fraction``, ``failure`` (reason or None), ``wall_seconds_per_sim_second``.
    """
    t = rollout.t
    err = rollout["x"] - rollout["x_r"]
    late = t >= TRANSIENT
    contact = rollout["in_contact"]
    force_norm = np.linalg.norm(rollout["tau_e"], axis=1)
    control_norm = np.linalg.norm(rollout["tau"][1:], axis=1)
    residual = np.linalg.norm(impedance_residual(rollout, impedance), axis=1)
    m: dict[str, Any] = {}
    for axis, name in enumerate("xy"):
        m[f"rms_error_{name}"] = _rms(err[:, axis])
        m[f"max_error_{name}"] = _max(np.abs(err[:, axis]))
        m[f"rms_error_{name}_after_2s"] = _rms(err[late, axis])
        m[f"max_error_{name}_after_2s"] = _max(np.abs(err[late, axis]))
    err_norm = np.linalg.norm(err, axis=1)
    m["rms_error_after_2s"] = _rms(err_norm[late])
    m["settling_time"] = settling_time(t, err_norm, SETTLE_TOLERANCE)
    m["first_within_5mm"] = first_within(t, err_norm, SETTLE_TOLERANCE)
    m["peak_contact_force"] = _max(force_norm)
    m["mean_contact_force"] = float(np.mean(force_norm[contact])) if contact.any() else 0.0
    m["force_overshoot"] = force_overshoot(t, rollout["tau_e"][:, 0], contact)
    # The reset sample has no acceleration estimate (and no contact: it starts free).
    m["rms_impedance_residual"] = (_rms(residual[contact[1:]]) if contact[1:].any()
                                   else math.nan)
    m["rms_control"] = _rms(control_norm)
    m["peak_control"] = _max(control_norm)
    m["saturation_count"] = int(np.count_nonzero(rollout["saturated"]))
    m["contact_fraction"] = float(np.mean(contact))
    m["failure"] = rollout.failure
    sim = rollout.simulated_time
    m["wall_seconds_per_sim_second"] = rollout.wall_time / sim if sim > 0 else math.nan
    return m
