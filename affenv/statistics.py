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
- **Interquartile mean** across training runs, with a percentile-bootstrap interval
  (rliable's convention).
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


def interquartile_mean(values: Any, n_boot: int = 2000, seed: int = 0) -> dict[str, float]:
    """Interquartile mean (the mean of the middle 50 %, ``scipy.stats.trim_mean(v, 0.25)``)
    and a 95 % percentile-bootstrap interval over runs (rliable's convention for results
    across training seeds)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    iqm = float(stats.trim_mean(v, 0.25))
    rng = np.random.default_rng(seed)
    boot = [stats.trim_mean(rng.choice(v, v.size), 0.25) for _ in range(n_boot)]
    lo, hi = np.percentile(boot, [2.5, 97.5])
    return {"iqm": iqm, "ci_low": float(lo), "ci_high": float(hi), "n": int(v.size)}
