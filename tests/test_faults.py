"""Regression tests of one issue's faults, one or more per item (each failed before its fix):
vector envs in ``from_env`` (3), the validated dt range (4), ``affenv-eval`` misuse (5),
playback speed (6), exact snapshots (7), small things (8), and the main job's figures,
variants and README media."""

from __future__ import annotations

import copy
import pickle
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import affenv
from baselines import AFFTCFIC, AFIC, PD

ROOT = Path(__file__).resolve().parents[1]
BASE_IDS = affenv.VECTOR_ENV_IDS  # the environments with a 22-float observation and N actions


# ------------------------------------------------------------------ 3: from_env on vector envs
def _gym_native():
    return gym.make_vec("affenv/ArmWall-v0", num_envs=3, frame_skip=2, max_force=300.0)


def _gym_sync():
    return gym.make_vec("affenv/ArmWall-v0", num_envs=3, vectorization_mode="sync",
                        frame_skip=2, max_force=300.0)


def _gym_wrapped():
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    return RecordEpisodeStatistics(_gym_native())


def _sb3_dummy():
    from stable_baselines3.common.env_util import make_vec_env

    return make_vec_env("affenv/ArmWall-v0", n_envs=2,
                        env_kwargs={"frame_skip": 2, "max_force": 300.0})


def _sb3_normalized():
    from stable_baselines3.common.vec_env import VecNormalize

    return VecNormalize(_sb3_dummy(), norm_obs=False, norm_reward=False)


@pytest.mark.parametrize("make", [_gym_native, _gym_sync, _gym_wrapped, _sb3_dummy,
                                  _sb3_normalized])
@pytest.mark.parametrize("controller", [PD, AFIC, AFFTCFIC])
def test_from_env_accepts_vector_envs(make, controller):
    envs = make()
    try:
        c = controller.from_env(envs)
        assert c.dt == pytest.approx(2e-3)
        np.testing.assert_array_equal(c.action_bound, [300.0, 300.0])
        obs = envs.reset()
        obs = obs[0] if isinstance(obs, tuple) else obs  # gymnasium returns (obs, info)
        action, _ = c.predict(obs)
        assert action.shape == (envs.num_envs, 2)
        envs.step(action)
    finally:
        envs.close()


def test_from_env_rejects_sub_environments_with_different_periods():
    envs = gym.vector.SyncVectorEnv([lambda: gym.make("affenv/ArmWall-v0", dt=1e-3),
                                     lambda: gym.make("affenv/ArmWall-v0", dt=2e-3)])
    with pytest.raises(ValueError, match="sub-environments differ in dt"):
        AFFTCFIC.from_env(envs)


def test_from_env_still_takes_single_envs():
    env = gym.make("affenv/ArmFree-v0", frame_skip=4)
    assert AFFTCFIC.from_env(env).dt == pytest.approx(4e-3)
    assert PD.from_env(env.unwrapped).dt == pytest.approx(4e-3)


def test_bench_takes_the_controller_period_from_the_vector_env():
    from baselines import bench

    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=2, frame_skip=3)
    controller = bench._batched_controller(envs)
    assert controller.dt == pytest.approx(3e-3)
    envs.close()


# ------------------------------------------------------------------ 4: the validated dt range
def test_dt_beyond_the_measured_stable_range_is_rejected():
    from affenv.envs.arm_env import MAX_DT

    assert MAX_DT == pytest.approx(4e-3)
    for dt in (0.005, 0.01, 0.02):
        with pytest.raises(ValueError, match=r"dt must be in \(0, 0.004\]"):
            gym.make("affenv/ArmWall-v0", dt=dt)
    gym.make("affenv/ArmWall-v0", dt=MAX_DT)  # the bound itself is accepted


