"""The batched world (affenv.sim.batch_world): N arms in one pymunk space step exactly as one
ArmWorld per arm."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from affenv.sim.batch_world import BatchArmWorld
from affenv.sim.model import ArmParameters, kinematics_scalar
from affenv.sim.world import ArmWorld, WallParameters

DT = 1e-3


def _arms() -> tuple[list[ArmParameters], list[WallParameters | None]]:
    """Six arms that differ in every way the scenarios vary a plant and a wall."""
    nominal = ArmParameters()
    params = [nominal,
              replace(nominal, payload_mass=0.4),
              replace(nominal, joint_viscous_friction=(0.3, 0.2)),
              replace(nominal, joint_coulomb_friction=(0.5, 0.4)),
              replace(nominal, link_masses=(1.2, 0.9)),
              nominal]
    walls = [WallParameters(model="compliant", position=0.8),
             WallParameters(model="compliant", position=0.75, stiffness=20000.0,
                            damping=10.0),
             WallParameters(model="compliant", position=0.85, friction=0.3),
             None,
             WallParameters(model="compliant", position=0.7, friction=0.1),
             None]
    return params, walls


def _tip(state: np.ndarray, params: list[ArmParameters]) -> np.ndarray:
    return np.array([kinematics_scalar(*s, *p.link_lengths)[:4] for s, p in
                     zip(state.tolist(), params, strict=True)])


def test_arms_in_one_space_step_bit_identically_to_one_world_each():
    """3,000 steps of random torques pushing the arms into their walls, with a human-like
    external force on two of them and one arm re-placed half way: every joint state, contact
    force and contact flag equal to the bit."""
    params, walls = _arms()
    starts = [((0.2 + 0.1 * i, 1.3 - 0.05 * i), (0.1 * i, -0.05 * i)) for i in range(6)]
    singles = [ArmWorld(p, w, DT) for p, w in zip(params, walls, strict=True)]
    for world, (q, dq) in zip(singles, starts, strict=True):
        world.set_joint_state(q, dq)
    batch = BatchArmWorld(params, walls, DT)
    for i, (q, dq) in enumerate(starts):
        batch.set_arm(i, params[i], walls[i], q, dq)
    rng = np.random.default_rng(0)
    touched = np.zeros(6, dtype=bool)
    for k in range(3000):
        if k == 1500:  # an autoreset: a fresh arm 2, the others undisturbed
            singles[2].set_joint_state((0.4, 1.1), (0.0, 0.0))
            batch.set_arm(2, params[2], walls[2], (0.4, 1.1), (0.0, 0.0))
        state = batch.joint_state()
        expected = np.array([w.joint_state() for w in singles])
        assert np.array_equal(state, expected), k
        tip = _tip(state, params)
        # torques that drive the tips outwards (+x) into the walls, with noise
        torques = rng.normal(0.0, 3.0, (6, 2)) + np.array([-8.0, -4.0])
        external = np.zeros((6, 2))
        external[[1, 4]] = rng.normal(0.0, 5.0, (2, 2))
        for i, world in enumerate(singles):
            push = tuple(external[i]) if i in (1, 4) else None
            world.step(float(torques[i, 0]), float(torques[i, 1]), push, tuple(tip[i]))
        batch.step(torques, tip, external)
        assert np.array_equal(batch.contact_force,
                              np.array([w.contact_force for w in singles])), k
        assert batch.in_contact.tolist() == [w.in_contact for w in singles], k
        touched |= batch.in_contact
    assert touched[[0, 1, 2, 4]].all()  # every wall was pushed on
    # one function (affenv.sim.world.links_pivot_gap) for both worlds: equal, not close
    assert batch.pivot_gap().tolist() == [w.pivot_gap() for w in singles]


def test_a_rigid_wall_or_a_mismatched_gravity_is_refused():
    params, walls = _arms()
    with pytest.raises(ValueError, match="rigid"):
        BatchArmWorld(params[:1], [WallParameters(model="rigid")], DT)
    with pytest.raises(ValueError, match="gravity"):
        BatchArmWorld([params[0], replace(params[0], gravity=1.6)], [None, None], DT)
    with pytest.raises(ValueError, match="same length"):
        BatchArmWorld(params, walls[:2], DT)


def test_the_compiled_kernel_gives_the_python_functions_numbers(monkeypatch):
    """The per-arm arithmetic compiled (no fast-math) gives the states the same function
    gives interpreted."""
    import affenv.sim.batch_world as bw

    params, walls = _arms()
    worlds = []
    for kernel in (bw._compiled_arm_inputs, bw._compiled_arm_inputs.py_func):
        monkeypatch.setattr(bw, "_compiled_arm_inputs", kernel)
        world = BatchArmWorld(params, walls, DT)
        for i in range(6):
            world.set_arm(i, params[i], walls[i], (0.3, 1.2), (0.0, 0.0))
        for _ in range(200):
            tip = _tip(world.joint_state(), params)
            world.step(np.tile([-8.0, -4.0], (6, 1)), tip, np.ones((6, 2)))
        worlds.append(world.joint_state())
    assert np.array_equal(*worlds)
