"""Desired end-effector trajectories ``x_d(t)`` (m, base frame).

A trajectory is any object with ``__call__(t) -> (x_d, xdot_d, xddot_d)``, three float
2-tuples in m, m/s and m/s^2. :func:`make_trajectory` builds one from a name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

Vec2 = tuple[float, float]


def circle_state(center_x: float, center_y: float, radius: float, rate: float,
                 t: float) -> tuple[float, float, float, float, float, float]:
    """:class:`Circle`'s ``x, y, xdot, ydot, xddot, yddot`` at ``t`` (s), in plain floats:
    the one formula, which the batched vector env compiles (:mod:`affenv.envs.batched`)."""
    w, r = rate, radius
    c, s = math.cos(w * t), math.sin(w * t)
    return (center_x - r * c, center_y + r * s, r * w * s, r * w * c, r * w * w * c,
            -r * w * w * s)


def figure_eight_state(center_x: float, center_y: float, amplitude_x: float,
                       amplitude_y: float, rate: float,
                       t: float) -> tuple[float, float, float, float, float, float]:
    """:class:`FigureEight`'s ``x, y, xdot, ydot, xddot, yddot`` at ``t`` (s), as
    :func:`circle_state`."""
    w, ax, ay = rate, amplitude_x, amplitude_y
    s, c = math.sin(w * t), math.cos(w * t)
    s2, c2 = math.sin(2 * w * t), math.cos(2 * w * t)
    # y = ay sin cos = ay/2 sin(2wt)
    return (center_x + ax * s, center_y + 0.5 * ay * s2, ax * w * c, ay * w * c2,
            -ax * w * w * s, -2 * ay * w * w * s2)


@runtime_checkable
class Trajectory(Protocol):
    """A desired trajectory: position, velocity and acceleration at time ``t`` (s)."""

    def __call__(self, t: float) -> tuple[Vec2, Vec2, Vec2]: ...


def _check_finite(name: str, *values: float) -> None:
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be finite, got {values}")


@dataclass(frozen=True)
class Circle:
    """The paper's circle ``x_d = (cx - r cos(w t), cy + r sin(w t))``.

    Defaults: centre (0.7, 0.7) m, radius 0.2 m, angular rate 1 rad/s.
    """

    center: Vec2 = (0.7, 0.7)
    radius: float = 0.2
    angular_rate: float = 1.0

    def __post_init__(self) -> None:
        _check_finite("Circle.center", *self.center)
        if not (math.isfinite(self.radius) and self.radius >= 0):
            raise ValueError(f"Circle.radius must be >= 0 m, got {self.radius}")
        _check_finite("Circle.angular_rate", self.angular_rate)

    def __call__(self, t: float) -> tuple[Vec2, Vec2, Vec2]:
        x, y, vx, vy, ax, ay = circle_state(self.center[0], self.center[1], self.radius,
                                            self.angular_rate, t)
        return (x, y), (vx, vy), (ax, ay)


@dataclass(frozen=True)
class FigureEight:
    """A lemniscate of Gerono: ``x = cx + ax sin(w t)``, ``y = cy + ay sin(w t) cos(w t)``.

    Defaults: centre (0.6, 0.8) m, half-widths (0.25, 0.2) m, rate 0.8 rad/s; the right
    lobe reaches x = 0.85 m, past the default wall at 0.8 m.
    """

    center: Vec2 = (0.6, 0.8)
    amplitude: Vec2 = (0.25, 0.2)
    angular_rate: float = 0.8

    def __post_init__(self) -> None:
        _check_finite("FigureEight.center", *self.center)
        _check_finite("FigureEight.amplitude", *self.amplitude)
        _check_finite("FigureEight.angular_rate", self.angular_rate)

    def __call__(self, t: float) -> tuple[Vec2, Vec2, Vec2]:
        x, y, vx, vy, ax, ay = figure_eight_state(self.center[0], self.center[1],
                                                  self.amplitude[0], self.amplitude[1],
                                                  self.angular_rate, t)
        return (x, y), (vx, vy), (ax, ay)


@dataclass(frozen=True)
class FixedPoint:
    """A set-point held still: ``x_d = point``; defaults to the paper's start (0.4, 1.0) m."""

    point: Vec2 = (0.4, 1.0)

    def __post_init__(self) -> None:
        _check_finite("FixedPoint.point", *self.point)

    def __call__(self, t: float) -> tuple[Vec2, Vec2, Vec2]:
        return (self.point[0], self.point[1]), (0.0, 0.0), (0.0, 0.0)


TRAJECTORIES: dict[str, type] = {
    "circle": Circle,
    "figure_eight": FigureEight,
    "fixed_point": FixedPoint,
}


def make_trajectory(spec: str | Trajectory) -> Trajectory:
    """A trajectory from its name (``"circle"``, ``"figure_eight"``, ``"fixed_point"``)
    or a ready trajectory object, returned as is."""
    if isinstance(spec, str):
        try:
            return TRAJECTORIES[spec]()
        except KeyError:
            raise ValueError(
                f"trajectory must be one of {sorted(TRAJECTORIES)} or a callable "
                f"t -> (x_d, xdot_d, xddot_d), got {spec!r}"
            ) from None
    if not callable(spec):
        raise ValueError(f"trajectory must be a name or a callable, got {spec!r}")
    return spec
