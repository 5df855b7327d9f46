"""The adaptive controllers against independent, equation-by-equation implementations.

``PaperAFFTCFIC`` and ``PaperAFIC`` below are written from the paper (eq. (4)-(5), (7), (11),
(12), (16)-(19)) and from the decisions that ``docs/reproduction.md`` records where the paper
is silent (rule base, Levant initial state, ``xi2 = 0``, explicit Euler, AFIC's law), with
plain numpy on 2-vectors, one row ``k`` of the weights at a time, and nothing imported from
``baselines``. Each is driven alongside the real controller on the real environment, with
random nonzero initial weights, through seconds of wall contact: every action must agree to
float32 round-off and every exposed internal signal to float64 round-off. A second group
compares the fused fuzzy terms (``FuzzyTerms``: the controllers' compiled fast path) with the
estimates and laws written one equation at a time (the matrices ``Dhat``, ``Chat``, ``Ghat``
and the package's one updating law ``baselines.laws.weight_rate`` applied to each of
(17)-(19)) and with the paper's sums.
"""

from __future__ import annotations

import importlib.util
import math

import gymnasium as gym
import numpy as np
import pytest

from baselines import AFFTCFIC, AFIC, PD, AFFTCFICConfig, AFICConfig
from baselines.adaptive import AdaptiveFuzzyModel, FuzzyTerms
from baselines.fuzzy import FuzzyBasis, default_rule_bases
from baselines.laws import weight_rate

# --------------------------------------------------------------------------------------
# The paper's laws, written independently
# --------------------------------------------------------------------------------------

#: docs/reproduction.md, "Fuzzy rule base": (offset, half-range) of positions (m),
#: velocity-like inputs x2, x_1c (m/s) and acceleration-like inputs xdot_1c (m/s^2);
#: 5 rules with centres offset + half_range * u_s, u_s = -1, -0.5, 0, 0.5, 1, and widths
#: sigma = half_range * du * sqrt(dim), du = 0.5.
SIGNAL_RANGES = {"p": (0.7, 0.3), "v": (0.0, 0.5), "a": (0.0, 2.0)}
N_RULES = 5
RULE_POSITIONS = [-1.0, -0.5, 0.0, 0.5, 1.0]
RULE_SPACING = 0.5
#: the kinds of the FLS inputs, each a (x, y) pair: Z_D = [x1, x2, x_1c, xdot_1c],
#: Z_C = [x1, x2, x_1c], Z_G = [x1, x2]
KINDS_D, KINDS_C, KINDS_G = "ppvvvvaa", "ppvvvv", "ppvv"


def _rule_base(kinds: str) -> tuple[np.ndarray, np.ndarray]:
    """Centres ``c_is`` and widths ``sigma_is``, shape ``(l, dim)``, of the documented base."""
    offsets = np.array([SIGNAL_RANGES[k][0] for k in kinds])
    half_ranges = np.array([SIGNAL_RANGES[k][1] for k in kinds])
    centres = offsets + half_ranges * np.array(RULE_POSITIONS)[:, None]
    widths = half_ranges * RULE_SPACING * math.sqrt(len(kinds))
    return centres, np.broadcast_to(widths, centres.shape)


RULE_BASES = {kinds: _rule_base(kinds) for kinds in (KINDS_D, KINDS_C, KINDS_G)}


def paper_basis(z: np.ndarray, kinds: str) -> np.ndarray:
    """``p_s = prod_i mu_is / sum_r prod_i mu_ir`` with ``mu_is = exp(-(z_i - c_is)^2 /
    sigma_is^2)``, eq. (4)-(5). Numerator and denominator are both multiplied by
    ``exp(-max_s E_s)`` (``E_s = log prod_i mu_is``) so that the quotient stays
    representable when every membership is tiny; it does not change ``p``."""
    c, sigma = RULE_BASES[kinds]
    exponents = -np.sum((z - c) ** 2 / sigma**2, axis=1)  # E_s, one per rule
    products = np.exp(exponents - exponents.max())
    return products / products.sum()


def sig(v: np.ndarray, beta: float) -> np.ndarray:
    """``v_*^beta`` of (11) and (16): ``|v_i|^beta sign(v_i)`` per entry."""
    return np.abs(v) ** beta * np.sign(v)


