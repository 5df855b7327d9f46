"""What an environment is made of, each concept in one module: the actuators, the sensors,
the scenarios and their presets, the simulated human, the desired trajectories, the
impedance reference, the cost, the task's reward, the observation and the step record's
layouts, the drawing. Each part's arithmetic is a plain function that the single env calls
and the batched kernels compile. Imports ``affenv.sim`` and ``affenv.util``."""
