"""Docstring tables shared by the environment files (one definition, three envs)."""

OBSERVATION_TABLE = """
    ## Observation space

    ``Box(-inf, inf, (22,), float32)``; :func:`affenv.parts.observation.unpack_observation`
    names the fields. All Cartesian quantities are in the base frame (x right, y up).

    | index | field     | meaning                                              | unit  |
    |-------|-----------|------------------------------------------------------|-------|
    | 0-1   | x         | end-effector position                                | m     |
    | 2-3   | xdot      | end-effector velocity                                | m/s   |
    | 4-5   | x_r       | impedance reference position (eq. (3))               | m     |
    | 6-7   | xdot_r    | reference velocity                                   | m/s   |
    | 8-9   | xddot_r   | reference acceleration                               | m/s^2 |
    | 10-11 | x_d       | desired trajectory                                   | m     |
    | 12-13 | xdot_d    | desired velocity                                     | m/s   |
    | 14-15 | xddot_d   | desired acceleration                                 | m/s^2 |
    | 16-17 | tau_e     | force sensor: force the end-effector exerts on its   | N     |
    |       |           | surroundings (paper eq. (1) sign)                    |       |
    | 18-19 | q         | joint angles (q1 from +x, q2 relative to link 1)     | rad   |
    | 20-21 | qdot      | joint velocities                                     | rad/s |

    ## Action space

    ``action_mode="cartesian_force"`` (default): ``Box(-max_force, max_force, (2,))``, the
    paper's control input tau, a Cartesian force (N) at the end-effector, mapped to joint
    torques with ``J(q)^T`` inside the environment. ``action_mode="joint_torque"``:
    ``Box(-torque_limit, torque_limit, (2,))`` joint torques (N m). Torques are clipped to
    ``torque_limit``; ``info["saturated"]`` reports any clipping. NaN or infinite actions
    raise ``ValueError`` and leave the state untouched.

    ## Reward

    ``-(tracking_weight * |x - x_r|^2 + effort_weight * |tau|^2)`` per step, terms in
    ``info["reward_tracking"]`` and ``info["reward_effort"]`` (defaults 1000 per m^2 and
    1e-5 per N^2).

    ## Episode end

    Truncation once ``duration`` simulated seconds have passed (default 10 s, the paper's).
    Termination if the simulation diverges (non-finite state, joint speed above 200 rad/s,
    a pivot opening by more than 1 cm): ``info["failure"]`` holds the reason, the
    observation is the last finite one and the reward a finite penalty.

    ## Info

    float64 arrays ``q``, ``qdot``, ``x``, ``xdot``, ``tau_e`` (the plant's true values),
    ``tau_e_measured`` (the sensor reading the observation holds), ``x_r``, ``xdot_r``,
    ``xddot_r``, ``x_d``, ``xdot_d``, ``xddot_d``, ``tau`` (Cartesian force applied, N),
    ``torque`` (joint torques applied, N m); ``t`` (s), ``in_contact``, ``saturated``,
    ``failure`` (``None`` or the reason), ``reward_tracking``, ``reward_effort``; at reset
    also ``scenario`` (the scenario drawn or pinned, see :mod:`affenv.parts.scenarios`). True and
    measured values differ only under a scenario's sensor noise, bias or delay.
"""
