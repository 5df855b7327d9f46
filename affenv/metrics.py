"""Metrics of one episode: the one place that scores controllers and agents alike.

All errors are between the end-effector ``x`` and the impedance reference ``x_r`` (the
target of the task), in the base frame. Forces are the sensor's ``tau_e`` (N); the control
input is the Cartesian force ``tau`` applied (N).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from affenv.impedance import TargetImpedance
from affenv.rollout import Rollout

SETTLE_TOLERANCE = 5e-3  # m
TRANSIENT = 2.0  # s, the "after 2 s" window
ONSET_WINDOW = 0.3  # s after first contact in which the onset peak is taken
SETTLED_WINDOW = 0.7  # s after the onset window over which the settled force is averaged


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
    """``M_d (xdd_d - xdd) + B_d (xd_d - xd) + K_d (x_d - x) - tau_e`` per sample (N).

    The end-effector's acceleration is the finite difference of its measured velocity.
    """
    xddot = np.gradient(rollout["xdot"], rollout.t, axis=0)
    return impedance.residual(rollout["xddot_d"], rollout["xdot_d"], rollout["x_d"], xddot,
                              rollout["xdot"], rollout["x"], rollout["tau_e"])


def episode_metrics(rollout: Rollout, impedance: TargetImpedance) -> dict[str, Any]:
    """All metrics of one episode as plain floats (JSON-ready).

    Keys: ``rms_error_{x,y}``, ``max_error_{x,y}`` (m, whole run), the same with suffix
    ``_after_2s``, ``rms_error_after_2s`` (m, of |x - x_r|), ``settling_time`` (s after
    which |x - x_r| stays inside 5 mm),
    ``first_within_5mm`` (s at which it first enters that band: convergence speed),
    ``peak_contact_force``, ``mean_contact_force`` (N, |tau_e| in contact),
    ``force_overshoot`` (N), ``rms_impedance_residual`` (N, norm, in contact),
    ``rms_control``, ``peak_control`` (N, |tau|), ``saturation_count`` (steps),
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
    m["rms_impedance_residual"] = _rms(residual[contact]) if contact.any() else math.nan
    m["rms_control"] = _rms(control_norm)
    m["peak_control"] = _max(control_norm)
    m["saturation_count"] = int(np.count_nonzero(rollout["saturated"]))
    m["contact_fraction"] = float(np.mean(contact))
    m["failure"] = rollout.failure
    sim = rollout.simulated_time
    m["wall_seconds_per_sim_second"] = rollout.wall_time / sim if sim > 0 else math.nan
    return m


def aggregate(per_seed: list[dict[str, Any]]) -> dict[str, Any]:
    """Summary over seeds: the mean and 95 % normal-approximation half-width of every
    numeric metric (over its finite values; ``inf`` when none is finite but some are
    infinite, e.g. a settling time never reached), the failure count and seed count."""
    out: dict[str, Any] = {"n_seeds": len(per_seed)}
    keys = [k for k, v in per_seed[0].items() if isinstance(v, (int, float)) and k != "failure"]
    for key in keys:
        values = np.array([s[key] for s in per_seed], dtype=float)
        finite = values[np.isfinite(values)]
        if finite.size:
            out[key] = float(np.mean(finite))
        else:
            out[key] = math.inf if np.any(np.isinf(values)) else math.nan
        if len(per_seed) > 1:
            half = 1.96 * np.std(finite, ddof=1) / np.sqrt(finite.size) if finite.size > 1 else 0
            out[f"{key}_ci95"] = float(half)
    out["failures"] = sum(1 for s in per_seed if s["failure"])
    return out


def cvar(values: np.ndarray, fraction: float = 0.1) -> float:
    """Conditional value at risk: the mean of the worst ``fraction`` of ``values`` (at
    least one value), for costs where larger is worse."""
    v = np.sort(np.asarray(values, dtype=float))[::-1]
    if v.size == 0:
        return math.nan
    k = max(1, int(math.ceil(fraction * v.size)))
    return float(np.mean(v[:k]))


def paired_difference(a: np.ndarray, b: np.ndarray) -> dict[str, float]:
    """Statistics of ``a - b`` over the same scenario seeds (costs: negative favours a).

    Returns the mean difference, its 95 % normal-approximation half-width, and the win
    rate of ``a`` (fraction of seeds where ``a < b``; ties count half).
    """
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    if d.size == 0:
        return {"mean": math.nan, "ci95": math.nan, "win_rate": math.nan, "n": 0}
    half = 1.96 * float(np.std(d, ddof=1)) / math.sqrt(d.size) if d.size > 1 else math.nan
    wins = float(np.mean((d < 0) + 0.5 * (d == 0)))
    return {"mean": float(np.mean(d)), "ci95": half, "win_rate": wins, "n": int(d.size)}