@pytest.mark.parametrize("policy", ["zero", "PD", "AFFTCFIC"])
def test_largest_valid_dt_holds_a_full_episode(policy):
    """The measurement behind MAX_DT (docs/environments.md): 10 s on the default wall."""
    from affenv.envs.arm_env import MAX_DT

    env = gym.make("affenv/ArmWall-v0", dt=MAX_DT)
    controller = {"zero": None, "PD": PD, "AFFTCFIC": AFFTCFIC}[policy]
    controller = controller.from_env(env) if controller else None
    obs, _ = env.reset(seed=0)
    gap = 0.0
    for _ in range(int(round(10.0 / MAX_DT))):
        action = np.zeros(2, np.float32) if controller is None else controller.predict(obs)[0]
        obs, _, terminated, truncated, info = env.step(action)
        gap = max(gap, env.unwrapped._world.pivot_gap())
        assert not terminated, info["failure"]
        if truncated:
            break
    assert truncated and gap < 1e-3  # pivots within a millimetre for the whole episode


# ------------------------------------------------------------------ 5: affenv-eval misuse
def _eval(args, tmp_path):
    from baselines.evaluate import main

    return main([*args, "--no-progress", "--no-figures", "--duration", "0.05"])


@pytest.mark.parametrize("env_id", ["affenv/ArmWallResidual-v0", "affenv/ArmHumanResidual-v0"])
def test_eval_rejects_residual_envs_by_name(env_id, tmp_path, capsys):
    out = tmp_path / "res"
    with pytest.raises(SystemExit):
        _eval(["--env", env_id, "--out", str(out)], tmp_path)
    err = capsys.readouterr().err
    assert env_id in err and "affenv-eval-residual" in err
    assert not out.exists()


def test_eval_lists_only_the_envs_it_runs(tmp_path, capsys):
    from baselines.evaluate import build_parser

    assert "Residual" not in build_parser().format_help()
    with pytest.raises(SystemExit):
        _eval(["--env", "affenv/Nope-v0", "--out", str(tmp_path / "res")], tmp_path)
    err = capsys.readouterr().err
    assert "'affenv/Nope-v0'" in err and "Residual-v0'" not in err
    assert err.count("affenv/ArmWall-v0") == 1  # the valid IDs are listed once


def test_eval_rejects_a_reference_that_is_not_run(tmp_path, capsys):
    out = tmp_path / "res"
    with pytest.raises(SystemExit):
        _eval(["--reference", "Oracle", "--controllers", "PD", "--out", str(out)], tmp_path)
    assert "--reference" in capsys.readouterr().err and not out.exists()


def test_eval_out_pointing_at_a_file_is_a_usage_error(tmp_path, capsys):
    target = tmp_path / "file.txt"
    target.write_text("x")
    for out in (target, target / "sub"):
        with pytest.raises(SystemExit):
            _eval(["--controllers", "PD", "--out", str(out)], tmp_path)
        assert "--out" in capsys.readouterr().err
    assert target.read_text() == "x"


def test_eval_unwritable_out_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit):
        _eval(["--controllers", "PD", "--out", "/proc/affenv-results"], tmp_path)
    assert "--out" in capsys.readouterr().err


def test_eval_failed_arguments_leave_no_folder(tmp_path):
    out = tmp_path / "new" / "res"
    with pytest.raises(SystemExit):
        _eval(["--env-kwargs", '{"wall_stiffness": -1}', "--out", str(out)], tmp_path)
    with pytest.raises(SystemExit):
        _eval(["--dt", "0.05", "--out", str(out)], tmp_path)
    assert not (tmp_path / "new").exists()


# ------------------------------------------------------------------ 6: playback speed
@pytest.mark.parametrize("dt, frame_skip, fps", [(1e-3, 1, 1000), (1e-3, 20, 50),
                                                  (2e-3, 5, 100), (4e-3, 1, 250)])
def test_render_fps_follows_the_env_step(dt, frame_skip, fps):
    env = gym.make("affenv/ArmWall-v0", dt=dt, frame_skip=frame_skip, render_mode="rgb_array")
    assert env.metadata["render_fps"] == fps == round(1 / env.unwrapped.dt)
    assert isinstance(env.metadata["render_fps"], int)
    other = gym.make("affenv/ArmWall-v0", render_mode="rgb_array")
    assert other.metadata["render_fps"] == 1000  # per instance, not shared by the class
    envs = gym.make_vec("affenv/ArmWall-v0", num_envs=2, dt=dt, frame_skip=frame_skip)
    assert envs.metadata["render_fps"] == fps


