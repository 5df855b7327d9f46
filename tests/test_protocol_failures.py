"""How the protocol charges a failed episode, written from its definition
(``affenv.benchmark.protocol``)::

    J = ( sum_{k=1..n} c_k + P * (N - n) ) / N

over the ``n`` physics steps the episode completed, ``P`` per step not completed, the step
that failed included. The costs ``c_k`` are computed here by hand from the recorded
signals (never through ``physics_step_cost`` or ``TargetImpedance.residual``). Failures are real:
a policy that applies 10^6 N m in a joint-torque env under the ``nominal`` preset (no
actuator delay, no drawn torque limit) makes the joint speed pass its limit in the very
physics step it acts, so the step that fails is the one the test chooses.
"""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

from affenv.benchmark import V1
from affenv.benchmark import methods as methods_module
from affenv.benchmark import protocol as protocol_module
from affenv.benchmark.methods import Method
from affenv.benchmark.protocol import Protocol, episode_cost
from affenv.benchmark.scoring import (
    run_policy_episode,
    score_batch,
    score_episode,
    without_failing_step,
)
from affenv.envs.rollout import Rollout
from affenv.parts.impedance import TargetImpedance

WALL = "affenv/ArmWall-v0"
#: a 0.2 s version of v1 (N = 200 physics steps) whose task env takes joint torques
STEPS = 200
BANG = 1e6  # N m: the joint speed limit (200 rad/s) is passed within one 1 ms step


class _TorqueProtocol(Protocol):
    def env_kwargs(self, preset: str) -> dict:
        return {**super().env_kwargs(preset), "action_mode": "joint_torque",
                "torque_limit": 10 * BANG}


SHORT = _TorqueProtocol(**{**dataclasses.asdict(V1), "version": "test-short",
                           "duration": STEPS * V1.dt})


# ------------------------------------------------------------------ the definition, by hand
def _hand_step_costs(rollout: Rollout, impedance: TargetImpedance, protocol: Protocol
                     ) -> np.ndarray:
    """``c_k`` for every sample after the reset's, from the recorded signals."""
    out = []
    for k in range(1, len(rollout.t)):
        e = rollout["x"][k] - rollout["x_r"][k]
        c = (e[0] ** 2 + e[1] ** 2) / protocol.error_scale ** 2
        if rollout["in_contact"][k]:
            xddot = (rollout["xdot"][k] - rollout["xdot"][k - 1]) / protocol.dt
            r = (impedance.mass @ (rollout["xddot_d"][k] - xddot)
                 + impedance.damping @ (rollout["xdot_d"][k] - rollout["xdot"][k])
                 + impedance.stiffness @ (rollout["x_d"][k] - rollout["x"][k])
                 - rollout["tau_e"][k])
            c += protocol.force_weight * (r[0] ** 2 + r[1] ** 2) / protocol.force_scale ** 2
        out.append(c)
    return np.array(out)


def _definition(step_costs: np.ndarray, completed: int, failed: bool, protocol: Protocol
                ) -> float:
    n = protocol.physics_steps
    missing = n - completed if failed else 0
    return (float(np.sum(step_costs[:completed])) + protocol.failure_cost * missing) / n


def _synthetic(samples: int, failure: str | None, seed: int = 0) -> Rollout:
    rng = np.random.default_rng(seed)
    signals = {k: rng.normal(0.0, 0.01, (samples, 2)) for k in
               ("x", "x_r", "xdot", "xddot_d", "xdot_d", "x_d", "tau_e")}
    signals["tau_e"] *= 1e3
    signals["in_contact"] = rng.random(samples) < 0.5
    return Rollout(t=np.arange(samples) * V1.dt, signals=signals, failure=failure, dt=V1.dt)


@pytest.mark.parametrize("failing_step", [1, 2, 7, STEPS - 1, STEPS])
def test_a_failed_episode_is_charged_its_completed_steps_and_p_per_step_not_completed(
        failing_step):
    """The trace of an episode that failed at step m holds the reset and steps 1 .. m - 1:
    those are charged their own cost, steps m .. N the failure cost each."""
    impedance = TargetImpedance()
    rollout = _synthetic(failing_step, "joint speed above 200.0 rad/s")
    cost = episode_cost(rollout, impedance, SHORT)
    completed = failing_step - 1
    hand = _hand_step_costs(rollout, impedance, SHORT)
    assert cost.completed_steps == completed
    assert cost.cost == pytest.approx(_definition(hand, completed, True, SHORT), rel=1e-12)
    assert cost.tracking + cost.force == pytest.approx(float(np.sum(hand)) / STEPS, rel=1e-12)
    if failing_step == 1:  # nothing completed: the whole episode at the failure cost
        assert cost.cost == SHORT.failure_cost


