"""Residual RL: the residual map, the agents' initialisation and warm-up, save/load,
seeding, the training CLI (fast), and a slow learning test with a negative control."""

import json
import pickle

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils import seeding

from affenv.envs.arm_residual import draw_scenario
from affenv.envs.arm_wall import ArmWallEnv
from affenv.rollout import run_episode
from agents.algorithms import (
    ConstantPolicy,
    ResidualPPO,
    ResidualSAC,
    ResidualTD3,
    ZeroInitSACPolicy,
    ZeroPolicy,
)
from agents.evaluation import (
    TEST_SEEDS,
    TRAIN_SEED_LIMIT,
    VALIDATION_SEEDS,
    evaluate_on_seeds,
    paired_comparison,
    rollout_cost,
    run_scored_episode,
)
from baselines import CONTROLLERS

torch.set_num_threads(1)
SHORT = {"duration": 1.0}


def run_residual(env, policy, seed=None):
    obs, _ = env.reset(seed=seed)
    rewards = []
    while True:
        action, _ = policy.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(reward)
        if terminated or truncated:
            return np.array(rewards), info


def inner_seed(seed):
    """The seed the residual env passes to its base env's reset (no scenario draw)."""
    rng, _ = seeding.np_random(seed)
    return int(rng.integers(2**31 - 1))


# ------------------------------------------------------------------ the residual map
@pytest.mark.parametrize("env_id, base_cls, base", [
    ("affenv/ArmWallResidual-v0", ArmWallEnv, "AFFTCFIC"),
    ("affenv/ArmWallResidual-v0", ArmWallEnv, "PD"),
    ("affenv/ArmHumanResidual-v0", None, "AFFTCFIC"),
])
def test_zero_residual_reproduces_base_bit_for_bit(env_id, base_cls, base):
    kwargs = {"duration": 2.0, "start_noise": 0.02}
    env = gym.make(env_id, record=True, base=base, **kwargs)
    run_residual(env, ZeroPolicy(), seed=5)
    ours = env.unwrapped.physics_rollout()
    if base_cls is None:
        from affenv.envs.arm_human import ArmHumanEnv as base_cls
    plain = base_cls(**kwargs)
    ref = run_episode(plain, CONTROLLERS[base].from_env(plain), seed=inner_seed(5))
    assert len(ref.t) == len(ours.t) == 2001
    for key in ("x", "xdot", "x_r", "tau_e", "tau", "torque", "q", "dq"):
        assert np.array_equal(ours[key], ref[key]), key
    assert np.array_equal(ours.t, ref.t)


def test_zero_residual_identity_under_a_scenario_preset():
    kwargs = {"duration": 1.0, "scenario": "hard"}
    env = gym.make("affenv/ArmWallResidual-v0", record=True, **kwargs)
    run_residual(env, ZeroPolicy(), seed=3)
    plain = ArmWallEnv(**kwargs)
    ref = run_episode(plain, CONTROLLERS["AFFTCFIC"].from_env(plain), seed=inner_seed(3))
    assert np.array_equal(env.unwrapped.physics_rollout()["x"], ref["x"])
    assert env.unwrapped.inner.scenario.payload_mass > 0  # the preset was drawn


def test_residual_is_scaled_held_and_added():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, residual_scale=0.2,
                   force_bound=50.0, **SHORT)
    a = np.array([0.5, -0.25], np.float32)
    run_residual(env, ConstantPolicy(a), seed=0)
    r = env.unwrapped.physics_rollout()
    expected = a.astype(float) * 0.2 * 50.0
    np.testing.assert_array_equal(r.diagnostics["residual"], np.tile(expected, (1000, 1)))
    # no saturation here: the applied force is base + residual, exactly
    np.testing.assert_array_equal(r["tau"][1:], r.diagnostics["base_command"] + expected)


def test_residual_held_between_agent_steps_and_agent_rate():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, agent_dt=0.01, **SHORT)
    assert env.unwrapped.n_inner == 10 and env.unwrapped.episode_steps == 100
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    for _ in range(100):
        *_, truncated, _ = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    assert truncated
    res = env.unwrapped.physics_rollout().diagnostics["residual"].reshape(100, 10, 2)
    assert np.all(res == res[:, :1])  # constant within each agent step
    assert not np.all(res[1:, 0] == res[:-1, 0])
    with pytest.raises(ValueError, match="multiple"):
        gym.make("affenv/ArmWallResidual-v0", agent_dt=0.0125)


