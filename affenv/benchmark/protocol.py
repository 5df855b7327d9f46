"""The benchmark protocol: tasks, presets, seeds, the episode cost and the per-episode record.

A :class:`Protocol` is frozen: every number it produces for a given method, task, preset and
seed is pinned by ``tests/test_protocol.py``; a change that must move one is a new version.

**v1** (:data:`V1`):

- tasks ``affenv/ArmWall-v0`` (the default compliant wall at 0.8 m) and
  ``affenv/ArmHuman-v0``, 10 s episodes at ``dt = 1 ms``;
- presets ``nominal`` (deterministic: one episode, seed 10000), ``easy``, ``medium``,
  ``hard`` and ``train`` (the residual agents' training mixture), each on the held-out reset
  seeds 10000-10099 (training uses seeds below 10000): 802 episodes per method;
- **the cost of an episode** (:func:`episode_cost`), computed from its physics-rate trace,
  whatever the method's action or rate::

      J = ( sum_k c_k + P * (N - n) ) / N,
      c_k = |x_k - x_r,k|^2 / (0.02 m)^2 + in_contact_k * |r_k|^2 / (40 N)^2,

  over the physics steps ``k = 1 .. n`` that the episode completed (``N = 10,000`` for a
  full 10 s episode); ``r`` is the impedance residual ``M_d (xdd_d - xdd) + B_d (xd_d - xd) +
  K_d (x_d - x) - tau_e`` (N) with the backward-difference acceleration
  (:func:`affenv.benchmark.metrics.impedance_residual`), charged in contact only; ``P = 100`` per
  physics step a failed episode did not complete (the step that failed included). A
  tracking error of 2 cm, or an impedance residual of 40 N in contact, each cost 1 per step.
  These are the tracking and force terms of the residual environment's evaluation cost
  (``info["cost"]``, the same scales and weight), without its correction-effort term: with a
  zero correction and no failure, the two agree (tested).

**v2** (:data:`V2`, the default; ``docs/protocol.md`` has the measurements behind each
choice): the same tasks, presets, seeds, episodes, scales and per-step cost as v1, and

- **the start on the trajectory**: at rest at ``x_d(0) = (0.5, 0.7)`` m, perturbed by a
  seeded uniform offset of at most 5 mm per axis (v1 starts 32 cm away, and its cost was
  mostly that reach);
- **actuation**: 200 N m per joint unless the preset draws its own limit (v1: 1,000 N m);
- **a resolution floor**: ``J_v2 = J + (1 mm / 2 cm)^2 = J + 0.0025``, so that tracking
  differences below 1 mm rms are not ranked (the log ratios of two near-perfect methods
  would otherwise rank numerical noise);
- **the start-up is not charged**: the steps of the first 0.5 s (the controller's own
  start-up transient: on the trajectory it still cost AFFTCFIC up to 35 % of its episode)
  are reported as ``cost_startup`` beside the cost; ``J = (sum_{k dt > 0.5 s} c_k
  + P (N - n)) / N + floor``;
- **components** that add up to the cost (:data:`COMPONENTS`): ``impact`` (tracking and
  force in the 100 ms from each contact onset), ``contact`` (tracking and force in the rest
  of contact), ``free`` (tracking elsewhere), ``failure`` (the failure charge) and
  ``resolution`` (the floor);
- **safety**: the time with the contact force ``|tau_e|`` above 100 N, per episode (the
  start-up included);
- **the top of the headline**: ``Oracle-true-plant`` (computed torque on the episode's true
  plant), not the nominal-model ``Oracle``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from affenv.benchmark.metrics import count_impacts, episode_metrics, trace_step_costs
from affenv.envs.rollout import Rollout
from affenv.parts.impedance import TargetImpedance


@dataclass(frozen=True)
class Protocol:
    """A frozen benchmark definition (see the module docstring for v1's and v2's values).

    Attributes:
        version: the name every output carries (``"v1"``, ``"v2"``).
        tasks: environment IDs the methods are scored on.
        presets: scenario presets (``affenv.parts.scenarios.DISTRIBUTIONS``).
        seeds: held-out reset seeds of every preset but the deterministic ones.
        deterministic_presets: presets scored on their first seed only.
        duration: episode length in s; ``dt``: physics step in s.
        error_scale: m, ``force_scale``: N, ``force_weight``: the cost's scales and weight.
        failure_cost: cost per physics step that a failed episode did not complete.
    """

    version: str
    tasks: tuple[str, ...]
    presets: tuple[str, ...]
    seeds: tuple[int, ...]
    deterministic_presets: tuple[str, ...]
    duration: float
    dt: float
    error_scale: float
    force_scale: float
    force_weight: float
    failure_cost: float
    #: the reference of every comparison (0 on the headline) and the top of its scale (100)
    base: str = "AFFTCFIC"
    top: str = "Oracle"
    #: the task env's start (m; None: its default, (0.4, 1.0)), the half-width (m) of a
    #: seeded uniform perturbation of it, and the actuator limit per joint (N m; None: the
    #: env's default, 1000 N m; a preset that draws a torque limit uses its own)
    start_position: tuple[float, float] | None = None
    start_noise: float = 0.0
    torque_limit: float | None = None
    #: m: the tracking resolution; every episode's cost includes the floor
    #: (resolution / error_scale)^2, so that differences below it are not ranked
    resolution: float = 0.0
    #: s: the start-up (its steps are reported as ``startup``, not charged; 0: no
    #: components) and the time after each contact onset that is ``impact``
    startup_window: float = 0.0
    impact_window: float = 0.0
    #: N: the safety limit on the contact force ``|tau_e|``
    force_limit: float = math.inf

    @property
    def has_components(self) -> bool:
        """Whether the records carry the cost's components (v2 on)."""
        return self.startup_window > 0

    @property
    def cost_floor(self) -> float:
        """The resolution floor every episode's cost includes."""
        return (self.resolution / self.error_scale) ** 2

    @property
    def physics_steps(self) -> int:
        """``N``: the physics steps of a full episode."""
        return round(self.duration / self.dt)

    def seeds_of(self, preset: str) -> tuple[int, ...]:
        """The reset seeds a preset is scored on."""
        return self.seeds[:1] if preset in self.deterministic_presets else self.seeds

    def episodes(self, tasks: tuple[str, ...] | None = None,
                 presets: tuple[str, ...] | None = None,
                 seeds: tuple[int, ...] | None = None) -> list[tuple[str, str, int]]:
        """``(task, preset, seed)`` of every episode, or of a subset (``seeds``: a subset of
        :attr:`seeds`; a deterministic preset keeps its one seed)."""
        out = []
        for task in tasks or self.tasks:
            for preset in presets or self.presets:
                chosen = self.seeds_of(preset)
                if seeds is not None and preset not in self.deterministic_presets:
                    chosen = tuple(s for s in chosen if s in set(seeds))
                out += [(task, preset, seed) for seed in chosen]
        return out

    def env_kwargs(self, preset: str) -> dict[str, Any]:
        """The task environment's kwargs for ``preset`` (every other kwarg at its default)."""
        kwargs: dict[str, Any] = {"scenario": preset, "duration": self.duration, "dt": self.dt}
        if self.start_position is not None:
            kwargs["start_position"] = self.start_position
        if self.start_noise > 0:
            kwargs["start_noise"] = self.start_noise
        if self.torque_limit is not None:
            kwargs["torque_limit"] = self.torque_limit
        return kwargs


