"""Fast unit tests of the baseline controllers' building blocks and of the controllers' API."""

from __future__ import annotations

import numpy as np
import pytest

from affenv.parts.observation import pack_observation
from affenv.sim.model import (
    ArmParameters,
    forward_dynamics,
    forward_kinematics,
    jacobian,
    jacobian_dot,
)
from baselines import (
    AFFTCFIC,
    AFIC,
    CONTROLLERS,
    PD,
    AdaptiveFuzzyModel,
    AFFTCFICConfig,
    AFICConfig,
    CompensationSignal,
    FuzzyBasis,
    LevantDifferentiator,
    Oracle,
    compensation_rate,
    default_rule_bases,
    line_rule_base,
    signed_power,
)
from baselines.laws import weight_rate

# --------------------------------------------------------------------------------------
# The updating laws (17)-(19) one equation at a time, from the package's one law
# (``weight_rate``, dW/dt = -Gamma (sigma W + v2 f) per weight) and the matrix estimates of
# (16); the controllers use the fused form (tests/test_reference_laws.py compares them).
# --------------------------------------------------------------------------------------


def matrix_estimate(weights: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``Mhat[n, k, j] = sum_s phi[n, s] W[n, k, s, j]``, shape ``(n, 2, 2)``."""
    return np.einsum("nksj,ns->nkj", weights, phi)


def vector_estimate(weights: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """``ghat[n, k] = sum_s phi[n, s] W[n, k, s]``, shape ``(n, 2)``."""
    return np.einsum("nks,ns->nk", weights, phi)


def matrix_weight_rate(weights, phi, signal, v2, gamma, sigma):
    """``dW/dt`` of (17)/(18), ``W`` of shape ``(n, 2, l, 2)``: feature ``phi_s signal_j``."""
    features = phi[:, None, :, None] * signal[:, None, None, :]
    return weight_rate(weights, features, v2[:, :, None, None], gamma, sigma)


def vector_weight_rate(weights, phi, v2, gamma, sigma):
    """``dW/dt`` of (19), ``W`` of shape ``(n, 2, l)``: feature ``phi_s``."""
    return weight_rate(weights, phi[:, None, :], v2[:, :, None], gamma, sigma)


# --------------------------------------------------------------------------------------
# signed power
# --------------------------------------------------------------------------------------


def test_signed_power_values_and_symmetry():
    v = np.array([-4.0, -0.25, 0.0, 0.25, 4.0])
    out = signed_power(v, 0.5)
    np.testing.assert_allclose(out, [-2.0, -0.5, 0.0, 0.5, 2.0])
    np.testing.assert_allclose(signed_power(-v, 0.6), -signed_power(v, 0.6))
    np.testing.assert_allclose(signed_power(v, 1.0), v)
    assert np.all(np.isfinite(signed_power(np.zeros(3), 0.6)))
    assert signed_power(0.0, 0.6) == 0.0


def test_signed_power_rejects_negative_exponent():
    with pytest.raises(ValueError):
        signed_power(1.0, -0.5)


# --------------------------------------------------------------------------------------
# fuzzy basis
# --------------------------------------------------------------------------------------


def _naive_basis(basis: FuzzyBasis, z: np.ndarray) -> np.ndarray:
    mu = np.exp(-((z[None, :] - basis.centres) ** 2) / basis.widths**2).prod(axis=1)
    return mu / mu.sum()


def test_basis_matches_eq4_and_is_normalised():
    rng = np.random.default_rng(0)
    basis = FuzzyBasis(rng.normal(size=(6, 3)), rng.uniform(0.5, 1.5, size=(6, 3)))
    z = rng.normal(size=(10, 3))
    phi = basis(z)
    assert phi.shape == (10, 6)
    np.testing.assert_allclose(phi.sum(axis=-1), 1.0, rtol=0, atol=1e-12)
    assert np.all(phi >= 0)
    for row, zi in zip(phi, z, strict=True):
        np.testing.assert_allclose(row, _naive_basis(basis, zi), rtol=1e-10)


def test_basis_stable_far_from_all_centres():
    basis = line_rule_base([0.7, 0.0], [0.3, 0.5], n_rules=5)
    for z in ([1e3, 1e3], [-1e6, 2e5], [50.0, -50.0]):
        raw = np.exp(-((np.array(z) - basis.centres) ** 2) / basis.widths**2).prod(axis=1)
        assert raw.sum() == 0.0  # the literal quotient would be 0/0 here
        phi = basis(np.array(z))
        assert np.all(np.isfinite(phi))
        assert phi.sum() == pytest.approx(1.0)
    # far beyond the last centre along the line the outermost rule takes everything
    np.testing.assert_allclose(basis(np.array([100.0, 100.0])), [0, 0, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(basis(np.array([-100.0, -100.0])), [1, 0, 0, 0, 0], atol=1e-12)


def test_basis_rejects_bad_input():
    basis = line_rule_base([0.0, 0.0], [1.0, 1.0])
    with pytest.raises(ValueError):
        basis(np.zeros(3))
    with pytest.raises(ValueError):
        basis(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError):
        FuzzyBasis(np.zeros((3, 2)), -1.0)


def test_line_rule_base_centres_and_overlap():
    basis = line_rule_base([0.7, 0.0], [0.3, 0.5], n_rules=5)
    np.testing.assert_allclose(basis.centres[:, 0], [0.4, 0.55, 0.7, 0.85, 1.0])
    np.testing.assert_allclose(basis.centres[:, 1], [-0.5, -0.25, 0.0, 0.25, 0.5])
    # at a rule's own centre that rule dominates, but neighbours are not negligible
    phi = basis(basis.centres[2])
    assert phi.argmax() == 2
    assert 0.05 < phi[1] < phi[2] and phi[1] == pytest.approx(phi[3])
    bases = default_rule_bases()
    assert [b.dim for b in bases] == [8, 6, 4]
    assert all(b.n_rules == 5 for b in bases)


# --------------------------------------------------------------------------------------
# Levant differentiator
# --------------------------------------------------------------------------------------


def _run_levant(r1, r2, f, fd, *, output=None, t_end=6.0, t_settle=3.0, dt=1e-3):
    kwargs = {} if output is None else {"output": output}
    lev = LevantDifferentiator(r1, r2, dt, dim=1, **kwargs)
    lev.allocate(1)
    err_pos, err_der = 0.0, 0.0
    for k in range(int(round(t_end / dt))):
        t = k * dt
        x1c, deriv = lev.step(np.array([[f(t)]]))
        if t >= t_settle:
            err_pos = max(err_pos, abs(x1c[0, 0] - f(t)))
            err_der = max(err_der, abs(deriv[0, 0] - fd(t)))
    return err_pos, err_der


def test_levant_converges_to_derivative_of_sine_standard_tuning():
    # Levant's tuning for |alpha''| <= L = 2: R2 = 1.1 L, R1 = 1.5 sqrt(L).
    err_pos, err_der = _run_levant(1.5 * np.sqrt(2.0), 2.2, np.sin, np.cos)
    assert err_pos < 1e-4
    assert err_der < 0.01


def test_levant_paper_gains_iota1_tracks_phi2_does_not():
    dt, r1 = 1e-3, 20.0
    chatter = r1**2 * dt / 2  # explicit-Euler chattering of iota1, 0.2 for the paper's gains

    def f(t):
        return np.sin(3 * t)

    def fd(t):
        return 3 * np.cos(3 * t)

    _, err_iota = _run_levant(r1, 0.6, f, fd)  # the default output is iota1
    _, err_phi2 = _run_levant(r1, 0.6, f, fd, output="phi2")
    assert err_iota < chatter + 0.02
    assert err_phi2 > 2.0  # R2 = 0.6 lets phi2 move only 0.6 /s^2: it cannot follow 3 cos 3t


def test_levant_initial_state_and_row_reset():
    lev = LevantDifferentiator(20.0, 0.6, 1e-3)
    lev.allocate(2)
    alpha = np.array([[0.3, -1.0], [2.0, 0.5]])
    x1c, deriv = lev.step(alpha)
    np.testing.assert_allclose(x1c, alpha)  # phi1(0) = alpha(0)
    np.testing.assert_allclose(deriv, 0.0)  # phi2(0) = 0 and no filter error
    for _ in range(50):
        lev.step(alpha + 1.0)
    lev.reset_rows(np.array([False, True]))
    x1c, _ = lev.step(alpha + 5.0)
    np.testing.assert_allclose(x1c[1], alpha[1] + 5.0)
    assert np.all(np.abs(x1c[0] - (alpha[0] + 5.0)) > 1.0)


# --------------------------------------------------------------------------------------
# adaptive laws
# --------------------------------------------------------------------------------------


def test_estimates_match_index_definition():
    rng = np.random.default_rng(1)
    w_m = rng.normal(size=(3, 2, 4, 2))
    w_v = rng.normal(size=(3, 2, 4))
    phi = rng.dirichlet(np.ones(4), size=3)
    m = matrix_estimate(w_m, phi)
    g = vector_estimate(w_v, phi)
    for n in range(3):
        for k in range(2):
            assert g[n, k] == pytest.approx(sum(phi[n, s] * w_v[n, k, s] for s in range(4)))
            for j in range(2):
                assert m[n, k, j] == pytest.approx(
                    sum(phi[n, s] * w_m[n, k, s, j] for s in range(4)))


def _scalar_regression(sigma: float, k: float = 2.0, g_true: float = 3.0, t_end: float = 40.0):
    """Plant m z' = -k z + (ghat - g*); ghat from law (19) with one rule (phi = 1)."""
    dt, gamma, mass = 1e-3, 5.0, 1.0
    w, z, phi = np.zeros((1, 1, 1)), np.zeros((1, 1)), np.ones((1, 1))
    for _ in range(int(t_end / dt)):
        g_hat = vector_estimate(w, phi)
        z_new = z + dt / mass * (-k * z + g_hat - g_true)
        w = w + dt * vector_weight_rate(w, phi, z, gamma, sigma)
        z = z_new
    return float(vector_estimate(w, phi)[0, 0])


def test_adaptive_law_identifies_constant_without_leakage():
    assert _scalar_regression(sigma=0.0) == pytest.approx(3.0, abs=1e-3)


def test_sigma_modification_biases_estimate_as_predicted():
    # steady state of (19) and the plant: sigma W + z = 0, -k z + W - g* = 0 -> W = g*/(1 + k sigma)
    assert _scalar_regression(sigma=0.5) == pytest.approx(3.0 / 2.0, abs=1e-3)


def test_sigma_modification_leaks_without_excitation():
    dt, gamma, sigma, t_end = 1e-3, 20.0, 0.01, 5.0
    w = np.full((1, 2, 3, 2), 2.0)
    phi = np.full((1, 3), 1 / 3)
    for _ in range(int(t_end / dt)):
        w = w + dt * matrix_weight_rate(w, phi, np.ones((1, 2)), np.zeros((1, 2)), gamma, sigma)
    np.testing.assert_allclose(w, 2.0 * np.exp(-gamma * sigma * t_end), rtol=1e-3)


def test_matrix_law_identifies_inertia_with_persistent_excitation():
    """m z' = -k z + (Dhat - D*) s(t) with law (17); s rich enough -> Dhat -> D*."""
    dt, gamma, k = 2e-3, 10.0, 4.0
    d_true = np.array([[1.5, -0.4], [0.3, 0.8]])
    w, z, phi = np.zeros((1, 2, 1, 2)), np.zeros((1, 2)), np.ones((1, 1))
    for i in range(int(80.0 / dt)):
        t = i * dt
        s = np.array([[np.sin(t), np.cos(1.7 * t)]])
        d_hat = matrix_estimate(w, phi)
        z_new = z + dt * (-k * z + np.einsum("nij,nj->ni", d_hat - d_true, s))
        w = w + dt * matrix_weight_rate(w, phi, s, z, gamma, 0.0)
        z = z_new
    np.testing.assert_allclose(matrix_estimate(w, phi)[0], d_true, atol=0.02)


def test_adaptive_model_rows_reset_to_initial_weights():
    model = AdaptiveFuzzyModel((2, 2, 2), gamma=20.0, sigma=0.01, dt=1e-3,
                               initial=(0.0, 0.0, np.array([[1.0, 1.0], [2.0, 2.0]])))
    model.allocate(3)
    phi = np.full((3, 2), 0.5)
    g0 = vector_estimate(model.w_g, phi)
    np.testing.assert_allclose(g0, [[1.0, 2.0]] * 3)
    for _ in range(10):
        model.w_g = model.w_g + model.dt * vector_weight_rate(model.w_g, phi, np.ones((3, 2)),
                                                              model.gamma, model.sigma)
    model.reset_rows(np.array([False, True, False]))
    g = vector_estimate(model.w_g, phi)
    np.testing.assert_allclose(g[1], [1.0, 2.0])
    assert np.all(g[[0, 2]] < g0[[0, 2]])


# --------------------------------------------------------------------------------------
# compensation signal
# --------------------------------------------------------------------------------------


def test_compensation_step_is_eq12():
    comp = CompensationSignal(np.array([6.0, 3.0]), h1=1.0, dt=1e-3)
    comp.allocate(1)
    comp.xi1[:] = [[0.2, -0.1]]
    d = np.array([[0.05, 0.4]])
    comp.advance(d)
    expected = np.array([0.2, -0.1]) + 1e-3 * (-np.array([6.0, 3.0]) * [0.2, -0.1] + d[0]
                                               - 1.0 * np.array([1.0, -1.0]))
    np.testing.assert_allclose(comp.xi1[0], expected)
    np.testing.assert_allclose(compensation_rate(0.0, 0.3, 6.0, 1.0), 0.3)  # xi(0)=0: sign 0


def test_compensation_converges():
    dt = 1e-3
    # without the sign term: xi1 -> (x_1c - alpha) / K1
    comp = CompensationSignal(np.array([6.0, 6.0]), h1=0.0, dt=dt)
    comp.allocate(1)
    d = np.array([[0.3, -0.6]])
    for _ in range(3000):
        comp.advance(d)
    np.testing.assert_allclose(comp.xi1, d / 6.0, rtol=1e-6)
    # with h1 > |x_1c - alpha|: xi1 reaches zero in finite time and chatters within h1 dt
    comp = CompensationSignal(np.array([6.0, 6.0]), h1=1.0, dt=dt)
    comp.allocate(1)
    comp.xi1[:] = 0.5
    for _ in range(2000):
        comp.advance(d)
    assert np.all(np.abs(comp.xi1) <= 1.0 * dt + 1e-12)


# --------------------------------------------------------------------------------------
# controllers
# --------------------------------------------------------------------------------------

PARAMS = ArmParameters()


def _observations(n_steps: int, n_rows: int, seed: int = 0) -> np.ndarray:
    """Consistent synthetic observations, shape (n_steps, n_rows, 22), one trajectory per row."""
    rng = np.random.default_rng(seed)
    q0 = np.array([2.19, -2.0]) + rng.normal(scale=0.1, size=(n_rows, 2))
    amp = rng.uniform(0.05, 0.2, size=(n_rows, 2))
    freq = rng.uniform(0.5, 2.0, size=(n_rows, 2))
    offset = rng.normal(scale=0.02, size=(n_rows, 2))
    force = rng.uniform(0.0, 20.0, size=(n_rows, 1)) * np.array([1.0, 0.0])
    out = []
    for k in range(n_steps):
        t = k * 1e-3
        q = q0 + amp * np.sin(freq * t)
        dq = amp * freq * np.cos(freq * t)
        x = forward_kinematics(q, PARAMS)
        xdot = np.einsum("nij,nj->ni", jacobian(q, PARAMS), dq)
        x_d = np.stack([0.7 - 0.2 * np.cos(t), 0.7 + 0.2 * np.sin(t)], -1) + 0 * x
        xdot_d = np.stack([0.2 * np.sin(t), 0.2 * np.cos(t)], -1) + 0 * x
        xddot_d = np.stack([0.2 * np.cos(t), -0.2 * np.sin(t)], -1) + 0 * x
        out.append(pack_observation(
            x=x, xdot=xdot, x_r=x + offset, xdot_r=xdot_d, xddot_r=xddot_d, x_d=x_d,
            xdot_d=xdot_d, xddot_d=xddot_d, tau_e=force * np.sin(3 * t) ** 2, q=q, qdot=dq))
    return np.stack(out)


def _make(name: str):
    cls = CONTROLLERS[name]
    return cls(params=PARAMS) if cls is Oracle else cls()


@pytest.mark.parametrize("name", list(CONTROLLERS))
def test_batch_equals_single(name):
    obs = _observations(60, 3)
    batch_ctrl = _make(name)
    singles = [_make(name) for _ in range(3)]
    for k in range(obs.shape[0]):
        a_batch, _ = batch_ctrl.predict(obs[k])
        assert a_batch.shape == (3, 2) and a_batch.dtype == np.float32
        for i, ctrl in enumerate(singles):
            a_single, _ = ctrl.predict(obs[k, i])
            assert a_single.shape == (2,) and a_single.dtype == np.float32
            np.testing.assert_allclose(a_batch[i], a_single, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", ["AFIC", "AFFTCFIC"])
def test_episode_start_resets_only_marked_rows(name):
    obs = _observations(80, 3, seed=2)
    ctrl, reference = _make(name), _make(name)
    start = np.zeros(3, dtype=bool)
    for k in range(40):
        ctrl.predict(obs[k], episode_start=start | (k == 0))
        reference.predict(obs[k])
    fresh = _make(name)
    reset = np.array([False, True, False])
    diverged = False
    for k in range(40, 80):
        a, _ = ctrl.predict(obs[k], episode_start=reset if k == 40 else start)
        a_ref, _ = reference.predict(obs[k])
        a_fresh, _ = fresh.predict(obs[k, 1])
        np.testing.assert_allclose(a[[0, 2]], a_ref[[0, 2]], rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(a[1], a_fresh, rtol=1e-6, atol=1e-6)
        diverged |= not np.allclose(a_fresh, a_ref[1], atol=1e-4)
    assert diverged, "the reset row should differ from the non-reset reference"


def test_pd_law_and_clipping():
    obs = _observations(1, 1)[0, 0].astype(np.float64)
    ctrl = PD()
    x, xdot, x_r, xdot_r = obs[0:2], obs[2:4], obs[4:6], obs[6:8]
    expected = -800 * (x - x_r) - 200 * (xdot - xdot_r)
    np.testing.assert_allclose(ctrl.predict(obs)[0], expected, rtol=1e-5)
    clipped = PD(action_bound=(1.0, 2.0)).predict(obs)[0]
    np.testing.assert_allclose(clipped, np.clip(expected, [-1, -2], [1, 2]), rtol=1e-6)


@pytest.mark.parametrize("params", [PARAMS, ArmParameters(joint_viscous_friction=(0.5, 0.3),
                                                            payload_mass=0.7)])
def test_oracle_produces_commanded_cartesian_acceleration(params):
    """Through the analytic model, the Oracle's force gives xdd = xdd_r - Kv e' - Kp e."""
    obs = _observations(5, 4, seed=3)[-1].astype(np.float64)
    ctrl = Oracle(params=params)
    tau = ctrl.predict(obs)[0].astype(np.float64)
    q, dq, x, xdot = obs[:, 18:20], obs[:, 20:22], obs[:, 0:2], obs[:, 2:4]
    x_r, xdot_r, xddot_r, tau_e = obs[:, 4:6], obs[:, 6:8], obs[:, 8:10], obs[:, 16:18]
    jac = jacobian(q, params)
    torque = np.einsum("nji,nj->ni", jac, tau)
    qdd = forward_dynamics(q, dq, torque, params, external_force=-tau_e)
    xdd = np.einsum("nij,nj->ni", jac, qdd) + np.einsum("nij,nj->ni", jacobian_dot(q, dq, params),
                                                         dq)
    wanted = xddot_r - 60.0 * (xdot - xdot_r) - 900.0 * (x - x_r)
    np.testing.assert_allclose(xdd, wanted, rtol=1e-4, atol=1e-3)


def test_afic_first_action_with_zero_weights():
    obs = _observations(1, 1)[0, 0].astype(np.float64)
    x, xdot, x_r, xdot_r, tau_e = obs[0:2], obs[2:4], obs[4:6], obs[6:8], obs[16:18]
    z1 = x - x_r
    z2 = xdot - (-6.0 * z1 + xdot_r)
    np.testing.assert_allclose(AFIC().predict(obs)[0], -8.0 * z2 + tau_e - z1, rtol=1e-5,
                               atol=1e-5)


def test_afftcfic_first_action_with_zero_weights():
    obs = _observations(1, 1)[0, 0].astype(np.float64)
    x, xdot, x_r, xdot_r, tau_e = obs[0:2], obs[2:4], obs[4:6], obs[6:8], obs[16:18]
    z1 = x - x_r  # xi1(0) = 0 -> v1 = z1
    alpha = -6.0 * z1 + xdot_r - 2.0 * signed_power(z1, 0.6)
    z2 = xdot - alpha  # x_1c(0) = alpha(0)
    expected = -8.0 * z2 + tau_e - z1 - 2.0 * signed_power(z2, 0.6) - 0.1 * np.sign(z2)
    np.testing.assert_allclose(AFFTCFIC().predict(obs)[0], expected, rtol=1e-5, atol=1e-5)


def test_controllers_reject_bad_observations_and_configs():
    ctrl = AFFTCFIC()
    with pytest.raises(ValueError):
        ctrl.predict(np.zeros(21))
    bad = np.zeros(22)
    bad[3] = np.nan
    with pytest.raises(ValueError):
        ctrl.predict(bad)
    with pytest.raises(ValueError):
        ctrl.predict(np.zeros((2, 22)), episode_start=np.ones(3, dtype=bool))
    with pytest.raises(ValueError):
        AFFTCFIC(AFFTCFICConfig(beta=1.5))
    with pytest.raises(ValueError):
        AFIC(AFICConfig(gamma=-1.0))


def test_divergent_state_raises_clear_error():
    ctrl = AFIC()
    obs = _observations(2, 1)[:, 0]
    ctrl.predict(obs[0])
    ctrl.model.w_g[:] = np.inf
    with np.errstate(invalid="ignore"), pytest.raises(FloatingPointError, match="non-finite"):
        ctrl.predict(obs[1])