def test_action_and_sum_are_clipped():
    # max_force 15 N: the base command (gravity, impact) and the residual exceed it.
    env = gym.make("affenv/ArmWallResidual-v0", record=True, max_force=15.0,
                   residual_scale=0.3, force_bound=100.0, **SHORT)
    run_residual(env, ConstantPolicy([3.0, -7.0]), seed=0)  # clipped to (1, -1)
    r = env.unwrapped.physics_rollout()
    np.testing.assert_array_equal(r.diagnostics["residual"][0] + r.diagnostics["base_command"][0],
                                  r["tau"][1])  # residual reported as applied - base
    applied = r["tau"][1:]
    assert np.max(np.abs(applied)) <= 15.0
    raw = r.diagnostics["base_command"] + np.array([30.0, -30.0])
    np.testing.assert_array_equal(applied, np.clip(raw, -15.0, 15.0))
    assert np.any(np.abs(raw) > 15.0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan, 0.0], np.float32))


def test_reward_is_minus_the_evaluation_cost():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, duration=3.0)
    m = run_scored_episode(env, ZeroPolicy(), seed=0)
    cost = rollout_cost(env.unwrapped.physics_rollout(), env.unwrapped)
    assert m["cost"] == pytest.approx(cost["cost_tracking"] + cost["cost_force"], rel=1e-9)
    assert m["residual_share"] == 0.0 and m["cost_force"] > 0  # contact from t = 2.1 s
    # a constant residual pays its size penalty on top
    env2 = gym.make("affenv/ArmWallResidual-v0", record=True, residual_weight=0.5,
                    change_weight=0.0, **SHORT)
    rewards, info = run_residual(env2, ConstantPolicy([0.2, 0.0]), seed=0)
    assert info["reward_effort"] == pytest.approx(-0.5 * 0.04)
    assert rewards[-1] == pytest.approx(info["reward_tracking"] + info["reward_effort"])


def test_observation_layout_and_ablation():
    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    obs, info = env.reset(seed=0)
    assert obs.shape == (28,) and obs.dtype == np.float32
    np.testing.assert_allclose(obs[:2], info["x"], atol=1e-6)
    np.testing.assert_allclose(obs[16:18], info["tau_e"] / 100.0, atol=1e-6)
    np.testing.assert_allclose(obs[22:24], (info["x"] - info["x_r"]) / 0.02, atol=1e-4)
    np.testing.assert_allclose(obs[24:26], (info["xdot"] - info["xdot_r"]) / 0.2, atol=1e-4)
    np.testing.assert_allclose(obs[26:], info["base_command"] / 100.0, rtol=1e-6)
    env = gym.make("affenv/ArmWallResidual-v0", observe_base_command=False, **SHORT)
    assert env.reset(seed=0)[0].shape == (26,)
    env = gym.make("affenv/ArmWallResidual-v0", observe_base_command=False,
                   observe_error=False, **SHORT)
    assert env.reset(seed=0)[0].shape == (22,)


def test_no_base_means_the_action_is_the_command():
    env = gym.make("affenv/ArmWallResidual-v0", record=True, base=None, residual_scale=1.0,
                   **SHORT)
    run_residual(env, ConstantPolicy([0.1, 0.3]), seed=0)
    r = env.unwrapped.physics_rollout()
    np.testing.assert_array_equal(r.diagnostics["base_command"], 0.0)
    expected = np.float32([0.1, 0.3]).astype(float) * 100.0
    np.testing.assert_array_equal(r["tau"][1:], np.tile(expected, (1000, 1)))


def test_failure_terminates_with_penalty_larger_than_any_remaining_cost():
    env = gym.make("affenv/ArmWallResidual-v0", base=None, residual_scale=500.0,
                   max_force=1e5, torque_limit=1e5, duration=2.0)
    rewards, info = run_residual(env, ConstantPolicy([1.0, -1.0]), seed=0)
    assert "joint speed" in info["failure"] and len(rewards) == 1
    assert rewards[-1] <= -100.0 * 100  # every agent step of the episode at cost 100
    with pytest.raises(RuntimeError, match="failed"):
        env.step(np.zeros(2, np.float32))


def test_invalid_kwargs_raise():
    for kwargs, match in [({"frame_skip": 2}, "frame_skip"), ({"base": "nope"}, "base"),
                          ({"scenarios": "x"}, "scenarios"), ({"residual_scale": 0}, "residual")]:
        with pytest.raises(ValueError, match=match):
            gym.make("affenv/ArmWallResidual-v0", **kwargs)