V1 = Protocol(
    version="v1",
    tasks=("affenv/ArmWall-v0", "affenv/ArmHuman-v0"),
    presets=("nominal", "easy", "medium", "hard", "train"),
    seeds=tuple(range(10_000, 10_100)),
    deterministic_presets=("nominal",),
    duration=10.0,
    dt=1e-3,
    error_scale=0.02,
    force_scale=40.0,
    force_weight=1.0,
    failure_cost=100.0,
)
#: v2 is v1 with what the issue "Protocol v2" found wrong changed (the module docstring)
V2 = replace(
    V1,
    version="v2",
    top="Oracle-true-plant",
    start_position=(0.5, 0.7),
    start_noise=0.005,
    torque_limit=200.0,
    resolution=0.001,
    startup_window=0.5,
    impact_window=0.1,
    force_limit=100.0,
)

#: every protocol by version
PROTOCOLS: dict[str, Protocol] = {V1.version: V1, V2.version: V2}
#: the protocol of every command that is not told another
DEFAULT_PROTOCOL = V2.version


def get_protocol(version: str) -> Protocol:
    """The protocol ``version``, or a ``ValueError`` listing the known ones."""
    try:
        return PROTOCOLS[version]
    except KeyError:
        raise ValueError(f"unknown protocol {version!r}; known: {sorted(PROTOCOLS)}") from None


