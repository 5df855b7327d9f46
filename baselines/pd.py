"""The paper's PD baseline (Section V, A): ``tau = -K1 z1 - K2 z2``.

``z1 = x - x_r`` (m), ``z2 = xdot - xdot_r`` (m/s); ``K1 = diag(800, 800)`` N/m and
``K2 = diag(200, 200)`` N s/m. Taken literally: no gravity compensation, no contact-force
feed-forward, so the arm sags under gravity by about ``|G| / K1`` (a few cm).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from numpy.typing import ArrayLike

from affenv.observation import Observation
from baselines.common import (
    AxisValue,
    Controller,
    Gain,
    action_bound_from_env,
    as_gain,
    dt_from_env,
)


@dataclass(frozen=True)
class PDConfig:
    """Gains of the PD law. ``k1``: stiffness in N/m; ``k2``: damping in N s/m (per axis)."""

    k1: Gain = 800.0
    k2: Gain = 200.0


class PD(Controller):
    """Stateless PD tracking of the impedance reference ``x_r``."""

    name = "PD"

    def __init__(self, config: PDConfig | None = None, dt: float = 1e-3,
                 action_bound: ArrayLike | None = None) -> None:
        super().__init__(dt, action_bound)
        self.config = config or PDConfig()
        self.k1 = as_gain("k1", self.config.k1)
        self.k2 = as_gain("k2", self.config.k2)
        self._gains = tuple(zip(self.k1.tolist(), self.k2.tolist(), strict=True))  # per axis

    @classmethod
    def from_env(cls, env: Any, config: PDConfig | None = None) -> PD:
        """Controller with ``dt`` and the force bound of ``env``."""
        return cls(config, dt=dt_from_env(env), action_bound=action_bound_from_env(env))

    def _act(self, axes: tuple[Observation, Observation]) -> list[AxisValue]:
        return [-k1 * (a.x - a.x_r) - k2 * (a.xdot - a.xdot_r)
                for a, (k1, k2) in zip(axes, self._gains, strict=True)]
