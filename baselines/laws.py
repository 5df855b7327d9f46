"""The arithmetic of every control law, written once, and its compilation with numba.

Each law of the paper is one small function on scalars (m, m/s, N, as the docstrings say):
the signed power and ``sign`` of (11) and (16), the Levant differentiator (7), the
compensation signal (12), the fuzzy basis functions (4)-(5) and the updating laws (17)-(19);
the kernels at the end run the fuzzy terms (AFIC, :class:`~baselines.fuzzy.LineBasisBank`) and
AFFTCFIC's whole law over the rows of a batch. Every function is plain Python:

- the standalone blocks (:mod:`baselines.levant`, :mod:`baselines.compensation`) and the
  tests call the laws directly, on floats or numpy arrays (``sign``, ``sqrt`` and
  ``signed_power`` dispatch on the type);
- the controllers call :func:`compiled`, which imports numba at the first use (not at
  ``import baselines``: PD, the Oracle and the environments never load it) and compiles the
  *same functions* (``register_jitable`` for the laws, ``njit(cache=True)`` for the kernels).
  Without numba it warns and returns the kernels uncompiled: the same numbers, slowly.

The arithmetic is the laws' own, not an emulation of other code: no fast-math and no fused
multiply-add (the compiled and the uncompiled functions give the same numbers), sums in
plain order, the C library's ``exp``. (Until issue 34 the sums reproduced numpy's pairwise
order and OpenBLAS's fused multiply-adds, and ``np.exp`` ran between two kernels, to stay
bit-identical to the numpy code the kernels replaced; dropping that moved the reported
``Ghat`` by at most 2.2e-15 N and no force, see docs/testing.md.)

Everything compiled code calls is defined in this file, because numba's on-disk cache is keyed
on the source file of the cached kernel (its modification time): any edit here recompiles,
an edit elsewhere could not.
"""

from __future__ import annotations

import functools
import math
import warnings
from types import SimpleNamespace
from typing import Any

import numpy as np

from affenv.parts.observation import OBSERVATION_FIELDS

# --------------------------------------------------------------------------------------
# Scalar helpers (floats and arrays from Python; float64 in compiled code)
# --------------------------------------------------------------------------------------

def sign(v: Any) -> Any:
    """``sign(v)`` with ``sign(0) = 0``, for a float or an array."""
    if type(v) is float:
        return (v > 0.0) - (v < 0.0)
    return np.sign(v)


def sqrt(v: Any) -> Any:
    """Square root of a float or an array."""
    if type(v) is float:
        return math.sqrt(v)
    return np.sqrt(v)


def signed_power_of_float(v: float, beta: float) -> float:
    """``sig(v)^beta = |v|^beta sign(v)`` of one float (see :func:`signed_power`)."""
    return math.copysign(abs(v) ** beta, v) if v != 0.0 else 0.0


def signed_power(v: Any, beta: float) -> Any:
    """The signed power ``sig(v)^beta = |v|^beta sign(v)``, elementwise.

    The paper writes ``v^beta`` for a vector with possibly negative entries and ``0 < beta < 1``;
    only this odd extension is real-valued. It is continuous, 0 at 0 (never NaN or inf for finite
    ``v``), but its slope is unbounded at 0 for ``beta < 1``.

    Args:
        v: a float (returns a float) or any array (unit of the signal).
        beta: exponent, ``beta >= 0``; ``beta = 0`` gives ``sign(v)``, ``beta = 1`` gives ``v``.
    """
    if not beta >= 0.0:
        raise ValueError(f"signed_power needs beta >= 0, got {beta!r}")
    if type(v) is float:
        return signed_power_of_float(v, beta)
    v = np.asarray(v, dtype=float)
    return np.sign(v) * np.abs(v) ** beta


# --------------------------------------------------------------------------------------
# The Levant differentiator, eq. (7), and the compensation signal, eq. (12)
# --------------------------------------------------------------------------------------

def levant_iota1(phi1: Any, phi2: Any, alpha: Any, r1: float) -> Any:
    """``iota1 = -R1 |phi1 - alpha|^(1/2) sign(phi1 - alpha) + phi2`` of (7)."""
    err = phi1 - alpha
    return -r1 * sqrt(abs(err)) * sign(err) + phi2


