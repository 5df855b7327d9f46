"""Statistics over seeds, in one place for every command (``affenv-eval``, the robustness
study, ``affenv-eval-residual``, ``affenv-train``'s report and the study scripts).

Conventions, stated once:

- **Means** are over the finite values (a failed seed is left out of a mean and counted
  separately by the caller).
- **Intervals** are 95 % Student-t half-widths of the mean, ``t_{0.975, n-1} s / sqrt(n)``
  (``scipy.stats.t``); one value has a half-width of 0 (no spread measured), none NaN.
- **Paired differences** ``a - b`` are over the seeds where both are finite: their mean,
  95 % Student-t half-width, and the **win rate** of ``a``: the share of seeds where
  ``a < b`` (lower is better), **a tie counting half** (so that the win rates of ``a``
  against ``b`` and of ``b`` against ``a`` add up to 1); the number of ties is reported too.
- **Cost ratios** ``a / b`` over the same seeds (both positive and finite): the geometric
  mean of the per-seed ratios with the 95 % Student-t interval of the mean log ratio,
  mapped back. Unlike the paired difference, a ratio is not dominated by the seeds where
  ``b`` blows up, so it reads the typical seed of a heavy-tailed cost; it supplements the
  paired difference and never replaces it.
- **CVaR**: the mean of the worst ``fraction`` of values (largest costs).
- **Interquartile mean** (:func:`iqm`), its **stratified bootstrap** interval and the
  **probability of improvement**: rliable's definitions (Agarwal et al. 2021), written
  out with numpy and scipy so that the core install needs neither rliable nor its arch and
  pandas; a test checks them against rliable where it is installed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

#: two-sided confidence level of every interval
CONFIDENCE = 0.95
_UPPER = 0.975  # the upper quantile of a two-sided 95 % interval, (1 + CONFIDENCE) / 2


def t_quantile(n: int) -> float:
    """The two-sided :data:`CONFIDENCE` Student-t quantile for ``n`` values (``n - 1``
    degrees of freedom, ``n >= 2``)."""
    from scipy import stats  # here: importing scipy.stats costs 0.6 s, one seed needs none

    return float(stats.t.ppf(_UPPER, n - 1))


def mean_ci(values: Any) -> tuple[float, float]:
    """Mean and 95 % Student-t half-width of the finite ``values`` (``(nan, nan)`` if none,
    half-width 0 for one)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    if v.size == 1:
        return float(v[0]), 0.0
    return float(v.mean()), t_quantile(v.size) * float(v.std(ddof=1)) / math.sqrt(v.size)


def paired_difference(a: Any, b: Any) -> dict[str, float]:
    """Statistics of ``a - b`` over the same seeds (costs: negative favours ``a``): the mean
    difference, its 95 % half-width, the win rate of ``a`` (ties count half), the number of
    ties and of pairs ``n`` (pairs where both are finite)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    d = a[ok] - b[ok]
    if d.size == 0:
        return {"mean": math.nan, "ci95": math.nan, "win_rate": math.nan, "ties": 0, "n": 0}
    mean, half = mean_ci(d)
    ties = int(np.count_nonzero(d == 0))
    wins = (int(np.count_nonzero(d < 0)) + 0.5 * ties) / d.size
    return {"mean": mean, "ci95": half, "win_rate": wins, "ties": ties, "n": int(d.size)}


def paired_ratio(a: Any, b: Any) -> dict[str, float]:
    """Geometric mean of ``a / b`` over the seeds where both are finite and positive, with
    the 95 % interval ``exp(mean(log(a / b)) +- half-width)`` (below 1 favours ``a`` for
    costs), and the number of pairs ``n``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b) & (a > 0) & (b > 0)
    if not ok.any():
        return {"ratio": math.nan, "low": math.nan, "high": math.nan, "n": 0}
    mean, half = mean_ci(np.log(a[ok] / b[ok]))
    return {"ratio": math.exp(mean), "low": math.exp(mean - half),
            "high": math.exp(mean + half), "n": int(ok.sum())}


