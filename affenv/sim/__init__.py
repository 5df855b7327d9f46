"""The simulator, the plant's truth: the arm's parameters and kinematics
(:mod:`~affenv.sim.model`), one arm in a pymunk space with its wall
(:mod:`~affenv.sim.world`) and many arms in one space (:mod:`~affenv.sim.batch_world`).
Controllers never read it; imports ``affenv.util`` only."""
