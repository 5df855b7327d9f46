"""Wrappers for affenv environments.

:class:`RenderEvery` turns a fast environment (1 kHz by default) into frames at a rate a
video can play in real time::

    import gymnasium as gym
    from gymnasium.wrappers import RecordVideo

    import affenv
    from affenv.envs.wrappers import RenderEvery

    env = RenderEvery(gym.make("affenv/ArmWall-v0", render_mode="rgb_array"), fps=50)
    env = RecordVideo(env, "videos")  # 10 s episodes give 10 s videos at 50 fps

Without it, ``metadata["render_fps"]`` is ``round(1 / env.dt)`` (Gymnasium's convention) and
a recorder that takes one frame per step writes 1000 frames per simulated second.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np


class RenderEvery(gym.Wrapper):
    """Draw a frame at the reset and every ``every``-th step, for real-time playback.

    ``render_mode`` becomes ``"rgb_array_list"`` (Gymnasium's convention for frames that
    do not arrive one per call): :meth:`render` returns the frames drawn since the previous
    call, usually ``[]`` or one frame, and ``metadata["render_fps"]`` is the rate at which
    they play in real time, ``round(1 / (every * env.dt))``. The wrapped environment draws
    nothing on the other steps, so the simulation runs at almost full speed.

    ``gymnasium.wrappers.RecordVideo`` on top of it records one frame per drawn frame
    (it warns once that a call returned no frame). Collecting them yourself::

        frames = env.reset(seed=0) and env.render()
        ...  # after each step: frames += env.render()

    Args:
        env: an environment with ``render_mode="rgb_array"`` and a ``dt`` (s per step).
        fps: frames per second of real time (default 50); ``every`` is then
            ``max(1, round(1 / (fps * dt)))``.
        every: draw every this many steps instead (give ``fps`` or ``every``, not both).
    """

    def __init__(self, env: gym.Env, fps: float | None = None, every: int | None = None
                 ) -> None:
        super().__init__(env)
        if env.render_mode != "rgb_array":
            raise ValueError(f"RenderEvery needs an environment made with "
                             f"render_mode='rgb_array', got {env.render_mode!r}")
        dt = float(env.unwrapped.dt)
        if every is not None and fps is not None:
            raise ValueError("give fps or every, not both")
        if every is None:
            fps = 50.0 if fps is None else fps
            if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
                raise ValueError(f"fps must be a positive number, got {fps!r}")
            every = max(1, round(1.0 / (fps * dt)))
        elif not (isinstance(every, (int, np.integer)) and every >= 1):
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        self.every = int(every)
        self.metadata = {**env.metadata, "render_fps": int(round(1.0 / (self.every * dt)))}
        self._frames: list[np.ndarray] = []
        self._steps = 0

    @property
    def render_mode(self) -> str:
        return "rgb_array_list"

    def reset(self, **kwargs: Any):
        obs, info = self.env.reset(**kwargs)
        self._steps = 0
        self._frames = [self.env.render()]
        return obs, info

    def step(self, action: Any):
        out = self.env.step(action)
        self._steps += 1
        if self._steps % self.every == 0:
            self._frames.append(self.env.render())
        return out

    def render(self) -> list[np.ndarray]:
        """The frames drawn since the last call (and forget them)."""
        frames, self._frames = self._frames, []
        return frames