def sgn(v: np.ndarray) -> np.ndarray:
    """``sign`` with ``sign(0) = 0``."""
    return np.sign(v)


def split(obs: np.ndarray) -> dict[str, np.ndarray]:
    """The observation's named pairs (affenv.parts.observation's table)."""
    o = np.asarray(obs, dtype=np.float64)
    names = ("x", "xdot", "x_r", "xdot_r", "xddot_r", "x_d", "xdot_d", "xddot_d", "tau_e")
    return {name: o[2 * i:2 * i + 2] for i, name in enumerate(names)}


class PaperFLS:
    """``theta_D, theta_C, theta_G`` and their updating laws (17)-(19), one row ``k`` at a
    time: ``theta[k]`` is the ``(l, 2)`` block of row ``k`` of ``Dhat`` (``(l,)`` for G)."""

    def __init__(self, theta_d0, theta_c0, theta_g0, gamma: float, sigma: float, dt: float):
        self.theta_d = [np.array(theta_d0[k], dtype=float) for k in range(2)]
        self.theta_c = [np.array(theta_c0[k], dtype=float) for k in range(2)]
        self.theta_g = [np.array(theta_g0[k], dtype=float) for k in range(2)]
        self.gamma, self.sigma, self.dt = gamma, sigma, dt

    def terms(self, x, xdot, s_c, s_d):
        """``(Dhat s_D + Chat s_C + Ghat, Ghat)`` with ``Dhat = theta_D^T phi_D(Z_D)`` etc.,
        ``Z_D = [x, xdot, s_C, s_D]``, ``Z_C = [x, xdot, s_C]``, ``Z_G = [x, xdot]``."""
        self.phi_d = paper_basis(np.concatenate([x, xdot, s_c, s_d]), KINDS_D)
        self.phi_c = paper_basis(np.concatenate([x, xdot, s_c]), KINDS_C)
        self.phi_g = paper_basis(np.concatenate([x, xdot]), KINDS_G)
        self.s_c, self.s_d = s_c.copy(), s_d.copy()
        # row k of Dhat = theta_Dk^T phi_D: entry (k, j) = sum_s theta_Dk[s, j] phi_D[s]
        d_hat = np.array([self.phi_d @ self.theta_d[k] for k in range(2)])
        c_hat = np.array([self.phi_c @ self.theta_c[k] for k in range(2)])
        g_hat = np.array([self.phi_g @ self.theta_g[k] for k in range(2)])
        return d_hat @ s_d + c_hat @ s_c + g_hat, g_hat

    def update(self, v2: np.ndarray) -> None:
        """One explicit-Euler step of (17)-(19) with the bases and signals of :meth:`terms`."""
        g, sg, dt = self.gamma, self.sigma, self.dt
        for k in range(2):
            rate_d = -g * (sg * self.theta_d[k] + np.outer(self.phi_d, self.s_d) * v2[k])
            rate_c = -g * (sg * self.theta_c[k] + np.outer(self.phi_c, self.s_c) * v2[k])
            rate_g = -g * (sg * self.theta_g[k] + self.phi_g * v2[k])
            self.theta_d[k] = self.theta_d[k] + dt * rate_d
            self.theta_c[k] = self.theta_c[k] + dt * rate_c
            self.theta_g[k] = self.theta_g[k] + dt * rate_g


