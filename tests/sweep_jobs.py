"""Jobs for the tests of affenv.util.execution (importable by worker processes and by Ray's
workers: tests/ is on their path), and the driver of the Ray tests, which run it in a
child process inside a private network namespace (``unshare -n``)."""

from __future__ import annotations

import json
import os
import pickle
import sys
import time
from pathlib import Path
from typing import Any


def _mark(marker_dir: str | None, name: str) -> None:
    """Leave one file per run of a job, so that a test counts how often it ran."""
    if marker_dir is not None:
        folder = Path(marker_dir)
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"{name}-{os.getpid()}-{time.monotonic_ns()}").touch()


def runs(marker_dir: str | Path, name: str) -> int:
    """How often the job ``name`` ran (see :func:`_mark`)."""
    return len(list(Path(marker_dir).glob(f"{name}-*")))


def square(x: float, marker_dir: str | None = None) -> float:
    _mark(marker_dir, f"square{x:g}")
    return float(x) ** 2 + 0.1 * float(x)


def fail_on(x: int, bad: int) -> int:
    if x == bad:
        raise ValueError(f"bad input {x}")
    return 3 * x


def die_once(x: int, marker_dir: str) -> int:
    """Ends its worker process the first time it runs, returns ``10 x`` after."""
    first = Path(marker_dir) / f"died{x}"
    if not first.exists():
        first.parent.mkdir(parents=True, exist_ok=True)
        first.touch()
        os._exit(1)
    return 10 * x


def die_always() -> None:
    os._exit(1)


def wait_to_be_killed(x: int, marker_dir: str) -> int:
    """The first run writes its process id to ``<marker_dir>/pid`` and waits (up to 2
    minutes) for the test to end that process; the retry returns ``7 x`` at once."""
    pid_file = Path(marker_dir) / "pid"
    if not pid_file.exists():
        pid_file.parent.mkdir(parents=True, exist_ok=True)
        tmp = pid_file.with_suffix(".tmp")
        tmp.write_text(str(os.getpid()))
        os.replace(tmp, pid_file)
        time.sleep(120)
        return -1  # not killed: the test fails on this value
    return 7 * x


def niceness() -> int:
    """The scheduling priority of the process that runs the job."""
    return os.getpriority(os.PRIO_PROCESS, 0)


def episode_jobs() -> list[Any]:
    """Short evaluation episodes of affenv-eval (two controllers, hard preset)."""
    from baselines.evaluate import evaluation_jobs

    return evaluation_jobs(["PD", "AFFTCFIC"], "affenv/ArmWall-v0",
                           {"scenario": "hard", "duration": 0.5}, [0, 1, 2], rollouts=False)


def exact(value: Any) -> Any:
    """``value`` with every float as its ``repr`` (so that NaN equals NaN and equality means
    bit-identical: repr round-trips a float exactly)."""
    if isinstance(value, dict):
        return {k: exact(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [exact(v) for v in value]
    if isinstance(value, float):
        return repr(value)
    return value


def comparable(results: dict[str, Any]) -> dict[str, Any]:
    """Episode results without their wall-clock timing (the only entry that differs from
    run to run), floats as text (:func:`exact`)."""
    out = {}
    for name, result in results.items():
        if isinstance(result, dict) and "metrics" in result:
            result = {k: v for k, v in result["metrics"].items()
                      if k != "wall_seconds_per_sim_second"}
        out[name] = exact(result)
    return out


def ray_driver(work: str) -> None:
    """The Ray part of tests/test_execution.py, run inside ``unshare -n``: one local Ray
    (2 CPUs) for (1) a sweep of episodes, numbers and a job whose worker the test ends
    (``wait_to_be_killed``), written to ``<work>/ray.pkl``; (2) the same sweep resumed
    from its store with two more jobs (``<work>/resumed.pkl``)."""
    import ray

    from affenv.util.execution import Execution, Job, local_ray_options, run_jobs

    work_dir = Path(work)
    markers = str(work_dir / "markers")
    ray.init(**local_ray_options(2))
    try:
        execution = Execution(backend="ray", workers=2, progress=False)
        jobs = [Job("killed", wait_to_be_killed, {"x": 6, "marker_dir": markers}),
                *episode_jobs(),
                *[Job(f"square{x}", square, {"x": x, "marker_dir": markers})
                  for x in range(4)],
                Job("niceness", niceness, {})]
        first = run_jobs(jobs, execution, store=work_dir / "store")
        (work_dir / "ray.pkl").write_bytes(pickle.dumps(comparable(first)))
        more = [Job(f"square{x}", square, {"x": x, "marker_dir": markers}) for x in (4, 5)]
        resumed = run_jobs(jobs + more, Execution(backend="ray", workers=2, resume=True,
                                                  progress=False),
                           store=work_dir / "store")
        (work_dir / "resumed.pkl").write_bytes(pickle.dumps(comparable(resumed)))
    finally:
        ray.shutdown()
    print(json.dumps({"ok": True}))


if __name__ == "__main__":
    ray_driver(sys.argv[1])
