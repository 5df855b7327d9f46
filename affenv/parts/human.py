"""A simulated human who pushes the end-effector: force profiles drawn from a seed.

Three kinds of interaction, each a force (N, base frame) applied *to* the end-effector:

- :class:`Push`: a short half-sine impulse (a tap or shove).
- :class:`SustainedForce`: a ramp up, a hold and a ramp down (a sustained push or pull).
- :class:`Tremor`: a sinusoid in the physiological tremor band with a smooth envelope.

:func:`sample_human_profile` draws a :class:`HumanProfile` (a sum of such events) from a
numpy ``Generator``, so the environment's seed fixes the episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from affenv.util.validation import check_number

Vec2 = tuple[float, float]

HUMAN_EVENT_KINDS = ("push", "sustained", "tremor")


@dataclass(frozen=True)
class Push:
    """Half-sine force pulse of peak ``amplitude`` (N) starting at ``start`` (s)."""

    start: float
    duration: float
    amplitude: Vec2

    def __call__(self, t: float) -> Vec2:
        s = t - self.start
        if s < 0.0 or s > self.duration:
            return 0.0, 0.0
        k = math.sin(math.pi * s / self.duration)
        return self.amplitude[0] * k, self.amplitude[1] * k


@dataclass(frozen=True)
class SustainedForce:
    """Force ramped up over ``ramp`` s, held for ``hold`` s, ramped down over ``ramp`` s."""

    start: float
    ramp: float
    hold: float
    amplitude: Vec2

    def __call__(self, t: float) -> Vec2:
        s = t - self.start
        total = 2 * self.ramp + self.hold
        if s < 0.0 or s > total:
            return 0.0, 0.0
        if s < self.ramp:
            k = s / self.ramp
        elif s < self.ramp + self.hold:
            k = 1.0
        else:
            k = (total - s) / self.ramp
        # Smoothstep keeps the force's derivative continuous at the corners.
        k = k * k * (3.0 - 2.0 * k)
        return self.amplitude[0] * k, self.amplitude[1] * k


@dataclass(frozen=True)
class Tremor:
    """Sinusoid of ``frequency`` (Hz) and peak ``amplitude`` (N) under a sine envelope."""

    start: float
    duration: float
    frequency: float
    amplitude: Vec2

    def __call__(self, t: float) -> Vec2:
        s = t - self.start
        if s < 0.0 or s > self.duration:
            return 0.0, 0.0
        k = math.sin(math.pi * s / self.duration) * math.sin(2 * math.pi * self.frequency * s)
        return self.amplitude[0] * k, self.amplitude[1] * k


@dataclass(frozen=True)
class HumanProfile:
    """The sum of a few interaction events; ``profile(t)`` is the force at ``t`` (N)."""

    events: tuple[Push | SustainedForce | Tremor, ...] = ()

    def __call__(self, t: float) -> Vec2:
        fx = fy = 0.0
        for event in self.events:
            ex, ey = event(t)
            fx += ex
            fy += ey
        return fx, fy


def _direction(rng: np.random.Generator) -> Vec2:
    angle = rng.uniform(-math.pi, math.pi)
    return math.cos(angle), math.sin(angle)


def sample_human_profile(
    rng: np.random.Generator,
    duration: float,
    force_scale: float = 1.0,
    kinds: tuple[str, ...] = HUMAN_EVENT_KINDS,
    n_events: tuple[int, int] = (1, 3),
) -> HumanProfile:
    """Draw a profile of ``n_events`` events (inclusive range) within ``duration`` s.

    Peak forces before ``force_scale``: push 10-40 N over 0.1-0.4 s, sustained 5-20 N for
    1-3 s, tremor 1-5 N at 4-12 Hz over 1-3 s. Events start after 1 s, so the start of an
    episode is free of interaction.
    """
    unknown = set(kinds) - set(HUMAN_EVENT_KINDS)
    if not kinds or unknown:
        raise ValueError(f"human_events must be a non-empty subset of {HUMAN_EVENT_KINDS}, "
                         f"got {kinds!r}")
    check_number("human_force_scale", force_scale, nonnegative=True)
    lo, hi = n_events
    count = int(rng.integers(lo, hi + 1))
    events: list[Push | SustainedForce | Tremor] = []
    latest_start = max(1.0, duration - 1.0)
    for _ in range(count):
        kind = kinds[int(rng.integers(len(kinds)))]
        start = float(rng.uniform(1.0, latest_start))
        dx, dy = _direction(rng)
        if kind == "push":
            peak = force_scale * rng.uniform(10.0, 40.0)
            events.append(Push(start, float(rng.uniform(0.1, 0.4)), (peak * dx, peak * dy)))
        elif kind == "sustained":
            peak = force_scale * rng.uniform(5.0, 20.0)
            events.append(SustainedForce(start, float(rng.uniform(0.2, 0.5)),
                                         float(rng.uniform(1.0, 3.0)), (peak * dx, peak * dy)))
        else:
            peak = force_scale * rng.uniform(1.0, 5.0)
            events.append(Tremor(start, float(rng.uniform(1.0, 3.0)),
                                 float(rng.uniform(4.0, 12.0)), (peak * dx, peak * dy)))
    return HumanProfile(tuple(events))
