"""Uncertainty and disturbance scenarios: typed, seeded, graded.

A :class:`Scenario` is one exact set of perturbations of the plant, the sensors, the
actuators and the contact. A preset (``nominal``, ``easy``, ``medium``, ``hard``) is a
:class:`ScenarioDistribution`: ranges from which :meth:`ScenarioDistribution.sample` draws
a scenario with the environment's ``np_random``, so the seed fixes the episode.

The split follows safe-control-gym: a scenario changes the *plant's truth*
(``env.unwrapped.plant_params``, the wall, what the sensors report); the nominal model a
controller may believe in stays ``env.unwrapped.arm_params``.

Usage::

    gym.make("affenv/ArmWall-v0", scenario="hard")            # drawn at every reset
    env.reset(seed=3, options={"scenario": {"payload_mass": 1.5}})  # pinned exactly
    info["scenario"]                                          # what was used, at reset
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

import numpy as np

from affenv.sim.model import ArmParameters
from affenv.util.validation import check_range

Range = tuple[float, float]


def _check(name: str, value: float, lo: float, hi: float = math.inf) -> None:
    check_range(f"scenario parameter {name}", value, lo, hi)


@dataclass(frozen=True)
class Scenario:
    """One exact scenario. Defaults are the nominal paper scenario (no perturbation).

    Plant (true parameters; controllers are not told):
        payload_mass: kg at the end-effector, [0, 5].
        link_mass_scale: multiplies both link masses, [0.5, 2].
        link_inertia_scale: multiplies both link inertias, [0.5, 2].
        joint_viscous_friction: N m s/rad at each joint, [0, 5].
        joint_coulomb_friction: N m at each joint, [0, 5].
    Sensing (Remark 3 of the paper: bounded noise):
        force_noise: N, half-width of uniform noise on each axis of tau_e, [0, 20].
        force_bias: N, constant offset of the force reading (x, y), each in [-20, 20].
        joint_position_noise: rad, half-width of uniform encoder noise, [0, 0.05].
        joint_velocity_noise: rad/s, half-width of uniform noise on joint rates, [0, 1].
        sensor_delay: s, every measurement reaches the observation this late, [0, 0.05].
    Actuation:
        torque_limit: N m per joint (None: the environment's), (0, inf).
        input_delay: s, the command is applied this late, [0, 0.05].
    Contact (wall environments):
        wall_x: m (None: the environment's); wall_stiffness: N/m, [10, 1e6];
        wall_damping: N s/m, [0, 1e4]; wall_friction: [0, 2] (None: keep).
    Human (ArmHuman):
        human_force_scale: multiplies the drawn human forces, [0, 10] (None: keep).
    """

    payload_mass: float = 0.0
    link_mass_scale: float = 1.0
    link_inertia_scale: float = 1.0
    joint_viscous_friction: float = 0.0
    joint_coulomb_friction: float = 0.0
    force_noise: float = 0.0
    force_bias: tuple[float, float] = (0.0, 0.0)
    joint_position_noise: float = 0.0
    joint_velocity_noise: float = 0.0
    sensor_delay: float = 0.0
    torque_limit: float | None = None
    input_delay: float = 0.0
    wall_x: float | None = None
    wall_stiffness: float | None = None
    wall_damping: float | None = None
    wall_friction: float | None = None
    human_force_scale: float | None = None

    def __post_init__(self) -> None:
        _check("payload_mass", self.payload_mass, 0.0, 5.0)
        _check("link_mass_scale", self.link_mass_scale, 0.5, 2.0)
        _check("link_inertia_scale", self.link_inertia_scale, 0.5, 2.0)
        _check("joint_viscous_friction", self.joint_viscous_friction, 0.0, 5.0)
        _check("joint_coulomb_friction", self.joint_coulomb_friction, 0.0, 5.0)
        _check("force_noise", self.force_noise, 0.0, 20.0)
        bias = tuple(float(b) for b in self.force_bias)
        if len(bias) != 2:
            raise ValueError(f"scenario parameter force_bias must be a pair (x, y) in N, "
                             f"got {self.force_bias!r}")
        for b in bias:
            _check("force_bias", b, -20.0, 20.0)
        object.__setattr__(self, "force_bias", bias)
        _check("joint_position_noise", self.joint_position_noise, 0.0, 0.05)
        _check("joint_velocity_noise", self.joint_velocity_noise, 0.0, 1.0)
        _check("sensor_delay", self.sensor_delay, 0.0, 0.05)
        _check("input_delay", self.input_delay, 0.0, 0.05)
        if self.torque_limit is not None:
            _check("torque_limit", self.torque_limit, 1e-9)
        if self.wall_x is not None:
            _check("wall_x", self.wall_x, -2.0, 2.0)
        if self.wall_stiffness is not None:
            _check("wall_stiffness", self.wall_stiffness, 10.0, 1e6)
        if self.wall_damping is not None:
            _check("wall_damping", self.wall_damping, 0.0, 1e4)
        if self.wall_friction is not None:
            _check("wall_friction", self.wall_friction, 0.0, 2.0)
        if self.human_force_scale is not None:
            _check("human_force_scale", self.human_force_scale, 0.0, 10.0)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> Scenario:
        """A scenario from a dict of its fields (unknown keys are an error)."""
        names = {f.name for f in fields(cls)}
        unknown = set(values) - names
        if unknown:
            raise ValueError(f"unknown scenario parameters {sorted(unknown)}; "
                             f"valid: {sorted(names)}")
        return cls(**values)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def plant(self, nominal: ArmParameters) -> ArmParameters:
        """The true arm parameters of this scenario, from the nominal ones."""
        m1, m2 = nominal.link_masses
        i1, i2 = nominal.link_inertias
        ms, js = self.link_mass_scale, self.link_inertia_scale
        b1, b2 = nominal.joint_viscous_friction
        f1, f2 = nominal.joint_coulomb_friction
        return replace(
            nominal,
            link_masses=(m1 * ms, m2 * ms),
            link_inertias=(i1 * js, i2 * js),
            payload_mass=nominal.payload_mass + self.payload_mass,
            joint_viscous_friction=(b1 + self.joint_viscous_friction,
                                    b2 + self.joint_viscous_friction),
            joint_coulomb_friction=(f1 + self.joint_coulomb_friction,
                                    f2 + self.joint_coulomb_friction),
        )


NOMINAL = Scenario()


@dataclass(frozen=True)
class ScenarioDistribution:
    """Uniform ranges (lo, hi) for each scenario parameter; ``wall_stiffness`` is drawn
    log-uniformly. A parameter with no range keeps its nominal value."""

    name: str
    payload_mass: Range = (0.0, 0.0)
    link_mass_scale: Range = (1.0, 1.0)
    link_inertia_scale: Range = (1.0, 1.0)
    joint_viscous_friction: Range = (0.0, 0.0)
    joint_coulomb_friction: Range = (0.0, 0.0)
    force_noise: Range = (0.0, 0.0)
    force_bias: Range = (0.0, 0.0)
    joint_position_noise: Range = (0.0, 0.0)
    joint_velocity_noise: Range = (0.0, 0.0)
    sensor_delay: Range = (0.0, 0.0)
    torque_limit: Range | None = None
    input_delay: Range = (0.0, 0.0)
    wall_x_offset: Range = (0.0, 0.0)
    wall_stiffness: Range | None = None
    wall_damping: Range | None = None
    wall_friction: Range | None = None
    human_force_scale: Range | None = None

    def sample(self, rng: np.random.Generator, nominal_wall_x: float | None) -> Scenario:
        """Draw one scenario. Draws happen in a fixed order, so a seed fixes the result."""
        def u(r: Range) -> float:
            return float(rng.uniform(r[0], r[1])) if r[1] > r[0] else float(r[0])

        def u_opt(r: Range | None) -> float | None:
            return None if r is None else u(r)

        values: dict[str, Any] = {
            "payload_mass": u(self.payload_mass),
            "link_mass_scale": u(self.link_mass_scale),
            "link_inertia_scale": u(self.link_inertia_scale),
            "joint_viscous_friction": u(self.joint_viscous_friction),
            "joint_coulomb_friction": u(self.joint_coulomb_friction),
            "force_noise": u(self.force_noise),
            "force_bias": (u(self.force_bias), u(self.force_bias)),
            "joint_position_noise": u(self.joint_position_noise),
            "joint_velocity_noise": u(self.joint_velocity_noise),
            "sensor_delay": u(self.sensor_delay),
            "torque_limit": u_opt(self.torque_limit),
            "input_delay": u(self.input_delay),
            "wall_damping": u_opt(self.wall_damping),
            "wall_friction": u_opt(self.wall_friction),
            "human_force_scale": u_opt(self.human_force_scale),
        }
        offset = u(self.wall_x_offset)
        values["wall_x"] = None if nominal_wall_x is None or self.wall_x_offset == (0.0, 0.0) \
            else nominal_wall_x + offset
        if self.wall_stiffness is not None:
            # the C library's log and exp, not numpy's: numpy's float64 exp runs its own SIMD
            # code on AVX-512 CPUs, 1 ulp off for about 3 % of these draws, which moved the
            # pinned scenarios (tests/data/pinned_scenarios.json) on such a machine
            lo, hi = math.log(self.wall_stiffness[0]), math.log(self.wall_stiffness[1])
            values["wall_stiffness"] = math.exp(rng.uniform(lo, hi))
        return Scenario(**values)


PRESETS: dict[str, ScenarioDistribution] = {
    "nominal": ScenarioDistribution("nominal"),
    "easy": ScenarioDistribution(
        "easy", payload_mass=(0.0, 0.25), link_mass_scale=(0.95, 1.05),
        link_inertia_scale=(0.95, 1.05), joint_viscous_friction=(0.0, 0.05),
        force_noise=(0.0, 0.2), force_bias=(-0.2, 0.2), joint_position_noise=(0.0, 1e-4),
        joint_velocity_noise=(0.0, 1e-3), wall_x_offset=(-0.02, 0.02),
        wall_stiffness=(3e3, 8e3), wall_damping=(30.0, 70.0), wall_friction=(0.0, 0.05),
        human_force_scale=(0.8, 1.2)),
    "medium": ScenarioDistribution(
        "medium", payload_mass=(0.0, 0.75), link_mass_scale=(0.9, 1.1),
        link_inertia_scale=(0.9, 1.1), joint_viscous_friction=(0.0, 0.2),
        joint_coulomb_friction=(0.0, 0.2), force_noise=(0.0, 0.5), force_bias=(-0.5, 0.5),
        joint_position_noise=(0.0, 5e-4), joint_velocity_noise=(0.0, 5e-3),
        sensor_delay=(0.0, 0.002), torque_limit=(150.0, 400.0), input_delay=(0.0, 0.002),
        wall_x_offset=(-0.04, 0.04), wall_stiffness=(2e3, 2e4), wall_damping=(20.0, 100.0),
        wall_friction=(0.0, 0.15), human_force_scale=(0.6, 1.6)),
    "hard": ScenarioDistribution(
        "hard", payload_mass=(0.0, 2.0), link_mass_scale=(0.8, 1.2),
        link_inertia_scale=(0.8, 1.2), joint_viscous_friction=(0.0, 0.5),
        joint_coulomb_friction=(0.0, 0.5), force_noise=(0.0, 1.0), force_bias=(-1.0, 1.0),
        joint_position_noise=(0.0, 1e-3), joint_velocity_noise=(0.0, 1e-2),
        sensor_delay=(0.0, 0.005), torque_limit=(80.0, 200.0), input_delay=(0.0, 0.005),
        wall_x_offset=(-0.06, 0.06), wall_stiffness=(1e3, 5e4), wall_damping=(10.0, 200.0),
        wall_friction=(0.0, 0.3), human_force_scale=(0.5, 2.0)),
}


@dataclass(frozen=True)
class ScenarioMixture:
    """A distribution that first picks one of ``components`` uniformly, then draws from it
    (both from the environment's ``np_random``)."""

    name: str
    components: tuple[ScenarioDistribution, ...]

    def sample(self, rng: np.random.Generator, nominal_wall_x: float | None) -> Scenario:
        """Draw one scenario: the component first, then its parameters."""
        component = self.components[int(rng.integers(len(self.components)))]
        return component.sample(rng, nominal_wall_x)


#: The training distribution of the residual agents (``scenario="train"``): each reset picks
#: ``easy``, ``medium`` or ``hard`` with equal chance and draws from it, so a policy trained
#: on it meets every graded preset. Training and held-out evaluation are separated by their
#: reset seeds (``agents.evaluation``), not by the distribution.
TRAINING = ScenarioMixture("train", (PRESETS["easy"], PRESETS["medium"], PRESETS["hard"]))
#: every named distribution that ``scenario=`` accepts: the presets and ``"train"``
DISTRIBUTIONS: dict[str, ScenarioDistribution | ScenarioMixture] = {**PRESETS, "train": TRAINING}


def make_distribution(spec: str | Sequence[str] | ScenarioDistribution | ScenarioMixture
                      | None) -> ScenarioDistribution | ScenarioMixture:
    """A named distribution (:data:`DISTRIBUTIONS`), a ready one, ``None`` for the nominal
    one, or a sequence of preset names: the :class:`ScenarioMixture` that picks one of them
    uniformly at every reset (repeat a name to weight it: ``["easy", "medium", "hard",
    "hard"]`` draws ``hard`` half of the time)."""
    if spec is None:
        return PRESETS["nominal"]
    if isinstance(spec, (ScenarioDistribution, ScenarioMixture)):
        return spec
    if isinstance(spec, (list, tuple)):
        if not spec or any(not isinstance(n, str) or n not in PRESETS for n in spec):
            raise ValueError(f"scenario: a mixture is a non-empty sequence of preset names "
                             f"of {sorted(PRESETS)} (repeat one to weight it), got {spec!r}")
        return ScenarioMixture(",".join(spec), tuple(PRESETS[n] for n in spec))
    try:
        return DISTRIBUTIONS[spec]
    except (KeyError, TypeError):
        raise ValueError(f"scenario must be one of {sorted(DISTRIBUTIONS)}, a list of preset "
                         f"names (a mixture), a ScenarioDistribution or None, got "
                         f"{spec!r}") from None