class PaperAFFTCFIC:
    """Eq. (7), (11), (12), (16)-(19) with the paper's gains (``K_r = 0.1``: not given)."""

    def __init__(self, initial, dt=1e-3, k1=6.0, k2=8.0, s1=2.0, s2=2.0, beta=0.6, h1=1.0,
                 kr=0.1, r1=20.0, r2=0.6, gamma=20.0, sigma=0.01, bound=1000.0):
        self.fls = PaperFLS(*initial, gamma=gamma, sigma=sigma, dt=dt)
        self.k1, self.k2, self.s1, self.s2, self.beta = k1, k2, s1, s2, beta
        self.h1, self.kr, self.r1, self.r2, self.dt, self.bound = h1, kr, r1, r2, dt, bound
        self.xi1 = np.zeros(2)  # xi1(0) = 0
        self.xi2 = np.zeros(2)  # xi2_dot = 0, xi2(0) = 0
        self.phi1 = None  # Levant state, initialised at the first input
        self.phi2 = None

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        o = split(obs)
        x, xdot, x_r, xdot_r, tau_e = o["x"], o["xdot"], o["x_r"], o["xdot_r"], o["tau_e"]
        z1 = x - x_r                                                           # (8)
        v1 = z1 - self.xi1                                                     # xi1 = z1 - v1
        alpha = -self.k1 * z1 + xdot_r - self.s1 * sig(v1, self.beta)          # (11)
        if self.phi1 is None:  # phi1(0) = alpha(0), phi2(0) = 0
            self.phi1, self.phi2 = alpha.copy(), np.zeros(2)
        delta = np.sqrt(np.abs(self.phi1 - alpha))
        iota1 = -self.r1 * delta * sgn(self.phi1 - alpha) + self.phi2          # (7)
        x1c, x1c_dot = self.phi1.copy(), iota1                                 # Lemma 4
        z2 = xdot - x1c                                                        # (8)
        v2 = z2 - self.xi2
        fls, g_hat = self.fls.terms(x, xdot, x1c, x1c_dot)
        tau = (-self.k2 * z2 + tau_e + fls - v1 - self.s2 * sig(v2, self.beta)
               - self.kr * sgn(v2))                                            # (16)
        signals = {"alpha": alpha, "x_1c": x1c, "xdot_1c": x1c_dot, "xi1": self.xi1.copy(),
                   "z1": z1, "v1": v1, "z2": z2, "g_hat": g_hat}
        # explicit-Euler steps of (7), (12), (17)-(19)
        self.phi1 = self.phi1 + self.dt * iota1
        self.phi2 = self.phi2 + self.dt * (-self.r2 * sgn(self.phi2 - iota1))
        xi1_dot = -self.k1 * self.xi1 + self.xi2 + (x1c - alpha) - self.h1 * sgn(self.xi1)
        self.xi1 = self.xi1 + self.dt * xi1_dot                                # (12)
        self.fls.update(v2)
        return np.clip(tau, -self.bound, self.bound), signals


class PaperAFIC:
    """docs/reproduction.md, "AFIC (reference [17])": the backstepping law without the
    finite-time terms and the filter, ``alpha_dot`` exact, updating laws (17)-(19) with
    ``x_1c -> alpha``, ``xdot_1c -> alpha_dot``, ``v2 = z2``."""

    def __init__(self, initial, dt=1e-3, k1=6.0, k2=8.0, gamma=20.0, sigma=0.01, bound=1000.0):
        self.fls = PaperFLS(*initial, gamma=gamma, sigma=sigma, dt=dt)
        self.k1, self.k2, self.bound = k1, k2, bound

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        o = split(obs)
        x, xdot, x_r, xdot_r, xddot_r = o["x"], o["xdot"], o["x_r"], o["xdot_r"], o["xddot_r"]
        z1 = x - x_r
        alpha = -self.k1 * z1 + xdot_r
        alpha_dot = -self.k1 * (xdot - xdot_r) + xddot_r
        z2 = xdot - alpha
        fls, g_hat = self.fls.terms(x, xdot, alpha, alpha_dot)
        tau = -self.k2 * z2 + o["tau_e"] + fls - z1
        self.fls.update(z2)
        signals = {"alpha": alpha, "alpha_dot": alpha_dot, "z1": z1, "z2": z2, "g_hat": g_hat}
        return np.clip(tau, -self.bound, self.bound), signals