def test_render_every_gives_real_time_frames():
    from affenv.envs.wrappers import RenderEvery

    env = RenderEvery(gym.make("affenv/ArmWall-v0", render_mode="rgb_array", duration=1.0),
                      fps=25)
    assert env.metadata["render_fps"] == 25 and env.every == 40
    assert env.render_mode == "rgb_array_list"
    env.reset(seed=0)
    frames = list(env.render())
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(2, np.float32))
        frames += env.render()
    # One frame at the reset and one per 40 ms: 1 s of simulation plays 1 s at 25 fps.
    assert len(frames) == 26 and frames[0].shape == (500, 500, 3)
    assert len(frames) / env.metadata["render_fps"] == pytest.approx(1.0, abs=0.05)


def test_record_video_over_render_every_records_real_time(tmp_path, monkeypatch):
    """gymnasium's RecordVideo on RenderEvery: one video frame per drawn frame, at the
    wrapper's fps (moviepy replaced by a stand-in that keeps the clip)."""
    import sys
    import types
    import warnings

    from gymnasium.wrappers import RecordVideo

    from affenv.envs.wrappers import RenderEvery

    clips = []

    class ImageSequenceClip:
        def __init__(self, frames, fps):
            clips.append((len(frames), fps))

        def write_videofile(self, path, logger=None):
            pass

    for name in ("moviepy", "moviepy.video", "moviepy.video.io",
                 "moviepy.video.io.ImageSequenceClip"):
        monkeypatch.setitem(sys.modules, name, types.ModuleType(name))
    sys.modules["moviepy.video.io.ImageSequenceClip"].ImageSequenceClip = ImageSequenceClip
    env = gym.make("affenv/ArmWall-v0", render_mode="rgb_array", duration=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # RecordVideo: "env.render() has just been called"
        env = RecordVideo(RenderEvery(env, fps=25), str(tmp_path), episode_trigger=lambda e: True,
                          disable_logger=True)
        env.reset(seed=0)
        truncated = False
        while not truncated:
            *_, truncated, _ = env.step(np.zeros(2, np.float32))
        env.close()
    assert clips == [(26, 25)]  # 1 s of simulation: a 1 s clip


def test_render_every_validates():
    from affenv.envs.wrappers import RenderEvery

    with pytest.raises(ValueError, match="rgb_array"):
        RenderEvery(gym.make("affenv/ArmWall-v0"), fps=25)
    with pytest.raises(ValueError, match="fps"):
        RenderEvery(gym.make("affenv/ArmWall-v0", render_mode="rgb_array"), fps=0)


def test_human_mode_plays_in_real_time():
    env = gym.make("affenv/ArmWall-v0", render_mode="human", duration=0.4)
    env.reset(seed=0)
    start = time.perf_counter()
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(2, np.float32))
    elapsed = time.perf_counter() - start
    env.close()
    # 0.4 s of simulation (400 steps); at the old fixed 50 fps it took 8 s.
    assert 0.3 < elapsed < 2.0


