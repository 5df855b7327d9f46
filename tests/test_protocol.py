"""The benchmark protocol v1: pinned costs, one cost for every method, methods from
anywhere through one interface, the command and its errors."""

from __future__ import annotations

import json
import math
import textwrap
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import affenv
from affenv.benchmark import V1
from affenv.benchmark.methods import resolve
from affenv.benchmark.protocol import episode_cost
from affenv.benchmark.scores import read_scores
from affenv.benchmark.scoring import score_episode

ROOT = Path(__file__).resolve().parents[1]
WALL, HUMAN = "affenv/ArmWall-v0", "affenv/ArmHuman-v0"

#: v1's costs of a few episodes (recorded with score_episode when v1 was frozen, commit
#: "protocol v1"). A change that moves one is protocol v2, never an edit here.
PINNED = {
    ("PD", WALL, "nominal", 10000): 3.2233417422255117,
    ("Oracle", WALL, "hard", 10042): 3.2583677166974816,
    ("AFFTCFIC", HUMAN, "medium", 10042): 3.1342947281427795,
}


@pytest.mark.parametrize("key", list(PINNED), ids=lambda k: "-".join(map(str, k)))
def test_pinned_v1_costs(key):
    method, task, preset, seed = key
    record = score_episode(method, task, preset, seed)
    assert record["protocol"] == "v1" and not record["failure"]
    assert record["cost"] == pytest.approx(PINNED[key], rel=1e-9)


def test_protocol_v1_is_the_documented_one():
    assert V1.tasks == (WALL, HUMAN)
    assert V1.presets == ("nominal", "easy", "medium", "hard", "train")
    assert V1.seeds == tuple(range(10_000, 10_100)) and V1.physics_steps == 10_000
    assert len(V1.episodes()) == 2 * (1 + 4 * 100)
    assert (V1.error_scale, V1.force_scale, V1.force_weight, V1.failure_cost) == (
        0.02, 40.0, 1.0, 100.0)


@pytest.mark.parametrize("task", [WALL, HUMAN])
def test_residual_env_cost_with_zero_correction_is_the_protocol_cost(task):
    """The residual env's info["cost"] (mean per agent step) with the base alone (a zero
    correction) equals the protocol's cost of its physics-rate trace, and AFFTCFIC's cost
    in the task env itself."""
    residual_id = {WALL: "affenv/ArmWallResidual-v0", HUMAN: "affenv/ArmHumanResidual-v0"}
    env = gym.make(residual_id[task], base_only=True, record=True, scenario="medium")
    obs, _ = env.reset(seed=10001, options={"task_seed": 10001})
    total, steps, done = 0.0, 0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        total += info["cost"]
        steps += 1
        done = terminated or truncated
    assert not terminated
    unwrapped = env.unwrapped
    cost = episode_cost(unwrapped.physics_rollout(), unwrapped.target_impedance)
    assert total / unwrapped.episode_steps == pytest.approx(cost.cost, rel=1e-12)
    assert score_episode("AFFTCFIC", task, "medium", 10001)["cost"] == pytest.approx(
        cost.cost, rel=1e-12)