def test_an_episode_that_did_not_fail_is_charged_every_step_and_nothing_more():
    impedance = TargetImpedance()
    rollout = _synthetic(STEPS + 1, None)
    cost = episode_cost(rollout, impedance, SHORT)
    hand = _hand_step_costs(rollout, impedance, SHORT)
    assert cost.completed_steps == STEPS
    assert cost.cost == pytest.approx(float(np.sum(hand)) / STEPS, rel=1e-12)
    with pytest.raises(ValueError, match="more than the protocol's"):
        episode_cost(_synthetic(STEPS + 2, None), impedance, SHORT)


# ------------------------------------------------------------------ real failures
class Bang:
    """Zero torque until step ``k`` (1-based) of each row, then +-10^6 N m: the episode
    fails at physics step ``k`` exactly. ``Bang.ks``: each row's ``k`` (a batch's rows in
    order; a single env is row 0)."""

    ks: tuple[int, ...] = (3,)

    def __init__(self, env) -> None:
        self.n = 0

    def reset(self) -> None:
        self.n = 0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(observation)
        rows = obs.shape[0] if obs.ndim == 2 else 1
        if episode_start is not None and np.any(episode_start):
            self.n = 0
        self.n += 1
        action = np.zeros((rows, 2), np.float32)
        ks = np.resize(np.array(self.ks), rows)  # one k given: every row's
        action[ks <= self.n] = (BANG, -BANG)
        return (action if obs.ndim == 2 else action[0]), state


class Diverging(Bang):
    """Raises ``FloatingPointError`` at step ``k`` of row 0 (its own state diverged)."""

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        action, state = super().predict(observation, state, episode_start, deterministic)
        if self.n >= self.ks[0]:
            raise FloatingPointError("the policy's estimate overflowed")
        return np.zeros_like(action), state


@pytest.fixture
def short_protocol(monkeypatch):
    monkeypatch.setitem(protocol_module.PROTOCOLS, SHORT.version, SHORT)
    methods_module.registered()  # the entry points first: ours must not be replaced
    for name, cls in (("test-bang", Bang), ("test-diverging", Diverging)):
        monkeypatch.setitem(methods_module._METHODS, name,
                            Method(name, cls, description="test", batched=True))
    return SHORT


def _task_episode(ks: tuple[int, ...], seed: int = 10_000):
    """The task env's own episode of ``Bang`` and its hand costs."""
    Bang.ks = ks
    env = gym.make(WALL, **SHORT.env_kwargs("nominal"))
    try:
        run = run_policy_episode(env, Bang(env), seed)
    finally:
        env.close()
    return run


@pytest.mark.parametrize("k", [1, 2, 50, STEPS])
def test_the_scorer_charges_a_real_failure_from_its_step(short_protocol, monkeypatch, k):
    monkeypatch.setattr(Bang, "ks", (k,))
    run = _task_episode((k,))
    assert run.episode.failure is not None and len(run.episode.t) == k + 1  # reset + k steps
    physics = without_failing_step(run.episode)
    assert len(physics.t) == k  # the failing step is not a completed one
    hand = _hand_step_costs(physics, run.impedance, SHORT)
    expected = _definition(hand, k - 1, True, SHORT)
    Bang.ks = (k,)
    record = score_episode("test-bang", WALL, "nominal", 10_000, SHORT.version)
    assert record["failure"] and record["failure_reason"] == run.episode.failure
    assert record["completed_steps"] == k - 1
    assert record["cost"] == pytest.approx(expected, rel=1e-12)
    assert record["cost"] >= SHORT.failure_cost * (STEPS - k + 1) / STEPS


