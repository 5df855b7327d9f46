"""The core install (``pip install affenv``, no extras) is enough for the environments, the
controllers, protocol scoring and the leaderboard: checked here with the extras' packages
made unimportable in a fresh interpreter (a fresh venv is measured in docs/install.md)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

#: what only the extras bring (rl, dev's cross-check, ray, bench)
EXTRAS_ONLY = ("pandas", "arch", "rliable", "torch", "stable_baselines3", "yaml", "optuna",
               "ray", "tensorboard", "rich", "mujoco")

_BLOCK = f"""
import importlib.abc, sys
class _ExtrasOnly(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {EXTRAS_ONLY!r}:
            raise ImportError(f"{{name}} comes with an extra, not the core install")
sys.meta_path.insert(0, _ExtrasOnly())
"""


def _run_core(code: str, tmp_path) -> str:
    script = tmp_path / "core.py"
    script.write_text(_BLOCK + textwrap.dedent(code))
    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


def test_the_core_makes_every_environment_and_resolves_every_method(tmp_path):
    out = _run_core("""
        import gymnasium as gym
        import affenv
        from affenv.benchmark.methods import registered
        try:
            import torch  # noqa: F401
        except ImportError:
            print("blocked")
        for env_id in affenv.ENV_IDS:
            env = gym.make(env_id)
            env.reset(seed=0)
            env.step(env.action_space.sample())
            env.close()
        print(len(affenv.ENV_IDS), "made;", len(registered()), "methods")
    """, tmp_path)
    assert "blocked" in out and "5 made" in out


@pytest.mark.slow  # three protocol episodes and the leaderboard: about 20 s
def test_the_core_scores_a_controller_and_prints_the_leaderboard_with_it(tmp_path):
    out = _run_core("""
        from affenv.benchmark.cli import main
        assert main(["--protocol", "v2", "--methods", "PD", "--tasks", "affenv/ArmWall-v0",
                     "--presets", "train", "--seeds", "10000", "--out", "scores",
                     "--no-figures", "--no-progress", "--workers", "1"]) == 0
        assert main(["--protocol", "v2", "--leaderboard", "scores/scores.json"]) == 0
    """, tmp_path)
    assert "| rank | method | headline" in out and "ConstantGains-v2" in out
