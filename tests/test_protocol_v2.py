"""Protocol v2: its definition, v1 untouched beside it, the components and safety counts
computed from their definitions, the start on the trajectory, the baselines a control
engineer tries first and the true-plant oracle at the top of the scale."""

from __future__ import annotations

import dataclasses
import math

import gymnasium as gym
import numpy as np
import pytest

from affenv.benchmark.protocol import (
    COMPONENTS,
    DEFAULT_PROTOCOL,
    V1,
    V2,
    EpisodeRecord,
    episode_cost,
)
from affenv.envs.rollout import Rollout
from affenv.parts.impedance import TargetImpedance

WALL, HUMAN = "affenv/ArmWall-v0", "affenv/ArmHuman-v0"


def test_v1_is_untouched_and_v2_is_the_default():
    assert V1.env_kwargs("hard") == {"scenario": "hard", "duration": 10.0, "dt": 1e-3}
    assert not V1.has_components and V1.cost_floor == 0.0 and V1.top == "Oracle"
    assert DEFAULT_PROTOCOL == "v2"
    assert V2.env_kwargs("medium") == {"scenario": "medium", "duration": 10.0, "dt": 1e-3,
                                       "start_position": (0.5, 0.7), "start_noise": 0.005,
                                       "torque_limit": 200.0}
    assert (V2.tasks, V2.presets, V2.seeds) == (V1.tasks, V1.presets, V1.seeds)
    assert (V2.error_scale, V2.force_scale, V2.force_weight, V2.failure_cost) == (
        V1.error_scale, V1.force_scale, V1.force_weight, V1.failure_cost)
    assert V2.cost_floor == pytest.approx((0.001 / 0.02) ** 2)
    assert (V2.base, V2.top, V2.force_limit) == ("AFFTCFIC", "Oracle-true-plant", 100.0)
    assert len(V2.episodes()) == 802


def _rollout(in_contact: np.ndarray, tau_norm: np.ndarray, failure=None, seed=0) -> Rollout:
    rng = np.random.default_rng(seed)
    n = in_contact.size
    signals = {k: rng.normal(0.0, 0.01, (n, 2)) for k in
               ("x", "x_r", "xdot", "xddot_d", "xdot_d", "x_d")}
    angle = rng.uniform(0, 2 * np.pi, n)
    signals["tau_e"] = np.stack([tau_norm * np.cos(angle), tau_norm * np.sin(angle)], axis=1)
    signals["in_contact"] = in_contact
    return Rollout(t=np.arange(n) * V2.dt, signals=signals, failure=failure, dt=V2.dt)


def _hand(rollout: Rollout, protocol) -> tuple[np.ndarray, np.ndarray]:
    """Per completed step: the tracking and the force term, by hand."""
    imp = TargetImpedance()
    track, force = [], []
    for k in range(1, len(rollout.t)):
        e = rollout["x"][k] - rollout["x_r"][k]
        track.append(float(e @ e) / protocol.error_scale ** 2)
        f = 0.0
        if rollout["in_contact"][k]:
            xddot = (rollout["xdot"][k] - rollout["xdot"][k - 1]) / protocol.dt
            r = (imp.mass @ (rollout["xddot_d"][k] - xddot)
                 + imp.damping @ (rollout["xdot_d"][k] - rollout["xdot"][k])
                 + imp.stiffness @ (rollout["x_d"][k] - rollout["x"][k]) - rollout["tau_e"][k])
            f = float(r @ r) / protocol.force_scale ** 2
        force.append(f)
    return np.array(track), np.array(force)


@pytest.mark.parametrize("failure", [None, "joint speed above 200.0 rad/s"])
def test_the_components_follow_their_windows_and_add_up_to_the_cost(failure):
    """A 0.4 s start-up and a 50 ms impact window on a 1 s episode: contact from 0.3 s
    (inside the start-up: not charged), from 0.6 s and from 0.8 s; the force above the
    limit at 7 steps, three of them in the start-up (safety counts the whole episode)."""
    protocol = dataclasses.replace(V2, duration=1.0, startup_window=0.4, impact_window=0.05)
    n = protocol.physics_steps
    samples = n + 1 if failure is None else 901  # failed at step 901
    t = np.arange(samples) * protocol.dt
    contact = ((t > 0.3) & (t <= 0.45)) | ((t > 0.6) & (t <= 0.7)) | (t > 0.8)
    tau = np.where(contact, 20.0, 0.0)
    tau[[310, 320, 330, 640, 650, 850, 860]] = 150.0
    rollout = _rollout(contact, tau, failure)
    cost = episode_cost(rollout, TargetImpedance(), protocol)
    track, force = _hand(rollout, protocol)
    k = np.arange(1, samples)  # step k ends at t = k ms
    step = track + force
    c = contact[1:]
    charged = k > 400
    impact = np.zeros(k.size, bool)
    for onset in (601, 801):  # the onset at 301 lies in the start-up with all its window
        impact[(k >= onset) & (k < onset + 50)] = True
    in_contact = c & charged & ~impact
    free = charged & ~impact & ~in_contact
    missing = 0 if failure is None else n - 900
    expected = {"impact": step[impact].sum() / n, "contact": step[in_contact].sum() / n,
                "free": track[free].sum() / n, "failure": 100.0 * missing / n,
                "resolution": 0.0025}
    for name in COMPONENTS:
        assert cost.components[name] == pytest.approx(expected[name], rel=1e-12, abs=1e-15), \
            name
    assert cost.startup == pytest.approx(step[~charged].sum() / n, rel=1e-12)
    assert sum(cost.components.values()) == pytest.approx(cost.cost, rel=1e-12)
    assert cost.cost == pytest.approx((step[charged].sum() + 100.0 * missing) / n + 0.0025,
                                      rel=1e-12)
    assert cost.time_above_force_limit == pytest.approx(7 * protocol.dt)