#: the components of a v2 cost, in the order of the records' ``cost_<name>`` fields; they
#: add up to the cost (the start-up, ``cost_startup``, is reported beside it, not in it)
COMPONENTS = ("free", "impact", "contact", "failure", "resolution")


@dataclass(frozen=True)
class EpisodeCost:
    """The cost of one episode and its terms (means over the ``N`` steps of a full one);
    ``components`` (protocols with components): :data:`COMPONENTS`, which add up to
    ``cost``; ``startup``: the start-up window's steps (tracking and force, not charged);
    ``time_above_force_limit``: s with ``|tau_e|`` above the protocol's limit (the whole
    episode, the start-up included)."""

    cost: float
    tracking: float
    force: float
    completed_steps: int
    components: dict[str, float] | None = None
    startup: float = math.nan
    time_above_force_limit: float = math.nan


def episode_cost(rollout: Rollout, impedance: TargetImpedance, protocol: Protocol = V1
                 ) -> EpisodeCost:
    """The protocol's cost of one episode from its physics-rate ``rollout``: the reset sample
    first, then one sample per physics step the episode **completed** (see the module
    docstring). A failed episode's trace ends before the step that failed (the task env's
    episode without its failing step, :func:`affenv.benchmark.scoring.without_failing_step`,
    or a residual env's recording, which never holds it); ``rollout.failure`` says it
    failed."""
    if not math.isclose(rollout.dt, protocol.dt, rel_tol=1e-9):
        raise ValueError(f"the protocol's cost needs a physics-rate trace (dt = {protocol.dt} "
                         f"s), got samples every {rollout.dt} s")
    track, force = trace_step_costs(rollout, impedance, protocol.error_scale,
                                    protocol.force_scale)
    completed = int(track.size)
    steps = protocol.physics_steps
    if completed > steps:
        raise ValueError(f"the trace has {completed} physics steps, more than the "
                         f"protocol's {steps}")
    components, startup, above = None, math.nan, math.nan
    if protocol.has_components:
        charged = np.arange(1, completed + 1) * protocol.dt > protocol.startup_window + 1e-12
        startup = float(np.sum((track + protocol.force_weight * force)[~charged])) / steps
        components = _components(track, protocol.force_weight * force,
                                 rollout["in_contact"][1:], charged, protocol)
        track, force = track[charged], force[charged]
        tau_e = rollout["tau_e"][1:]
        above = float(np.count_nonzero(np.hypot(tau_e[:, 0], tau_e[:, 1])
                                       > protocol.force_limit) * protocol.dt)
    tracking, force_sum = float(np.sum(track)), float(np.sum(force))
    # the step that failed is among the steps not completed
    missing = steps - completed if rollout.failure is not None else 0
    total = tracking + protocol.force_weight * force_sum + protocol.failure_cost * missing
    if components is not None:
        components["failure"] = protocol.failure_cost * missing / steps
        components["resolution"] = protocol.cost_floor
    return EpisodeCost(cost=total / steps + protocol.cost_floor, tracking=tracking / steps,
                       force=force_sum / steps, completed_steps=completed,
                       components=components, startup=startup, time_above_force_limit=above)


