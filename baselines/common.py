"""Shared helpers of the baselines: the signed power, gain parsing and the SB3-style base class.

Every controller maps the 22-float affenv observation (see :mod:`affenv.parts.observation`) to a
Cartesian end-effector force ``tau`` in N, shape ``(2,)``, or a batch ``(n, 2)``.

Speed: the arithmetic of the laws is written once, in :mod:`baselines.laws`, on scalars, and
compiled with numba into kernels that loop over the rows of a batch (AFFTCFIC whole; the fuzzy
terms of AFIC). The simpler laws (PD, AFIC's backstepping) are written *per axis* on values
that are plain Python floats for one environment and numpy columns ``(n,)`` for a batch
(``sign``, ``sqrt`` and ``signed_power``, re-exported here, dispatch on the type).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from affenv.parts.observation import OBSERVATION_SIZE, Observation
from affenv.util.validation import check_number
from baselines.laws import sign, signed_power, sqrt  # noqa: F401  (re-exported)

FloatArray = NDArray[np.float64]
_new_observation = tuple.__new__  # Observation from a sequence of its 11 fields, no checks
Gain = float | tuple[float, float]
#: one axis of a signal: a float (one environment) or a column of shape (n,) (a batch)
AxisValue = float | FloatArray


def rows_of(values: Sequence[AxisValue]) -> FloatArray:
    """Per-axis values (floats, or columns ``(n,)``) as one array of shape ``(n, len(values))``."""
    return np.array(values, dtype=float).T.reshape(-1, len(values))


def axes_of(rows: FloatArray, scalar: bool) -> list[AxisValue]:
    """Inverse of :func:`rows_of`: the columns of ``rows`` ``(n, k)``, as floats if ``scalar``."""
    return rows.reshape(-1).tolist() if scalar else list(rows.T)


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
    return check_number(name, value, positive=not allow_zero, nonnegative=allow_zero)


def _is_vector_env(env: Any) -> bool:
    """A Gymnasium vector env (or vector wrapper) or a stable-baselines3 ``VecEnv``."""
    from gymnasium.vector import VectorEnv

    if isinstance(env, VectorEnv):
        return True
    # SB3's VecEnv and VecEnvWrapper (duck-typed: stable-baselines3 is an optional extra)
    return all(hasattr(env, name) for name in ("num_envs", "get_attr", "env_method"))


def env_attribute(env: Any, name: str) -> Any:
    """Attribute ``name`` of the environment behind ``env``.

    ``env`` may be a single environment (wrapped or not: ``env.unwrapped.<name>``), a
    Gymnasium vector env or vector wrapper (``gym.make_vec``, ``SyncVectorEnv``,
    ``AsyncVectorEnv``, affenv's native vector env) or a stable-baselines3 ``VecEnv``
    (``make_vec_env``, ``DummyVecEnv``, ``SubprocVecEnv``, ``VecNormalize``, ...). For a vector
    env every sub-environment must hold the same value (a controller runs at one period).

    Raises:
        ValueError: the attribute is missing, or the sub-environments differ in it.
    """
    if _is_vector_env(env):
        from gymnasium.vector import VectorEnv

        base = env.unwrapped if isinstance(env, VectorEnv) else env
        getter = getattr(base, "get_attr", None)
        if getter is None:
            raise ValueError(f"the vector environment {type(base).__name__} has no get_attr(); "
                             f"cannot read its sub-environments' `{name}`")
        try:
            values = list(getter(name))
        except AttributeError:
            raise ValueError(f"the sub-environments have no `{name}`") from None
        if not values:
            raise ValueError("the vector environment has no sub-environments")
        first = values[0]
        if any(not _same(v, first) for v in values[1:]):
            raise ValueError(f"the sub-environments differ in {name}: {values}; build one "
                             f"controller per setting")
        return first
    value = getattr(getattr(env, "unwrapped", env), name, None)
    if value is None:
        raise ValueError(f"the environment has no `unwrapped.{name}`")
    return value


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(np.array_equal(a, b))
    except Exception:  # pragma: no cover - objects without a usable equality
        return a is b


def action_bound_from_env(env: Any) -> FloatArray | None:
    """The symmetric force bound (N, shape ``(2,)``) of the env's action space (of one
    sub-environment for a vector env: ``single_action_space``), or ``None``."""
    space = getattr(env, "single_action_space", None)
    if space is None:
        space = getattr(env, "action_space", None)  # a single env, or an SB3 VecEnv
    high = getattr(space, "high", None)
    if high is None:
        return None
    high = np.asarray(high, dtype=float).reshape(-1)
    if high.shape != (2,):
        raise ValueError(f"expected a 2-dimensional action space, got high={high!r}")
    return high


def dt_from_env(env: Any) -> float:
    """The control period ``env.unwrapped.dt`` in s; for a Gymnasium vector env or an SB3
    ``VecEnv``, that of its sub-environments (see :func:`env_attribute`)."""
    try:
        dt = env_attribute(env, "dt")
    except ValueError as err:
        raise ValueError(f"{err} (the control period in s is needed)") from None
    return float(dt)


class Controller:
    """Base class: the SB3 ``predict`` plumbing shared by every baseline.

    Subclasses implement :meth:`_allocate` (fresh state for ``n`` rows), :meth:`_reset_rows`
    (fresh state for the rows of a boolean mask) and :meth:`_act`, the control law. ``_act``
    receives one :class:`~affenv.parts.observation.Observation` per Cartesian axis whose fields are
    that axis' values (floats for one environment, columns ``(n,)`` for a batch), and returns
    the force per axis in N *before* clipping; it then advances the internal state by one
    explicit-Euler step of ``dt``. Per-step signals go to ``self._diagnostics`` (name -> per-axis
    values) and are exposed as :attr:`last`.

    The controller keeps one independent internal state per batch row. The batch size is fixed
    by the first call after construction or :meth:`reset`; a call with a different batch size
    starts fresh state for every row.
    """

    #: short name used in reports and in :data:`baselines.CONTROLLERS`
    name: str = "controller"
    #: True if the law is the compiled :meth:`_act_rows` (rows of floats) instead of the
    #: per-axis :meth:`_act`
    _compiled: bool = False

    def __init__(self, dt: float = 1e-3, action_bound: ArrayLike | None = None) -> None:
        self.dt = as_positive_scalar("dt", dt)
        if action_bound is None:
            self.action_bound: FloatArray | None = None
        else:
            bound = as_gain("action_bound", action_bound)  # type: ignore[arg-type]
            if np.any(bound <= 0):
                raise ValueError(f"action_bound must be > 0, got {action_bound!r}")
            self.action_bound = bound
        self._bound = None if self.action_bound is None else tuple(self.action_bound.tolist())
        self._n: int | None = None
        self._diagnostics: dict[str, Sequence[AxisValue]] = {}

    # --- to implement --------------------------------------------------------------------
    def _allocate(self, n: int) -> None:
        """Create fresh internal state for ``n`` rows (per-axis floats if ``n == 1``)."""

    def _reset_rows(self, mask: NDArray[np.bool_]) -> None:
        """Reset the internal state of the rows where ``mask`` is True (``n > 1``)."""

    def _act(self, axes: tuple[Observation, Observation]) -> Sequence[AxisValue]:
        raise NotImplementedError

    def _check_state(self) -> None:
        """Raise if the internal state is not finite (subclasses with state override)."""

    # --- public API ----------------------------------------------------------------------
    @property
    def n_rows(self) -> int | None:
        """Batch size of the current internal state (None before the first call)."""
        return self._n

    @property
    def last(self) -> dict[str, FloatArray]:
        """Signals of the last call (for plots), name -> array of shape ``(n, 2)``."""
        return {key: v.copy() if isinstance(v, np.ndarray) else rows_of(v)
                for key, v in self._diagnostics.items()}

    def reset(self) -> None:
        """Forget all internal state; the next call starts fresh."""
        self._n = None
        self._diagnostics = {}

    def allocate_rows(self, n: int) -> None:
        """Fresh internal state for batches of ``n`` rows now (as the first call with ``n``
        rows would make it)."""
        self._allocate(int(n))
        self._n = int(n)

    def row_state(self, rows: ArrayLike) -> tuple[NDArray[np.float64], ...]:
        """Copies of the internal state of batch ``rows`` (an index array): what
        :meth:`set_row_state` puts back, here or into the rows of another controller of
        the same class and configuration (the vectorised residual env moves a row's state
        between a one-row controller and its batch). Controllers with a compiled law
        implement it."""
        raise NotImplementedError(f"{self.name} does not expose its per-row state")

    def set_row_state(self, rows: ArrayLike, state: tuple[NDArray[np.float64], ...]) -> None:
        """Give batch ``rows`` the internal state ``state`` (from :meth:`row_state`)."""
        raise NotImplementedError(f"{self.name} does not expose its per-row state")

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
        obs = observation
        if not (type(obs) is np.ndarray and obs.dtype.char in "fd"):
            obs = np.asarray(obs, dtype=np.float64)
        if obs.ndim not in (1, 2) or obs.shape[-1] != OBSERVATION_SIZE:
            raise ValueError(f"{self.name}: observation must have shape ({OBSERVATION_SIZE},) or "
                             f"(n, {OBSERVATION_SIZE}), got {obs.shape}")
        n = 1 if obs.ndim == 1 else obs.shape[0]
        if self._compiled:
            return self._predict_rows(obs, n, episode_start), state
        if n == 1:  # plain floats (float32 -> float64 is exact)
            values = (obs if obs.ndim == 1 else obs[0]).tolist()
            # float32/float64 sums of 22 finite entries overflow only past 1e307: then check.
            finite = math.isfinite(sum(values)) or bool(np.all(np.isfinite(obs)))
        else:
            cols = np.ascontiguousarray(obs.T, dtype=np.float64)  # (22, n): rows = columns
            values = cols
            finite = bool(np.isfinite(cols).all())
        if not finite:
            raise ValueError(f"{self.name}: observation contains non-finite values: {obs!r}")
        if self._n != n:
            self._allocate(n)
            self._n = n
        if episode_start is not None:
            self._reset_marked(n, episode_start)
        # One Observation per axis: its fields are that axis' values (x[j], xdot[j], ...).
        axes = (_new_observation(Observation, values[0::2]),
                _new_observation(Observation, values[1::2]))
        tau = self._act(axes)
        if n == 1:
            t0, t1 = tau
            if not (math.isfinite(t0) and math.isfinite(t1)):
                raise FloatingPointError(f"{self.name}: control law produced a non-finite force "
                                         f"{[t0, t1]!r} for observation {obs!r}")
            self._check_state()
            if self._bound is not None:
                b0, b1 = self._bound
                if not -b0 <= t0 <= b0:
                    t0 = math.copysign(b0, t0)
                if not -b1 <= t1 <= b1:
                    t1 = math.copysign(b1, t1)
            action = np.array([t0, t1] if obs.ndim == 1 else [[t0, t1]], dtype=np.float32)
            return action, state
        action = np.stack(tau, axis=-1)
        if not np.isfinite(action).all():
            raise FloatingPointError(f"{self.name}: control law produced a non-finite force "
                                     f"{action!r} for observation {obs!r}")
        self._check_state()
        if self.action_bound is not None:
            np.clip(action, -self.action_bound, self.action_bound, out=action)
        return action.astype(np.float32), state

    def _reset_marked(self, n: int, episode_start: ArrayLike) -> None:
        """Reset the rows that ``episode_start`` marks (a boolean array ``(n,)``)."""
        mask = np.asarray(episode_start, dtype=bool).reshape(-1)
        if mask.shape != (n,):
            raise ValueError(f"{self.name}: episode_start must have shape ({n},), "
                             f"got {np.shape(episode_start)}")
        if n == 1:
            if mask[0]:
                self._allocate(1)
        elif mask.any():
            self._reset_rows(mask)

    def _predict_rows(self, obs: NDArray[np.floating], n: int,
                      episode_start: ArrayLike | None) -> NDArray[np.float32]:
        """:meth:`predict` for a controller whose law is compiled (:meth:`_act_rows`).

        The observation's finiteness is checked by the compiled law, before it changes any
        state (but after the allocation or reset that ``n`` and ``episode_start`` ask for).
        """
        if self._n != n:
            self._allocate(n)
            self._n = n
        if episode_start is not None:
            mask = episode_start
            if not (type(mask) is np.ndarray and mask.dtype == np.bool_ and mask.shape == (n,)):
                mask = np.asarray(episode_start, dtype=bool).reshape(-1)
                if mask.shape != (n,):
                    raise ValueError(f"{self.name}: episode_start must have shape ({n},), "
                                     f"got {np.shape(episode_start)}")
            if (mask[0] if n == 1 else mask.any()):
                self._reset_rows(mask)
        if obs.ndim == 1:
            return self._act_rows(obs.reshape(1, -1))[0]
        return self._act_rows(obs)

    def _act_rows(self, obs: NDArray[np.floating]) -> NDArray[np.float32]:
        """The compiled law: clipped float32 forces ``(n, 2)`` for observations ``(n, 22)``,
        internal state advanced (set :attr:`_compiled` to use it instead of :meth:`_act`)."""
        raise NotImplementedError

    def __call__(self, observation: ArrayLike) -> NDArray[np.float32]:
        """Shorthand for ``predict(observation)[0]``."""
        return self.predict(observation)[0]


def all_finite(*values: Any) -> bool:
    """True if every value (float or array) is finite.

    Floats: one sum (finite unless some value is not, or the sum overflows; then each is
    checked).
    """
    if type(values[0]) is float:
        return math.isfinite(sum(values)) or all(math.isfinite(v) for v in values)
    return all(bool(np.isfinite(v).all()) for v in values)


def check_finite_state(name: str, **arrays: Any) -> None:
    """Raise :class:`FloatingPointError` naming the first non-finite state array."""
    for key, arr in arrays.items():
        if not np.all(np.isfinite(arr)):
            raise FloatingPointError(
                f"{name}: internal state `{key}` became non-finite (the closed loop diverged; "
                f"try a smaller dt, smaller adaptation gain or check the observation scale)"
            )