def levant_outputs(phi1: Any, phi2: Any, alpha: Any, r1: float,
                   derivative_is_iota1: bool) -> tuple[Any, Any, Any]:
    """``(x_1c, xdot_1c, iota1)`` of (7) for the input ``alpha``, state unchanged.

    ``x_1c = phi1``; ``xdot_1c`` is ``iota1`` (Lemma 4) or, with ``derivative_is_iota1``
    false, ``phi2`` (the text's literal reading; see :mod:`baselines.levant`).
    """
    iota1 = levant_iota1(phi1, phi2, alpha, r1)
    return phi1, (iota1 if derivative_is_iota1 else phi2), iota1


def levant_initial_state(alpha: float) -> tuple[float, float]:
    """``(phi1(0), phi2(0)) = (alpha(0), 0)``: no initial filter error, no known derivative."""
    return alpha, 0.0


def levant_advance(phi1: Any, phi2: Any, iota1: Any, r2: float, dt: float) -> tuple[Any, Any]:
    """One explicit-Euler step of (7): the next ``(phi1, phi2)``."""
    return phi1 + dt * iota1, phi2 - dt * r2 * sign(phi2 - iota1)


def compensation_rate(xi1: Any, filter_error: Any, k1: Any, h1: float, xi2: Any = 0.0) -> Any:
    """``xi1_dot`` of eq. (12) in m/s: ``-K1 xi1 + xi2 + (x_1c - alpha) - h1 sign(xi1)``.

    Floats, or numpy arrays that broadcast (``k1`` per axis, 1/s; ``h1`` in m/s).
    """
    return -k1 * xi1 + xi2 + filter_error - h1 * sign(xi1)


# --------------------------------------------------------------------------------------
# Fuzzy bases, eq. (4)-(5), and the updating laws, eq. (17)-(19)
# --------------------------------------------------------------------------------------

#: columns of a row of the basis table (:meth:`baselines.fuzzy.LineBasisBank.table`):
#: the weights of the normalised mean of the inputs (one per input), its offset, the
#: inverse rule width and the rule positions divided by the width
BANK_INPUTS = 8
BANK_OFFSET = BANK_INPUTS
BANK_INV_WIDTH = BANK_INPUTS + 1
BANK_POSITIONS = BANK_INPUTS + 2


def mean_of_inputs(z: np.ndarray, table: np.ndarray, basis: int) -> float:
    """``m(z) = sum_i z_i w_i + offset`` of one line basis (see ``LineFuzzyBasis``), summed
    in input order."""
    total = 0.0
    for i in range(BANK_INPUTS):
        total += z[i] * table[basis, i]
    return total + table[basis, BANK_OFFSET]


def log_memberships(z: np.ndarray, table: np.ndarray, out: np.ndarray) -> None:
    """Log-memberships of every rule of every basis at the input ``z``, shifted so that each
    basis' largest is 0 (``out`` of shape ``(n_bases, l)``; ``exp`` of it, normalised by
    :func:`normalise_memberships`, is the basis ``phi``).

    Rule ``s`` of a line basis: ``-((m(z) - u_s) / w)^2`` (the Gaussian (5) along the
    normalised mean ``m``, the constant part cancelling in the normalisation).
    """
    n_bases, n_rules = out.shape
    for b in range(n_bases):
        m = mean_of_inputs(z, table, b)
        top = -np.inf
        for s in range(n_rules):
            t = m * table[b, BANK_INV_WIDTH] - table[b, BANK_POSITIONS + s]
            out[b, s] = -(t * t)
            top = max(top, out[b, s])
        for s in range(n_rules):
            out[b, s] = out[b, s] - top


def normalise_memberships(e: np.ndarray) -> None:
    """Divide each row of ``e`` (``exp`` of the log-memberships) by its sum, in place: the
    normalised fuzzy basis functions (4), each row summing to 1."""
    for b in range(e.shape[0]):
        total = 0.0
        for s in range(e.shape[1]):
            total += e[b, s]
        for s in range(e.shape[1]):
            e[b, s] = e[b, s] / total


def exp_in_place(values: np.ndarray) -> None:
    """``values <- exp(values)`` for an array of three dimensions (the C library's ``exp``,
    compiled or not)."""
    for r in range(values.shape[0]):
        for b in range(values.shape[1]):
            for s in range(values.shape[2]):
                values[r, b, s] = math.exp(values[r, b, s])


