"""affenv.util.execution: the same results on every backend, resume, retries of dead workers,
failures reported by name, and the command-line options; the Ray part runs a real local
Ray (2 CPUs) in a child process inside a private network namespace (docs/scale.md)."""

from __future__ import annotations

import importlib.util
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import sweep_jobs

from affenv.util import execution as ex
from affenv.util.execution import Execution, Job, SweepError, run_jobs

ROOT = Path(__file__).resolve().parents[1]
TESTS = Path(__file__).resolve().parent


def _child_env() -> dict[str, str]:
    """This environment with the project and tests/ on the path, and no RAY_ADDRESS (the
    tests start their own local Ray)."""
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(TESTS), env.get("PYTHONPATH", "")])
    return env


def _squares(markers: Path, xs=range(6)) -> list[Job]:
    return [Job(f"square{x}", sweep_jobs.square, {"x": x, "marker_dir": str(markers)})
            for x in xs]


# ------------------------------------------------------------------ the layer
def test_import_affenv_and_baselines_does_not_load_ray():
    code = ("import sys, affenv, baselines, affenv.util.execution, baselines.evaluate; "
            "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=_child_env(), check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_processes_give_the_serial_results_whatever_the_order(tmp_path):
    jobs = sweep_jobs.episode_jobs()
    serial = sweep_jobs.comparable(run_jobs(jobs, Execution(progress=False)))
    assert len(serial) == 6 and all("rms_error_x" in m for m in serial.values())
    backwards = run_jobs(jobs[::-1], Execution("processes", workers=2, progress=False))
    assert list(backwards) == [job.name for job in jobs[::-1]]  # in the order asked
    assert sweep_jobs.comparable(backwards) == serial
    one = run_jobs(jobs, Execution("processes", workers=1, progress=False))
    assert sweep_jobs.comparable(one) == serial


@pytest.mark.parametrize("backend", ["serial", "processes"])
def test_a_failing_job_is_reported_by_name_and_the_rest_completes(backend, tmp_path):
    jobs = [Job(f"x{x}", sweep_jobs.fail_on, {"x": x, "bad": 2}) for x in range(5)]
    with pytest.raises(SweepError) as info:
        run_jobs(jobs, Execution(backend, workers=None if backend == "serial" else 2,
                                 progress=False), store=tmp_path / "store")
    err = info.value
    assert [f.name for f in err.failures] == ["x2"]
    assert "ValueError: bad input 2" in err.failures[0].error and "x2" in str(err)
    assert err.results == {"x0": 0, "x1": 3, "x3": 9, "x4": 12}
    assert len(list((tmp_path / "store").glob("*.pkl"))) == 4  # kept for --resume


def test_resume_runs_only_the_unfinished_jobs(tmp_path, monkeypatch):
    markers = tmp_path / "markers"
    jobs = _squares(markers)
    full = run_jobs(jobs, Execution(progress=False))
    calls = []

    def interrupted(fn, kwargs):  # Ctrl-C while the fourth job runs
        calls.append(kwargs["x"])
        if len(calls) == 4:
            raise KeyboardInterrupt
        return fn(**kwargs)

    monkeypatch.setattr(ex, "call", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_jobs(jobs, Execution(progress=False), store=tmp_path / "store")
    monkeypatch.undo()
    assert len(list((tmp_path / "store").glob("*.pkl"))) == 3
    before = {x: sweep_jobs.runs(markers, f"square{x}") for x in range(6)}
    resumed = run_jobs(jobs, Execution("processes", workers=2, resume=True, progress=False),
                       store=tmp_path / "store")
    assert resumed == full
    ran = {x: sweep_jobs.runs(markers, f"square{x}") - before[x] for x in range(6)}
    assert ran == {0: 0, 1: 0, 2: 0, 3: 1, 4: 1, 5: 1}
    # a store of other jobs under the same names is refused, not mixed in
    other = [Job(j.name, sweep_jobs.square, {**j.kwargs, "x": j.kwargs["x"] + 1}) for j in jobs]
    with pytest.raises(ValueError, match="different job"):
        run_jobs(other, Execution(resume=True, progress=False), store=tmp_path / "store")
    # without resume the old results are dropped and everything runs again
    run_jobs(jobs, Execution(progress=False), store=tmp_path / "store")
    assert sweep_jobs.runs(markers, "square0") == before[0] + 1


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_a_dead_worker_process_is_retried_and_nothing_is_lost(tmp_path):
    markers = tmp_path / "markers"
    jobs = [*_squares(markers, range(4)),
            Job("dies-once", sweep_jobs.die_once, {"x": 5, "marker_dir": str(markers)}),
            *_squares(markers, range(4, 8))]
    results = run_jobs(jobs, Execution("processes", workers=2, progress=False))
    assert results["dies-once"] == 50
    assert results == {**run_jobs(_squares(markers, range(8)), Execution(progress=False)),
                       "dies-once": 50}
    assert (markers / "died5").exists()
    assert all(sweep_jobs.runs(markers, f"square{x}") >= 2 for x in range(8))


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_a_worker_that_always_dies_fails_by_name_after_the_retries(tmp_path):
    jobs = [Job("doomed", sweep_jobs.die_always), *_squares(tmp_path / "m", range(3))]
    with pytest.raises(SweepError) as info:
        run_jobs(jobs, Execution("processes", workers=2, progress=False))
    (failure,) = info.value.failures
    assert failure.name == "doomed" and f"died {ex.MAX_RETRIES + 1} times" in failure.error
    assert set(info.value.results) == {"square0", "square1", "square2"}


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_a_worker_killed_from_outside_is_retried(tmp_path):
    markers = tmp_path / "markers"
    jobs = [Job("killed", sweep_jobs.wait_to_be_killed, {"x": 6, "marker_dir": str(markers)}),
            *_squares(markers, range(4))]
    script = ("import pickle, sys, sweep_jobs; from affenv.util.execution import Execution, "
              "Job, run_jobs; jobs = pickle.loads(sys.stdin.buffer.read()); "
              "r = run_jobs(jobs, Execution('processes', workers=2, progress=False)); "
              "sys.stdout.buffer.write(pickle.dumps(r))")
    child = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, env=_child_env())
    child.stdin.write(pickle.dumps(jobs))
    child.stdin.close()
    os.kill(_wait_for_pid(markers / "pid"), signal.SIGKILL)
    results = pickle.loads(child.stdout.read())
    assert child.wait(timeout=120) == 0
    assert results == {"killed": 42, **{f"square{x}": x ** 2 + 0.1 * x for x in range(4)}}


def _wait_for_pid(path: Path, timeout: float = 180.0,
                  child: subprocess.Popen | None = None) -> int:
    """The process id a :func:`sweep_jobs.wait_to_be_killed` job wrote to ``path``; fails
    at once with the child's error output if ``child`` (the sweep) ends first."""
    deadline = time.monotonic() + timeout
    while not path.exists():
        if child is not None and child.poll() is not None:
            raise AssertionError(f"the sweep ended before a worker wrote {path}:\n"
                                 f"{child.stderr.read()[-3000:] if child.stderr else ''}")
        assert time.monotonic() < deadline, f"no worker wrote {path}"
        time.sleep(0.05)
    return int(path.read_text())


def test_execution_options_are_checked():
    for kwargs, match in [({"backend": "foo"}, "backend must be one of"),
                          ({"workers": 0}, "workers must be an integer >= 1"),
                          ({"backend": "serial", "workers": 2}, "serial"),
                          ({"backend": "processes", "address": "auto"}, "ray backend")]:
        with pytest.raises(ValueError, match=match):
            Execution(**kwargs)
    with pytest.raises(ValueError, match="unique"):
        run_jobs([Job("a", sweep_jobs.square, {"x": 1})] * 2, Execution(progress=False))
    with pytest.raises(ValueError, match="store"):
        run_jobs([], Execution(resume=True, progress=False))


@pytest.mark.parametrize("argv, match", [
    (["--workers", "0"], "--workers must be an integer >= 1, got 0"),
    (["--backend", "foo"], "--backend must be one of serial, processes, ray, got 'foo'"),
    (["--address", "auto"], "--address auto needs --backend ray"),
    (["--backend", "serial", "--workers", "2"], "--workers 2 needs --backend processes or ray"),
])
def test_affenv_eval_refuses_bad_execution_options(argv, match, tmp_path, capsys):
    from baselines.evaluate import main

    out = tmp_path / "res"
    with pytest.raises(SystemExit):
        main([*argv, "--out", str(out), "--no-progress", "--duration", "0.05"])
    assert match in capsys.readouterr().err
    assert not out.exists()


def test_affenv_train_refuses_execution_options_without_seeds(tmp_path, capsys):
    from agents.train import main

    for argv, match in [(["--workers", "2"], "--workers runs several trainings")]:
        with pytest.raises(SystemExit):
            main([*argv, "--out", str(tmp_path), "--no-progress"])
        assert match in capsys.readouterr().err
    assert not any(tmp_path.iterdir())
    # --resume of one run: a folder without a saved training state is refused, and kept
    (tmp_path / "sac_residual_seed0").mkdir()
    (tmp_path / "sac_residual_seed0" / "config.json").write_text("{}")
    with pytest.raises(SystemExit):
        main(["--resume", "--out", str(tmp_path), "--no-progress"])
    assert "has no saved training state to resume" in capsys.readouterr().err
    assert (tmp_path / "sac_residual_seed0" / "config.json").read_text() == "{}"


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_affenv_eval_interrupted_then_resumed_equals_an_uninterrupted_run(tmp_path,
                                                                        monkeypatch):
    from baselines.evaluate import JOBS_FOLDER, main

    # serial (--workers 1), so that the interruption below happens in this process
    argv = ["--controllers", "PD", "AFFTCFIC", "--scenario", "hard", "--seeds", "0-2",
            "--duration", "0.5", "--no-progress", "--no-figures", "--workers", "1"]
    assert main([*argv, "--out", str(tmp_path / "whole")]) == 0
    assert not (tmp_path / "whole" / JOBS_FOLDER).exists()  # the folder as before
    calls = []

    def interrupted(fn, kwargs):
        calls.append(kwargs)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return fn(**kwargs)

    out = tmp_path / "cut"
    monkeypatch.setattr(ex, "call", interrupted)
    assert main([*argv, "--out", str(out)]) == 130
    monkeypatch.undo()
    assert not (out / "metrics.json").exists()
    assert len(list((out / JOBS_FOLDER).glob("*.pkl"))) == 3
    resumed = []

    def counted(fn, kwargs):
        resumed.append((kwargs["controller"], kwargs["seed"]))
        return fn(**kwargs)

    monkeypatch.setattr(ex, "call", counted)
    assert main([*argv, "--out", str(out), "--resume"]) == 0
    assert resumed == [("AFFTCFIC", 0), ("AFFTCFIC", 1), ("AFFTCFIC", 2)]
    assert _without_timing(out / "metrics.json") == _without_timing(
        tmp_path / "whole" / "metrics.json")
    assert not (out / JOBS_FOLDER).exists()


def _descendants(pid: int) -> set[int]:
    """The processes below ``pid`` (from /proc)."""
    out, todo = set(), [pid]
    while todo:
        parent = todo.pop()
        for task in Path(f"/proc/{parent}/task").glob("*"):
            try:
                kids = [int(k) for k in (task / "children").read_text().split()]
            except OSError:
                continue
            out.update(kids)
            todo.extend(kids)
    return out


@pytest.mark.slow
def test_ctrl_c_stops_the_workers_and_leaves_a_resumable_folder(tmp_path):
    """SIGINT to affenv-eval on two worker processes: exit code 130 at once, no worker
    left running, the finished episodes kept; --resume then completes the run."""
    out = tmp_path / "res"
    command = [sys.executable, "-m", "baselines.evaluate", "--controllers", "PD", "AFFTCFIC",
               "--seeds", "0-9", "--duration", "1.5", "--no-figures", "--no-progress",
               "--workers", "2", "--out", str(out)]
    child = subprocess.Popen(command, env=_child_env(), stderr=subprocess.PIPE, text=True,
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    store = out / ".jobs"
    deadline = time.monotonic() + 240
    while len(list(store.glob("*.pkl"))) < 2:
        assert child.poll() is None and time.monotonic() < deadline, "no job finished"
        time.sleep(0.05)
    workers = _descendants(child.pid)
    assert workers
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=30)
    assert child.returncode == 130 and "--resume" in err
    time.sleep(0.5)
    assert not [pid for pid in workers if Path(f"/proc/{pid}").exists()
                and "Z" not in Path(f"/proc/{pid}/stat").read_text().split(")")[1][:3]]
    kept = len(list(store.glob("*.pkl")))
    assert 2 <= kept < 20 and not (out / "metrics.json").exists()
    assert not list(store.glob("*.tmp"))
    done = subprocess.run([*command, "--resume"], env=_child_env(), capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    metrics = json.loads((out / "metrics.json").read_text())
    assert [len(e["per_seed"]) for e in metrics.values()] == [10, 10]


def _without_timing(path: Path):
    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items()
                    if "wall_seconds" not in k and k != "versions"}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return value

    return sweep_jobs.exact(strip(json.loads(path.read_text())))


@pytest.mark.slow
def test_affenv_train_seeds_give_one_run_folder_each_as_single_runs(tmp_path):
    """--seeds 0-1 on two processes: the runs of --seed 0 and --seed 1 (same weights)."""
    import yaml

    from agents.train import load_hyperparams, main

    hp = load_hyperparams("td3")
    hp["run"].update(eval_freq=40, n_eval_episodes=1, checkpoint_freq=40, n_envs=1)
    hp["algorithm"].update(learning_starts=20, batch_size=16, buffer_size=1000)
    path = tmp_path / "hp.yaml"
    path.write_text(yaml.safe_dump(hp))
    common = ["--algo", "td3", "--hyperparams", str(path), "--timesteps", "60",
              "--no-progress", "--no-final-eval", "--env-kwargs",
              json.dumps({"duration": 0.4})]
    assert main([*common, "--seeds", "0-1", "--workers", "2", "--out",
                 str(tmp_path / "many")]) == 0
    for seed in (0, 1):
        assert main([*common, "--seed", str(seed), "--name", f"td3_residual_seed{seed}",
                     "--out", str(tmp_path / "one")]) == 0
    import zipfile

    for seed in (0, 1):
        many = tmp_path / "many" / f"td3_residual_seed{seed}"
        one = tmp_path / "one" / f"td3_residual_seed{seed}"
        with zipfile.ZipFile(many / "model.zip") as a, zipfile.ZipFile(one / "model.zip") as b:
            assert a.read("policy.pth") == b.read("policy.pth")
        assert json.loads((many / "config.json").read_text())["seed"] == seed
    with zipfile.ZipFile(tmp_path / "many" / "td3_residual_seed0" / "model.zip") as a, \
            zipfile.ZipFile(tmp_path / "many" / "td3_residual_seed1" / "model.zip") as b:
        assert a.read("policy.pth") != b.read("policy.pth")
    assert not list((tmp_path / "many").glob(".*.jobs"))
    # finished runs are refused without --overwrite or --resume; --resume keeps them
    with pytest.raises(SystemExit):
        main([*common, "--seeds", "0-1", "--out", str(tmp_path / "many")])


# ------------------------------------------------------------------ a real local Ray
def _ray_available() -> str | None:
    """Why the Ray tests cannot run here, or None."""
    if importlib.util.find_spec("ray") is None:
        return "Ray is not installed (python -m pip install -e '.[ray]')"
    if shutil.which("unshare") is None:
        return "unshare (util-linux) is missing"
    probe = subprocess.run(["unshare", "-n", "true"], capture_output=True)
    if probe.returncode != 0:
        return "unshare -n needs root (CI runs as root)"
    return None


_WHY_NOT = _ray_available()
needs_ray = pytest.mark.skipif(_WHY_NOT is not None, reason=_WHY_NOT or "")


def _in_private_network(command: str) -> list[str]:
    """``command`` in a network namespace of its own, loopback only: Ray's traffic stays on
    127.0.0.1 (docs/scale.md)."""
    return ["unshare", "-n", "bash", "-c", f"ip link set lo up; {command}"]


@pytest.mark.slow  # a local Ray starts in 3 to 20 s here; the full suite (CI) runs it
@pytest.mark.xdist_group("ray")  # one local Ray at a time, in one test process
@needs_ray
def test_ray_equals_serial_survives_a_killed_worker_and_resumes(tmp_path):
    markers = tmp_path / "markers"
    child = subprocess.Popen(
        _in_private_network(f"exec {sys.executable} -m sweep_jobs {tmp_path}"),
        env=_child_env(), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    try:
        # a Ray worker, mid-job (a local Ray may take minutes to start on a loaded machine)
        os.kill(_wait_for_pid(markers / "pid", timeout=600, child=child), signal.SIGKILL)
        out, err = child.communicate(timeout=600)
    finally:
        child.kill()
    assert child.returncode == 0, err[-3000:]
    serial = sweep_jobs.comparable(run_jobs(sweep_jobs.episode_jobs(),
                                            Execution(progress=False)))
    squares = {f"square{x}": repr(x ** 2 + 0.1 * x) for x in range(6)}
    on_ray = pickle.loads((tmp_path / "ray.pkl").read_bytes())
    # the local Ray's workers run at nice 0, as local processes do (local_ray_options)
    assert on_ray == {"killed": 42, **serial, "niceness": 0,
                      **{k: squares[k] for k in ("square0", "square1", "square2", "square3")}}
    resumed = pickle.loads((tmp_path / "resumed.pkl").read_bytes())
    assert resumed == {**on_ray, "square4": squares["square4"], "square5": squares["square5"]}
    # the resumed sweep ran only the two new jobs
    assert [sweep_jobs.runs(markers, f"square{x}") for x in range(6)] == [1] * 6


@pytest.mark.slow  # a local Ray starts in 3 to 20 s here; the full suite (CI) runs it
@pytest.mark.xdist_group("ray")  # one local Ray at a time, in one test process
@needs_ray
def test_affenv_eval_on_local_ray_writes_the_serial_per_seed_metrics(tmp_path):
    argv = ("--controllers PD AFFTCFIC --scenario hard --seeds 0-5 --duration 0.5 "
            "--no-figures --no-progress")
    ray_out, serial_out = tmp_path / "ray", tmp_path / "serial"
    run = subprocess.run(
        _in_private_network(f"{sys.executable} -m baselines.evaluate {argv} --backend ray "
                            f"--workers 2 --out {ray_out}"),
        env=_child_env(), capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-3000:]
    from baselines.evaluate import main

    assert main([*argv.split(), "--out", str(serial_out)]) == 0
    ray_metrics = _without_timing(ray_out / "metrics.json")
    assert ray_metrics == _without_timing(serial_out / "metrics.json")
    assert [len(e["per_seed"]) for e in ray_metrics.values()] == [6, 6]
    assert sorted(p.name for p in ray_out.iterdir()) == ["metrics.json", "metrics.md"]


def test_a_stopped_sweep_says_what_failed_and_how_to_finish(tmp_path, capsys):
    failed = SweepError([ex.JobFailure("hard_PD_seed3", "ValueError: boom")], {"other": 1})
    assert ex.report_stopped("affenv-eval", failed, tmp_path / "jobs") == 1
    err = capsys.readouterr().err
    assert "hard_PD_seed3: ValueError: boom" in err and "1 of 2 jobs failed" in err
    assert f"{tmp_path / 'jobs'}/" in err and "--resume" in err
    assert ex.report_stopped("affenv-train", KeyboardInterrupt(), tmp_path, kept="runs") == 130
    err = capsys.readouterr().err
    assert err.startswith("affenv-train: interrupted; the finished runs are kept in")
    assert ex.report_stopped("affenv-eval-residual", KeyboardInterrupt(), None) == 130
    err = capsys.readouterr().err
    assert "nothing was kept" in err and "--resume" not in err