def test_pickle_mid_run_clone_stays_close():
    env = gym.make("affenv/ArmWallResidual-v0").unwrapped
    env.reset(seed=2)
    for _ in range(100):
        env.step(np.array([0.3, 0.1], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(15):  # 0.3 s, as the base env's pickle test
        o1, *_ = env.step(np.array([0.3, 0.1], np.float32))
        o2, *_ = clone.step(np.array([0.3, 0.1], np.float32))
    np.testing.assert_allclose(o1, o2, atol=1e-3)


# ------------------------------------------------------------------ scenarios
def test_scenarios_drawn_from_seed_and_nominal():
    a = draw_scenario(np.random.default_rng(3))
    assert a == draw_scenario(np.random.default_rng(3)) != draw_scenario(np.random.default_rng(4))
    assert 0 <= a["payload_mass"] <= 1.5 and 3e3 <= a["wall_stiffness"] <= 2e4
    env = gym.make("affenv/ArmWallResidual-v0", scenarios="train", **SHORT)
    _, i1 = env.reset(seed=10_000)
    _, i2 = env.reset(seed=10_000)
    assert i1["scenario"] == i2["scenario"]
    assert env.unwrapped.inner.arm_params.payload_mass == i1["scenario"]["payload_mass"]
    assert env.unwrapped.inner.wall.stiffness == i1["scenario"]["wall_stiffness"]
    nominal = gym.make("affenv/ArmWallResidual-v0", scenarios="nominal", **SHORT)
    _, info = nominal.reset(seed=1)
    assert info["scenario"]["payload_mass"] == 0 and info["scenario"]["wall_x"] == 0.8


def test_held_out_seeds_are_disjoint_from_training():
    assert min(TEST_SEEDS) >= TRAIN_SEED_LIMIT and min(VALIDATION_SEEDS) >= TRAIN_SEED_LIMIT
    assert not set(TEST_SEEDS) & set(VALIDATION_SEEDS)
    from agents.train import train

    with pytest.raises(ValueError, match="below"):
        train("sac", seed=TRAIN_SEED_LIMIT, final_eval=False)


def test_seed_cycle_restarts_every_evaluation():
    from agents.callbacks import SeedCycle

    env = SeedCycle(gym.make("affenv/ArmWallResidual-v0", scenarios="train", **SHORT),
                    seeds=[20_000, 20_001])
    s = [env.reset()[1]["scenario"] for _ in range(3)]
    env.restart_seeds()
    assert s[0] == s[2] == env.reset()[1]["scenario"] != s[1]


# ------------------------------------------------------------------ agents
def obs_batch(n=16, size=28):
    return np.random.default_rng(0).normal(size=(n, size)).astype(np.float32)


@pytest.mark.parametrize("cls", [ResidualSAC, ResidualTD3, ResidualPPO])
def test_actor_starts_at_zero(cls):
    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    kwargs = {"policy_kwargs": {"net_arch": [16, 16]}, "seed": 0, "device": "cpu"}
    if cls is ResidualPPO:
        kwargs["n_steps"] = 64
    model = cls(env=env, **kwargs)
    action, _ = model.predict(obs_batch(), deterministic=True)
    assert np.array_equal(action, np.zeros_like(action))
    if cls is ResidualTD3:
        with torch.no_grad():
            target = model.policy.actor_target(torch.as_tensor(obs_batch())).numpy()
        assert np.array_equal(target, np.zeros_like(target))


def short_sac(seed=0, zero_warmup=True, learning_starts=60, **kwargs):
    env = gym.make("affenv/ArmWallResidual-v0", duration=0.4)
    return ResidualSAC(env=env, seed=seed, device="cpu", learning_starts=learning_starts,
                       batch_size=32, train_freq=4, gradient_steps=1, zero_warmup=zero_warmup,
                       policy_kwargs={"net_arch": [16, 16]}, **kwargs)


def test_warmup_collects_zero_residual():
    model = short_sac().learn(60)
    actions = model.replay_buffer.actions[: model.replay_buffer.pos]
    assert actions.shape[0] == 60 and np.all(actions == 0)
    uniform = short_sac(zero_warmup=False).learn(60)
    assert np.abs(uniform.replay_buffer.actions[:60]).mean() > 0.2
    after = short_sac(learning_starts=20).learn(60)
    acts = after.replay_buffer.actions[:60]
    assert np.all(acts[:20] == 0) and np.all(acts[20:] != 0)  # SAC samples after warm-up


def test_save_load_round_trip(tmp_path):
    model = short_sac(learning_starts=20).learn(80)
    model.save(tmp_path / "m.zip")
    loaded = ResidualSAC.load(tmp_path / "m.zip", device="cpu")
    assert isinstance(loaded.policy, ZeroInitSACPolicy) and loaded.zero_warmup
    obs = obs_batch()
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0],
                                  loaded.predict(obs, deterministic=True)[0])
    assert np.abs(model.predict(obs, deterministic=True)[0]).max() > 0  # it moved


def test_same_seed_same_weights():
    def weights(seed):
        m = short_sac(seed=seed, learning_starts=20).learn(80)
        return torch.cat([p.detach().flatten() for p in m.policy.parameters()]).numpy()

    a, b, c = weights(1), weights(1), weights(2)
    assert np.array_equal(a, b) and not np.array_equal(a, c)


