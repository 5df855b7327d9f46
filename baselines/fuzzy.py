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
        log_mu = self.log_memberships(z)
        log_mu = log_mu - np.max(log_mu, axis=-1, keepdims=True)
        e = np.exp(log_mu)
        return e / np.sum(e, axis=-1, keepdims=True)


def line_rule_base(
    offsets: Sequence[float] | ArrayLike,
    scales: Sequence[float] | ArrayLike,
    n_rules: int = 5,
    width_factor: float = 1.0,
) -> FuzzyBasis:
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
    dim = offsets.size
    u = np.linspace(-1.0, 1.0, n_rules) if n_rules > 1 else np.zeros(1)
    du = 2.0 / (n_rules - 1) if n_rules > 1 else 2.0
    centres = offsets[None, :] + scales[None, :] * u[:, None]
    widths = np.broadcast_to(width_factor * du * np.sqrt(dim) * scales, centres.shape)
    return FuzzyBasis(centres, widths)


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
) -> tuple[FuzzyBasis, FuzzyBasis, FuzzyBasis]:
    """The three rule bases of the paper's FLS inputs, each from :func:`line_rule_base`.

    ``Z_D = [x1, x2, x_1c, xdot_1c]`` (8 inputs), ``Z_C = [x1, x2, x_1c]`` (6),
    ``Z_G = [x1, x2]`` (4); each entry a (x-axis, y-axis) pair.

    Returns:
        ``(basis_D, basis_C, basis_G)``.
    """
    sig = {"p": position, "v": velocity, "a": acceleration}

    def make(kinds: str) -> FuzzyBasis:
        offsets = [sig[k][0] for k in kinds for _ in range(2)]
        scales = [sig[k][1] for k in kinds for _ in range(2)]
        return line_rule_base(offsets, scales, n_rules=n_rules, width_factor=width_factor)

    return make("pvva"), make("pvv"), make("pv")