@pytest.mark.parametrize("task", [WALL, HUMAN])
def test_the_residual_env_made_with_v2s_kwargs_costs_v2s_cost(task):
    """With ``protocol_env_kwargs("v2", preset)`` and the base alone, the residual env's mean
    ``info["cost"]`` plus v2's resolution floor is v2's cost of its trace: the first 0.5 s
    uncharged, the rest as v1, in the single and in the vectorised env."""
    from affenv.benchmark.protocol import V2
    from agents.residual_env import protocol_env_kwargs

    residual_id = {WALL: "affenv/ArmWallResidual-v0", HUMAN: "affenv/ArmHumanResidual-v0"}
    kwargs = {**protocol_env_kwargs("v2", "medium"), "base_only": True, "record": True}
    assert kwargs["startup_window"] == 0.5 and kwargs["start_position"] == V2.start_position
    env = gym.make(residual_id[task], **kwargs)
    env.reset(seed=10001, options={"task_seed": 10001})
    venv = gym.make_vec(residual_id[task], num_envs=2, vectorization_mode="vector_entry_point",
                        **kwargs)
    venv.reset(seed=[10001, 10002], options={"task_seed": [10001, 10002]})
    total, rows, done = 0.0, np.zeros(2), False
    while not done:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        _, _, _, _, vinfo = venv.step(np.zeros((2, *env.action_space.shape)))
        total += info["cost"]
        rows += vinfo["cost"]
        done = terminated or truncated
    unwrapped = env.unwrapped
    cost = episode_cost(unwrapped.physics_rollout(), unwrapped.target_impedance, V2)
    mean = total / unwrapped.episode_steps
    assert not terminated and cost.startup > 0
    assert mean + V2.cost_floor == pytest.approx(cost.cost, rel=1e-12)
    assert rows[0] == total  # row 0 of the vectorised env: the same episode, bit for bit
    v1 = gym.make(residual_id[task], **{**kwargs, "startup_window": 0.0})
    v1.reset(seed=10001, options={"task_seed": 10001})
    v1_total, done = 0.0, False
    while not done:
        _, _, terminated, truncated, info = v1.step(np.zeros(env.action_space.shape))
        v1_total += info["cost"]
        done = terminated or truncated
    assert v1_total / unwrapped.episode_steps == pytest.approx(
        mean + cost.startup, rel=1e-12)


def test_the_residual_comparison_reports_the_protocol_cost():
    """affenv-eval-residual's per-seed ``benchmark_cost`` is the protocol's cost of the same
    episode (the base alone: AFFTCFIC's protocol record), and its ratios are the protocol's
    statistic on it."""
    from agents.compare import BASE, add_paired, benchmark_ratio
    from agents.evaluation import run_scored_episode

    env = gym.make("affenv/ArmWallResidual-v0", base_only=True, record=True, scenario="hard")
    zero = type("Zero", (), {"predict": lambda self, obs, *a, **k: (
        np.zeros(env.action_space.shape, dtype=np.float32), None)})()
    per_seed = [run_scored_episode(env, zero, seed, {"task_seed": seed})
                for seed in (10002, 10003)]
    env.close()
    for entry in per_seed:
        record = score_episode("AFFTCFIC", WALL, "hard", entry["seed"])
        assert entry["benchmark_cost"] == pytest.approx(record["cost"], rel=1e-12)
        assert entry["benchmark_cost"] == pytest.approx(entry["cost"], rel=1e-12)
    doubled = [{**e, "benchmark_cost": 2 * e["benchmark_cost"]} for e in per_seed]
    assert benchmark_ratio(doubled, per_seed)["ratio"] == pytest.approx(2.0)
    rows = {BASE: {"per_seed": per_seed}, "twice": {"per_seed": doubled}}
    add_paired(rows)
    assert rows["twice"]["ratio"]["ratio"] == pytest.approx(2.0)


USER_PD = """
import numpy as np

class MyPD:
    def __init__(self, bound):
        self.bound = bound

    @classmethod
    def from_env(cls, env):
        return cls(env.action_space.high)

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        obs = np.asarray(obs, dtype=np.float64)
        force = [-800.0 * (obs[i] - obs[4 + i]) - 200.0 * (obs[2 + i] - obs[6 + i])
                 for i in range(2)]
        return np.clip(np.array(force), -self.bound, self.bound).astype(np.float32), state

def zero_force(env):
    class Zero:
        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            return np.zeros(2, np.float32), state
    return Zero()

not_a_policy = 3

def no_predict(env):
    return object()
"""


@pytest.fixture
def user_module(tmp_path):
    path = tmp_path / "user_methods.py"
    path.write_text(textwrap.dedent(USER_PD))
    return path


def _cli(argv, tmp_path):
    from baselines.evaluate import main

    return main(["--protocol", "v1", *argv, "--no-progress", "--workers", "1"])


