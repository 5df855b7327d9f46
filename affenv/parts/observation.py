"""The observation layout shared by every environment, controller and agent.

An observation is a float32 vector of 22 entries, pairs of (x-axis, y-axis) or
(joint 1, joint 2) values in the base frame:

=====  ===========  ======================================================  =======
index  name         meaning                                                 unit
=====  ===========  ======================================================  =======
0-1    ``x``        end-effector position                                   m
2-3    ``xdot``     end-effector velocity                                   m/s
4-5    ``x_r``      impedance reference (commanded) position, eq. (3)       m
6-7    ``xdot_r``   reference velocity                                      m/s
8-9    ``xddot_r``  reference acceleration                                  m/s^2
10-11  ``x_d``      desired trajectory position                             m
12-13  ``xdot_d``   desired velocity                                        m/s
14-15  ``xddot_d``  desired acceleration                                    m/s^2
16-17  ``tau_e``    force-sensor reading: force the end-effector exerts     N
                    on the environment (paper eq. (1) sign)
18-19  ``q``        joint angles (q1 from +x, q2 relative to link 1)        rad
20-21  ``qdot``     joint velocities                                        rad/s
=====  ===========  ======================================================  =======

:func:`unpack_observation` turns one observation, or a batch of shape ``(n, 22)``, into
named float64 fields.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

OBSERVATION_FIELDS: tuple[str, ...] = (
    "x",
    "xdot",
    "x_r",
    "xdot_r",
    "xddot_r",
    "x_d",
    "xdot_d",
    "xddot_d",
    "tau_e",
    "q",
    "qdot",
)
FIELD_SLICES: dict[str, slice] = {
    name: slice(2 * i, 2 * i + 2) for i, name in enumerate(OBSERVATION_FIELDS)
}
OBSERVATION_SIZE = 2 * len(OBSERVATION_FIELDS)


class Observation(NamedTuple):
    """Named view of an observation; every field has shape ``(..., 2)``, float64."""

    x: NDArray[np.float64]
    xdot: NDArray[np.float64]
    x_r: NDArray[np.float64]
    xdot_r: NDArray[np.float64]
    xddot_r: NDArray[np.float64]
    x_d: NDArray[np.float64]
    xdot_d: NDArray[np.float64]
    xddot_d: NDArray[np.float64]
    tau_e: NDArray[np.float64]
    q: NDArray[np.float64]
    qdot: NDArray[np.float64]


def unpack_observation(observation: ArrayLike) -> Observation:
    """Split an observation of shape ``(..., 22)`` into named float64 fields.

    Raises:
        ValueError: if the last dimension is not 22.
    """
    obs = np.asarray(observation, dtype=np.float64)
    if obs.shape[-1:] != (OBSERVATION_SIZE,):
        raise ValueError(
            f"observation must have last dimension {OBSERVATION_SIZE} (the affenv layout), "
            f"got shape {obs.shape}"
        )
    return Observation(*(obs[..., FIELD_SLICES[name]] for name in OBSERVATION_FIELDS))


def pack_observation(**fields: ArrayLike) -> NDArray[np.float32]:
    """Inverse of :func:`unpack_observation`: build a float32 observation from named fields.

    Every field of :data:`OBSERVATION_FIELDS` must be given, each of shape ``(..., 2)``.
    """
    missing = set(OBSERVATION_FIELDS) - set(fields)
    extra = set(fields) - set(OBSERVATION_FIELDS)
    if missing or extra:
        raise ValueError(f"pack_observation needs exactly {OBSERVATION_FIELDS}; "
                         f"missing {sorted(missing)}, unknown {sorted(extra)}")
    parts = [np.asarray(fields[name], dtype=np.float64) for name in OBSERVATION_FIELDS]
    return np.concatenate(parts, axis=-1).astype(np.float32)