class PaperPD:
    """Section V A: ``tau = -K1 (x - x_r) - K2 (xdot - xdot_r)``, K1 = 800, K2 = 200."""

    def act(self, obs: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
        o = split(obs)
        tau = -800.0 * (o["x"] - o["x_r"]) - 200.0 * (o["xdot"] - o["xdot_r"])
        return np.clip(tau, -1000.0, 1000.0), {}


def random_weights(seed: int, scale: float = 0.5):
    """Nonzero initial weights ``(theta_D0 (2, l, 2), theta_C0 (2, l, 2), theta_G0 (2, l))``:
    kg, kg/s and N, normal with standard deviation ``scale``; G's y entries offset by 5 N
    (a partial gravity prior, so that the run stays a sensible one)."""
    rng = np.random.default_rng(seed)
    w_d = rng.normal(scale=scale, size=(2, N_RULES, 2))
    w_c = rng.normal(scale=scale, size=(2, N_RULES, 2))
    w_g = rng.normal(scale=scale, size=(2, N_RULES)) + np.array([[0.0], [5.0]])
    return w_d, w_c, w_g


# --------------------------------------------------------------------------------------
# Driving the real controller and the independent one side by side
# --------------------------------------------------------------------------------------

#: The drives' walls: the default (5000 N/m at 0.8 m; the circle meets it at t = 2.09 s and
#: AFFTCFIC bounces on it) and a soft wall at 0.74 m (1000 N/m) on which both adaptive
#: controllers stay in contact for about half of a 5 s run.
DEFAULT_WALL: dict = {}
SOFT_WALL = {"wall_x": 0.74, "wall_stiffness": 1000.0}


def drive(controller, papers, walls, seconds, signal_keys):
    """Step one environment per wall with ``controller`` (one batch row per environment, or
    plain single-environment calls for one wall); at every step compare each row's action
    with its ``papers[i]`` (float32 round-off: at most 1 ulp apart) and the controller's
    exposed signals (float64 round-off). Returns the physics steps in contact, per wall."""
    envs = [gym.make("affenv/ArmWall-v0", duration=seconds, **w) for w in walls]
    obs = np.stack([env.reset(seed=0)[0] for env in envs])
    batch = len(envs) > 1
    contact = np.zeros(len(envs), dtype=int)
    start = np.ones(len(envs), dtype=bool)
    for step in range(round(seconds / 1e-3)):
        if batch:
            actions, _ = controller.predict(obs, episode_start=start)
        else:
            actions = controller.predict(obs[0], episode_start=start)[0][None]
        start[:] = False
        last = controller.last
        for i, (paper, env) in enumerate(zip(papers, envs, strict=True)):
            expected, signals = paper.act(obs[i])
            expected32 = expected.astype(np.float32)
            ulp = np.abs(actions[i].astype(np.float64) - expected32) / np.spacing(
                np.abs(expected32))
            assert ulp.max() <= 1.0, (f"row {i}, step {step} (t = {step * 1e-3:.3f} s): "
                                      f"action {actions[i]} != paper {expected}")
            for key in signal_keys:
                err = np.max(np.abs(last[key][i] - signals[key]) / (1.0 + np.abs(signals[key])))
                assert err < 1e-12, (f"row {i}, step {step}: {key} = {last[key][i]}, paper "
                                    f"{signals[key]}")
            obs[i], _, terminated, truncated, info = env.step(actions[i])
            contact[i] += bool(info["in_contact"])
            assert not terminated, info["failure"]
            assert truncated == (step == round(seconds / 1e-3) - 1)
    return contact


AFFTCFIC_SIGNALS = ("alpha", "x_1c", "xdot_1c", "xi1", "z1", "v1", "z2", "g_hat")
AFIC_SIGNALS = ("alpha", "alpha_dot", "z1", "z2", "g_hat")


def _afftcfic(seed):
    initial = random_weights(seed)
    env = gym.make("affenv/ArmWall-v0")
    return initial, AFFTCFIC.from_env(env, AFFTCFICConfig(initial_weights=initial))


def _afic(seed):
    initial = random_weights(seed)
    env = gym.make("affenv/ArmWall-v0")
    return initial, AFIC.from_env(env, AFICConfig(initial_weights=initial))


def test_afftcfic_equals_paper_equations_in_contact():
    """5 s on the soft wall: 2.5 s of contact; every path of (7), (12), (16)-(19) active."""
    initial, controller = _afftcfic(0)
    paper = PaperAFFTCFIC(initial)
    contact = drive(controller, [paper], [SOFT_WALL], 5.0, AFFTCFIC_SIGNALS)
    assert contact[0] * 1e-3 > 2.0
    assert np.max(np.abs(paper.xi1)) > 1e-4  # the compensation signal is not idle
    assert not np.allclose(paper.fls.theta_d[0], initial[0][0], atol=1e-3)  # weights moved


def test_afftcfic_batch_equals_paper_equations_on_both_walls():
    """The vectorised path (two rows): the soft wall and the default wall's impacts."""
    initial, controller = _afftcfic(1)
    contact = drive(controller, [PaperAFFTCFIC(initial), PaperAFFTCFIC(initial)],
                    [SOFT_WALL, DEFAULT_WALL], 3.5, AFFTCFIC_SIGNALS)
    assert contact[0] > 500 and contact[1] > 50


def test_afic_equals_paper_equations_in_contact():
    initial, controller = _afic(0)
    contact = drive(controller, [PaperAFIC(initial)], [SOFT_WALL], 5.0, AFIC_SIGNALS)
    assert contact[0] * 1e-3 > 2.0


def test_afic_batch_equals_paper_equations_on_both_walls():
    initial, controller = _afic(1)
    contact = drive(controller, [PaperAFIC(initial), PaperAFIC(initial)],
                    [SOFT_WALL, DEFAULT_WALL], 3.5, AFIC_SIGNALS)
    assert contact[0] > 500 and contact[1] > 50


def test_pd_equals_paper_law_in_contact():
    controller = PD.from_env(gym.make("affenv/ArmWall-v0"))
    contact = drive(controller, [PaperPD()], [SOFT_WALL], 4.0, ())
    assert contact[0] * 1e-3 > 1.0


# --------------------------------------------------------------------------------------
# The fused fuzzy terms against the readable per-equation functions and the paper's sums
# --------------------------------------------------------------------------------------


def _axes(rows: np.ndarray, n: int):
    """Per-axis values as the controllers pass them: floats for one row, columns for more."""
    return [float(rows[0, j]) for j in range(2)] if n == 1 else [rows[:, j] for j in range(2)]


@pytest.mark.parametrize("n", [1, 4])
def test_fused_terms_equal_readable_functions_and_paper(n):
    rng = np.random.default_rng(10 + n)
    gamma, sigma, dt = 20.0, 0.01, 1e-3
    bases = default_rule_bases()
    model = AdaptiveFuzzyModel((N_RULES,) * 3, gamma, sigma, dt)
    model.allocate(n)
    model.weights[:] = rng.normal(size=model.weights.shape)
    w_d, w_c, w_g = model.w_d.copy(), model.w_c.copy(), model.w_g.copy()
    terms = FuzzyTerms(bases, model)
    x = rng.uniform(0.4, 1.0, (n, 2))
    xdot = rng.normal(scale=0.3, size=(n, 2))
    s_c = rng.normal(scale=0.4, size=(n, 2))   # x_1c (m/s)
    s_d = rng.normal(scale=1.5, size=(n, 2))   # xdot_1c (m/s^2)
    v2 = rng.normal(scale=0.2, size=(n, 2))
    est, g_hat = terms.step(_axes(x, n), _axes(xdot, n), _axes(s_c, n), _axes(s_d, n),
                            _axes(v2, n))

    # one equation at a time: the literal Gaussian basis (FuzzyBasis, not the line
    # shortcut), the matrices of (16) and each of the laws (17)-(19)
    phi_d = FuzzyBasis.__call__(bases[0], np.concatenate([x, xdot, s_c, s_d], axis=1))
    phi_c = FuzzyBasis.__call__(bases[1], np.concatenate([x, xdot, s_c], axis=1))
    phi_g = FuzzyBasis.__call__(bases[2], np.concatenate([x, xdot], axis=1))
    d_hat = np.einsum("nksj,ns->nkj", w_d, phi_d)  # Dhat[k, j] = sum_s phi_D[s] W_D[k, s, j]
    c_hat = np.einsum("nksj,ns->nkj", w_c, phi_c)
    g_readable = np.einsum("nks,ns->nk", w_g, phi_g)
    readable = (np.einsum("nkj,nj->nk", d_hat, s_d) + np.einsum("nkj,nj->nk", c_hat, s_c)
                + g_readable)
    np.testing.assert_allclose(est, readable, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(g_hat, g_readable, rtol=1e-12, atol=1e-12)
    # (17): the feature of W_D[k, s, j] is phi_D[s] s_D[j], driven by v2[k]; (18) likewise
    # with phi_C and s_C; (19): phi_G[s]
    rate_d = weight_rate(w_d, phi_d[:, None, :, None] * s_d[:, None, None, :],
                         v2[:, :, None, None], gamma, sigma)
    rate_c = weight_rate(w_c, phi_c[:, None, :, None] * s_c[:, None, None, :],
                         v2[:, :, None, None], gamma, sigma)
    rate_g = weight_rate(w_g, phi_g[:, None, :], v2[:, :, None], gamma, sigma)
    np.testing.assert_allclose(model.w_d, w_d + dt * rate_d, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.w_c, w_c + dt * rate_c, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(model.w_g, w_g + dt * rate_g, rtol=1e-12, atol=1e-14)

    # the paper's sums, row by row
    for i in range(n):
        fls = PaperFLS(w_d[i], w_c[i], w_g[i], gamma, sigma, dt)
        paper, paper_g = fls.terms(x[i], xdot[i], s_c[i], s_d[i])
        np.testing.assert_allclose(est[i], paper, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(g_hat[i], paper_g, rtol=1e-12, atol=1e-12)
        fls.update(v2[i])
        for k in range(2):
            np.testing.assert_allclose(model.w_d[i, k], fls.theta_d[k], rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(model.w_c[i, k], fls.theta_c[k], rtol=1e-12, atol=1e-14)
            np.testing.assert_allclose(model.w_g[i, k], fls.theta_g[k], rtol=1e-12, atol=1e-14)


def test_rule_base_is_the_documented_one():
    """The controllers' centres and widths are those written down (and used above)."""
    for basis, kinds in zip(default_rule_bases(), (KINDS_D, KINDS_C, KINDS_G), strict=True):
        centres, widths = RULE_BASES[kinds]
        np.testing.assert_allclose(basis.centres, centres, rtol=1e-15, atol=1e-15)
        np.testing.assert_allclose(basis.widths, widths, rtol=1e-15)


# --------------------------------------------------------------------------------------
# Stored reference trajectories on the default wall
# --------------------------------------------------------------------------------------


REFERENCE = importlib.import_module("tools.make_reference_trajectories")
#: tolerances (m for x, N for the forces). Measured (docs/testing.md): one float32 ulp added
#: to a single action moves PD's, AFIC's and the Oracle's 10 s trajectories by at most
#: 1.3e-9 m and 1.2e-4 N, so 1e-7 m and 1e-3 N leave a margin of ~10-100 for numerics that
#: are not bit-identical and still catch any change of a law. AFFTCFIC is chaotic on this
#: wall (it bounces): the same one-ulp kick grows to 7 mm and 40 N by t = 10 s, but stays
#: below 1e-6 m and 5e-3 N up to t = 3 s (through the first impacts at 2.09 s); it is compared
#: tightly there and loosely after.
TOLERANCE = {"x": 1e-7, "tau": 1e-3, "tau_e": 1e-3}
AFFTCFIC_TIGHT_UNTIL = 3.0  # s
AFFTCFIC_TIGHT = {"x": 1e-5, "tau": 0.05, "tau_e": 0.05}
AFFTCFIC_LOOSE = {"x": 0.02, "tau": 100.0, "tau_e": 100.0}
REGENERATE = ("python tools/make_reference_trajectories.py --reason '...' (only when the "
              "change is meant to move the trajectories; see docs/testing.md)")


@pytest.mark.parametrize("name", ["PD", "AFIC", "AFFTCFIC", "Oracle"])
def test_trajectory_equals_stored_reference(name):
    stored, meta = REFERENCE.load()
    fresh = REFERENCE.reference_signals(name)
    t = np.arange(len(fresh["x"])) * REFERENCE.SUBSAMPLE * 1e-3
    for signal, value in fresh.items():
        ref = stored[REFERENCE.key(name, signal)]
        assert value.shape == ref.shape, f"{name} {signal}: {value.shape} vs {ref.shape}"
        diff = np.max(np.abs(value - ref), axis=1)
        if name == "AFFTCFIC":
            tight = t <= AFFTCFIC_TIGHT_UNTIL
            checks = [(tight, AFFTCFIC_TIGHT[signal]), (~tight, AFFTCFIC_LOOSE[signal])]
        else:
            checks = [(np.ones_like(t, dtype=bool), TOLERANCE[signal])]
        for window, tol in checks:
            worst = int(np.argmax(np.where(window, diff, -1.0)))
            assert diff[window].max() <= tol, (
                f"{name} {signal} differs from the stored reference by {diff[worst]:.3g} "
                f"(> {tol:g}) at t = {t[worst]:.2f} s; stored at {meta['commit'][:10]} "
                f"({meta['reason']}). If the change is intended: {REGENERATE}")
