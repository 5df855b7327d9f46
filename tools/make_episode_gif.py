"""Make the README's animation: one episode of affenv/ArmWall-v0 as a real-time GIF.

    python tools/make_episode_gif.py                      # docs/arm_wall_episode.gif
    python tools/make_episode_gif.py --controller PD --fps 25 --out /tmp/pd.gif

The frames come from the environment's own ``rgb_array`` rendering through
:class:`affenv.envs.wrappers.RenderEvery`, which draws one frame every ``1 / fps`` s of simulated
time, so the GIF plays in real time (a 10 s episode lasts 10 s). Pillow writes it, scaled
down and with a small palette, to stay well under 2 MB.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image, ImageDraw  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import affenv  # noqa: E402,F401  (registers the IDs)
from affenv.envs.wrappers import RenderEvery  # noqa: E402
from baselines.registry import build_controller, controller_names  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def episode_frames(controller_name: str, fps: float, seed: int,
                   env_kwargs: dict) -> tuple[list[np.ndarray], list[float], int]:
    """The episode's frames, their simulated times (s) and the wrapper's frame rate."""
    env = RenderEvery(gym.make("affenv/ArmWall-v0", render_mode="rgb_array", **env_kwargs),
                      fps=fps)
    controller = build_controller(controller_name, env)
    obs, info = env.reset(seed=seed)
    frames, times = list(env.render()), [info["t"]]
    done = False
    while not done:
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        new = env.render()
        frames += new
        times += [info["t"]] * len(new)
        done = terminated or truncated
    rate = env.metadata["render_fps"]
    env.close()
    return frames, times, rate


def write_gif(frames: list[np.ndarray], times: list[float], rate: int, path: Path,
              size: int, caption: str, colors: int) -> None:
    images = []
    for frame, t in zip(frames, times, strict=True):
        image = Image.fromarray(frame).resize((size, size), Image.Resampling.LANCZOS)
        draw = ImageDraw.Draw(image)
        draw.text((8, 6), f"{caption}   t = {t:4.1f} s", fill=(30, 30, 30))
        images.append(image.quantize(colors=colors, method=Image.Quantize.MEDIANCUT,
                                     dither=Image.Dither.NONE))
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], loop=0,
                   duration=round(1000 / rate), optimize=True, disposal=1)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--controller", default="AFFTCFIC-tuned",
                        help=f"one of {controller_names()}")
    parser.add_argument("--fps", type=float, default=20.0,
                        help="frames per second of the GIF (real time)")
    parser.add_argument("--size", type=int, default=320, help="width and height in pixels")
    parser.add_argument("--colors", type=int, default=32, help="palette size")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--env-kwargs", type=json.loads, default={},
                        help="JSON dict of environment kwargs")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "arm_wall_episode.gif")
    args = parser.parse_args(argv)
    if args.controller not in controller_names():
        parser.error(f"--controller must be one of {controller_names()}")
    frames, times, rate = episode_frames(args.controller, args.fps, args.seed, args.env_kwargs)
    write_gif(frames, times, rate, args.out, args.size, args.controller, args.colors)
    size = args.out.stat().st_size
    print(f"wrote {args.out}: {len(frames)} frames at {rate} fps "
          f"({len(frames) / rate:.1f} s), {size / 1e6:.2f} MB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
