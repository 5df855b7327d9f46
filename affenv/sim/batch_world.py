"""Many arms in one pymunk space: :class:`BatchArmWorld`, the batched twin of
:class:`affenv.sim.world.ArmWorld`.

N two-link arms live in **one** ``pymunk.Space`` and advance with one ``space.step``. Their
joint torques, the forces at their tips and their states cross the Python/C boundary once
per step for all arms together (``pymunk.batch``: one buffer of every body's fields, in the
space's native body order), and everything around the step (viscous friction, the compliant
wall's penalty force, the torque of a force applied at the tip) is computed for all arms at
once in numpy. Bodies of different arms share no constraint (each base pivot holds one arm
to the static body), so the solver treats each arm as it would alone: the trajectories are
bit-identical to one :class:`ArmWorld` per arm (tested), as long as the floating-point
operations are the same, which this module keeps them (the order of every sum and product
is :class:`ArmWorld`'s and Chipmunk's, see :meth:`BatchArmWorld.step`).

Scope: free space and the ``"compliant"`` wall (a massless penalty contact computed here).
The ``"rigid"`` wall is pymunk's own contact between a tip circle and a wall segment;
per-arm walls in one space need a collision filter per arm pair (32 categories at most) or
a Python callback per contact, so rigid-wall arms keep one :class:`ArmWorld` each.

Arrays are per arm, shape ``(N, ...)``, in SI units and the base frame; arm ``i``'s state is
row ``i`` whatever the native body order (:meth:`BatchArmWorld.set_arm` re-creates one
arm's bodies, which reorders the native records; the index map is rebuilt then).
"""

from __future__ import annotations

import math

import numpy as np
import pymunk
import pymunk.batch as pb
from numba import njit
from numba.extending import register_jitable

from affenv.sim import world
from affenv.sim.model import ArmParameters
from affenv.sim.world import (
    ArmBodies,
    WallParameters,
    links_pivot_gap,
    viscous_torques,
    wall_penalty,
)
from affenv.util.compiled import drop_stale_machine_code

_STATE_FIELDS = (pb.BodyFields.POSITION | pb.BodyFields.ANGLE | pb.BodyFields.VELOCITY
                 | pb.BodyFields.ANGULAR_VELOCITY)
_INPUT_FIELDS = pb.BodyFields.FORCE | pb.BodyFields.TORQUE
#: The columns of a body's state record (:attr:`BatchArmWorld.bodies`; get_body_layout's
#: packing order): angle (rad), the origin's position x, y (m), the centre of gravity's
#: velocity x, y (m/s), angular velocity (rad/s).
BODY_ANGLE, BODY_X, BODY_Y, BODY_VX, BODY_VY, BODY_W = range(6)
_STATE_STRIDE = 6
# Float layout of an input record: force x, y, torque.
_INPUT_STRIDE = 3
_NO_WALL = math.inf


