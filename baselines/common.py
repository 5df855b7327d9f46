"""Shared helpers of the baselines: the signed power, gain parsing and the SB3-style base class.

Every controller maps the 22-float affenv observation (see :mod:`affenv.observation`) to a
Cartesian end-effector force ``tau`` in N, shape ``(2,)``, or a batch ``(n, 2)``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from affenv.observation import OBSERVATION_SIZE, Observation, unpack_observation

FloatArray = NDArray[np.float64]
Gain = float | tuple[float, float]


def signed_power(v: ArrayLike, beta: float) -> FloatArray:
    """The signed power ``sig(v)^beta = |v|^beta sign(v)``, elementwise.

    The paper writes ``v^beta`` for a vector with possibly negative entries and ``0 < beta < 1``;
    only this odd extension is real-valued. It is continuous, 0 at 0 (never NaN or inf for finite
    ``v``), but its slope is unbounded at 0 for ``beta < 1``.

    Args:
        v: any array (unit of the signal).
        beta: exponent, ``beta >= 0``; ``beta = 0`` gives ``sign(v)``, ``beta = 1`` gives ``v``.
    """
    if not beta >= 0.0:
        raise ValueError(f"signed_power needs beta >= 0, got {beta!r}")
    v = np.asarray(v, dtype=float)
    return np.sign(v) * np.abs(v) ** beta


def as_gain(name: str, value: Gain) -> FloatArray:
    """A diagonal gain given as a scalar or a per-axis pair, as a finite array of shape ``(2,)``.

    The paper writes every gain as ``diag(a, b)``; the controllers use the diagonal only.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        arr = np.full(2, float(arr))
    if arr.shape != (2,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"gain {name} must be a finite scalar or pair, got {value!r}")
    return arr


def as_positive_scalar(name: str, value: float, *, allow_zero: bool = False) -> float:
    """A finite scalar that must be > 0 (or >= 0 with ``allow_zero``)."""
    v = float(value)
    if not np.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        op = ">=" if allow_zero else ">"
        raise ValueError(f"{name} must be finite and {op} 0, got {value!r}")
    return v


def action_bound_from_env(env: Any) -> FloatArray | None:
    """The symmetric force bound (N, shape ``(2,)``) of ``env.action_space``, or ``None``."""
    space = getattr(env, "action_space", None)
    high = getattr(space, "high", None)
    if high is None:
        return None
    high = np.asarray(high, dtype=float).reshape(-1)
    if high.shape != (2,):
        raise ValueError(f"expected a 2-dimensional action space, got high={high!r}")
    return high


def dt_from_env(env: Any) -> float:
    """The control period ``env.unwrapped.dt`` in s."""
    dt = getattr(getattr(env, "unwrapped", env), "dt", None)
    if dt is None:
        raise ValueError("the environment has no `unwrapped.dt` (control period in s)")
    return float(dt)


class Controller:
    """Base class: the SB3 ``predict`` plumbing shared by every baseline.

    Subclasses implement :meth:`_allocate` (fresh state for ``n`` rows), :meth:`_reset_rows`
    (fresh state for the rows of a boolean mask) and :meth:`_act` (the control law on a batch
    of unpacked observations; it returns the force ``(n, 2)`` in N *before* clipping and then
    advances the internal state by one explicit-Euler step of ``dt``).

    The controller keeps one independent internal state per batch row. The batch size is fixed
    by the first call after construction or :meth:`reset`; a call with a different batch size
    starts fresh state for every row.
    """

    #: short name used in reports and in :data:`baselines.CONTROLLERS`
    name: str = "controller"

    def __init__(self, dt: float = 1e-3, action_bound: ArrayLike | None = None) -> None:
        self.dt = as_positive_scalar("dt", dt)
        if action_bound is None:
            self.action_bound: FloatArray | None = None
        else:
            bound = as_gain("action_bound", action_bound)  # type: ignore[arg-type]
            if np.any(bound <= 0):
                raise ValueError(f"action_bound must be > 0, got {action_bound!r}")
            self.action_bound = bound
        self._n: int | None = None

    # --- to implement --------------------------------------------------------------------
    def _allocate(self, n: int) -> None:
        """Create fresh internal state for ``n`` rows."""

    def _reset_rows(self, mask: NDArray[np.bool_]) -> None:
        """Reset the internal state of the rows where ``mask`` is True."""

    def _act(self, obs: Observation) -> FloatArray:
        raise NotImplementedError

    def _check_state(self) -> None:
        """Raise if the internal state is not finite (subclasses with state override)."""

    # --- public API ----------------------------------------------------------------------
    @property
    def n_rows(self) -> int | None:
        """Batch size of the current internal state (None before the first call)."""
        return self._n

    def reset(self) -> None:
        """Forget all internal state; the next call starts fresh."""
        self._n = None

    def predict(
        self,
        observation: ArrayLike,
        state: Any = None,
        episode_start: ArrayLike | None = None,
        deterministic: bool = True,
    ) -> tuple[NDArray[np.float32], Any]:
        """Compute the force for one observation ``(22,)`` or a batch ``(n, 22)``.

        Args:
            observation: affenv observation(s).
            state: ignored and returned unchanged (the internal state is kept here); present
                for the stable-baselines3 signature.
            episode_start: boolean array ``(n,)``; rows marked True are reset before computing.
            deterministic: ignored (the control laws are deterministic).

        Returns:
            ``(action, state)``: float32 force in N of shape ``(2,)`` or ``(n, 2)``, clipped to
            the action bound if one is set.

        Raises:
            ValueError: malformed or non-finite observation.
            FloatingPointError: the control law or its internal state became non-finite.
        """
        obs = np.asarray(observation, dtype=np.float64)
        single = obs.ndim == 1
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBSERVATION_SIZE:
            raise ValueError(f"{self.name}: observation must have shape ({OBSERVATION_SIZE},) or "
                             f"(n, {OBSERVATION_SIZE}), got {obs.shape}")
        batch = obs.reshape(-1, OBSERVATION_SIZE)
        if not np.all(np.isfinite(batch)):
            raise ValueError(f"{self.name}: observation contains non-finite values: {batch!r}")
        n = batch.shape[0]
        if self._n != n:
            self._allocate(n)
            self._n = n
        if episode_start is not None:
            mask = np.asarray(episode_start, dtype=bool).reshape(-1)
            if mask.shape != (n,):
                raise ValueError(f"{self.name}: episode_start must have shape ({n},), "
                                 f"got {np.shape(episode_start)}")
            if mask.any():
                self._reset_rows(mask)
        action = self._act(unpack_observation(batch))
        if not np.all(np.isfinite(action)):
            raise FloatingPointError(f"{self.name}: control law produced a non-finite force "
                                     f"{action!r} for observation {batch!r}")
        self._check_state()
        if self.action_bound is not None:
            action = np.clip(action, -self.action_bound, self.action_bound)
        action = action.astype(np.float32)
        return (action[0] if single else action), state

    def __call__(self, observation: ArrayLike) -> NDArray[np.float32]:
        """Shorthand for ``predict(observation)[0]``."""
        return self.predict(observation)[0]


def check_finite_state(name: str, **arrays: FloatArray) -> None:
    """Raise :class:`FloatingPointError` naming the first non-finite state array."""
    for key, arr in arrays.items():
        if not np.all(np.isfinite(arr)):
            raise FloatingPointError(
                f"{name}: internal state `{key}` became non-finite (the closed loop diverged; "
                f"try a smaller dt, smaller adaptation gain or check the observation scale)"
            )