def test_a_v1_cost_has_no_components_and_no_floor():
    rollout = _rollout(np.zeros(V1.physics_steps + 1, bool), np.zeros(V1.physics_steps + 1))
    cost = episode_cost(rollout, TargetImpedance(), V1)
    track, _ = _hand(rollout, V1)
    assert cost.components is None and math.isnan(cost.time_above_force_limit)
    assert cost.cost == pytest.approx(track.sum() / V1.physics_steps, rel=1e-12)


@pytest.mark.parametrize("task", [WALL, HUMAN])
def test_a_v2_episode_starts_at_rest_near_the_trajectory(task):
    env = gym.make(task, **V2.env_kwargs("hard"))
    starts = []
    for seed in (10_000, 10_001, 10_000):
        _, info = env.reset(seed=seed)
        offset = np.asarray(info["x"]) - np.asarray(V2.start_position)
        assert np.all(np.abs(offset) <= V2.start_noise + 1e-9), offset
        assert np.allclose(info["xdot"], 0.0, atol=1e-9)
        starts.append(offset)
    assert not np.allclose(starts[0], starts[1]) and np.array_equal(starts[0], starts[2])
    assert env.unwrapped.torque_limit == V2.torque_limit


def test_the_true_plant_oracle_knows_the_episode_and_the_oracle_the_nominal_arm():
    from baselines.registry import build_controller

    env = gym.make(WALL, **V2.env_kwargs("hard"))
    true, nominal = build_controller("Oracle-true-plant", env), build_controller("Oracle", env)
    obs, _ = env.reset(seed=10_003)
    true.predict(obs, episode_start=np.array([True]))
    plant = env.unwrapped.plant_params
    assert plant != env.unwrapped.arm_params  # the hard preset perturbs the plant
    assert true.params == plant and nominal.params == env.unwrapped.arm_params
    obs, _ = env.reset(seed=10_004)
    true.predict(obs, episode_start=np.array([True]))
    assert true.params == env.unwrapped.plant_params != plant  # read anew per episode
    venv = gym.make_vec(WALL, num_envs=2, vectorization_mode="vector_entry_point",
                        **V2.env_kwargs("hard"))
    rows = build_controller("Oracle-true-plant", venv)
    obs, _ = venv.reset(seed=[10_003, 10_004])
    rows.predict(obs, episode_start=np.array([True, True]))
    plants = venv.unwrapped.get_attr("plant_params")
    for i in range(2):  # each row's own plant, as columns
        assert [float(c[i]) for c in rows.params.link2_effective] == \
            list(plants[i].link2_effective)


def test_the_gravity_compensated_pd_adds_the_nominal_gravity_and_the_contact_force():
    """PD-tuned's law, against the Cartesian dynamics' own G (the matrix form)."""
    from affenv.parts.observation import FIELD_SLICES, unpack_observation
    from affenv.sim.model import cartesian_dynamics
    from baselines import PD, PDConfig

    env = gym.make(WALL, **V2.env_kwargs("nominal"))
    obs, _ = env.reset(seed=10_000)
    obs = obs.astype(np.float64)
    obs[FIELD_SLICES["tau_e"]] = (3.0, -2.0)  # a contact force reading, fed forward
    o = unpack_observation(obs)
    plain = PD.from_env(env, PDConfig(k1=500.0, k2=40.0))
    full = PD.from_env(env, PDConfig(k1=500.0, k2=40.0, gravity_compensation=True,
                                     force_feedforward=True))
    _, _, gravity = cartesian_dynamics(o.q, o.qdot, env.unwrapped.arm_params)
    assert np.allclose(unpack_observation(obs).tau_e, (3.0, -2.0))
    expected = plain.predict(obs)[0].astype(float) + gravity + (3.0, -2.0)
    assert np.allclose(full.predict(obs)[0], expected, rtol=1e-5, atol=1e-3)