def test_a_batch_charges_each_row_its_own_failure(short_protocol, monkeypatch):
    """Rows failing at different steps (and one not failing) in one batch get the records
    of their single episodes."""
    ks = (1, 4, STEPS, 10 * STEPS)
    seeds = [10_000, 10_001, 10_002, 10_003]
    monkeypatch.setattr(Bang, "ks", ks)
    # nominal: the presets with perturbations draw their own torque limit and delay
    batch = score_batch("test-bang", WALL, "nominal", seeds, SHORT.version)
    for k, seed, record in zip(ks, seeds, batch, strict=True):
        monkeypatch.setattr(Bang, "ks", (k,))
        single = score_episode("test-bang", WALL, "nominal", seed, SHORT.version)
        assert record["completed_steps"] == min(k - 1, STEPS)
        assert record["failure"] == (k <= STEPS)
        for key in ("cost", "cost_tracking", "cost_force", "failure", "failure_reason",
                    "completed_steps"):
            assert record[key] == single[key], (k, key)


def test_a_diverged_policy_is_a_failure_at_the_start_alone_or_in_a_batch(short_protocol,
                                                                         monkeypatch):
    monkeypatch.setattr(Bang, "ks", (5,))
    record = score_episode("test-diverging", WALL, "nominal", 10_000, SHORT.version)
    assert record["failure"] and "policy diverged" in record["failure_reason"]
    assert record["completed_steps"] == 0 and record["cost"] == SHORT.failure_cost
    assert math.isnan(record["cost_tracking"])
    batch = score_batch("test-diverging", WALL, "hard", [10_000, 10_001], SHORT.version)
    assert [r["failure"] for r in batch] == [True, True]  # row 0's k holds for every episode
    assert all(r["cost"] == SHORT.failure_cost for r in batch)


def test_a_floating_point_error_of_the_env_is_a_bug_not_a_failure(short_protocol,
                                                                  monkeypatch):
    """Only the policy's own divergence becomes a failed episode; the same error from the
    environment (a bug in the batched or the single path) propagates."""
    from affenv.envs.vector import ArmVectorEnv

    monkeypatch.setattr(Bang, "ks", (10 * STEPS,))

    def broken(self, actions):
        raise FloatingPointError("a bug in the batched kernels")

    monkeypatch.setattr(ArmVectorEnv, "step", broken)
    with pytest.raises(FloatingPointError, match="a bug in the batched"):
        score_batch("test-bang", WALL, "hard", [10_000, 10_001], SHORT.version)
    env_class = type(gym.make(WALL).unwrapped)
    monkeypatch.setattr(env_class, "step", broken)
    with pytest.raises(FloatingPointError, match="a bug in the batched"):
        score_episode("test-bang", WALL, "nominal", 10_000, SHORT.version)


def test_the_residual_batch_falls_back_only_where_there_is_no_batched_path(monkeypatch):
    """``gym.make_vec`` refusing with ``NotBatchable`` runs one episode at a time; any other
    error of the batched residual path surfaces."""
    import affenv.benchmark.scoring as scoring
    from affenv.envs.batched import NotBatchable

    calls = []
    monkeypatch.setattr(scoring, "_one_at_a_time", lambda *a: calls.append(a) or ["fallback"])
    real_make_vec = gym.make_vec

    def refuse(*args, **kwargs):
        raise NotBatchable("no per-row state")

    monkeypatch.setattr(scoring.gym, "make_vec", refuse)
    assert score_batch("ConstantGains", WALL, "hard", [10_000, 10_001]) == ["fallback"]
    assert len(calls) == 1

    def wrong(*args, **kwargs):
        raise ValueError("a bug in the vectorised residual env's constructor")

    monkeypatch.setattr(scoring.gym, "make_vec", wrong)
    with pytest.raises(ValueError, match="a bug"):
        score_batch("ConstantGains", WALL, "hard", [10_000, 10_001])

    def broken_step(*args, **kwargs):
        venv = real_make_vec(*args, **kwargs)

        def step(actions):
            raise FloatingPointError("a bug in the vectorised residual step")

        venv.step = step
        return venv

    monkeypatch.setattr(scoring.gym, "make_vec", broken_step)
    with pytest.raises(FloatingPointError, match="a bug"):
        score_batch("ConstantGains", WALL, "hard", [10_000, 10_001])
    assert len(calls) == 1