@pytest.mark.slow  # whole 10 s episodes through the command
def test_user_methods_and_builtins_in_one_command(user_module, tmp_path):
    """A user PD written from scratch gets PD's costs exactly; a zero force costs more than
    PD on every seed; with a shipped agent, one scores.json with every method, one
    scorecard."""
    out = tmp_path / "scores"
    agent = "td3-scratch-60k-seed1"
    assert _cli(["--methods", "PD", f"{user_module}:MyPD", f"{user_module}:zero_force", agent,
                 "--tasks", WALL, "--presets", "nominal", "hard", "--seeds", "10000-10001",
                 "--out", str(out), "--no-figures"], tmp_path) == 0
    protocol, complete, records = read_scores(out / "scores.json")
    assert protocol == "v1" and complete is False
    cost = {(r.method, r.preset, r.seed): r.cost for r in records}
    user, zero = f"{user_module}:MyPD", f"{user_module}:zero_force"
    assert {r.method for r in records} == {"PD", user, zero, agent, "AFFTCFIC", "Oracle"}
    assert len(records) == 6 * 3 and all(math.isfinite(r.cost) for r in records)
    episodes = [(p, s) for (m, p, s) in cost if m == "PD"]
    assert len(episodes) == 3
    for preset, seed in episodes:
        assert cost[(user, preset, seed)] == cost[("PD", preset, seed)]
        assert cost[(zero, preset, seed)] > cost[("PD", preset, seed)]
    data = json.loads((out / "scores.json").read_text())
    assert set(data) == {"protocol", "affenv_version", "seeds_complete", "records"}
    assert data["affenv_version"] == affenv.__version__  # the version in every output
    assert {"method", "task", "preset", "seed", "cost", "failure", "rms_error_x_after_2s",
            "peak_contact_force", "impacts", "wall_seconds"} <= set(data["records"][0])
    card = (out / "scorecard.md").read_text()
    assert "Not the full protocol" in card and "geo-mean cost ratio" in card
    assert user in card and agent in card and "Headline" in card
    assert not (out / ".jobs").exists()


@pytest.mark.slow  # whole 10 s episodes through the command
def test_the_example_controller_runs_through_the_command(tmp_path):
    out = tmp_path / "example"
    example = ROOT / "examples" / "my_impedance_controller.py"
    assert _cli(["--methods", f"{example}:GravityCompensatedPD", "--tasks", WALL,
                 "--presets", "nominal", "--out", str(out)], tmp_path) == 0
    _, _, records = read_scores(out / "scores.json")
    mine = [r for r in records if r.method.endswith(":GravityCompensatedPD")]
    assert len(mine) == 1 and not mine[0].failure and math.isfinite(mine[0].cost)
    assert (out / "performance_profile.png").is_file() and (out / "ratios.png").is_file()


@pytest.mark.parametrize("argv, match", [
    (["--methods", "NoSuchMethod"], "unknown method 'NoSuchMethod'"),
    (["--methods", "no_such_module_xyz:Thing"], "does not import"),
    (["--methods", "{user}:not_a_policy"], "must be a class with from_env"),
    (["--methods", "{user}:no_predict"], "without predict"),
    (["--methods", "{user}:missing"], "has no attribute 'missing'"),
    (["--methods", "{runs}"], "config.json"),
    (["--methods", "PD", "--tasks", "affenv/Nope-v0"], "--tasks: unknown"),
    (["--methods", "PD", "--presets", "brutal"], "--presets: unknown"),
    (["--methods", "PD", "--seeds", "5"], "--seeds: unknown"),
    (["--methods", "PD", "--protocol", "v9"], "unknown protocol 'v9'"),
])
def test_bad_input_is_refused_before_any_episode(argv, match, user_module, tmp_path, capsys,
                                                 monkeypatch):
    runs = tmp_path / "run"
    runs.mkdir()
    (runs / "model.zip").write_bytes(b"")
    argv = [a.format(user=user_module, runs=runs) for a in argv]
    import affenv.benchmark.scoring as scoring

    monkeypatch.setattr(scoring, "score_episode", None)  # an episode would fail loudly
    with pytest.raises(SystemExit):
        _cli([*argv, "--out", str(tmp_path / "out")], tmp_path)
    assert match in capsys.readouterr().err


@pytest.mark.slow  # whole 10 s episodes through the command
def test_shipped_agents_and_the_constant_gains_are_methods():
    from agents import pretrained

    for name in ["ConstantGains", *pretrained.names()]:
        method = resolve(name)
        env_id, kwargs = method.environment(WALL)
        assert env_id == "affenv/ArmWallResidual-v0" and "scenario" not in kwargs
        assert method.environment(HUMAN)[0] == "affenv/ArmHumanResidual-v0"
    record = score_episode("td3-scratch-60k-seed1", WALL, "nominal", 10000)
    assert record["method"] == "td3-scratch-60k-seed1" and not record["failure"]


