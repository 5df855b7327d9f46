"""affenv: target-impedance tracking of a two-link arm in physical contact (pymunk + Gymnasium).

``import affenv`` registers the environments; :data:`ENV_IDS` lists them::

    import gymnasium as gym
    import affenv

    env = gym.make("affenv/ArmWall-v0")
"""

from __future__ import annotations

from gymnasium.envs.registration import register, registry

from affenv.parts.impedance import TargetImpedance
from affenv.parts.observation import OBSERVATION_FIELDS, Observation, unpack_observation
from affenv.sim.model import ArmParameters
from affenv.util import moved

moved.install()  # the modules' 0.2 names, for code and snapshots of 0.2 (until 1.0)

#: the package version (CHANGELOG.md says what bumps it; pyproject.toml reads it from here)
__version__ = "0.2.0"

# Registered variants: ID -> entry point. Every test over environments is parametrised
# over ENV_IDS, so a new variant is tested by adding it here.
_VARIANTS: dict[str, str] = {
    "affenv/ArmWall-v0": "affenv.envs.arm_wall:ArmWallEnv",
    "affenv/ArmFree-v0": "affenv.envs.arm_free:ArmFreeEnv",
    "affenv/ArmHuman-v0": "affenv.envs.arm_human:ArmHumanEnv",
    "affenv/ArmWallResidual-v0": "agents.residual_env:ArmWallResidualEnv",
    "affenv/ArmHumanResidual-v0": "agents.residual_env:ArmHumanResidualEnv",
}

# Variants with a native vector env, the default of gym.make_vec: affenv.envs.vector for the
# base envs, agents.residual_vector for the residual envs (one batched world and one batched
# base controller for all sub-environments).
_VECTOR_VARIANTS: dict[str, str] = {
    "affenv/ArmWall-v0": "affenv.envs.vector:ArmWallVectorEnv",
    "affenv/ArmFree-v0": "affenv.envs.vector:ArmFreeVectorEnv",
    "affenv/ArmHuman-v0": "affenv.envs.vector:ArmHumanVectorEnv",
    "affenv/ArmWallResidual-v0": "agents.residual_vector:ArmWallResidualVectorEnv",
    "affenv/ArmHumanResidual-v0": "agents.residual_vector:ArmHumanResidualVectorEnv",
}
#: the base envs' native vector envs (affenv.envs.vector)
VECTOR_ENV_IDS: list[str] = [env_id for env_id, entry in _VECTOR_VARIANTS.items()
                             if entry.startswith("affenv.")]

ENV_IDS: list[str] = []
for _env_id, _entry_point in _VARIANTS.items():
    if _env_id not in registry:
        register(id=_env_id, entry_point=_entry_point,
                 vector_entry_point=_VECTOR_VARIANTS.get(_env_id))
    ENV_IDS.append(_env_id)

__all__ = [
    "ENV_IDS",
    "VECTOR_ENV_IDS",
    "OBSERVATION_FIELDS",
    "ArmParameters",
    "Observation",
    "TargetImpedance",
    "unpack_observation",
]