#: rows of the basis table and of ``phi``: the bases of Dhat, Chat and Ghat
BASIS_D, BASIS_C, BASIS_G = 0, 1, 2


def fuzzy_features(phi: np.ndarray, s_d: tuple[float, float], s_c: tuple[float, float],
                   out: np.ndarray) -> None:
    """The features ``f = [phi_D (x) s_D, phi_C (x) s_C, phi_G]`` of ``W f``, shape ``(5 l,)``.

    ``Dhat s_D + Chat s_C + Ghat = W f`` for the fused weights ``W`` (``(2, 5 l)``, see
    :mod:`baselines.adaptive`): ``f[2 s + j] = phi_D[s] s_D[j]``,
    ``f[2 l + 2 s + j] = phi_C[s] s_C[j]``, ``f[4 l + s] = phi_G[s]``.
    """
    n_rules = phi.shape[1]
    for s in range(n_rules):
        for j in range(2):
            out[2 * s + j] = phi[BASIS_D, s] * s_d[j]
            out[2 * n_rules + 2 * s + j] = phi[BASIS_C, s] * s_c[j]
        out[4 * n_rules + s] = phi[BASIS_G, s]


def weighted_sum(weights: np.ndarray, features: np.ndarray, start: int, stop: int) -> float:
    """``sum_k W_k f_k`` over ``k`` in ``[start, stop)``, summed in order."""
    total = 0.0
    for k in range(start, stop):
        total += weights[k] * features[k]
    return total


def weight_rate(weight: Any, feature: Any, v2: Any, gamma: float, sigma: float) -> Any:
    """The updating laws (17)-(19) for one weight: ``dW/dt = -Gamma (sigma W + v2 f)``.

    ``W`` is a weight of the estimate of output ``j``, ``f`` its feature (``phi_D[s] s_D``,
    ``phi_C[s] s_C`` or ``phi_G[s]``) and ``v2`` the error of output ``j`` in m/s. Floats, or
    numpy arrays that broadcast.
    """
    return (v2 * feature + sigma * weight) * -gamma


def fuzzy_terms_row(weights: np.ndarray, phi: np.ndarray, s_d: tuple[float, float],
                    s_c: tuple[float, float], v2: tuple[float, float], gamma: float,
                    sigma: float, dt: float, features: np.ndarray
                    ) -> tuple[float, float, float, float]:
    """The FLS terms of one row, then one Euler step of (17)-(19) on its weights.

    Args:
        weights: ``W`` of the row, ``(2, 5 l)``, updated in place.
        phi: ``exp`` of :func:`log_memberships`, ``(3, l)``, normalised in place.
        s_d, s_c: the signals multiplying ``Dhat`` and ``Chat`` (x and y axis).
        v2: the error driving the laws (m/s).
        features: scratch of length ``5 l``.

    Returns:
        ``(e_x, e_y, g_x, g_y)``: ``Dhat s_D + Chat s_C + Ghat`` and ``Ghat``, N.
    """
    normalise_memberships(phi)
    fuzzy_features(phi, s_d, s_c, features)
    n_features = features.shape[0]
    g_start = n_features - phi.shape[1]
    e0 = weighted_sum(weights[0], features, 0, n_features)
    g0 = weighted_sum(weights[0], features, g_start, n_features)
    e1 = weighted_sum(weights[1], features, 0, n_features)
    g1 = weighted_sum(weights[1], features, g_start, n_features)
    for j in range(2):
        for k in range(n_features):
            w = weights[j, k]
            weights[j, k] = w + dt * weight_rate(w, features[k], v2[j], gamma, sigma)
    return e0, e1, g0, g1


# --------------------------------------------------------------------------------------
# Compiled kernels: the fuzzy terms (AFIC, AFFTCFIC) and AFFTCFIC's whole law
# --------------------------------------------------------------------------------------
#
# Each kernel loops over the rows of a batch (one row for one environment), so a batch row
# gives exactly the numbers of a single environment. The exponentials of the fuzzy bases
# are numpy's, computed between a ``..._begin`` and a ``..._finish`` kernel (see the module
# docstring). They run compiled through :func:`compiled`.

#: observation layout (:mod:`affenv.parts.observation`): field ``f`` of axis ``j`` at ``2 f + j``
OBS_X, OBS_XDOT, OBS_X_R, OBS_XDOT_R, OBS_TAU_E = (
    2 * OBSERVATION_FIELDS.index(name) for name in ("x", "xdot", "x_r", "xdot_r", "tau_e"))


