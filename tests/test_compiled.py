"""The compiled laws (``baselines.laws``): batch rows equal single environments bit for bit,
the machine code is cached on disk, and without numba the same functions run uncompiled,
with a warning and the same numbers."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines import AFFTCFIC, AFIC, AFFTCFICConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("cls", [AFFTCFIC, AFIC])
def test_batch_rows_equal_single_environments_bit_for_bit(cls):
    """Three environments stepped by one batched controller and, alongside, each by its own
    single-environment controller (with an episode restart of one row): every action and
    every diagnostic agrees exactly (the kernels loop over rows with the same arithmetic)."""
    n, steps = 3, 400
    envs = [gym.make("affenv/ArmWall-v0") for _ in range(n)]
    singles = [cls.from_env(env) for env in envs]
    batch = cls.from_env(envs[0])
    obs = np.stack([env.reset(seed=i)[0] for i, env in enumerate(envs)])
    for k in range(steps):
        start = np.zeros(n, dtype=bool)
        if k == 250:
            start[1] = True  # restart row 1's controller mid-episode
        action, _ = batch.predict(obs, episode_start=start)
        last = batch.last
        for i in range(n):
            one, _ = singles[i].predict(obs[i], episode_start=np.array([start[i] or k == 0]))
            assert np.array_equal(one, action[i]), (k, i)
            for key, value in singles[i].last.items():
                assert np.array_equal(value[0], last[key][i]), (k, i, key)
        obs = np.stack([env.step(a)[0] for env, a in zip(envs, action, strict=True)])


def test_many_rules_run_as_few_do():
    """The sums run in plain order over any number of rules (no block of numpy's summation
    order bounds them): 40 rules give a finite force, batch rows equal to single ones."""
    config = AFFTCFICConfig(n_rules=40)
    envs = [gym.make("affenv/ArmWall-v0") for _ in range(2)]
    batch, single = AFFTCFIC.from_env(envs[0], config), AFFTCFIC.from_env(envs[1], config)
    obs = np.stack([env.reset(seed=i)[0] for i, env in enumerate(envs)])
    for _ in range(50):
        action, _ = batch.predict(obs)
        one, _ = single.predict(obs[1])
        assert np.all(np.isfinite(action)) and np.array_equal(one, action[1])
        obs = np.stack([env.step(a)[0] for env, a in zip(envs, action, strict=True)])


def test_non_finite_weights_raise_naming_the_state():
    ctrl = AFFTCFIC()
    obs = np.zeros(22)
    obs[0:2] = 0.6
    ctrl.predict(obs)
    ctrl.model.w_g[:] = np.inf
    with np.errstate(invalid="ignore"), pytest.raises(FloatingPointError, match="non-finite"):
        ctrl.predict(obs)


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, env=dict(os.environ, PYTHONPATH=str(ROOT), **env),
                          timeout=600, check=False)


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_compiled_code_is_cached_on_disk():
    """A fresh process loads the kernels from numba's cache instead of compiling them (the
    first call of a newcomer's first run compiles; later runs only load)."""
    code = ("import numpy as np; from baselines import AFFTCFIC; from baselines import laws; "
            "AFFTCFIC().predict(np.full(22, 0.5)); k = laws.compiled(); "
            "print(sum(k.afftcfic.stats.cache_hits.values()))")
    _python(code)  # compiles if no cache exists yet
    out = _python(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["1"], out.stdout


def test_environments_and_simple_controllers_do_not_load_numba():
    code = ("import sys, gymnasium as gym, affenv, baselines; env = gym.make('affenv/ArmWall-v0'); "
            "obs, _ = env.reset(seed=0); baselines.PD.from_env(env).predict(obs); "
            "baselines.Oracle.from_env(env).predict(obs); print('numba' in sys.modules)")
    out = _python(code)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False"]


_ROLLOUT = """
import sys
if sys.argv[1] == "blocked":
    sys.modules["numba"] = None  # as if numba were not installed
import warnings
import gymnasium as gym
import numpy as np
import affenv
from baselines import AFFTCFIC, AFIC
out = {}
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    for cls in (AFFTCFIC, AFIC):
        env = gym.make("affenv/ArmWall-v0")
        ctrl = cls.from_env(env)
        obs, _ = env.reset(seed=0)
        acts, g = [], []
        for _ in range(150):
            a, _ = ctrl.predict(obs)
            acts.append(a)
            g.append(ctrl.internal_state()["g_hat"])
            obs, *_ = env.step(a)
        out[cls.name + "_act"] = np.array(acts)
        out[cls.name + "_g_hat"] = np.array(g)
np.savez(sys.argv[2], **out)
print(sum("numba is not available" in str(w.message) for w in caught))
"""


def test_without_numba_the_same_functions_run_uncompiled_with_the_same_results(tmp_path):
    runs = {}
    for mode in ("compiled", "blocked"):
        path = tmp_path / f"{mode}.npz"
        out = subprocess.run([sys.executable, "-c", _ROLLOUT, mode, str(path)], cwd=ROOT,
                             capture_output=True, text=True, timeout=600, check=False,
                             env=dict(os.environ, PYTHONPATH=str(ROOT)))
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == (["1"] if mode == "blocked" else ["0"]), out.stdout
        runs[mode] = np.load(path)
    for key in runs["compiled"].files:
        assert np.array_equal(runs["compiled"][key], runs["blocked"][key]), key


def test_pickled_controller_continues_identically():
    """A pickled AFFTCFIC (as inside a pickled residual env) carries its state, not stale
    copies of its diagnostic views."""
    import pickle

    env = gym.make("affenv/ArmWall-v0")
    ctrl = AFFTCFIC.from_env(env)
    obs, _ = env.reset(seed=0)
    for _ in range(50):
        action, _ = ctrl.predict(obs)
        obs, *_ = env.step(action)
    clone = pickle.loads(pickle.dumps(ctrl))
    assert np.array_equal(clone.internal_state()["xi1"], ctrl.internal_state()["xi1"])
    for _ in range(20):
        a1, _ = ctrl.predict(obs)
        a2, _ = clone.predict(obs)
        assert np.array_equal(a1, a2)
        for key, value in ctrl.internal_state().items():
            assert np.array_equal(value, clone.internal_state()[key]), key
        obs, *_ = env.step(a1)


def test_a_kernel_cache_older_than_a_module_it_compiles_from_is_dropped(tmp_path, monkeypatch):
    """numba keys a kernel's cache on its own file only: the index of ``kernels.py``'s
    machine code goes when ``parts.py`` (whose functions it compiles) is newer."""
    import importlib

    from affenv.util.compiled import drop_stale_machine_code

    (tmp_path / "parts.py").write_text("def f(x):\n    return x\n")
    (tmp_path / "kernels.py").write_text("")
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old = cache / "kernels.hold-10.py311.nbi"
    other = cache / "somethingelse.hold-10.py311.nbi"
    for path in (old, other):
        path.write_text("")
        os.utime(path, (1_000_000, 1_000_000))
    monkeypatch.syspath_prepend(str(tmp_path))
    parts, kernels = importlib.import_module("parts"), importlib.import_module("kernels")
    assert drop_stale_machine_code(kernels.__name__, (parts,)) == 1
    assert not old.exists() and other.exists()
    fresh = cache / "kernels.hold-10.py311.nbi"
    fresh.write_text("")  # written after parts.py: kept
    assert drop_stale_machine_code(kernels.__name__, (parts,)) == 0 and fresh.exists()