class BatchArmWorld:
    """N arms, each with its own plant parameters and wall (free or compliant), in one
    pymunk space.

    Args:
        params: each arm's true physical parameters (N of them).
        walls: each arm's wall: ``None`` (free space) or a ``"compliant"``
            :class:`WallParameters`.
        dt: physics time step in s (one for all arms).

    After :meth:`step`, ``contact_force`` ``(N, 2)`` holds the wall's force on each
    end-effector during the step (N, base frame) and ``in_contact`` ``(N,)`` whether it
    touched the wall.
    """

    def __init__(self, params: list[ArmParameters], walls: list[WallParameters | None],
                 dt: float) -> None:
        if len(params) != len(walls) or not params:
            raise ValueError(f"params and walls must be lists of the same length >= 1, got "
                             f"{len(params)} and {len(walls)}")
        self.n = len(params)
        self.dt = float(dt)
        space = pymunk.Space()
        space.gravity = (0.0, -params[0].gravity)
        self.space = space
        self._arms: list[ArmBodies | None] = [None] * self.n
        self.params: list[ArmParameters] = list(params)
        self.walls: list[WallParameters | None] = [None] * self.n
        self._tip = np.zeros(self.n)  # link 2's length (m): the tip in its body frame
        self._cog2 = np.zeros(self.n)  # link 2's centre of gravity in its body frame (m)
        self._l1 = np.zeros(self.n)
        self._viscous = np.zeros((self.n, 2))
        self._wall_x = np.full(self.n, _NO_WALL)
        self._wall_stiffness = np.zeros(self.n)
        self._wall_damping = np.zeros(self.n)
        self._wall_friction = np.zeros(self.n)
        self._state_buffer = pb.Buffer()
        self._input_buffer = pb.Buffer()
        self.contact_force = np.zeros((self.n, 2))
        self.in_contact = np.zeros(self.n, dtype=bool)
        self._no_external = np.zeros((self.n, 2))
        for i, (p, wall) in enumerate(zip(params, walls, strict=True)):
            self._place(i, p, wall, (0.0, 0.0), (0.0, 0.0))
        self._index_bodies()

    # ------------------------------------------------------------------ arms
    def set_arm(self, i: int, params: ArmParameters, wall: WallParameters | None,
                q: tuple[float, float], dq: tuple[float, float]) -> None:
        """Make arm ``i`` a fresh arm of ``params`` and ``wall`` at joint angles ``q`` (rad)
        with rates ``dq`` (rad/s): new bodies and pivots, so that no joint warm-start state
        survives (as :meth:`ArmWorld.set_joint_state` rebuilds its space)."""
        self.set_arms([(i, params, wall, q, dq)])

    def set_arms(self, arms: list[tuple[int, ArmParameters, WallParameters | None,
                                        tuple[float, float], tuple[float, float]]]) -> None:
        """:meth:`set_arm` for several arms ``(i, params, wall, q, dq)`` at once (the
        constraints are re-ordered and the bodies re-indexed once)."""
        if not arms:
            return
        for i, params, wall, q, dq in arms:
            self._place(i, params, wall, q, dq)
        self._order_constraints()
        self._index_bodies()

    def _order_constraints(self) -> None:
        """Every arm's constraints in the order of :class:`ArmWorld`'s space (base pivot,
        elbow pivot, friction motors). Chipmunk's solver takes them in the order of its
        array, and removing an arm moves the array's last constraint into the gap, so that
        one arm's reset would change the order, and the rounding, of another arm's solve.
        Re-adding a constraint keeps its accumulated impulse (the warm start)."""
        constraints = [c for arm in self._arms for c in arm.objects[2:]]
        self.space.remove(*constraints)
        self.space.add(*constraints)

    def _place(self, i: int, params: ArmParameters, wall: WallParameters | None,
               q: tuple[float, float], dq: tuple[float, float]) -> None:
        if wall is not None and wall.model != "compliant":
            raise ValueError(f"BatchArmWorld arms have no wall or a compliant one, got the "
                             f"{wall.model!r} wall of arm {i}: use ArmWorld for it")
        if params.gravity != -self.space.gravity.y:
            raise ValueError(f"every arm of a BatchArmWorld has the gravity of the space "
                             f"({-self.space.gravity.y} m/s^2), got {params.gravity} for "
                             f"arm {i}")
        old = self._arms[i]
        if old is not None:
            self.space.remove(*old.objects)
        arm = ArmBodies(params, self.space.static_body)
        self.space.add(*arm.objects)
        arm.place(params, q, dq)
        self._arms[i] = arm
        self.params[i] = params
        self.walls[i] = wall
        self._tip[i] = params.link_lengths[1]
        self._cog2[i] = params.link2_effective[1]
        self._l1[i] = params.link_lengths[0]
        self._viscous[i] = params.joint_viscous_friction
        self._wall_x[i] = _NO_WALL if wall is None else wall.position
        self._wall_stiffness[i] = 0.0 if wall is None else wall.stiffness
        self._wall_damping[i] = 0.0 if wall is None else wall.damping
        self._wall_friction[i] = 0.0 if wall is None else wall.friction
        self.contact_force[i] = 0.0
        self.in_contact[i] = False

    def _index_bodies(self) -> None:
        """Where each arm's links sit among the space's native body records (the batch API
        reads and writes in that order, static body included): ``_order[2 i + k]`` is the
        record of arm ``i``'s link ``k + 1``."""
        buffer = self._state_buffer
        buffer.clear()
        pb.get_space_bodies(self.space, pb.BodyFields.BODY_ID, buffer)
        ids = np.frombuffer(buffer.int_buf(), dtype=np.int64)
        where = {int(body_id): k for k, body_id in enumerate(ids)}
        self._order = np.array([where[body.id] for arm in self._arms
                                for body in (arm.link1, arm.link2)])
        self._inputs = np.zeros((len(ids), _INPUT_STRIDE))
        self._input_buffer.set_float_buf(self._inputs.reshape(-1))
        self._viscous_any = bool(np.any(self._viscous))
        self._refresh()

    # ------------------------------------------------------------------ state
    def _refresh(self) -> None:
        """Read every body's state once (after each step): ``_bodies`` ``(N, 2, 6)``, per arm
        and link the angle, the origin's position, the centre of gravity's velocity and the
        angular velocity."""
        buffer = self._state_buffer
        buffer.clear()
        pb.get_space_bodies(self.space, _STATE_FIELDS, buffer)
        records = np.frombuffer(buffer.float_buf(), dtype=np.float64)
        self._bodies = records.reshape(-1, _STATE_STRIDE)[self._order].reshape(
            self.n, 2, _STATE_STRIDE)

    @property
    def bodies(self) -> np.ndarray:
        """``(N, 2, 6)``: per arm and link, the state read after the last step: the angle
        (rad), the origin's position (m), the centre of gravity's velocity (m/s) and the
        angular velocity (rad/s)."""
        return self._bodies

    @property
    def link1_lengths(self) -> np.ndarray:
        """``(N,)``: each arm's true link-1 length (m), where its elbow pivot sits."""
        return self._l1

    def joint_state(self) -> np.ndarray:
        """``(N, 4)``: ``q1, q2, dq1, dq2`` of every arm in rad and rad/s, as joint encoders
        read them (:meth:`ArmWorld.joint_state`)."""
        bodies = self._bodies
        out = np.empty((self.n, 4))
        out[:, 0] = bodies[:, 0, BODY_ANGLE]
        np.subtract(bodies[:, 1, BODY_ANGLE], bodies[:, 0, BODY_ANGLE], out=out[:, 1])
        out[:, 2] = bodies[:, 0, BODY_W]
        np.subtract(bodies[:, 1, BODY_W], bodies[:, 0, BODY_W], out=out[:, 3])
        return out

    def pivot_gap(self) -> np.ndarray:
        """``(N,)``: the largest opening of each arm's two pivots, in m."""
        return np.array([links_pivot_gap(link1[BODY_X], link1[BODY_Y], link1[BODY_ANGLE], l1,
                                         link2[BODY_X], link2[BODY_Y])
                         for (link1, link2), l1 in zip(self._bodies.tolist(),
                                                       self._l1.tolist(), strict=True)])

    # ------------------------------------------------------------------ stepping
    def step(self, torques: np.ndarray, tip: np.ndarray,
             external_force: np.ndarray | None = None) -> None:
        """Advance every arm one physics step of ``dt`` s.

        Args:
            torques: ``(N, 2)`` joint motor torques in N m (joint 2 acts between the links).
            tip: ``(N, 4)`` each tip's current ``x, y, xdot, ydot`` (m, m/s), from the
                joint state just read (the compliant wall's penetration and its rate).
            external_force: ``(N, 2)`` force (N, base frame) applied *to* each end-effector
                by something other than the wall (the simulated human), or ``None``.
        """
        external = self._no_external if external_force is None else external_force
        _compiled_arm_inputs(self._bodies, np.ascontiguousarray(torques, dtype=np.float64),
                              np.ascontiguousarray(tip, dtype=np.float64),
                              np.ascontiguousarray(external, dtype=np.float64),
                              self._viscous, self._wall_x, self._wall_stiffness,
                              self._wall_damping, self._wall_friction, self._tip, self._cog2,
                              self._order, self._inputs, self.contact_force, self.in_contact)
        pb.set_space_bodies(self.space, _INPUT_FIELDS, self._input_buffer)
        self.space.step(self.dt)
        self._refresh()