# ------------------------------------------------------------------ training CLI
def test_hyperparameter_files_build_every_algorithm():
    from agents.train import load_hyperparams, make_model

    env = gym.make("affenv/ArmWallResidual-v0", **SHORT)
    for algo, cls in (("sac", ResidualSAC), ("td3", ResidualTD3), ("ppo", ResidualPPO)):
        hp = load_hyperparams(algo)
        assert hp["run"]["total_timesteps"] > 0
        model = make_model(algo, env, hp, seed=0)
        assert isinstance(model, cls)
        assert model.policy.net_arch in ([64, 64], {"pi": [64, 64], "vf": [64, 64]}) or \
            list(getattr(model.policy, "net_arch", [64, 64])) == [64, 64]


def test_train_writes_run_folder(tmp_path):
    from agents.train import load_hyperparams, main

    hp = load_hyperparams("sac")
    hp["run"].update(eval_freq=40, n_eval_episodes=1, checkpoint_freq=40)
    hp["algorithm"].update(learning_starts=20, batch_size=16, buffer_size=1000)
    path = tmp_path / "hp.yaml"
    import yaml

    path.write_text(yaml.safe_dump(hp))
    assert main(["--algo", "sac", "--hyperparams", str(path), "--timesteps", "80",
                 "--out", str(tmp_path), "--name", "r", "--no-progress", "--n-test", "1",
                 "--env-kwargs", json.dumps({"duration": 0.4})]) == 0
    run = tmp_path / "r"
    for name in ("model.zip", "config.json", "versions.json", "report.json",
                 "eval/evaluations.npz"):
        assert (run / name).exists(), name
    report = json.loads((run / "report.json").read_text())
    assert report["total_timesteps"] == 80 and report["paired_cost"]["n"] == 1
    config = json.loads((run / "config.json").read_text())
    assert config["hyperparams"]["algorithm"]["learning_starts"] == 20
    assert json.loads((run / "versions.json").read_text())["stable-baselines3"]
    evals = np.load(run / "eval" / "evaluations.npz")
    assert evals["results"].shape == (2, 1)
    # affenv-eval-residual on the same run: base and agent on the same held-out seed
    from agents.compare import main as compare_main

    out = tmp_path / "cmp"
    assert compare_main([str(run), "--seeds", "10000", "--out", str(out), "--no-progress",
                         "--models", "last", "best"]) == 0
    table = (out / "results.md").read_text()
    assert table.count("\n") == 5 and "AFFTCFIC alone" in table and "best model" in table
    results = json.loads((out / "results.json").read_text())
    assert (out / "learning_curve.png").exists() and results["meta"]["seeds"] == [10000]


def test_paired_comparison():
    a = [{"seed": i, "cost": 1.0 + 0.1 * i} for i in range(4)]
    b = [{"seed": i, "cost": 2.0} for i in range(4)]
    pc = paired_comparison(a, b)
    assert pc["win_rate"] == 1.0 and pc["mean_diff"] == pytest.approx(-0.85) and pc["n"] == 4


# ------------------------------------------------------------------ learning (slow)
LEARN_KWARGS = {"duration": 4.0}
LEARN_SEEDS = TEST_SEEDS[:10]


def improves_on_base(policy, base_results):
    """The check: on held-out seeds, the paired cost difference against the base is
    negative with its whole 95 % interval, and the nominal scenario is not worse by more
    than 10 %."""
    res = evaluate_on_seeds(LEARN_KWARGS, policy, LEARN_SEEDS)
    pc = paired_comparison(res["per_seed"], base_results["per_seed"])
    nominal_ok = res["nominal"]["cost"] <= 1.1 * base_results["nominal"]["cost"]
    return pc["mean_diff"] + pc["ci95"] < 0 and nominal_ok, pc, res


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_residual_sac_improves_on_base_and_negative_control_fails():
    from agents.train import load_hyperparams, make_model

    base = evaluate_on_seeds(LEARN_KWARGS, ZeroPolicy(), LEARN_SEEDS)
    hp = load_hyperparams("sac")
    env = gym.make("affenv/ArmWallResidual-v0", scenarios="train", **LEARN_KWARGS)
    model = make_model("sac", env, hp, seed=0)
    # negative control: the same network, untrained, with a non-zero (random) actor
    control = make_model("sac", env, hp, seed=0)
    for layer in (control.policy.actor.mu,):
        torch.nn.init.normal_(layer.weight, std=0.5)
    ok, pc, _ = improves_on_base(control, base)
    assert not ok, f"negative control passed the check: {pc}"
    model.learn(15_000)
    ok, pc, res = improves_on_base(model, base)
    assert ok, f"no measured improvement: {pc}, nominal {res['nominal']['cost']:.3f} vs " \
               f"{base['nominal']['cost']:.3f}"
