"""``affenv/ArmHuman-v0``: physical human-robot interaction. A simulated human pushes,
pulls and shakes the end-effector while the arm tracks its trajectory."""

from __future__ import annotations

from typing import Any

from affenv.envs._docs import OBSERVATION_TABLE
from affenv.envs.arm_env import ArmContactEnv
from affenv.parts.human import HUMAN_EVENT_KINDS, HumanProfile, sample_human_profile


class ArmHumanEnv(ArmContactEnv):
    __doc__ = """Target-impedance tracking under a simulated human's forces.

    Instead of a wall, a human applies a force profile to the end-effector: short pushes
    (half-sine, 10-40 N), sustained pushes or pulls (5-20 N for 1-3 s) and tremor-like
    oscillation (1-5 N at 4-12 Hz), 1 to 3 events per episode at random times after 1 s,
    in random directions, all drawn from the reset seed (scaled by ``human_force_scale``).
    The force sensor reads them (``tau_e = -f_human``) and the impedance reference yields
    to them as the target impedance prescribes.
    """ + OBSERVATION_TABLE + """
    ## Starting state

    As ``affenv/ArmWall-v0``. ``reset(options={"human_profile": HumanProfile(...)})`` pins
    an exact profile instead of drawing one; ``info["human_profile"]`` at reset lists the
    profile drawn.

    ## Arguments

    ``human_force_scale`` (>= 0, multiplies every drawn force), ``human_events`` (a subset
    of ``("push", "sustained", "tremor")``); all other keyword arguments of
    :class:`affenv.envs.arm_env.ArmContactEnv` except the wall's.
    """

    def __init__(self, human_force_scale: float = 1.0,
                 human_events: tuple[str, ...] = HUMAN_EVENT_KINDS, **kwargs: Any) -> None:
        for key in ("wall", "wall_x", "wall_stiffness", "wall_damping", "wall_friction"):
            if key in kwargs:
                raise ValueError(f"{key} is not an argument of ArmHuman (the human replaces "
                                 f"the wall)")
        super().__init__(wall=None, **kwargs)
        self.human_events = tuple(human_events)
        self.human_force_scale = float(human_force_scale)
        # Validate now rather than at the first reset.
        sample_human_profile(self.np_random, self.duration, self.human_force_scale,
                             self.human_events)
        self._human = HumanProfile()

    def _reset_options(self, options: dict[str, Any]) -> None:
        pinned = options.pop("human_profile", None)
        if pinned is not None:
            if not isinstance(pinned, HumanProfile):
                raise ValueError(f"options['human_profile'] must be a HumanProfile, "
                                 f"got {type(pinned).__name__}")
            self._human = pinned
        else:
            scale = self.human_force_scale
            if self.scenario.human_force_scale is not None:
                scale *= self.scenario.human_force_scale
            self._human = sample_human_profile(self.np_random, self.duration, scale,
                                               self.human_events)

    def _extra_option_names(self) -> str:
        return ", 'human_profile'"

    def _external_force(self, t: float) -> tuple[float, float]:
        return self._human(t)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        obs, info = super().reset(seed=seed, options=options)
        info["human_profile"] = repr(self._human)
        return obs, info
