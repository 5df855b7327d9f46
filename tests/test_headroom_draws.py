"""studies/headroom_draws.py: a fresh draw keeps the episode's scenario and draws the rest anew,
and its report reads the result it writes."""

from __future__ import annotations

import importlib

import gymnasium as gym
import numpy as np

from affenv.benchmark.protocol import V2

draws = importlib.import_module("studies.headroom_draws")
TASK = "affenv/ArmWall-v0"


def test_fresh_draw_keeps_the_scenario_and_redraws_the_noise():
    seed, fresh_seed = 21007, 21007 + draws.DRAW_STRIDE
    scenario = draws.scenarios_of(TASK, "hard", [seed])[0]
    env = gym.make(TASK, **V2.env_kwargs("hard"))
    try:
        _, own = env.reset(seed=seed)
        assert own["scenario"] == scenario
        # unpinned, the fresh draw's seed would draw another scenario
        assert env.reset(seed=fresh_seed)[1]["scenario"] != scenario
    finally:
        env.close()
    # the probe env, one row reset at a time as probe_records does: row 1 the fresh draw
    headroom = importlib.import_module("studies.headroom")
    venv = headroom.probe_env(TASK, "hard", 2)
    try:
        infos = headroom.reset_rows(venv, [(seed, None), (fresh_seed, scenario)])
    finally:
        venv.close()
    for i, info in enumerate(infos):
        for name, value in scenario.items():
            assert np.all(np.asarray(info["scenario"][name][i]) == np.asarray(value)), name
    # the start offset is drawn again: the fresh draw starts elsewhere
    start, fresh_start = np.array(infos[0]["x"][0]), np.array(infos[1]["x"][1])
    assert not np.allclose(fresh_start, start)
    assert np.allclose(fresh_start, start, atol=2e-2)


def test_report_tables():
    rng = np.random.default_rng(0)
    cost = lambda *shape: np.exp(rng.normal(size=shape)).tolist()  # noqa: E731
    names = ("per-episode gains", "ConstantGains-v2", "AFFTCFIC (zero gains)")
    ceiling = {"seeds": [1, 2, 3], "draws": 2,
               "fresh": {n: (np.asarray(cost(3, 2)) * (k + 1)).tolist()
                         for k, n in enumerate(names)},
               "own_draw": {n: (np.asarray(cost(3)) * (k + 1)).tolist()
                            for k, n in enumerate(names)}}
    result = {"ceiling": {f"{TASK}|hard": ceiling},
              "lottery": {"hard": {"own_draw": cost(10), "fresh": cost(2, 10),
                                   "jittered": cost(2, 10)}},
              "tails": {"preset": "hard", "seeds": list(range(10)),
                        "costs": {"ConstantGains-v2": cost(3, 10), "x": cost(3, 10)}}}
    text = draws.report(result)
    assert text.count("| ArmWall-v0 | hard |") == 2  # the geometric means, then the tails
    # the tail table: each method's worst 10 % and the ceiling's share of the constant gains'
    own = ceiling["own_draw"]
    tail = draws.cvar(own["per-episode gains"]) / draws.cvar(own["ConstantGains-v2"])
    start = f"| ArmWall-v0 | hard | {draws.cvar(own['ConstantGains-v2']):.3f} |"
    row = next(line for line in text.splitlines() if line.startswith(start))
    assert f"| {tail:.3f} |" in row
    assert "| hard |" in text and "| x |" in text
    assert "1.000 [1.000, 1.000]" in text  # the constant gains against themselves


def test_score_episode_pins_a_scenario():
    """score_episode(scenario=...) applies the pinned scenario, in the task env and in an
    env around it (the residual env of the constant gains), and draws the rest from the
    seed."""
    from affenv.benchmark.scoring import score_episode

    heavy = {"payload_mass": 2.0}
    for method in ("AFFTCFIC", "ConstantGains-v2"):
        free = score_episode(method, TASK, "nominal", 10_000, "v2")
        pinned = score_episode(method, TASK, "nominal", 10_000, "v2", scenario=heavy)
        assert pinned["cost"] > free["cost"], method  # the unknown payload sags the arm
        again = score_episode(method, TASK, "nominal", 10_000, "v2", scenario=heavy)
        assert {**again, "wall_seconds": 0} == {**pinned, "wall_seconds": 0}, method
