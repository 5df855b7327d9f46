"""The metrics module on synthetic episodes with known answers."""

import math

import numpy as np
import pytest

from affenv.benchmark.metrics import (
    episode_metrics,
    first_within,
    force_overshoot,
    settling_time,
)
from affenv.envs.rollout import RECORDED_FLAGS, RECORDED_KEYS, Rollout
from affenv.parts.impedance import TargetImpedance
from affenv.util.statistics import aggregate, mean_ci, paired_difference, paired_ratio


def synthetic(t, **overrides):
    n = t.size
    signals = {k: np.zeros((n, 2)) for k in RECORDED_KEYS}
    signals.update({k: np.zeros(n, dtype=bool) for k in RECORDED_FLAGS})
    signals.update(overrides)
    return Rollout(t=t, signals=signals, wall_time=0.5, dt=float(t[1] - t[0]))


def test_settling_and_first_within():
    t = np.linspace(0, 4, 401)
    err = np.where(t < 1.0, 0.02, 0.001)
    err[250] = 0.01  # one excursion at t = 2.5 s
    assert settling_time(t, err, 5e-3) == pytest.approx(2.51)
    assert first_within(t, err, 5e-3) == pytest.approx(1.0)
    assert settling_time(t, np.full_like(t, 0.02), 5e-3) == math.inf
    assert first_within(t, np.full_like(t, 0.02), 5e-3) == math.inf


def test_force_overshoot():
    t = np.linspace(0, 3, 3001)
    contact = t >= 1.0
    force = np.where(contact, 10.0, 0.0)
    force[(t >= 1.0) & (t < 1.05)] = 25.0
    assert force_overshoot(t, force, contact) == pytest.approx(15.0)
    assert math.isnan(force_overshoot(t, force, np.zeros_like(contact)))


def test_episode_metrics_known_values():
    t = np.linspace(0, 10, 10001)
    x = np.zeros((t.size, 2))
    x[:, 0] = 0.003  # constant 3 mm error in x
    x[t < 2.0, 1] = 0.05
    contact = (t > 4) & (t < 6)
    tau_e = np.zeros((t.size, 2))
    tau_e[contact, 0] = 6.0
    tau = np.zeros((t.size, 2))
    tau[:, 1] = 4.0
    r = synthetic(t, x=x, tau_e=tau_e, tau=tau, in_contact=contact)
    m = episode_metrics(r, TargetImpedance())
    assert m["rms_error_x"] == pytest.approx(0.003)
    assert m["rms_error_y_after_2s"] == pytest.approx(0.0)
    assert m["max_error_y"] == pytest.approx(0.05)
    assert m["settling_time"] == pytest.approx(2.0, abs=2e-3)
    assert m["peak_contact_force"] == pytest.approx(6.0)
    assert m["mean_contact_force"] == pytest.approx(6.0)
    assert m["rms_control"] == pytest.approx(4.0)
    assert m["contact_fraction"] == pytest.approx(0.2, abs=1e-3)
    # Residual in contact: K_d (x_d - x) - tau_e = 60 * (-0.003) - 6 = -6.18 (x); 0 (y).
    assert m["rms_impedance_residual"] == pytest.approx(6.18, rel=1e-6)
    assert m["wall_seconds_per_sim_second"] == pytest.approx(0.05)


def test_aggregate_mean_ci_and_infinite():
    runs = [{"a": 1.0, "s": math.inf, "failure": None}, {"a": 3.0, "s": math.inf,
                                                          "failure": "x"}]
    out = aggregate(runs)
    # Student t with one degree of freedom: t_0.975 = 12.706
    assert out["a"] == 2.0 and out["a_ci95"] == pytest.approx(12.7062 * np.sqrt(2) / np.sqrt(2),
                                                              rel=1e-4)
    assert out["s"] == math.inf and out["failures"] == 1 and out["n_seeds"] == 2


def test_mean_ci_is_student_t():
    mean, half = mean_ci([1.0, 2.0, 3.0, 4.0, np.nan])  # the NaN is left out
    assert mean == 2.5 and half == pytest.approx(3.1824 * np.std([1, 2, 3, 4], ddof=1) / 2,
                                                 rel=1e-4)
    assert mean_ci([5.0]) == (5.0, 0.0)
    assert all(math.isnan(v) for v in mean_ci([]))


def test_paired_ratio_is_a_geometric_mean_that_a_blow_up_does_not_dominate():
    base = np.array([2.0] * 19 + [200.0])  # one blow-up seed in 20
    half = paired_ratio(base / 2, base)  # half the cost on every seed
    assert half["ratio"] == pytest.approx(0.5) and half["n"] == 20
    assert half["low"] == pytest.approx(0.5) and half["high"] == pytest.approx(0.5)
    fixed = np.ones(20)  # halves the typical seed, removes the blow-up
    r = paired_ratio(fixed, base)
    log_ratios = np.log(fixed / base)
    assert r["ratio"] == pytest.approx(np.exp(log_ratios.mean()))
    mean, halfwidth = mean_ci(log_ratios)
    assert (r["low"], r["high"]) == pytest.approx((np.exp(mean - halfwidth),
                                                   np.exp(mean + halfwidth)))
    assert r["high"] < 1.0  # below 1 although the paired difference's interval includes 0
    d = paired_difference(fixed, base)
    assert d["mean"] + d["ci95"] > 0
    assert paired_ratio([0.0, np.nan], [1.0, 1.0])["n"] == 0  # no positive finite pair


def test_paired_difference_counts_a_tie_half_and_reports_ties():
    a = np.array([1.0, 2.0, 3.0, 4.0, np.inf])
    b = np.array([2.0, 2.0, 1.0, 5.0, 0.0])  # a wins twice, one tie, one loss; inf left out
    d = paired_difference(a, b)
    assert d["n"] == 4 and d["ties"] == 1 and d["win_rate"] == pytest.approx(2.5 / 4)
    assert paired_difference(b[:4], a[:4])["win_rate"] == pytest.approx(1 - 2.5 / 4)
    assert d["mean"] == pytest.approx(0.0)
