"""pygame drawing of the arm, the wall, the x_d and x_r traces and the contact force.

One off-screen Surface serves both render modes: ``rgb_array`` reads its pixels and
``human`` blits it to a window. Without a display (no ``DISPLAY``/``WAYLAND_DISPLAY``)
SDL's dummy video driver is used, so ``human`` mode runs headless (nothing is shown).

``human`` mode keeps to real time: the environment renders after every step, each step is
``env.dt`` of simulated time (``metadata["render_fps"] = round(1 / env.dt)`` steps per
second), and the renderer waits until the wall clock has caught up with the simulation; it
draws at most :data:`HUMAN_MAX_FPS` frames per second of wall time and skips the rest (a
1 kHz environment would otherwise spend more time drawing than simulating).
"""

from __future__ import annotations

import math
import os
import time
from collections import deque
from typing import Any, Protocol

import numpy as np

os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
import pygame  # noqa: E402

from affenv.parts.record import info_value  # noqa: E402
from affenv.sim.model import ArmParameters, elbow_position  # noqa: E402
from affenv.sim.world import WallParameters  # noqa: E402

SCREEN_SIZE = 500
# Visible world window (m): x from -1.0 to 1.2, y from -0.3 to 1.9.
_VIEW_X0, _VIEW_Y0, _VIEW_SPAN = -1.0, -0.3, 2.2
_PIXELS_PER_M = SCREEN_SIZE / _VIEW_SPAN
# Contact-force arrow length per newton (m/N).
_ARROW_M_PER_N = 0.02
_ARROW_MAX_M = 0.6
#: Most frames drawn per second of wall time in ``human`` mode.
HUMAN_MAX_FPS = 60
# If the loop falls this far (s) behind real time (a slow policy, a pause between
# episodes), the schedule restarts from now instead of rushing to catch up.
_MAX_LAG = 0.1

_BACKGROUND = (250, 250, 250)
_LINK = (60, 60, 70)
_JOINT = (200, 80, 40)
_WALL = (120, 120, 120)
_DESIRED = (150, 190, 240)
_REFERENCE = (40, 170, 80)
_FORCE = (220, 30, 30)


class Drawn(Protocol):
    """What the renderer reads of an environment (:class:`affenv.envs.ArmContactEnv`):
    its public values, the traces of ``x_d`` and ``x_r`` (m), the wall, the arm and the
    end-effector radius (m)."""

    metadata: dict[str, Any]
    traces: tuple[deque, deque]
    wall: WallParameters | None
    arm_params: ArmParameters
    ee_radius: float

    def state_values(self) -> tuple[float, ...]: ...


def _to_screen(x: float, y: float) -> tuple[int, int]:
    return (int(round((x - _VIEW_X0) * _PIXELS_PER_M)),
            int(round(SCREEN_SIZE - (y - _VIEW_Y0) * _PIXELS_PER_M)))


class ArmRenderer:
    """Draws an environment (:class:`Drawn`) with the traces of ``x_d`` and ``x_r``."""

    def __init__(self, env: Drawn, human: bool) -> None:
        self.human = human
        self.surface = pygame.Surface((SCREEN_SIZE, SCREEN_SIZE))
        self.window = None
        if human:
            if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
                os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
            pygame.display.init()
            self.window = pygame.display.set_mode((SCREEN_SIZE, SCREEN_SIZE))
            pygame.display.set_caption("affenv")
            self.fps = env.metadata["render_fps"]
            self._start = time.perf_counter()  # wall time of frame 0 of the schedule
            self._frames = 0  # render calls since then, one per env step
            self._last_drawn = -math.inf

    def _keep_real_time(self) -> bool:
        """Wait until the wall clock reaches this step's time; True if a frame is due."""
        self._frames += 1
        due = self._start + self._frames / self.fps
        now = time.perf_counter()
        if now > due + _MAX_LAG:  # behind: restart the schedule here
            self._start, self._frames, due = now, 0, now
        elif due - now > 1e-3:
            time.sleep(due - now)
            now = due
        if now - self._last_drawn < 1.0 / HUMAN_MAX_FPS:
            return False
        self._last_drawn = now
        return True

    def render(self, env: Drawn) -> np.ndarray | None:
        if self.human:
            pygame.event.pump()
            if not self._keep_real_time():
                return None
        surf = self.surface
        surf.fill(_BACKGROUND)
        if env.wall is not None:
            wx, _ = _to_screen(env.wall.position, 0.0)
            pygame.draw.rect(surf, _WALL, pygame.Rect(wx, 0, SCREEN_SIZE - wx, SCREEN_SIZE))
        # Base plate.
        bx, by = _to_screen(0.0, 0.0)
        pygame.draw.rect(surf, _LINK, pygame.Rect(bx - 15, by, 30, 8))

        values = env.state_values()
        x_d = info_value(values, "x_d")
        x_r = info_value(values, "x_r")
        x = info_value(values, "x")
        # x_d wide underneath, x_r narrow on top: where they coincide both stay visible.
        for trace, color, width in zip(env.traces, (_DESIRED, _REFERENCE), (6, 2), strict=True):
            if len(trace) > 1:
                pygame.draw.lines(surf, color, False, [_to_screen(*p) for p in trace], width)

        elbow = elbow_position(info_value(values, "q"), env.arm_params)
        points = [_to_screen(0.0, 0.0), _to_screen(*elbow), _to_screen(*x)]
        pygame.draw.lines(surf, _LINK, False, points, 8)
        for p in points[:2]:
            pygame.draw.circle(surf, _JOINT, p, 7)
        radius_px = max(3, int(env.ee_radius * _PIXELS_PER_M))
        pygame.draw.circle(surf, _LINK, points[2], radius_px)
        pygame.draw.circle(surf, _DESIRED, _to_screen(*x_d), 5)
        pygame.draw.circle(surf, _REFERENCE, _to_screen(*x_r), 4)

        # The force the surroundings apply to the end-effector: -tau_e.
        fx, fy = info_value(values, "tau_e")
        magnitude = (fx * fx + fy * fy) ** 0.5
        if magnitude > 0:
            tip = x
            # Long arrows (impacts of hundreds of N) are capped at _ARROW_MAX_M.
            scale = min(_ARROW_M_PER_N, _ARROW_MAX_M / magnitude)
            end = _to_screen(tip[0] - scale * fx, tip[1] - scale * fy)
            pygame.draw.line(surf, _FORCE, points[2], end, 4)
            pygame.draw.circle(surf, _FORCE, end, 5)

        if self.human:
            self.window.blit(surf, (0, 0))
            pygame.display.flip()
            return None
        return np.transpose(pygame.surfarray.array3d(surf), (1, 0, 2)).copy()

    def close(self) -> None:
        if self.window is not None:
            pygame.display.quit()
            self.window = None