def _records(method, costs, task=WALL, preset="hard"):
    from affenv.benchmark.protocol import EpisodeRecord

    return [EpisodeRecord(protocol="v1", method=method, task=task, preset=preset, seed=10_000 + i,
                          cost=c, cost_tracking=c, cost_force=0.0, failure=False,
                          failure_reason=None, completed_steps=10_000,
                          rms_error_x_after_2s=0.0, rms_error_y_after_2s=0.0,
                          peak_contact_force=0.0, impacts=0, contact_time=0.0)
            for i, c in enumerate(costs)]


def test_headline_is_zero_for_afftcfic_and_hundred_for_the_oracle_and_robust_to_a_tail():
    from affenv.benchmark.scorecard import compare, headline

    rng = np.random.default_rng(0)
    base = np.exp(rng.normal(1.0, 0.5, 40))
    records = (_records("AFFTCFIC", base) + _records("Oracle", base / 4)
               + _records("Half", base / 2))
    tailed = base / 2
    tailed[0] *= 1e4  # one seed blows up ten thousand fold
    records += _records("HalfWithTail", tailed)
    scores = headline(records, reps=200)
    assert scores["AFFTCFIC"]["iqm"] == pytest.approx(0.0, abs=1e-9)
    assert scores["Oracle"]["iqm"] == pytest.approx(100.0)
    assert scores["Half"]["iqm"] == pytest.approx(50.0)
    assert scores["HalfWithTail"]["iqm"] == pytest.approx(50.0)  # the tail is trimmed
    stats = compare(records, "AFFTCFIC")[(WALL, "hard")]
    assert stats["Half"]["ratio"]["ratio"] == pytest.approx(0.5)
    assert stats["Half"]["win_rate"] == 1.0 and stats["Half"]["probability_of_improvement"] > 0.5
    assert stats["HalfWithTail"]["win_rate"] == pytest.approx(39 / 40)
    assert stats["HalfWithTail"]["mean_cost"] > 100 * stats["Half"]["mean_cost"]


def test_leaderboard_ranks_a_users_scores_among_the_shipped_ones(tmp_path, monkeypatch, capsys):
    from affenv.benchmark import leaderboard
    from affenv.benchmark.protocol import V1
    from affenv.benchmark.scores import write_scores

    base = np.linspace(2.0, 6.0, 10)
    ours = _records("AFFTCFIC", base) + _records("Oracle", base / 4) + _records("PD", base * 2)
    # a subset stands for the shipped records (a file claiming to be complete is refused)
    monkeypatch.setattr(leaderboard, "shipped", lambda protocol: ours)
    theirs = tmp_path / "mine.json"
    # the user's file holds their method and their own copies of the references
    write_scores(theirs, V1, _records("Mine", base / 3) + _records("AFFTCFIC", base)
                 + _records("Oracle", base / 4), complete=False)
    assert _cli(["--leaderboard", str(theirs)], tmp_path) == 0
    text = capsys.readouterr().out
    rows = [line for line in text.splitlines() if line.startswith("| ") and "rank" not in line]
    assert [row.split("|")[2].strip() for row in rows] == ["Oracle", "**Mine**", "AFFTCFIC",
                                                           "PD"]
    assert "not the full protocol" in text
    with pytest.raises(SystemExit):
        _cli(["--leaderboard", str(tmp_path / "nope.json")], tmp_path)
    assert "--leaderboard" in capsys.readouterr().err


