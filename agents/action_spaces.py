"""The residual env's action spaces, one small class each: what an agent action means, the
correction it adds to the base command at every physics step, and what the effort terms of
the reward charge.

An action space turns a (validated, clipped) action ``a in [-1, 1]^size`` (or a batch of
them, shape ``(n, size)``: the vectorised residual env's; every operation is elementwise,
so a row of a batch gets the numbers a single action gets) into an
:class:`AgentStep` with :meth:`ActionSpace.begin`; the residual env then asks that step for
the correction of each of its physics steps (:meth:`AgentStep.correction`, N, base frame,
added to the base command before the actuator bound) and, at the end of the agent step, for
the correction in units of its bound that the effort terms charge (:meth:`AgentStep.effort`)
and for what ``info`` reports (:meth:`AgentStep.info`).

- :class:`ForceResidual` (``residual="force"``): a force held for the agent step.
- :class:`ImpedanceGains` (``residual="impedance"``, in the spirit of VICES,
  Martin-Martin et al. 2019): the gains of a feedback correction evaluated at every
  physics step.
- :class:`ForceOnConstantGains` (``residual="force"`` with ``constant_correction=``): a
  held force on top of a fixed-gain correction, whose zero action is that correction.
- :class:`NoCorrection` (``base_only=True``): nothing, whatever the action.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from affenv.parts.observation import FIELD_SLICES
from affenv.util.validation import check_number, check_pair

_X, _X_R = FIELD_SLICES["x"], FIELD_SLICES["x_r"]
_XDOT, _XDOT_R = FIELD_SLICES["xdot"], FIELD_SLICES["xdot_r"]


@dataclass(frozen=True)
class ImpedanceCorrection:
    """The gains of a feedback correction around a centre: ``a in [-1, 1]^6`` -> per-axis
    gains (the :class:`ImpedanceGains` action; only the centre for
    :class:`ForceOnConstantGains`).

    ``a[0:2]`` set ``K_p = max(kp + kp_span a, 0)`` (N/m, x and y), ``a[2:4]`` set
    ``K_d = max(kd + kd_span a, 0)`` (N s/m), ``a[4:6]`` set ``f_ff = feedforward +
    feedforward_span a`` (N). The zero action is the centre: by default ``K_p = 1000``,
    ``K_d = 50``, ``f_ff = 0`` (the constant correction measured in ``docs/residual.md``);
    the recommended agent is centred on the tuned constant gains
    (:mod:`agents.constant_gain`), so that its zero action is that reference. The
    correction ``K_p (x_r - x) + K_d (xdot_r - xdot) + f_ff`` is clipped to
    ``+-correction_bound`` N per axis.

    Gains are not rate-limited: they are held for an agent period and the correction is a
    continuous function of the state, so a gain step changes the force by at most
    ``correction_bound``, the same as a force-residual step.
    """

    kp: tuple[float, float] = (1000.0, 1000.0)
    kd: tuple[float, float] = (50.0, 50.0)
    feedforward: tuple[float, float] = (0.0, 0.0)
    kp_span: float = 1000.0
    kd_span: float = 50.0
    feedforward_span: float = 10.0
    correction_bound: float = 30.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "kp", check_pair("kp", self.kp, nonnegative=True))
        object.__setattr__(self, "kd", check_pair("kd", self.kd, nonnegative=True))
        object.__setattr__(self, "feedforward",
                           check_pair("feedforward", self.feedforward, nonnegative=False))
        for name in ("kp_span", "kd_span", "feedforward_span", "correction_bound"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be >= 0 and finite, got {value!r}")
            object.__setattr__(self, name, value)

    def gains(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(K_p, K_d, f_ff)``, each of shape ``(2,)`` (``(n, 2)`` for a batch), for an
        action in ``[-1, 1]^6``."""
        kp = np.maximum(np.add(self.kp, self.kp_span * action[..., 0:2]), 0.0)
        kd = np.maximum(np.add(self.kd, self.kd_span * action[..., 2:4]), 0.0)
        return kp, kd, np.add(self.feedforward, self.feedforward_span * action[..., 4:6])


def correction_of(value: ImpedanceCorrection | dict[str, Any] | None
                  ) -> ImpedanceCorrection | None:
    """An :class:`ImpedanceCorrection` from itself, a dict of its fields or ``None``."""
    return ImpedanceCorrection(**value) if isinstance(value, dict) else value


class AgentStep(ABC):
    """What one agent action sets for the physics steps of its agent step."""

    def __init__(self, shape: tuple[int, ...]) -> None:
        #: the sum of the feedback corrections applied so far (N; zero without feedback),
        #: shape ``(2,)`` or ``(n, 2)``
        self.correction_sum = np.zeros(shape)

    @abstractmethod
    def correction(self, inner_obs: np.ndarray, active: np.ndarray | None = None
                   ) -> np.ndarray:
        """The correction (N, base frame) added to the base command at this physics step,
        from the inner env's current observation (float64, :mod:`affenv.parts.observation`);
        for a batch, only the ``active`` rows (bool ``(n,)``; all if ``None``) count it in
        :attr:`correction_sum`."""

    @abstractmethod
    def effort(self, n: Any) -> np.ndarray:
        """The applied correction in units of its bound after ``n`` physics steps (an int,
        or ``(n, 1)`` per row of a batch), what the reward's effort terms charge
        (``residual_weight |c|^2 + change_weight |c - c_prev|^2``)."""

    def info(self, n: Any, last: np.ndarray) -> dict[str, Any]:
        """What the agent step's ``info`` reports: ``residual``, the correction (N) of the
        step (``last``: that of its last physics step), and any further entries."""
        return {"residual": last}