def test_a_v2_record_must_carry_components_that_add_up(tmp_path):
    from affenv.benchmark.scores import ScoresFileError, check_scores

    parts = {"cost_free": 0.2, "cost_impact": 0.05, "cost_contact": 0.1,
             "cost_failure": 0.0, "cost_resolution": V2.cost_floor}
    record = EpisodeRecord(
        protocol="v2", method="Mine", task=WALL, preset="hard", seed=10_001,
        cost=sum(parts.values()), cost_tracking=0.3, cost_force=0.06, failure=False,
        failure_reason=None, completed_steps=10_000, rms_error_x_after_2s=0.0,
        rms_error_y_after_2s=0.0, peak_contact_force=20.0, impacts=1, contact_time=1.0,
        time_above_force_limit=0.0, cost_startup=0.01, **parts).as_dict()
    check_scores({"protocol": "v2", "records": [record]})
    with pytest.raises(ScoresFileError, match="components add up to"):
        check_scores({"protocol": "v2", "records": [{**record, "cost": 1.0}]})
    with pytest.raises(ScoresFileError, match="components .* must be finite"):
        check_scores({"protocol": "v2", "records": [{**record, "cost_free": None}]})
    with pytest.raises(ScoresFileError, match="v1 has no components"):
        check_scores({"protocol": "v1", "records": [{**record, "protocol": "v1"}]})


def test_a_user_controller_that_acts_on_batches_is_scored_in_batches(monkeypatch):
    """The example controller says ``acts_on_batches``: its seeds run side by side and give
    the records of one episode per job (v2 cut to 0.5 s episodes, to be quick)."""
    from pathlib import Path

    from affenv.benchmark import protocol as protocol_module
    from affenv.benchmark.methods import resolve
    from affenv.benchmark.scoring import protocol_jobs, score_batch, score_episode

    short = dataclasses.replace(V2, version="test-v2-short", duration=0.5)
    monkeypatch.setitem(protocol_module.PROTOCOLS, short.version, short)

    spec = f"{Path(__file__).parents[1] / 'examples' / 'my_impedance_controller.py'}" \
           ":GravityCompensatedPD"
    assert resolve(spec).batched
    jobs = protocol_jobs([spec], short, short.episodes((WALL,), ("hard",), (10_000, 10_001)))
    assert [j.fn.__name__ for j in jobs] == ["score_batch"]
    for method, seeds in ((spec, [10_000, 10_001]), ("Oracle-true-plant", [10_000, 10_001]),
                          ("Oracle-true-plant", [10_002])):  # the top: each row its plant
        batch = score_batch(method, WALL, "hard", seeds, short.version)
        single = [score_episode(method, WALL, "hard", s, short.version) for s in seeds]
        for a, b in zip(batch, single, strict=True):
            assert {k: v for k, v in a.items() if k != "wall_seconds"} == \
                {k: v for k, v in b.items() if k != "wall_seconds"}


#: v2's costs of a few episodes (score_episode when v2 was frozen). A change that moves one
#: is protocol v3, never an edit here.
PINNED_V2 = {
    ("PD", WALL, "nominal", 10000): 0.16206016121564895,
    ("Oracle", WALL, "hard", 10042): 3.0497189845897164,
    ("AFFTCFIC", HUMAN, "medium", 10042): 1.2139719732183152,
}


@pytest.mark.parametrize("key", list(PINNED_V2), ids=lambda k: "-".join(map(str, k)))
def test_pinned_v2_costs(key):
    from affenv.benchmark.scoring import score_episode

    method, task, preset, seed = key
    record = score_episode(method, task, preset, seed, "v2")
    assert record["protocol"] == "v2" and not record["failure"]
    assert record["cost"] == pytest.approx(PINNED_V2[key], rel=1e-9)
    parts = sum(record[f"cost_{name}"] for name in COMPONENTS)
    assert parts == pytest.approx(record["cost"], rel=1e-12)


@pytest.mark.slow  # reads 18,446 records and bootstraps the headline of 23 methods
def test_the_shipped_v2_leaderboard_is_complete_and_ranks_as_its_page_says():
    """Every v2 episode for every method on it, the pinned costs among them, the page made
    from them; the tuned laws above their untuned kind and nothing above the top."""
    from pathlib import Path

    from affenv.benchmark.leaderboard import shipped, table
    from affenv.benchmark.scorecard import headline

    records = shipped("v2")
    methods = {r.method for r in records}
    assert {"PD-tuned", "CT-tuned", "Oracle-true-plant", "ConstantGains-v2",
            "td3-impedance-seed0"} <= methods
    episodes = set(V2.episodes())
    for method in methods:
        assert {(r.task, r.preset, r.seed) for r in records if r.method == method} == episodes
    cost = {(r.method, r.task, r.preset, r.seed): r.cost for r in records}
    for key, pinned in PINNED_V2.items():
        assert cost[key] == pytest.approx(pinned, rel=1e-9)
    page = (Path(__file__).parents[1] / "docs" / "leaderboard_v2.md").read_text()
    assert table(records).splitlines()[2] in page
    scores = headline(records, reps=200)
    top = scores["Oracle-true-plant"]
    assert all(s["iqm"] <= top["high"] for s in scores.values())
    example = "examples/my_impedance_controller.py:GravityCompensatedPD"
    assert scores["CT-tuned"]["low"] > scores["PD-tuned"]["high"] > scores[example]["high"]