def aggregate(per_seed: list[dict[str, Any]], keys: tuple[str, ...] | None = None
              ) -> dict[str, Any]:
    """Summary over seeds of per-episode metrics: the mean of each numeric metric (over its
    finite values; ``inf`` when none is finite but some are infinite, e.g. a settling time
    never reached), its 95 % half-width (``{key}_ci95``; 0 for one seed), the failure count
    (entries whose ``failure`` is set) and the seed count ``n_seeds``. ``keys``: the metrics
    to summarise (default: every numeric entry of the first seed's but ``failure``)."""
    out: dict[str, Any] = {"n_seeds": len(per_seed)}
    if keys is None:
        keys = tuple(k for k, v in per_seed[0].items()
                     if isinstance(v, (int, float)) and k != "failure")
    for key in keys:
        values = np.array([s[key] for s in per_seed], dtype=float)
        mean, half = mean_ci(values)
        if not np.any(np.isfinite(values)):
            mean = math.inf if np.any(np.isinf(values)) else math.nan
            half = 0.0
        out[key] = mean
        out[f"{key}_ci95"] = half
    out["failures"] = sum(1 for s in per_seed if s.get("failure"))
    return out


def cvar(values: Any, fraction: float = 0.1) -> float:
    """Conditional value at risk: the mean of the worst ``fraction`` of ``values`` (at
    least one value), for costs where larger is worse."""
    v = np.sort(np.asarray(values, dtype=float))[::-1]
    if v.size == 0:
        return math.nan
    k = max(1, int(math.ceil(fraction * v.size)))
    return float(np.mean(v[:k]))


def iqm(scores: Any) -> float:
    """The interquartile mean of every value of ``scores`` (any shape): the mean of the
    middle 50 %, the ``int(n / 4)`` smallest and largest of the ``n`` values cut
    (``scipy.stats.trim_mean(scores, 0.25, axis=None)``, rliable's ``aggregate_iqm``;
    written out because scipy's argument handling costs 1 ms a call, 50x the arithmetic,
    and a bootstrap calls it thousands of times)."""
    v = np.asarray(scores, dtype=float).ravel()
    if v.size == 0:
        return math.nan
    low = int(0.25 * v.size)
    high = v.size - low
    return float(np.mean(np.partition(v, (low, high - 1))[low:high]))


def stratified_bootstrap(scores: Any, statistic: Any = iqm, reps: int = 2000,
                         seed: int = 0) -> tuple[float, float]:
    """The 95 % percentile-bootstrap interval of ``statistic(scores)``, ``scores`` a
    ``(runs, strata)`` matrix whose columns are resampled independently (each stratum keeps
    its number of runs, so each weighs the same in every resample): rliable's
    ``get_interval_estimates`` with its stratified bootstrap, written out (equal to it,
    tested where rliable is installed). The draws come from ``numpy.random.RandomState
    (seed)`` (the legacy generator rliable draws from), a ``(runs, strata)`` matrix of row
    indices per resample."""
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2 or 0 in scores.shape:
        raise ValueError(f"scores must be a non-empty (runs, strata) matrix, got shape "
                         f"{scores.shape}")
    reps = int(reps)
    if reps < 1:
        raise ValueError(f"reps must be >= 1 (bootstrap resamples), got {reps}")
    runs, strata = scores.shape
    generator = np.random.RandomState(seed)  # noqa: NPY002  (rliable's generator, kept)
    columns = np.arange(strata)[None, :]
    values = [statistic(scores[generator.choice(runs, (runs, strata), replace=True),
                               columns]) for _ in range(reps)]
    alpha = (1.0 - CONFIDENCE) / 2
    low, high = np.percentile(values, [100 * alpha, 100 * (1.0 - alpha)])
    return float(low), float(high)


def probability_of_improvement(a: Any, b: Any) -> float:
    """``P(A < B)`` for costs ``a`` and ``b`` (lower is better) over all pairs of their
    values, ties counting half (the Mann-Whitney U statistic over ``len(a) * len(b)``;
    rliable's probability of improvement of one task, equal values giving 0.5)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.size == 0 or b.size == 0:
        raise ValueError("probability_of_improvement needs at least one value of each")
    if np.array_equal(a, b):
        return 0.5
    less = np.sum(a[:, None] < b[None, :])
    ties = np.sum(a[:, None] == b[None, :])
    return float((less + 0.5 * ties) / (a.size * b.size))


def interquartile_mean(values: Any, n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """:func:`iqm` of ``values`` across training runs and a 95 % percentile-bootstrap
    interval over runs (rliable's convention for results across training seeds; the
    resamples drawn by ``numpy.random.default_rng(seed)``, as the residual studies'
    shipped numbers were)."""
    v = np.asarray(values, dtype=float)
    rng = np.random.default_rng(seed)
    boot = [iqm(rng.choice(v, v.size)) for _ in range(n_boot)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {"iqm": iqm(v), "ci_low": float(lo), "ci_high": float(hi), "n": int(v.size)}