# ------------------------------------------------------------------ 7: exact snapshots
def _closed_loop(env, controller, obs, n):
    out = []
    for _ in range(n):
        action, _ = controller.predict(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        out.append(np.concatenate([obs, [reward], info["xdot"], info["tau_e"]]))
        if terminated or truncated:
            break
    return obs, np.array(out)


@pytest.mark.parametrize("env_id, kwargs", [
    ("affenv/ArmWall-v0", {}), ("affenv/ArmWall-v0", {"wall": "rigid"}),
    ("affenv/ArmWall-v0", {"scenario": "hard", "start_noise": 0.01}),
    ("affenv/ArmHuman-v0", {}), ("affenv/ArmFree-v0", {"frame_skip": 3}),
])
@pytest.mark.parametrize("copier", ["pickle", "deepcopy"])
def test_snapshot_mid_episode_is_exact(env_id, kwargs, copier):
    clone_of = {"pickle": lambda e: pickle.loads(pickle.dumps(e)),
                "deepcopy": copy.deepcopy}[copier]
    env = gym.make(env_id, **kwargs).unwrapped
    controller = AFFTCFIC.from_env(env)
    obs, _ = env.reset(seed=4)
    done = 0
    # After 50 steps, then at 2.3 s (in contact with the wall; twice through the snapshot).
    for checkpoint, copies in ((50, 1), (2300 // env.frame_skip, 2)):
        obs, _ = _closed_loop(env, controller, obs, checkpoint - done)
        clone, twin = env, copy.deepcopy(controller)
        for _ in range(copies):
            clone = clone_of(clone)
        obs_env, a = _closed_loop(env, controller, obs, 300)
        _, b = _closed_loop(clone, twin, obs, 300)
        assert len(a) == 300
        np.testing.assert_array_equal(a, b)
        obs, done = obs_env, checkpoint + 300


def test_snapshot_before_any_reset_and_after_a_failure_is_exact():
    env = gym.make("affenv/ArmFree-v0", action_mode="joint_torque", torque_limit=1e6).unwrapped
    for _ in range(20):  # stepping without a reset is allowed by the unwrapped env
        env.step(np.array([1.0, -0.5], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    for _ in range(20):
        np.testing.assert_array_equal(env.step(np.array([2.0, 0.5], np.float32))[0],
                                      clone.step(np.array([2.0, 0.5], np.float32))[0])
    env.reset(seed=1)
    terminated = False
    while not terminated:
        *_, terminated, _, info = env.step(np.array([1e6, -1e6], np.float32))
    clone = pickle.loads(pickle.dumps(env))
    assert clone.arm_state().failure == env.arm_state().failure is not None
    assert clone._state.last_values == env._state.last_values
    with pytest.raises(RuntimeError, match="reset"):
        clone.step(np.zeros(2, np.float32))


def test_a_snapshot_of_another_layout_is_refused_at_load():
    """A pickle made by affenv before the per-step record (layout 1, commit 95712e2: an
    ArmWall-v0 five steps into seed 3) is refused when loaded, naming its layout and ours,
    instead of warning and failing at the next step; a snapshot of today's layout says so."""
    from affenv.envs.arm_env import SNAPSHOT_LAYOUT

    old = (Path(__file__).parent / "data" / "snapshot_layout1_armwall.pkl").read_bytes()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with pytest.raises(pickle.UnpicklingError,
                           match=f"layout 1 .* reads layout {SNAPSHOT_LAYOUT} only"):
            pickle.loads(old)
    # refused, not warned about; its classes' 0.2 module names resolve (affenv.util.moved)
    assert [w.category for w in caught if w.category is not DeprecationWarning] == []
    env = gym.make("affenv/ArmWall-v0").unwrapped
    env.reset(seed=3)
    state = env.__getstate__()
    assert state["_snapshot_layout"] == SNAPSHOT_LAYOUT
    state["_snapshot_layout"] = SNAPSHOT_LAYOUT + 1
    clone = type(env).__new__(type(env))
    with pytest.raises(pickle.UnpicklingError, match=f"layout {SNAPSHOT_LAYOUT + 1}"):
        clone.__setstate__(state)


def test_snapshot_of_a_modified_env_falls_back_with_a_warning():
    env = gym.make("affenv/ArmWall-v0").unwrapped
    env.reset(seed=0)
    for _ in range(30):
        env.step(np.array([5.0, 0.0], np.float32))
    env._world.link1.angular_velocity += 0.1  # changed behind the env's back
    with pytest.warns(UserWarning, match="replay"):
        clone = pickle.loads(pickle.dumps(env))
    assert clone._world.link1.angular_velocity == env._world.link1.angular_velocity


# ------------------------------------------------------------------ 8: small things
def test_non_numeric_action_names_the_problem():
    env = gym.make("affenv/ArmWall-v0").unwrapped
    env.reset(seed=0)
    for action in (["a", "b"], np.array(["a", "b"]), [1.0, "b"]):
        with pytest.raises(ValueError, match="numbers") as err:
            env.step(action)
        assert "got (2,)" not in str(err.value)
    with pytest.raises(ValueError, match=r"shape \(2,\), got \(3,\)"):
        env.step(np.zeros(3))


@pytest.mark.parametrize("env_id", BASE_IDS)
def test_joint_speeds_are_called_qdot_everywhere(env_id):
    from affenv.envs.rollout import RECORDED_KEYS, run_episode

    env = gym.make(env_id, duration=0.01)
    _, info = env.reset(seed=0, options={"q": [0.5, 1.0], "qdot": [0.2, -0.1]})
    assert "dq" not in info
    np.testing.assert_allclose(info["qdot"], [0.2, -0.1], atol=1e-12)
    obs, *_, info = env.step(np.zeros(2, np.float32))
    assert "dq" not in info
    np.testing.assert_array_equal(np.float32(info["qdot"]), affenv.unpack_observation(obs).qdot)
    assert "qdot" in RECORDED_KEYS and "dq" not in RECORDED_KEYS
    assert run_episode(env, PD.from_env(env), seed=0)["qdot"].shape[1] == 2
    envs = gym.make_vec(env_id, num_envs=2)
    envs.reset(seed=0)
    *_, info = envs.step(np.zeros((2, 2)))
    assert "qdot" in info and "dq" not in info


def test_reset_option_dq_is_deprecated_for_qdot():
    env = gym.make("affenv/ArmFree-v0")
    with pytest.warns(DeprecationWarning, match="qdot"):
        _, info = env.reset(options={"dq": [0.2, -0.1]})
    np.testing.assert_allclose(info["qdot"], [0.2, -0.1], atol=1e-12)
    with pytest.raises(ValueError, match="both"):
        env.reset(options={"dq": [0.0, 0.0], "qdot": [0.0, 0.0]})


def test_docs_name_plant_params_as_the_truth_under_a_scenario():
    text = (ROOT / "docs" / "environments.md").read_text()
    assert "plant_params" in text
    assert "true parameters are in\n`env.unwrapped.arm_params`" not in text
    env = gym.make("affenv/ArmWall-v0", scenario="hard")
    env.reset(seed=0)
    assert env.unwrapped.plant_params != env.unwrapped.arm_params


# ------------------------------------------------------------------ the main job reads right
@pytest.fixture(scope="module")
def short_rollouts():
    from baselines.evaluate import DEFAULT_CONTROLLERS, evaluate

    _, first = evaluate(list(DEFAULT_CONTROLLERS), "affenv/ArmWall-v0", {"duration": 3.0}, [0],
                        progress=False)
    return first


def test_default_run_has_the_tuned_afftcfic():
    from baselines.evaluate import DEFAULT_CONTROLLERS
    from baselines.registry import VARIANTS, build_controller

    assert "AFFTCFIC-tuned" in DEFAULT_CONTROLLERS
    variant = VARIANTS["AFFTCFIC-tuned"]
    assert variant.base == "AFFTCFIC" and (variant.config.r1, variant.config.r2) == (50.0, 5.0)
    controller = build_controller("AFFTCFIC-tuned", gym.make("affenv/ArmWall-v0"))
    assert controller.config.r1 == 50.0 and controller.name == "AFFTCFIC"


def test_metrics_md_says_why_the_tuned_variant_differs(tmp_path):
    from baselines.evaluate import main

    out = tmp_path / "res"
    main(["--duration", "0.3", "--out", str(out), "--no-progress", "--no-figures",
          "--controllers", "AFFTCFIC", "AFFTCFIC-tuned", "--workers", "1"])
    text = (out / "metrics.md").read_text()
    assert "| AFFTCFIC-tuned |" in text
    assert "R1 = 50, R2 = 5" in text and "docs/reproduction.md" in text and "bounce" in text


def test_fig4_legend_is_outside_the_data(short_rollouts):
    from baselines.evaluate import figure_tracking

    fig = figure_tracking(short_rollouts)
    fig.canvas.draw()
    legends = fig.legends or [ax.get_legend() for ax in fig.axes if ax.get_legend()]
    assert legends
    for legend in legends:
        box = legend.get_window_extent()
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent())


def test_fig5_has_a_millimetre_panel_after_2s(short_rollouts):
    from baselines.evaluate import figure_errors

    fig = figure_errors(short_rollouts)
    zoom = [ax for ax in fig.axes if ax.get_xlim()[0] >= 2.0 - 1e-9]
    assert len(zoom) == 2 and all("mm" in ax.get_ylabel() for ax in zoom)
    for axis, ax in enumerate(zoom):
        lo, hi = ax.get_ylim()
        late = max(np.abs(1e3 * (r["x"][:, axis] - r["x_r"][:, axis])[r.t >= 2.0]).max()
                   for r in short_rollouts.values())
        assert hi - lo < 4 * late + 1.0  # scaled to the errors after 2 s, not the start


def test_fig7_chatter_does_not_hide_the_smooth_controllers(short_rollouts):
    from baselines.evaluate import figure_control

    fig = figure_control(short_rollouts)
    for ax in fig.axes:
        lines = {line.get_label(): line for line in ax.get_lines()}
        raw = [line for label, line in lines.items() if label.startswith("_raw AFFTCFIC")]
        if not raw:
            continue
        for name in ("PD", "AFIC"):
            assert lines[name].get_zorder() > max(line.get_zorder() for line in raw)
        assert all(line.get_alpha() is not None and line.get_alpha() <= 0.5 for line in raw)


def test_readme_shows_a_figure_and_an_episode_gif():
    readme = (ROOT / "README.md").read_text()
    gif = ROOT / "docs" / "arm_wall_episode.gif"
    assert "docs/arm_wall_episode.gif" in readme and gif.exists()
    assert gif.stat().st_size < 2_000_000
    assert "docs/fig6_force.png" in readme or "docs/fig4_tracking.png" in readme
    assert (ROOT / "tools" / "make_episode_gif.py").exists()
    from PIL import Image

    with Image.open(gif) as image:
        assert image.n_frames >= 50
        # real-time-ish: frame durations (ms) times the frames span the episode shown
        assert 20 <= image.info["duration"] <= 100


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_figures_drawn_in_parallel_equal_the_serial_ones(short_rollouts, tmp_path):
    """The main job draws Figs. 4-8 in forked processes: the same files, byte for byte."""
    from baselines.evaluate import write_figures

    serial, parallel = tmp_path / "serial", tmp_path / "parallel"
    serial.mkdir()
    parallel.mkdir()
    names = [p.name for p in write_figures(short_rollouts, serial, 0.8, workers=1)]
    assert names == [p.name for p in write_figures(short_rollouts, parallel, 0.8, workers=2)]
    assert names == [f"fig{i}_{n}.png" for i, n in
                     [(4, "tracking"), (5, "errors"), (6, "force"), (7, "control"), (8, "alpha")]]
    for name in names:
        assert (serial / name).read_bytes() == (parallel / name).read_bytes(), name


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_the_main_job_runs_its_episodes_on_every_core(monkeypatch, tmp_path):
    """Without --backend/--workers affenv-eval runs one process per core (at most one per
    episode), serially for one episode or on one core; --workers 1 is serial."""
    from affenv.util.execution import Execution
    from baselines import evaluate

    monkeypatch.setattr("os.cpu_count", lambda: 2)
    assert Execution.per_core(5) == Execution(backend="processes", workers=2)
    assert Execution.per_core(1) == Execution()
    monkeypatch.setattr("os.cpu_count", lambda: 1)
    assert Execution.per_core(5) == Execution()
    monkeypatch.setattr("os.cpu_count", lambda: 4)
    seen = []
    real = evaluate.evaluate

    def spy(*args, **kwargs):
        seen.append(kwargs["execution"])
        return real(*args, **kwargs)

    monkeypatch.setattr(evaluate, "evaluate", spy)
    for extra in ([], ["--workers", "1"], ["--resume"]):
        evaluate.main(["--controllers", "PD", "Oracle", "--duration", "0.05", "--no-progress",
                       "--no-figures", "--out", str(tmp_path / str(len(extra))), *extra])
    assert [(e.backend, e.workers, e.resume) for e in seen] == [
        ("processes", 2, False), ("serial", 1, False), ("processes", 2, True)]