class _HeldForce(AgentStep):
    def __init__(self, force: np.ndarray, effort: np.ndarray) -> None:
        super().__init__(force.shape)
        self.force, self._effort = force, effort

    def correction(self, inner_obs: np.ndarray, active: np.ndarray | None = None
                   ) -> np.ndarray:
        return self.force

    def effort(self, n: Any) -> np.ndarray:
        return self._effort


class _Feedback(AgentStep):
    """``clip(K_p (x_r - x) + K_d (xdot_r - xdot) + f_ff, +-bound)`` at every physics step,
    plus a held ``learned_force`` (N) if given."""

    def __init__(self, gains: tuple[np.ndarray, np.ndarray, np.ndarray], bound: float,
                 learned_force: np.ndarray | None = None,
                 action: np.ndarray | None = None) -> None:
        super().__init__(gains[0].shape)
        self.kp, self.kd, self.feedforward = gains
        self.bound = bound
        self.learned_force = learned_force
        self.action = action

    def correction(self, inner_obs: np.ndarray, active: np.ndarray | None = None
                   ) -> np.ndarray:
        o = inner_obs
        force = (self.kp * (o[..., _X_R] - o[..., _X])
                 + self.kd * (o[..., _XDOT_R] - o[..., _XDOT]) + self.feedforward)
        np.clip(force, -self.bound, self.bound, out=force)
        if active is None:
            self.correction_sum += force
        else:
            self.correction_sum[active] += force[active]
        return force if self.learned_force is None else force + self.learned_force

    def effort(self, n: Any) -> np.ndarray:
        feedback = self.correction_sum / (n * max(self.bound, 1e-12))
        if self.learned_force is None:
            return feedback
        # both parts charged as their own spaces charge them, so that the zero action costs
        # exactly what the constant-gain reference costs in the impedance space
        return np.concatenate([feedback, self.action], axis=-1)

    def info(self, n: Any, last: np.ndarray) -> dict[str, Any]:
        if self.learned_force is not None:
            return {"residual": self.correction_sum / n + self.learned_force}
        return {"residual": self.correction_sum / n, "kp": self.kp, "kd": self.kd,
                "feedforward": self.feedforward}


class ActionSpace(ABC):
    """One action space of the residual env (see the module)."""

    #: the action's length: the agent acts in ``Box(-1, 1, (size,), float32)``
    size: int = 2
    #: the length of :meth:`AgentStep.effort`
    effort_size: int = 2
    #: whether the training reward's pull towards the zero action (``deviation_weight
    #: |a|^2``) applies
    pulls_to_centre: bool = False

    @abstractmethod
    def begin(self, action: np.ndarray) -> AgentStep:
        """The agent step of ``action`` (validated and clipped to ``[-1, 1]``)."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class NoCorrection(ActionSpace):
    """No correction whatever the action (``base_only``: the base alone, scored in the very
    same env); keeps the action length of the space it replaces."""

    def __init__(self, size: int = 2) -> None:
        self.size = int(size)

    def begin(self, action: np.ndarray) -> AgentStep:
        zeros = np.zeros((*action.shape[:-1], 2))
        return _HeldForce(zeros, zeros.copy())


class ForceResidual(ActionSpace):
    """``a in [-1, 1]^2`` -> the force ``bound * a`` (N) added to the base command and held
    for the agent step; the effort terms charge ``a``."""

    def __init__(self, bound: float) -> None:
        self.bound = check_number("residual bound", bound, positive=True, unit="N")

    def begin(self, action: np.ndarray) -> AgentStep:
        return _HeldForce(action * self.bound, action)

    def __repr__(self) -> str:
        return f"ForceResidual(bound={self.bound})"


class ImpedanceGains(ActionSpace):
    """``a in [-1, 1]^6`` -> the gains of an :class:`ImpedanceCorrection`, held for the
    agent step while the correction is evaluated at every physics step; the effort terms
    charge the mean correction over the agent step / ``correction_bound``, and ``info``
    reports the gains (``kp``, ``kd``, ``feedforward``)."""

    size = 6
    pulls_to_centre = True

    def __init__(self, correction: ImpedanceCorrection) -> None:
        self.correction = correction

    def begin(self, action: np.ndarray) -> AgentStep:
        return _Feedback(self.correction.gains(action), self.correction.correction_bound)

    def __repr__(self) -> str:
        return f"ImpedanceGains({self.correction})"


class ForceOnConstantGains(ActionSpace):
    """``a in [-1, 1]^2`` -> a held force ``bound * a`` (N) on top of the centre gains of
    ``correction`` evaluated at every physics step: its zero action is that constant-gain
    correction, bit for bit. The effort terms charge both parts as their own spaces do (the
    mean feedback correction / its bound, then ``a``)."""

    effort_size = 4

    def __init__(self, correction: ImpedanceCorrection, bound: float) -> None:
        self.correction = correction
        self.bound = check_number("residual bound", bound, positive=True, unit="N")

    def begin(self, action: np.ndarray) -> AgentStep:
        gains = self.correction.gains(np.zeros((*action.shape[:-1], 6)))
        return _Feedback(gains, self.correction.correction_bound,
                         learned_force=action * self.bound, action=action)

    def __repr__(self) -> str:
        return f"ForceOnConstantGains({self.correction}, bound={self.bound})"