def basis_log_memberships(z: np.ndarray, table: np.ndarray, out: np.ndarray) -> None:
    """:func:`log_memberships` of each row of ``z`` ``(n, 8)`` into ``out`` ``(n, n_bases, l)``."""
    for r in range(z.shape[0]):
        log_memberships(z[r], table, out[r])


def basis_normalise(e: np.ndarray) -> None:
    """:func:`normalise_memberships` of each row of ``e`` ``(n, n_bases, l)``, in place."""
    for r in range(e.shape[0]):
        normalise_memberships(e[r])


def basis_values(z: np.ndarray, table: np.ndarray, out: np.ndarray) -> None:
    """The normalised fuzzy bases (4) of each row of ``z`` ``(n, 8)`` into ``out``
    ``(n, n_bases, l)``: :func:`basis_log_memberships`, ``exp``, :func:`basis_normalise`."""
    basis_log_memberships(z, table, out)
    exp_in_place(out)
    basis_normalise(out)


def fuzzy_terms(z: np.ndarray, table: np.ndarray, phi: np.ndarray, weights: np.ndarray,
                signals: np.ndarray, gamma: float, sigma: float, dt: float,
                out: np.ndarray) -> None:
    """The FLS terms of every row at the inputs ``z`` ``(n, 8)``, then one Euler step of the
    updating laws: the bases' log-memberships (``table``: the basis table) and their ``exp``
    into ``phi`` (scratch ``(n, 3, l)``), then :func:`fuzzy_terms_row` of every row.

    Args:
        weights: ``W`` ``(n, 2, 5 l)``, advanced in place by one Euler step.
        signals: ``(n, 6)``: ``s_D``, ``s_C`` and ``v2``, x and y axis each.
        out: ``(n, 4)``: ``Dhat s_D + Chat s_C + Ghat`` (x, y) and ``Ghat`` (x, y), N.
    """
    basis_log_memberships(z, table, phi)
    exp_in_place(phi)
    features = np.empty(weights.shape[2])
    for r in range(weights.shape[0]):
        s = signals[r]
        e0, e1, g0, g1 = fuzzy_terms_row(weights[r], phi[r], (s[0], s[1]), (s[2], s[3]),
                                         (s[4], s[5]), gamma, sigma, dt, features)
        out[r, 0] = e0
        out[r, 1] = e1
        out[r, 2] = g0
        out[r, 3] = g1


#: AFFTCFIC's parameters, a float vector: per-axis gains (x, y) at these offsets ...
P_K1, P_K2, P_S1, P_S2, P_KR, P_BOUND = 0, 2, 4, 6, 8, 10
#: ... then scalars (``P_IOTA1``: 1 if ``xdot_1c = iota1``; ``P_HAS_BOUND``: 1 if clipped)
P_BETA, P_H1, P_R1, P_R2, P_DT, P_FF, P_GAMMA, P_SIGMA, P_IOTA1, P_HAS_BOUND = range(12, 22)
P_SIZE = 22

#: AFFTCFIC's state, one float row per environment: the Levant state (7), the compensation
#: signal (12); of the current step iota1, the signals ``s_C``, ``s_D`` of the FLS terms and
#: the unclipped force; the fresh-start flag ...
S_PHI1, S_PHI2, S_XI1, S_IOTA1, S_S_C, S_S_D, S_TAU, S_FRESH = 0, 2, 4, 6, 8, 10, 12, 14
#: ... and the diagnostics of the last call (x, y each), in this order from ``S_DIAGNOSTICS``
S_DIAGNOSTICS = 15
AFFTCFIC_DIAGNOSTICS = ("alpha", "x_1c", "xdot_1c", "xi1", "z1", "v1", "z2", "g_hat")
D_ALPHA, D_X1C, D_X1C_DOT, D_XI1, D_Z1, D_V1, D_Z2, D_G_HAT = (
    S_DIAGNOSTICS + 2 * k for k in range(len(AFFTCFIC_DIAGNOSTICS)))
S_SIZE = S_DIAGNOSTICS + 2 * len(AFFTCFIC_DIAGNOSTICS)

#: status bits of the kernels
OBSERVATION_NOT_FINITE, FORCE_NOT_FINITE, STATE_NOT_FINITE = 1, 2, 4


