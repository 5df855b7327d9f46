"""Regenerate ``tests/data/reference_trajectories.npz``: each baseline on the default wall.

The file holds, for every controller of :data:`baselines.CONTROLLERS` with its default
(paper) configuration on the default ``affenv/ArmWall-v0`` (compliant wall at 0.8 m, the
paper's circle, 10 s, dt = 1 ms, seed 0), the end-effector position ``x`` (m), the applied
force ``tau`` (N) and the contact force ``tau_e`` (N), every ``SUBSAMPLE`` physics steps,
in float64, plus a ``meta`` JSON string (commit, versions, date, the reason given).
``tests/test_reference_laws.py`` compares a fresh run with it at a tight tolerance.

Regenerate only on purpose, when a change is *meant* to move the trajectories (a fix in a
control law, the plant or the contact model), never to make a failing test pass without
knowing why, and say why in the commit that updates the file::

    python tools/make_reference_trajectories.py --reason "wall damping now ..."
    python tools/make_reference_trajectories.py --check    # compare only, write nothing

``--check`` prints, per controller and signal, the largest difference from the stored file.
"""

from __future__ import annotations

import argparse
import datetime
import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401  (registers the environments)
from baselines import CONTROLLERS

ROOT = Path(__file__).resolve().parents[1]
PATH = ROOT / "tests" / "data" / "reference_trajectories.npz"
SIGNALS = ("x", "tau", "tau_e")
SUBSAMPLE = 10  # physics steps (10 ms)
SEED = 0


def reference_signals(name: str) -> dict[str, np.ndarray]:
    """One episode of controller ``name`` on the default wall: ``signal -> (samples, 2)``,
    from the reset state to the last step, every ``SUBSAMPLE`` physics steps."""
    env = gym.make("affenv/ArmWall-v0")
    controller = CONTROLLERS[name].from_env(env)
    obs, info = env.reset(seed=SEED)
    rows = {s: [np.array(info[s], dtype=float)] for s in SIGNALS}
    start = np.array([True])
    while True:
        action, _ = controller.predict(obs, episode_start=start)
        start = np.array([False])
        obs, _, terminated, truncated, info = env.step(action)
        for s in SIGNALS:
            rows[s].append(np.array(info[s], dtype=float))
        if terminated:
            raise RuntimeError(f"{name} failed on the default wall: {info['failure']}")
        if truncated:
            break
    return {s: np.stack(v)[::SUBSAMPLE] for s, v in rows.items()}


def key(name: str, signal: str) -> str:
    return f"{name}__{signal}"


def load(path: Path = PATH) -> tuple[dict[str, np.ndarray], dict]:
    """The stored arrays (``key(name, signal) -> array``) and the metadata."""
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files if k != "meta"}
        meta = json.loads(str(data["meta"]))
    return arrays, meta


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True,
                              check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _versions() -> dict[str, str]:
    import platform

    import pymunk

    return {"python": platform.python_version(), "numpy": np.__version__,
            "pymunk": pymunk.version, "gymnasium": gym.__version__,
            "machine": platform.machine()}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--reason", help="why the trajectories are regenerated (stored)")
    mode.add_argument("--check", action="store_true", help="compare with the file only")
    args = parser.parse_args(argv)
    fresh = {key(name, s): v for name in CONTROLLERS
             for s, v in reference_signals(name).items()}
    if args.check:
        stored, meta = load()
        print(f"stored: {meta}")
        for k, v in fresh.items():
            diff = np.max(np.abs(v - stored[k])) if k in stored else float("nan")
            print(f"{k:20s} max |fresh - stored| = {diff:.3g}")
        return 0
    dirty = bool(_git("status", "--porcelain", "--", "affenv", "baselines"))
    meta = {"commit": _git("rev-parse", "HEAD"), "package_code_uncommitted": dirty,
            "date": datetime.date.today().isoformat(), "reason": args.reason,
            "subsample": SUBSAMPLE, "seed": SEED, "signals": list(SIGNALS),
            "controllers": list(CONTROLLERS), "versions": _versions()}
    PATH.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(PATH, meta=np.array(json.dumps(meta)), **fresh)
    print(f"wrote {PATH} ({PATH.stat().st_size / 1024:.0f} KiB): {meta}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
