"""Gaussian fuzzy logic system, paper eq. (4)-(5), with normalised fuzzy basis functions.

With ``l`` rules and input ``z`` of dimension ``n`` the basis is

    p_s(z) = prod_i mu_is(z_i) / sum_r prod_i mu_ir(z_i),
    mu_is(z_i) = exp(-(z_i - c_is)^2 / sigma_is^2),

(the corrected membership; the paper prints ``exp[-(x_i - c_is^2)/sigma_is^2]``), and an output
is ``y_j = theta_j^T p(z)``. The normalisation is computed as a softmax of the log-memberships
(log-sum-exp), so the basis stays finite and sums to one even when ``z`` is far from every
centre (where every raw membership underflows to 0 and the literal quotient is 0/0).

Default rule base (the paper gives none): :func:`line_rule_base`. ``l`` rules whose centres lie
equally spaced on a line through the operating box, *the same normalised centre for every input*
(the usual construction in the adaptive-fuzzy-backstepping literature), with each input first
scaled by its own nominal offset and half-range so that positions (~0.4-1.0 m), velocities
(~0.3 m/s) and accelerations share one grid. With equal normalised centres the basis depends on
the inputs only through their (width-weighted) normalised mean, i.e. the FLS is a 1-D partition
of the operating range; that is the inherent price of "rules on a line" (a full grid over the
4-8 inputs would need ``l^8`` rules).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from baselines import laws

FloatArray = NDArray[np.float64]


class FuzzyBasis:
    """Normalised Gaussian fuzzy basis ``phi(z)`` of ``l`` rules over ``dim`` inputs.

    Args:
        centres: ``c``, shape ``(l, dim)``, in the unit of each input.
        widths: ``sigma``, shape ``(l, dim)`` or broadcastable to it (e.g. ``(dim,)``), > 0, in
            the unit of each input.
    """

    def __init__(self, centres: ArrayLike, widths: ArrayLike) -> None:
        c = np.array(centres, dtype=float)
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
            raise ValueError(f"centres must have shape (rules, dim), got {c.shape}")
        try:
            w = np.broadcast_to(np.asarray(widths, dtype=float), c.shape).copy()
        except ValueError as exc:
            raise ValueError(f"widths of shape {np.shape(widths)} do not broadcast to the "
                             f"centres' shape {c.shape}") from exc
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(w))) or np.any(w <= 0):
            raise ValueError("centres must be finite and widths finite and > 0")
        self.centres = c
        self.widths = w
        self.centres.setflags(write=False)
        self.widths.setflags(write=False)
        self._inv_w = 1.0 / w

    @property
    def n_rules(self) -> int:
        """Number of rules ``l``."""
        return int(self.centres.shape[0])

    @property
    def dim(self) -> int:
        """Input dimension."""
        return int(self.centres.shape[1])

    def log_memberships(self, z: ArrayLike) -> FloatArray:
        """``log prod_i mu_is(z_i)`` for each rule, shape ``(..., l)``."""
        z = np.asarray(z, dtype=float)
        if z.shape[-1:] != (self.dim,):
            raise ValueError(f"fuzzy input must have last dimension {self.dim}, got {z.shape}")
        d = (z[..., None, :] - self.centres) * self._inv_w
        return -np.einsum("...si,...si->...s", d, d)

    def __call__(self, z: ArrayLike) -> FloatArray:
        """The basis ``phi(z)``, shape ``(..., l)``, each row non-negative and summing to 1.

        Raises:
            ValueError: if ``z`` has the wrong last dimension or non-finite entries.
        """
        z = np.asarray(z, dtype=float)
        if not np.all(np.isfinite(z)):
            raise ValueError(f"fuzzy input must be finite, got {z!r}")
        return normalised_exp(self.log_memberships(z))


def normalised_exp(log_mu: FloatArray) -> FloatArray:
    """``exp(log_mu)`` normalised to sum 1 over the last axis (a softmax), computed in place.

    The largest entry is subtracted first, so the result is finite and sums to one even when
    every ``exp(log_mu)`` underflows.
    """
    log_mu -= np.maximum.reduce(log_mu, -1, keepdims=True)
    e = np.exp(log_mu, out=log_mu)
    e /= np.add.reduce(e, -1, keepdims=True)
    return e


class LineFuzzyBasis(FuzzyBasis):
    """A basis of :func:`line_rule_base`: rules on a line, evaluated in one dimension.

    With centres ``c_is = offset_i + scale_i u_s`` and widths ``sigma_i = w sqrt(dim) scale_i``,
    ``log prod_i mu_is(z) = -((m(z) - u_s) / w)^2 + const(z)`` where
    ``m(z) = mean_i (z_i - offset_i) / scale_i`` is the normalised mean of the inputs, and the
    constant cancels in the normalisation. So ``phi(z)`` is a softmax over ``l`` numbers
    instead of ``l x dim`` Gaussians (same value, to rounding).

    Args:
        offsets, scales: nominal centre and half-range of each input, shape ``(dim,)``.
        rule_positions: ``u_s``, shape ``(l,)``, in units of the half-range.
        mean_width: ``w``, width of each rule along the normalised mean (> 0).
    """

    def __init__(self, offsets: ArrayLike, scales: ArrayLike, rule_positions: ArrayLike,
                 mean_width: float) -> None:
        offsets = np.asarray(offsets, dtype=float)
        scales = np.asarray(scales, dtype=float)
        u = np.asarray(rule_positions, dtype=float)
        dim = offsets.size
        centres = offsets[None, :] + scales[None, :] * u[:, None]
        super().__init__(centres, np.broadcast_to(mean_width * np.sqrt(dim) * scales,
                                                  centres.shape))
        self.rule_positions = u
        self.mean_width = float(mean_width)
        #: ``m(z) = z @ mean_weights + mean_offset``
        self.mean_weights = 1.0 / (dim * scales)
        self.mean_offset = float(-np.sum(offsets / scales) / dim)

    def normalised_mean(self, z: FloatArray) -> FloatArray:
        """``m(z)``, shape ``(...)``."""
        return np.dot(z, self.mean_weights) + self.mean_offset

    def __call__(self, z: ArrayLike) -> FloatArray:
        z = np.asarray(z, dtype=float)
        if z.shape[-1:] != (self.dim,):
            raise ValueError(f"fuzzy input must have last dimension {self.dim}, got {z.shape}")
        if not np.all(np.isfinite(z)):
            raise ValueError(f"fuzzy input must be finite, got {z!r}")
        t = (self.normalised_mean(z)[..., None] - self.rule_positions) / self.mean_width
        return normalised_exp(-np.square(t, out=t))


class LineBasisBank:
    """Several :class:`LineFuzzyBasis` evaluated together on nested inputs.

    Basis ``b`` reads the first ``bases[b].dim`` entries of one input vector ``z`` (as the
    paper's ``Z_G`` is a prefix of ``Z_C``, itself a prefix of ``Z_D``); all bases need the same
    number of rules and ``z`` has 8 entries (the paper's ``Z_D``). The bases are evaluated by
    the compiled :func:`baselines.laws.log_memberships` and
    :func:`~baselines.laws.normalise_memberships` from :attr:`table`.
    """

    def __init__(self, bases: Sequence[LineFuzzyBasis]) -> None:
        if not all(isinstance(b, LineFuzzyBasis) for b in bases):
            raise TypeError("LineBasisBank needs bases made by line_rule_base")
        if len({b.n_rules for b in bases}) != 1:
            raise ValueError("the bases of a bank must have the same number of rules")
        self.dim = max(b.dim for b in bases)
        if self.dim != laws.BANK_INPUTS:
            raise ValueError(f"a basis bank reads {laws.BANK_INPUTS} inputs (Z_D), got bases "
                             f"of dimensions {[b.dim for b in bases]}")
        self.n_rules = bases[0].n_rules
        weights = np.zeros((self.dim, len(bases)))
        for k, b in enumerate(bases):
            weights[:b.dim, k] = b.mean_weights
        inv_w = np.array([[1.0 / b.mean_width] for b in bases])
        #: one row per basis: the weights of the normalised mean (one per input, 0 past the
        #: basis' dimension), its offset, ``1 / w`` and the rule positions ``u_s / w``
        #: (columns ``baselines.laws.BANK_*``)
        self.table = np.concatenate(
            [weights.T, np.array([[b.mean_offset] for b in bases]), inv_w,
             np.stack([b.rule_positions for b in bases]) * inv_w], axis=1)

    def log_memberships(self, z: FloatArray) -> FloatArray:
        """The shifted log-memberships at ``z`` ``(n, 8)`` (finite, not checked), shape
        ``(n, n_bases, l)``; ``exp`` of them, normalised, is the basis."""
        out = np.empty((z.shape[0], self.table.shape[0], self.n_rules))
        laws.compiled().basis_log_memberships(np.ascontiguousarray(z, dtype=float), self.table,
                                              out)
        return out

    def __call__(self, z: FloatArray) -> FloatArray:
        """The bases at ``z`` ``(n, 8)`` (finite, not checked), shape ``(n, n_bases, l)``."""
        out = np.empty((z.shape[0], self.table.shape[0], self.n_rules))
        laws.compiled().basis_values(np.ascontiguousarray(z, dtype=float), self.table, out)
        return out


def line_rule_base(
    offsets: Sequence[float] | ArrayLike,
    scales: Sequence[float] | ArrayLike,
    n_rules: int = 5,
    width_factor: float = 1.0,
) -> LineFuzzyBasis:
    """Rules with centres equally spaced on a line through the scaled operating box.

    For rule ``s`` (``u_s`` = ``linspace(-1, 1, n_rules)``) and input ``i`` the centre is
    ``c_is = offset_i + scale_i * u_s`` and the width ``sigma_is = width_factor * scale_i *
    du * sqrt(dim)`` with ``du = 2 / (n_rules - 1)``. The ``sqrt(dim)`` makes the partition of
    the normalised mean of the inputs have width ``width_factor * du``: adjacent rules then
    overlap at ``exp(-1/4)`` (about 0.78) of their peak for ``width_factor = 1``, a smooth
    partition of unity, neither step-like nor flat.

    Args:
        offsets: nominal centre of each input (unit of the input), shape ``(dim,)``.
        scales: nominal half-range of each input (> 0, unit of the input), shape ``(dim,)``.
        n_rules: number of rules ``l`` (>= 1; 1 rule gives ``phi = 1``, a constant estimate).
        width_factor: width relative to the rule spacing (> 0).
    """
    offsets = np.asarray(offsets, dtype=float).reshape(-1)
    scales = np.asarray(scales, dtype=float).reshape(-1)
    if offsets.shape != scales.shape or offsets.size == 0:
        raise ValueError(f"offsets and scales must be equal-length vectors, got {offsets.shape} "
                         f"and {scales.shape}")
    if np.any(scales <= 0) or not np.all(np.isfinite(scales)):
        raise ValueError(f"scales must be finite and > 0, got {scales!r}")
    if int(n_rules) != n_rules or n_rules < 1:
        raise ValueError(f"n_rules must be a positive integer, got {n_rules!r}")
    if not width_factor > 0:
        raise ValueError(f"width_factor must be > 0, got {width_factor!r}")
    n_rules = int(n_rules)
    u = np.linspace(-1.0, 1.0, n_rules) if n_rules > 1 else np.zeros(1)
    du = 2.0 / (n_rules - 1) if n_rules > 1 else 2.0
    return LineFuzzyBasis(offsets, scales, u, width_factor * du)


#: Nominal (offset, half-range) of the signals the paper feeds to its FLSs.
#: Positions: the workspace of the scenario, x in [0.4, 0.8] m, y in [0.5, 1.0] m -> 0.7 +- 0.3 m.
#: Velocities (x2 and the virtual control x_1c ~ alpha): 0 +- 0.5 m/s (the circle runs at
#: 0.2 m/s; the start transient is faster). Accelerations (xdot_1c ~ alpha_dot): 0 +- 2 m/s^2.
POSITION_SIGNAL = (0.7, 0.3)
VELOCITY_SIGNAL = (0.0, 0.5)
ACCELERATION_SIGNAL = (0.0, 2.0)


def default_rule_bases(
    n_rules: int = 5,
    width_factor: float = 1.0,
    position: tuple[float, float] = POSITION_SIGNAL,
    velocity: tuple[float, float] = VELOCITY_SIGNAL,
    acceleration: tuple[float, float] = ACCELERATION_SIGNAL,
) -> tuple[LineFuzzyBasis, LineFuzzyBasis, LineFuzzyBasis]:
    """The three rule bases of the paper's FLS inputs, each from :func:`line_rule_base`.

    ``Z_D = [x1, x2, x_1c, xdot_1c]`` (8 inputs), ``Z_C = [x1, x2, x_1c]`` (6),
    ``Z_G = [x1, x2]`` (4); each entry a (x-axis, y-axis) pair.

    Returns:
        ``(basis_D, basis_C, basis_G)``.
    """
    sig = {"p": position, "v": velocity, "a": acceleration}

    def make(kinds: str) -> LineFuzzyBasis:
        offsets = [sig[k][0] for k in kinds for _ in range(2)]
        scales = [sig[k][1] for k in kinds for _ in range(2)]
        return line_rule_base(offsets, scales, n_rules=n_rules, width_factor=width_factor)

    return make("pvva"), make("pvv"), make("pv")