# ---------------------------------------------------------------------------------------
# The per-arm arithmetic of a step, compiled: numpy on arrays of a few dozen arms spends its
# time dispatching two dozen small operations, and numpy's float64 cos and sin are its own
# SIMD code on AVX-512 CPUs, where they may differ in the last bit from the C library's that
# Chipmunk uses for the body transform. Compiled code calls the C library, like Chipmunk,
# and does :class:`ArmWorld`'s float operations in its order (no fast-math, no fused
# multiply-add), so that the arms stay bit-identical to one ArmWorld each on any machine.


def arm_inputs(bodies, torques, tip, external, viscous, wall_x, stiffness, damping,
               friction, tip_length, cog, order, inputs, contact_force, in_contact):
    """Fill ``inputs`` (the native records' force x, y and torque) for one step of every
    arm, and each arm's ``contact_force`` and ``in_contact``: :meth:`ArmWorld.step`'s
    arithmetic per arm (viscous friction, the compliant wall's penalty force, the torque of
    the force at the tip as ``cpBodyApplyForceAtWorldPoint`` computes it)."""
    for i in range(bodies.shape[0]):
        torque1, torque2 = torques[i, 0], torques[i, 1]
        if viscous[i, 0] != 0.0 or viscous[i, 1] != 0.0:
            torque1, torque2 = viscous_torques(torque1, torque2, bodies[i, 0, BODY_W],
                                               bodies[i, 1, BODY_W], viscous[i, 0], viscous[i, 1])
        fx, fy = external[i, 0], external[i, 1]
        penalty_x, penalty_y = wall_penalty(tip[i, 0], tip[i, 2], tip[i, 3], wall_x[i],
                                            stiffness[i], damping[i], friction[i])
        if penalty_x != 0.0 or penalty_y != 0.0:
            fx += penalty_x
            fy += penalty_y
        contact_force[i, 0] = penalty_x
        contact_force[i, 1] = penalty_y
        in_contact[i] = penalty_x != 0.0
        link1, link2 = order[2 * i], order[2 * i + 1]
        inputs[link1, 0] = 0.0
        inputs[link1, 1] = 0.0
        inputs[link1, 2] = torque1 - torque2
        if fx != 0.0 or fy != 0.0:
            # cpBodyLocalToWorld of the tip (l2, 0) and of the centre of gravity (cog, 0),
            # from the body transform (cos and sin of the angle, the origin's position)
            angle, tx, ty = bodies[i, 1, BODY_ANGLE], bodies[i, 1, BODY_X], bodies[i, 1, BODY_Y]
            c, s = math.cos(angle), math.sin(angle)
            rx = (c * tip_length[i] + tx) - (c * cog[i] + tx)
            ry = (s * tip_length[i] + ty) - (s * cog[i] + ty)
            inputs[link2, 0] = 0.0 + fx
            inputs[link2, 1] = 0.0 + fy
            inputs[link2, 2] = torque2 + (rx * fy - ry * fx)
        else:
            inputs[link2, 0] = 0.0
            inputs[link2, 1] = 0.0
            inputs[link2, 2] = torque2


# compiled lazily at the first call and cached on disk (error_model="numpy": a division by
# zero gives inf or NaN, as float arithmetic does), with the world's shared arithmetic
drop_stale_machine_code(__name__, (world,))  # arm_inputs compiles world's functions
register_jitable(viscous_torques)
register_jitable(wall_penalty)
_compiled_arm_inputs = njit(cache=True, error_model="numpy")(arm_inputs)