def _components(track: np.ndarray, force: np.ndarray, in_contact: np.ndarray,
                charged: np.ndarray, protocol: Protocol) -> dict[str, float]:
    """The charged steps' cost by phase (each a share of the episode's mean): ``impact``
    the ``impact_window`` s from each contact onset (tracking and force), ``contact`` the
    other steps in contact (tracking and force), ``free`` the other steps' tracking."""
    n = track.size
    onset = np.flatnonzero(in_contact & ~np.concatenate(([False], in_contact[:-1])))
    after_onset = np.zeros(n, dtype=bool)
    width = round(protocol.impact_window / protocol.dt)
    for first in onset:
        after_onset[first:first + width] = True
    impact = after_onset & charged
    contact = in_contact & charged & ~impact
    free = charged & ~impact & ~contact
    steps = protocol.physics_steps
    return {"free": float(np.sum(track[free])) / steps,
            "impact": float(np.sum((track + force)[impact])) / steps,
            "contact": float(np.sum((track + force)[contact])) / steps}


@dataclass(frozen=True)
class EpisodeRecord:
    """One scored episode: who, where, the protocol's cost and the familiar metrics.

    Errors are ``x - x_r`` in m after the first 2 s, forces ``|tau_e|`` in N, ``contact_time``
    in s; a failed episode has ``failure`` True, its reason in ``failure_reason`` and NaN for
    the metrics it did not reach.
    """

    protocol: str
    method: str
    task: str
    preset: str
    seed: int
    cost: float
    cost_tracking: float
    cost_force: float
    failure: bool
    failure_reason: str | None
    completed_steps: int
    rms_error_x_after_2s: float
    rms_error_y_after_2s: float
    peak_contact_force: float
    impacts: int
    contact_time: float
    #: protocols with components (v2): the cost's components (:data:`COMPONENTS`, adding up
    #: to ``cost``), the start-up's cost beside it (not charged) and the s with the contact
    #: force above the safety limit; NaN before v2
    cost_startup: float = math.nan
    cost_free: float = math.nan
    cost_impact: float = math.nan
    cost_contact: float = math.nan
    cost_failure: float = math.nan
    cost_resolution: float = math.nan
    time_above_force_limit: float = math.nan
    #: wall-clock s of the episode's predict and step calls (the only field that is not a
    #: function of the method and the episode: it measures what the protocol costs)
    wall_seconds: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> EpisodeRecord:
        """A record from :meth:`as_dict`'s output (unknown keys are an error)."""
        names = {f.name for f in fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown record fields {sorted(unknown)}; valid: {sorted(names)}")
        return cls(**values)


def score_rollout(rollout: Rollout, impedance: TargetImpedance, *, method: str, task: str,
                  preset: str, seed: int, protocol: Protocol = V1,
                  wall_seconds: float = math.nan) -> EpisodeRecord:
    """The :class:`EpisodeRecord` of a physics-rate ``rollout``."""
    cost = episode_cost(rollout, impedance, protocol)
    metrics = episode_metrics(rollout, impedance)
    contact = rollout["in_contact"]
    parts = {f"cost_{name}": value for name, value in (cost.components or {}).items()}
    return EpisodeRecord(**parts, cost_startup=cost.startup,
                         time_above_force_limit=cost.time_above_force_limit,
        protocol=protocol.version, method=method, task=task, preset=preset, seed=int(seed),
        cost=cost.cost, cost_tracking=cost.tracking, cost_force=cost.force,
        failure=rollout.failure is not None, failure_reason=rollout.failure,
        completed_steps=cost.completed_steps,
        rms_error_x_after_2s=metrics["rms_error_x_after_2s"],
        rms_error_y_after_2s=metrics["rms_error_y_after_2s"],
        peak_contact_force=metrics["peak_contact_force"],
        impacts=count_impacts(contact, rollout.dt),
        contact_time=float(np.count_nonzero(contact[1:]) * rollout.dt),
        wall_seconds=float(wall_seconds))