def afftcfic_begin(obs: np.ndarray, p: np.ndarray, state: np.ndarray, table: np.ndarray,
                   log_mu: np.ndarray) -> int:
    """AFFTCFIC up to its fuzzy bases: the virtual control (11), the filter outputs (7), the
    errors, and the bases' log-memberships into ``log_mu`` ``(n, 3, l)``.

    Returns :data:`OBSERVATION_NOT_FINITE` (and changes nothing) if an observation is not
    finite, else 0.
    """
    n = obs.shape[0]
    for r in range(n):
        for i in range(obs.shape[1]):
            if not math.isfinite(obs[r, i]):
                return OBSERVATION_NOT_FINITE
    beta, r1 = p[P_BETA], p[P_R1]
    derivative_is_iota1 = p[P_IOTA1] != 0.0
    z = np.empty(BANK_INPUTS)  # Z_D = [x, xdot, x_1c, xdot_1c]
    for r in range(n):
        o, st = obs[r], state[r]
        fresh = st[S_FRESH] != 0.0
        for j in range(2):
            # float64 before any arithmetic (float32 observations; numba's float() keeps float32)
            x, xdot = np.float64(o[OBS_X + j]), np.float64(o[OBS_XDOT + j])
            x_r, xdot_r = np.float64(o[OBS_X_R + j]), np.float64(o[OBS_XDOT_R + j])
            xi1 = st[S_XI1 + j]
            z1 = x - x_r
            v1 = z1 - xi1
            alpha = -p[P_K1 + j] * z1 + xdot_r - p[P_S1 + j] * signed_power(v1, beta)
            if fresh:
                st[S_PHI1 + j], st[S_PHI2 + j] = levant_initial_state(alpha)
            x1c, x1c_dot, iota1 = levant_outputs(st[S_PHI1 + j], st[S_PHI2 + j], alpha, r1,
                                                 derivative_is_iota1)
            st[S_IOTA1 + j] = iota1
            st[D_ALPHA + j], st[D_X1C + j], st[D_X1C_DOT + j] = alpha, x1c, x1c_dot
            st[D_XI1 + j], st[D_Z1 + j], st[D_V1 + j] = xi1, z1, v1
            st[D_Z2 + j] = xdot - x1c
            s_c, s_d = x1c, x1c_dot  # the FLS signals of (16): Chat x_1c + Dhat xdot_1c
            st[S_S_C + j], st[S_S_D + j] = s_c, s_d
            z[j], z[2 + j], z[4 + j], z[6 + j] = x, xdot, s_c, s_d
        st[S_FRESH] = 0.0
        log_memberships(z, table, log_mu[r])
    return 0


def afftcfic_finish(obs: np.ndarray, p: np.ndarray, state: np.ndarray, weights: np.ndarray,
                    phi: np.ndarray, action: np.ndarray) -> int:
    """AFFTCFIC from its fuzzy bases (``phi``: ``exp`` of ``afftcfic_begin``'s ``log_mu``):
    the force (16), clipped to the bound, into ``action`` (float32 ``(n, 2)``), then one Euler
    step of the filter (7), the compensation signal (12) and the updating laws (17)-(19).

    Returns the status bits :data:`FORCE_NOT_FINITE` and :data:`STATE_NOT_FINITE` (0: fine).
    """
    beta, dt, ff = p[P_BETA], p[P_DT], p[P_FF]
    features = np.empty(weights.shape[2])
    status = 0
    for r in range(obs.shape[0]):
        o, st = obs[r], state[r]
        e0, e1, g0, g1 = fuzzy_terms_row(
            weights[r], phi[r], (st[S_S_D], st[S_S_D + 1]), (st[S_S_C], st[S_S_C + 1]),
            (st[D_Z2], st[D_Z2 + 1]), p[P_GAMMA], p[P_SIGMA], dt, features)
        st[D_G_HAT], st[D_G_HAT + 1] = g0, g1
        for j in range(2):
            k1, k2, s2, kr = p[P_K1 + j], p[P_K2 + j], p[P_S2 + j], p[P_KR + j]
            z2, v1, alpha = st[D_Z2 + j], st[D_V1 + j], st[D_ALPHA + j]
            e = e0 if j == 0 else e1
            v2 = z2  # xi2 = 0
            tau = (-k2 * z2 + ff * np.float64(o[OBS_TAU_E + j]) + e - v1
                   - s2 * signed_power(v2, beta) - kr * sign(v2))
            st[S_TAU + j] = tau
            if not math.isfinite(tau):
                status |= FORCE_NOT_FINITE
            bound = p[P_BOUND + j]
            if p[P_HAS_BOUND] != 0.0 and not -bound <= tau <= bound:
                tau = math.copysign(bound, tau)
            action[r, j] = tau
            st[S_PHI1 + j], st[S_PHI2 + j] = levant_advance(
                st[S_PHI1 + j], st[S_PHI2 + j], st[S_IOTA1 + j], p[P_R2], dt)
            xi1 = st[S_XI1 + j]
            st[S_XI1 + j] = xi1 + dt * compensation_rate(xi1, st[D_X1C + j] - alpha, k1,
                                                         p[P_H1])
            if not (math.isfinite(st[S_PHI1 + j]) and math.isfinite(st[S_PHI2 + j])
                    and math.isfinite(st[S_XI1 + j])):
                status |= STATE_NOT_FINITE
        for j in range(2):
            for k in range(weights.shape[2]):
                if not math.isfinite(weights[r, j, k]):
                    status |= STATE_NOT_FINITE
    return status


