"""rliable's statistics written out (affenv.util.statistics) equal rliable's own."""

from __future__ import annotations

import numpy as np
import pytest

from affenv.util.statistics import iqm, probability_of_improvement, stratified_bootstrap


def _scores(seed: int, shape: tuple[int, int]) -> np.ndarray:
    # heavy-tailed, with ties, as normalised log-ratio scores are
    rng = np.random.default_rng(seed)
    return np.round(rng.standard_t(3, size=shape) * 40.0, 1)


@pytest.mark.parametrize("shape", [(100, 8), (7, 3), (1, 4), (30, 1)])
def test_iqm_and_the_stratified_bootstrap_equal_rliables(shape):
    rliable = pytest.importorskip("rliable", reason="the cross-check needs rliable (dev extra)")
    from rliable import library, metrics

    scores = _scores(sum(shape), shape)
    assert iqm(scores) == float(metrics.aggregate_iqm(scores))
    saved = np.random.get_state()  # noqa: NPY002  (rliable draws from the legacy generator)
    try:
        np.random.seed(5)  # noqa: NPY002
        point, interval = library.get_interval_estimates(
            {"m": scores}, lambda x: np.array([metrics.aggregate_iqm(x)]), reps=300)
    finally:
        np.random.set_state(saved)  # noqa: NPY002
    assert rliable is not None
    assert iqm(scores) == float(point["m"][0])
    assert stratified_bootstrap(scores, iqm, reps=300, seed=5) == (
        float(interval["m"][0, 0]), float(interval["m"][1, 0]))


def test_probability_of_improvement_equals_rliables():
    pytest.importorskip("rliable", reason="the cross-check needs rliable (dev extra)")
    from rliable import metrics

    a, b = _scores(1, (40, 1))[:, 0], _scores(2, (25, 1))[:, 0]
    for x, y in ((a, b), (b, a), (a, a), (a, a + 1.0), (a[:1], b)):
        # rliable's scores are better when higher; these are costs
        assert probability_of_improvement(x, y) == float(
            metrics.probability_of_improvement(-x[:, None], -y[:, None]))


def test_statistics_by_their_definitions():
    """Without rliable: the definitions themselves, and bad input named."""
    v = np.arange(8.0)  # the middle 50 %: 2, 3, 4, 5
    assert iqm(v) == 3.5 and iqm(v.reshape(4, 2)) == 3.5
    assert probability_of_improvement([1.0, 2.0], [2.0, 3.0]) == (3 + 0.5) / 4
    assert probability_of_improvement([5.0], [5.0]) == 0.5
    constant = np.full((10, 3), 2.0)
    assert stratified_bootstrap(constant, reps=50) == (2.0, 2.0)
    low, high = stratified_bootstrap(_scores(0, (50, 4)), reps=200, seed=1)
    assert low < iqm(_scores(0, (50, 4))) < high
    # the strata are kept: a resample of a (runs, 2) matrix keeps each column's values
    seen = []
    stratified_bootstrap(np.array([[0.0, 10.0], [1.0, 11.0]]), lambda s: seen.append(s) or 0.0,
                         reps=20)
    assert all(set(s[:, 0]) <= {0.0, 1.0} and set(s[:, 1]) <= {10.0, 11.0} for s in seen)
    with pytest.raises(ValueError, match="scores must be a non-empty"):
        stratified_bootstrap(np.zeros(5))
    with pytest.raises(ValueError, match="reps must be >= 1"):
        stratified_bootstrap(np.zeros((2, 2)), reps=0)
    with pytest.raises(ValueError, match="at least one value"):
        probability_of_improvement([], [1.0])
