"""What a compiled dependency would buy AFFTCFIC: a measurement, not part of the package.

AFFTCFIC's ``predict`` on one environment spends about half its time in the fuzzy terms
(:class:`baselines.adaptive.FuzzyTerms`: the rule bases, the estimate ``W f`` and the weight
update), numpy calls on arrays of 8 to 50 numbers whose fixed cost is the whole cost. This
probe compiles exactly those two steps with numba, swaps them in for one-environment calls
(batched calls keep the numpy code), and times the closed loop of ``affenv-bench`` both
ways, alternating, in one process. It also checks that the trajectory is unchanged.

Needs numba, which the project does not depend on: ``python -m pip install numba``.
Run: ``python scripts/numba_fls_probe.py`` (about a minute).
"""

from __future__ import annotations

import statistics

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401
from baselines import AFFTCFIC
from baselines.adaptive import FuzzyTerms
from baselines.bench import closed_loop_runner

try:
    import numba
except ImportError as err:  # pragma: no cover - optional
    raise SystemExit("this probe needs numba: python -m pip install numba") from err


@numba.njit(cache=True)
def _estimate(z, mean_weights, offsets, inv_width, positions, phi_index, signal_index,
              weights, g_start, g_stop, features):  # pragma: no cover - compiled
    n_bases, n_rules = positions.shape
    phi = np.empty((n_bases, n_rules))
    for b in range(n_bases):
        m = offsets[b]
        for i in range(z.shape[0]):
            m += z[i] * mean_weights[i, b]
        top = -np.inf
        for s in range(n_rules):
            t = m * inv_width[b] - positions[b, s]
            phi[b, s] = -t * t
            top = max(top, phi[b, s])
        total = 0.0
        for s in range(n_rules):
            phi[b, s] = np.exp(phi[b, s] - top)
            total += phi[b, s]
        for s in range(n_rules):
            phi[b, s] /= total
    flat = phi.ravel()
    signals = np.empty(z.shape[0] + 1)
    signals[:-1] = z
    signals[-1] = 1.0
    for k in range(features.shape[0]):
        features[k] = flat[phi_index[k]] * signals[signal_index[k]]
    estimate = np.zeros(2)
    gravity = np.zeros(2)
    for j in range(2):
        for k in range(features.shape[0]):
            estimate[j] += weights[j, k] * features[k]
        for k in range(g_start, g_stop):
            gravity[j] += weights[j, k] * features[k]
    return estimate, gravity


@numba.njit(cache=True)
def _advance(weights, features, v2, dt, gamma, sigma):  # pragma: no cover - compiled
    for j in range(2):
        for k in range(features.shape[0]):
            weights[j, k] += dt * (-gamma * (v2[j] * features[k] + sigma * weights[j, k]))


_numpy_estimate, _numpy_advance = FuzzyTerms.estimate, FuzzyTerms.advance


def _compiled_estimate(self, x, xdot, s_c, s_d, one):
    if type(one) is not float:
        return _numpy_estimate(self, x, xdot, s_c, s_d, one)
    bank = self.bank
    features = np.empty(self.model.n_features)
    estimate, gravity = _estimate(
        np.array([*x, *xdot, *s_c, *s_d]), bank._weights, bank._offsets,
        bank._inv_width[:, 0].copy(), bank._scaled_positions, self._phi_index,
        self._signal_index, self.model.weights[0], self._g.start, self._g.stop, features)
    self._features = features
    return estimate[None], gravity[None]


def _compiled_advance(self, v2):
    if self._features.ndim == 2:
        return _numpy_advance(self, v2)
    m = self.model
    _advance(m.weights[0], self._features, np.array(v2, dtype=float), m.dt, m.gamma, m.sigma)
    return None


def _use(compiled: bool) -> None:
    FuzzyTerms.estimate = _compiled_estimate if compiled else _numpy_estimate
    FuzzyTerms.advance = _compiled_advance if compiled else _numpy_advance


def _closed_loop_rate(steps: int = 10_000, repeats: int = 5) -> float:
    run = closed_loop_runner("AFFTCFIC", steps)  # the benchmark's own closed loop
    run()  # warm-up
    return statistics.median(run() for _ in range(repeats))


def _trajectory(steps: int = 10_000) -> np.ndarray:
    env = gym.make("affenv/ArmWall-v0")
    controller = AFFTCFIC.from_env(env)
    obs, _ = env.reset(seed=0)
    out = []
    for _ in range(steps):
        action, _ = controller.predict(obs)
        obs, *_ = env.step(action)
        out.append(obs)
    return np.array(out)


def main() -> None:
    _use(True)
    _closed_loop_rate(steps=100, repeats=1)  # compile (or load the cache) first
    rates: dict[str, list[float]] = {"numpy": [], "numba": []}
    for _ in range(2):
        for label in rates:
            _use(label == "numba")
            rates[label].append(_closed_loop_rate())
    _use(False)
    reference = _trajectory()
    _use(True)
    compiled = _trajectory()
    _use(False)
    for label, values in rates.items():
        print(f"AFFTCFIC closed loop, FLS terms in {label}: "
              f"{', '.join(f'{v:.1f}' for v in values)} x real time (medians of 5)")
    print(f"largest observation difference over 10 s: {np.abs(reference - compiled).max():.3g}")


if __name__ == "__main__":
    main()