def afftcfic(obs: np.ndarray, p: np.ndarray, state: np.ndarray, table: np.ndarray,
             log_mu: np.ndarray, weights: np.ndarray, action: np.ndarray) -> int:
    """AFFTCFIC's law on every row: :func:`afftcfic_begin`, the ``exp`` of the bases'
    log-memberships (``log_mu``, scratch ``(n, 3, l)``), :func:`afftcfic_finish`. Returns
    :data:`OBSERVATION_NOT_FINITE` (nothing changed) or :func:`afftcfic_finish`'s status."""
    status = afftcfic_begin(obs, p, state, table, log_mu)
    if status:
        return status
    exp_in_place(log_mu)
    return afftcfic_finish(obs, p, state, weights, log_mu, action)


# --------------------------------------------------------------------------------------
# Compilation
# --------------------------------------------------------------------------------------

#: the functions that compiled code calls, compiled where they are called
_LAWS = (signed_power_of_float, levant_iota1, levant_outputs,
         levant_initial_state, levant_advance, compensation_rate, mean_of_inputs,
         log_memberships, normalise_memberships, exp_in_place, fuzzy_features, weighted_sum,
         weight_rate, fuzzy_terms_row, basis_log_memberships, basis_normalise, afftcfic_begin,
         afftcfic_finish)
#: the kernels, called from Python
KERNELS = ("basis_log_memberships", "basis_values", "fuzzy_terms", "afftcfic")


@functools.cache
def compiled() -> SimpleNamespace:
    """The kernels of this module compiled with numba (``name -> dispatcher``).

    The first call imports numba and registers the laws; each kernel compiles at its first
    call for its argument types, or loads the machine code that an earlier process left in
    ``baselines/__pycache__`` (``NUMBA_CACHE_DIR`` moves it). If numba cannot be imported,
    warns once and returns the Python functions themselves: the same results, about a hundred
    times slower.
    """
    try:
        from numba import njit
        from numba.extending import overload, register_jitable
    except ImportError as err:
        warnings.warn(f"numba is not available ({err}); the control laws run uncompiled, "
                      f"with the same results but about a hundred times slower: "
                      f"python -m pip install 'numba>=0.60'", RuntimeWarning, stacklevel=2)
        return SimpleNamespace(**{name: globals()[name] for name in KERNELS})

    # In compiled code the helpers take float64 only. numba needs an overload and its
    # implementation to have identical signatures (annotations included): none is annotated.
    @overload(sign)
    def _sign(v):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
        return lambda v: float((v > 0.0) - (v < 0.0))

    @overload(sqrt)
    def _sqrt(v):  # type: ignore[no-untyped-def]  # pragma: no cover - compiled
        return lambda v: math.sqrt(v)

    @overload(signed_power)
    def _signed_power(v, beta):  # type: ignore[no-untyped-def]  # pragma: no cover
        return lambda v, beta: signed_power_of_float(v, beta)

    for law in _LAWS:
        register_jitable(law)
    # error_model="numpy": a division by zero gives inf/NaN as in numpy instead of raising
    return SimpleNamespace(**{name: njit(cache=True, error_model="numpy")(globals()[name])
                              for name in KERNELS})
