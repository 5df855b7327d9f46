"""The pymunk simulator: a two-link arm, an optional wall and the end-effector force sensor.

This is the plant's truth. Controllers never read it; the environment reads it and
reports what a force sensor and joint encoders would measure.

Bodies and frames: each link is a pymunk body whose origin sits on its proximal joint and
whose local +x axis points along the link, so ``body.angle`` is the absolute link angle.
Joints are ``PivotJoint``s with ``error_bias = 0`` (the default is tuned for 60 Hz games
and lets the pivots open by millimetres at 1 kHz; see ``../shared/notes/pymunk.md``).

Contact (only the end-effector touches the wall; the links pass through it):

- ``"rigid"``: pymunk's own contact between a circle of radius ``ee_radius`` at the tip
  and a static segment placed ``ee_radius`` beyond ``wall_x``, so contact starts when the
  tip point reaches ``wall_x``. The sensor reads the contact impulse of each step
  (``arbiter.total_impulse / dt``); a rigid impact delivers its impulse in one step, so the
  reading at the impact step is of order ``m_eff v / dt``.
- ``"compliant"``: a massless penalty contact ``f = k p + d pdot`` (never pulling) on the
  penetration ``p = x_tip - wall_x``, applied to link 2 at the tip inside pymunk's step.
  Its peak force does not depend on ``dt``; a pymunk plate on a spring would add the
  plate's mass to every impact and ring (``../shared/notes/pymunk.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from affenv.sim.model import ArmParameters
from affenv.util.validation import check_number

EE_COLLISION_TYPE = 1
WALL_COLLISION_TYPE = 2
_ARM_GROUP = 1
_CAT_ARM = 0b01
_CAT_WALL = 0b10
# Separation (m) pymunk allows before pushing bodies apart; its default (0.1) is for pixels.
_COLLISION_SLOP = 1e-4
# The Body.torque property setter itself: assigning ``body.torque`` goes through pymunk's
# Python-level ``__setattr__`` hook first, which doubles the cost of the call.
_SET_TORQUE = pymunk.Body.torque.fset
# The getters of Body.angle and Body.angular_velocity, called directly: 15 % cheaper than
# the attribute lookup, which finds them through the type's descriptors every time.
_GET_ANGLE = pymunk.Body.angle.fget
_GET_ANGULAR_VELOCITY = pymunk.Body.angular_velocity.fget
# Signs of divergence: a pivot that opened by more than this (m) or joint speeds above
# this (rad/s) mean the integration has blown up.
MAX_PIVOT_GAP = 0.01
MAX_JOINT_SPEED = 200.0

#: the wall's smoothed Coulomb friction ``-mu N tanh(v / FRICTION_SLIP_SPEED)`` reaches
#: 76 % of ``mu N`` at this sliding speed (m/s)
FRICTION_SLIP_SPEED = 1e-3

# Why an episode ends early: a code (the batched record's) and its text (``info["failure"]``).
NONFINITE_JOINT_STATE, JOINT_TOO_FAST, PIVOT_OPENED = 1, 2, 3
NONFINITE_OBSERVATION, NONFINITE_REWARD = 4, 5
FAILURE_REASONS = {
    NONFINITE_JOINT_STATE: "non-finite joint state",
    JOINT_TOO_FAST: f"joint speed above {MAX_JOINT_SPEED} rad/s",
    PIVOT_OPENED: "pivot opened by {gap:.3g} m (> " + f"{MAX_PIVOT_GAP} m)",
    NONFINITE_OBSERVATION: "non-finite observation",
    NONFINITE_REWARD: "non-finite reward",
}


def rates_within_limit(dq1: float, dq2: float) -> bool:
    """Whether both joint rates (rad/s) are within ``+-MAX_JOINT_SPEED`` (False for NaN):
    the test every physics step runs, before the full :func:`joint_failure`."""
    return -MAX_JOINT_SPEED <= dq1 <= MAX_JOINT_SPEED and -MAX_JOINT_SPEED <= dq2 <= MAX_JOINT_SPEED


def joint_failure(q1: float, q2: float, dq1: float, dq2: float) -> int:
    """The failure code of a joint state (rad, rad/s), 0 if it is sound: not finite, or a
    joint faster than :data:`MAX_JOINT_SPEED`. The single env calls it as it is; the batched
    vector env compiles it."""
    if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(dq1)
            and math.isfinite(dq2)):
        return NONFINITE_JOINT_STATE
    if max(abs(dq1), abs(dq2)) > MAX_JOINT_SPEED:
        return JOINT_TOO_FAST
    return 0


def pivot_gap_of(base_x: float, base_y: float, elbow_x: float, elbow_y: float) -> float:
    """The larger opening (m) of the base pivot (link 1's origin off the world origin) and
    the elbow (link 1's tip off link 2's origin); products rather than ``** 2`` (the C
    library's ``pow``), as compiled code squares."""
    return max(math.sqrt(base_x * base_x + base_y * base_y),
               math.sqrt(elbow_x * elbow_x + elbow_y * elbow_y))


def links_pivot_gap(base_x: float, base_y: float, angle1: float, link1_length: float,
                    link2_x: float, link2_y: float) -> float:
    """:func:`pivot_gap_of` from the links' poses: link 1's origin ``(base_x, base_y)`` (m)
    and angle (rad), its length (m), and link 2's origin (m); the elbow's opening is link
    1's tip ``(link1_length, 0)`` (in its frame) off link 2's origin. The single world, the
    batched world and the batched vector env's kernel compute it here."""
    elbow_x = (math.cos(angle1) * link1_length + base_x) - link2_x
    elbow_y = (math.sin(angle1) * link1_length + base_y) - link2_y
    return pivot_gap_of(base_x, base_y, elbow_x, elbow_y)


def exerted_force(contact_x: float, contact_y: float, external_x: float, external_y: float,
                  pushed: bool, wall_contact: bool) -> tuple[float, float, bool]:
    """``(tau_e_x, tau_e_y, in_contact)``: the force (N) the end-effector exerts on its
    surroundings, the reaction to what the wall (``contact``) and a pusher (``external``,
    counted if ``pushed``) apply to it (the sign of the paper's eq. (1)), and whether it
    touches the wall or is pushed. The single env calls it as it is; the batched vector env
    compiles it."""
    if pushed:
        return (-(contact_x + external_x), -(contact_y + external_y),
                wall_contact or (external_x != 0.0 or external_y != 0.0))
    return -contact_x, -contact_y, wall_contact


def viscous_torques(torque1: float, torque2: float, link1_rate: float, link2_rate: float,
                    friction1: float, friction2: float) -> tuple[float, float]:
    """The joint motor torques (N m) less the joints' viscous friction (N m s/rad): joint 1
    turns at link 1's rate, joint 2 at link 2's rate relative to link 1 (rad/s)."""
    return (torque1 - friction1 * link1_rate,
            torque2 - friction2 * (link2_rate - link1_rate))


def wall_penalty(tip_x: float, tip_xdot: float, tip_ydot: float, wall_x: float,
                 stiffness: float, damping: float, friction: float) -> tuple[float, float]:
    """The compliant wall's force (N) on the tip at ``tip_x`` (m) moving at ``(tip_xdot,
    tip_ydot)`` (m/s): a spring-damper normal force ``max(0, k d + c xdot)`` for a
    penetration ``d = tip_x - wall_x > 0`` (0 otherwise; NaN to 0, as ``max`` does) and a
    Coulomb friction along the wall smoothed over :data:`FRICTION_SLIP_SPEED`."""
    penetration = tip_x - wall_x
    if not penetration > 0.0:
        return 0.0, 0.0
    normal = stiffness * penetration + damping * tip_xdot
    normal = normal if normal > 0.0 else 0.0
    return -normal, -friction * normal * math.tanh(tip_ydot / FRICTION_SLIP_SPEED)


def failure_reason(code: int, gap: float = math.nan) -> str:
    """The ``info["failure"]`` text of a failure ``code`` (``gap``: the pivot gap, m)."""
    return FAILURE_REASONS[code].format(gap=gap)

WALL_MODELS = ("rigid", "compliant")


@dataclass(frozen=True)
class WallParameters:
    """A vertical wall at ``x = position`` (m); the arm's free side is ``x < position``.

    Attributes:
        position: x coordinate of the wall surface in m.
        model: ``"rigid"`` (pymunk contact) or ``"compliant"`` (penalty spring-damper).
        stiffness: N/m, compliant model only.
        damping: N s/m, compliant model only.
        friction: Coulomb coefficient along the wall (0: frictionless, as in the paper).
    """

    position: float = 0.8
    model: str = "rigid"
    stiffness: float = 5000.0
    damping: float = 50.0
    friction: float = 0.0

    def __post_init__(self) -> None:
        if self.model not in WALL_MODELS:
            raise ValueError(f"wall must be one of {WALL_MODELS} or None, got {self.model!r}")
        checked = {"position": check_number("wall_x", self.position, unit="m"),
                   "stiffness": check_number("wall_stiffness", self.stiffness, positive=True,
                                             unit="N/m"),
                   "damping": check_number("wall_damping", self.damping, nonnegative=True,
                                           unit="N s/m"),
                   "friction": check_number("wall_friction", self.friction, nonnegative=True)}
        for name, value in checked.items():  # frozen: floats, not the strings float() took
            object.__setattr__(self, name, value)


class _ImpulseSensor:
    """Collision callback that sums the contact impulses on the end-effector in a step.

    A module-level class rather than a closure so the space stays picklable.
    """

    def __init__(self) -> None:
        self.impulse_x = 0.0
        self.impulse_y = 0.0
        self.touching = False

    def __call__(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: dict) -> None:
        j = arbiter.total_impulse
        self.impulse_x += j.x
        self.impulse_y += j.y
        self.touching = True


class ArmBodies:
    """The pymunk objects of one arm: two link bodies (each origin on its proximal joint,
    local +x along the link), the base and elbow pivots and the joints' dry friction (a
    zero-rate motor with bounded torque), built for a space whose static body is ``static``
    and added by the caller (``space.add(*arm.objects)``). :class:`ArmWorld` holds one, the
    batched world one per arm."""

    def __init__(self, params: ArmParameters, static: pymunk.Body) -> None:
        l1 = params.link_lengths[0]
        link1 = pymunk.Body(params.link_masses[0], params.link_inertias[0])
        link1.center_of_gravity = (params.link_centroids[0], 0.0)
        m2, lc2, inertia2 = params.link2_effective
        link2 = pymunk.Body(m2, inertia2)
        link2.center_of_gravity = (lc2, 0.0)
        base_pivot = pymunk.PivotJoint(static, link1, (0.0, 0.0), (0.0, 0.0))
        elbow_pivot = pymunk.PivotJoint(link1, link2, (l1, 0.0), (0.0, 0.0))
        for joint in (base_pivot, elbow_pivot):
            joint.error_bias = 0.0
            joint.collide_bodies = False
        motors = []
        for body_a, body_b, limit in ((static, link1, params.joint_coulomb_friction[0]),
                                      (link1, link2, params.joint_coulomb_friction[1])):
            if limit > 0:
                motor = pymunk.SimpleMotor(body_a, body_b, 0.0)
                motor.max_force = limit
                motors.append(motor)
        self.link1, self.link2 = link1, link2
        self.objects = (link1, link2, base_pivot, elbow_pivot, *motors)

    def place(self, params: ArmParameters, q: tuple[float, float],
              dq: tuple[float, float]) -> None:
        """Joint angles ``q`` (rad) and rates ``dq`` (rad/s): each link's angle, origin,
        angular velocity and the velocity of its centre of gravity (pymunk's body velocity)."""
        q1, q2 = float(q[0]), float(q[1])
        w1, w2 = float(dq[0]), float(dq[0]) + float(dq[1])
        l1 = params.link_lengths[0]
        lc1, lc2 = params.link_centroids[0], params.link2_effective[1]
        q12 = q1 + q2
        self.link1.angle = q1
        self.link1.position = (0.0, 0.0)
        self.link1.angular_velocity = w1
        self.link2.angle = q12
        self.link2.position = (l1 * math.cos(q1), l1 * math.sin(q1))
        self.link2.angular_velocity = w2
        self.link1.velocity = (-lc1 * math.sin(q1) * w1, lc1 * math.cos(q1) * w1)
        elbow_v = (-l1 * math.sin(q1) * w1, l1 * math.cos(q1) * w1)
        self.link2.velocity = (elbow_v[0] - lc2 * math.sin(q12) * w2,
                               elbow_v[1] + lc2 * math.cos(q12) * w2)


class ArmWorld:
    """A pymunk space holding the arm and, optionally, a wall.

    Args:
        params: the arm's true physical parameters.
        wall: the wall, or ``None`` for free space.
        dt: physics time step in s.
        ee_radius: radius of the end-effector's contact circle in m (rigid wall).
    """

    def __init__(self, params: ArmParameters, wall: WallParameters | None, dt: float,
                 ee_radius: float = 0.02) -> None:
        self.params = params
        self.wall = wall
        self.dt = dt
        self.ee_radius = ee_radius
        self._tip_local = (params.link_lengths[1], 0.0)
        self._viscous = any(params.joint_viscous_friction)
        self._compliant = wall is not None and wall.model == "compliant"
        self._rigid = wall is not None and wall.model == "rigid"
        self._build()

    # ------------------------------------------------------------------ construction
    def _build(self) -> None:
        p = self.params
        space = pymunk.Space()
        space.gravity = (0.0, -p.gravity)
        space.collision_slop = _COLLISION_SLOP
        self.space = space
        self.arm = ArmBodies(p, space.static_body)
        self.link1, self.link2 = self.arm.link1, self.arm.link2
        tip = pymunk.Circle(self.link2, self.ee_radius, offset=(p.link_lengths[1], 0.0))
        tip.collision_type = EE_COLLISION_TYPE
        tip.filter = pymunk.ShapeFilter(group=_ARM_GROUP, categories=_CAT_ARM, mask=_CAT_WALL)
        tip.friction = 1.0
        tip.elasticity = 0.0
        # The tip shape has no density: the bodies' mass and moment are set above.
        space.add(*self.arm.objects, tip)

        self.sensor = _ImpulseSensor()
        if self.wall is not None and self.wall.model == "rigid":
            x_surface = self.wall.position + self.ee_radius
            segment = pymunk.Segment(space.static_body, (x_surface, -10.0), (x_surface, 10.0),
                                     0.0)
            segment.collision_type = WALL_COLLISION_TYPE
            segment.filter = pymunk.ShapeFilter(categories=_CAT_WALL, mask=_CAT_ARM)
            segment.friction = self.wall.friction
            segment.elasticity = 0.0
            space.add(segment)
            space.on_collision(EE_COLLISION_TYPE, WALL_COLLISION_TYPE, post_solve=self.sensor)
        self.contact_force = (0.0, 0.0)
        self.in_contact = False

    # ------------------------------------------------------------------ state
    def set_joint_state(self, q: tuple[float, float], dq: tuple[float, float]) -> None:
        """Place the arm at joint angles ``q`` (rad) with joint rates ``dq`` (rad/s).

        Rebuilds the space so that no contact or joint warm-start state survives.
        """
        self._build()
        self.arm.place(self.params, q, dq)
        self.space.reindex_shapes_for_body(self.link2)
        self.contact_force = (0.0, 0.0)
        self.in_contact = False

    def joint_state(self) -> tuple[float, float, float, float]:
        """``(q1, q2, dq1, dq2)`` in rad and rad/s, as joint encoders would read them."""
        link1, link2 = self.link1, self.link2
        a1 = _GET_ANGLE(link1)
        w1 = _GET_ANGULAR_VELOCITY(link1)
        return a1, _GET_ANGLE(link2) - a1, w1, _GET_ANGULAR_VELOCITY(link2) - w1

    def tip_state(self) -> tuple[float, float, float, float]:
        """True tip position (m) and velocity (m/s) of link 2's distal end."""
        pos = self.link2.local_to_world(self._tip_local)
        vel = self.link2.velocity_at_local_point(self._tip_local)
        return pos.x, pos.y, vel.x, vel.y

    def pivot_gap(self) -> float:
        """Largest opening of the two pivots, in m (0 for an ideal chain)."""
        base_x, base_y = self.link1.position
        link2_x, link2_y = self.link2.position
        return links_pivot_gap(base_x, base_y, self.link1.angle, self.params.link_lengths[0],
                               link2_x, link2_y)

    # ------------------------------------------------------------------ stepping
    def step(self, torque1: float, torque2: float,
             external_force: tuple[float, float] | None = None,
             tip: tuple[float, float, float, float] | None = None) -> None:
        """Advance one physics step of ``dt`` seconds.

        Args:
            torque1, torque2: joint motor torques in N m (joint 2 acts between the links).
            external_force: force (N, base frame) applied *to* the end-effector by
                something other than the wall, e.g. the simulated human; ``None`` for none.
            tip: the tip's current (x, y, xdot, ydot) in m and m/s if the caller has just
                computed it from the joint state (it saves reading it from pymunk); only
                the compliant wall uses it.

        Afterwards ``contact_force`` holds the wall's force on the end-effector during
        the step (N, base frame) and ``in_contact`` whether the tip touched the wall.
        """
        link1, link2 = self.link1, self.link2
        if self._viscous:
            torque1, torque2 = viscous_torques(torque1, torque2, link1.angular_velocity,
                                               link2.angular_velocity,
                                               *self.params.joint_viscous_friction)
        # Chipmunk clears body force and torque inside each step: set them every step.
        _SET_TORQUE(link1, torque1 - torque2)
        _SET_TORQUE(link2, torque2)
        fx, fy = (0.0, 0.0) if external_force is None else external_force
        wall = self.wall
        if self._compliant:
            tx, ty, vx, vy = self.tip_state() if tip is None else tip
            penalty = wall_penalty(tx, vx, vy, wall.position, wall.stiffness, wall.damping,
                                   wall.friction)
            if penalty[0] != 0.0 or penalty[1] != 0.0:
                fx += penalty[0]
                fy += penalty[1]
        if fx or fy:
            link2.apply_force_at_world_point((fx, fy), link2.local_to_world(self._tip_local))
        if self._rigid:
            sensor = self.sensor
            sensor.impulse_x = sensor.impulse_y = 0.0
            sensor.touching = False
            self.space.step(self.dt)
            self.contact_force = (sensor.impulse_x / self.dt, sensor.impulse_y / self.dt)
            self.in_contact = sensor.touching
        else:
            self.space.step(self.dt)
            if self._compliant:
                self.contact_force = penalty
                self.in_contact = penalty[0] != 0.0

    def diverged(self, q1: float, q2: float, dq1: float, dq2: float,
                 check_pivots: bool = True) -> str | None:
        """A reason string if the simulation has blown up, else ``None``.

        Takes the joint state just read (rad, rad/s) so that it is not read twice.
        """
        code = joint_failure(q1, q2, dq1, dq2)
        if code:
            return failure_reason(code)
        if check_pivots:
            gap = self.pivot_gap()
            if not gap < MAX_PIVOT_GAP:
                return failure_reason(PIVOT_OPENED, gap)
        return None