def test_imported_records_are_renamed_only_if_the_new_name_reproduces_them(tmp_path,
                                                                         monkeypatch):
    """The leaderboard's import (tools/leaderboard.py --import): records scored under a run
    folder's name join the leaderboard under the shipped name after a stratum's first seed
    is scored again under that name and matches; any difference refuses the import."""
    import dataclasses

    import affenv.benchmark.scoring as scoring
    from affenv.benchmark.leaderboard import imported_records
    from affenv.benchmark.protocol import V1
    from affenv.benchmark.scores import write_scores

    old = _records("runs/x/best_model.zip", [3.0, 2.0, 1.0]) + _records("Other", [1.0])
    path = tmp_path / "scores.json"
    write_scores(path, V1, old, complete=False)
    asked = []

    def rescore(method, task, preset, seed, protocol, shift=0.0):
        asked.append((method, preset, seed, protocol))
        r = next(r for r in old if r.seed == seed and r.method != "Other")
        return dataclasses.replace(r, method=method, cost=r.cost + shift,
                                   wall_seconds=9.0).as_dict()

    monkeypatch.setattr(scoring, "score_episode", rescore)
    new, checked = imported_records(path, ["runs/x/best_model.zip=agent-seed0"])
    assert checked == 1 and asked == [("agent-seed0", "hard", 10_000, "v1")]
    assert [r.method for r in new] == ["agent-seed0"] * 3
    assert [r.cost for r in new] == [3.0, 2.0, 1.0]
    monkeypatch.setattr(scoring, "score_episode",
                        lambda *a: rescore(*a, shift=1e-12))
    with pytest.raises(ValueError, match="not the same method"):
        imported_records(path, ["runs/x/best_model.zip=agent-seed0"])
    with pytest.raises(ValueError, match="not among"):
        imported_records(path, ["runs/y.zip=agent-seed0"])
    with pytest.raises(ValueError, match="protocol v1's records, not v2's"):
        imported_records(path, ["runs/x/best_model.zip=agent-seed0"], "v2")


@pytest.mark.slow  # 16 whole episodes
def test_batched_and_one_episode_jobs_give_the_same_records():
    """A preset's seeds run side by side in the task's vector env (the baselines act on
    batches) give exactly the records of one episode per job, whatever the batch size."""
    from affenv.benchmark.scoring import protocol_jobs, score

    episodes = V1.episodes((WALL,), ("nominal", "hard"), (10000, 10001, 10002))
    methods = ["PD", "AFFTCFIC"]
    assert [j.fn.__name__ for j in protocol_jobs(methods, V1, episodes, 2)] == \
        ["score_batch"] * 6  # nominal, hard 10000-10001, hard 10002, for each method
    batched, single = (score(methods, V1, episodes, batch_size=b) for b in (2, 1))

    def without_timing(records):
        return [{k: v for k, v in r.as_dict().items() if k != "wall_seconds"} for r in records]

    assert len(batched) == len(single) == 8
    assert without_timing(batched) == without_timing(single)


@pytest.mark.slow  # 12 whole episodes
def test_batched_residual_env_jobs_give_the_same_records():
    """Agents and the constant gains act in the residual env: their seeds run side by side
    in its vectorised env (the policy asked row by row) give exactly the records of one
    episode per job."""
    from affenv.benchmark.scoring import protocol_jobs, score

    episodes = V1.episodes((WALL,), ("nominal", "hard"), (10000, 10001))
    methods = ["ConstantGains", "td3-scratch-60k-seed1"]
    assert [j.fn.__name__ for j in protocol_jobs(methods, V1, episodes, 2)] == \
        ["score_batch"] * 4
    batched, single = (score(methods, V1, episodes, batch_size=b) for b in (2, 1))

    def without_timing(records):
        return [{k: v for k, v in r.as_dict().items() if k != "wall_seconds"} for r in records]

    assert without_timing(batched) == without_timing(single)


@pytest.mark.slow  # reads 5,614 records and bootstraps the headline
def test_the_shipped_leaderboard_is_a_complete_v1_run_of_the_pinned_protocol():
    """The package's leaderboard records: every episode of v1 for every method on it, the
    pinned costs among them, and docs/leaderboard.md made from them."""
    from affenv.benchmark.leaderboard import shipped, table

    records = shipped("v1")
    methods = {r.method for r in records}
    assert {"PD", "AFIC", "AFFTCFIC", "AFFTCFIC-tuned", "Oracle", "ConstantGains"} <= methods
    episodes = set(V1.episodes())
    for method in methods:
        assert {(r.task, r.preset, r.seed) for r in records if r.method == method} == episodes
    cost = {(r.method, r.task, r.preset, r.seed): r.cost for r in records}
    for key, pinned in PINNED.items():
        assert cost[key] == pytest.approx(pinned, rel=1e-9)
    page = (ROOT / "docs" / "leaderboard.md").read_text()
    assert table(records).splitlines()[2] in page  # the top row, as the script wrote it
