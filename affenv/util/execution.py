"""Run independent jobs serially, in local processes or on Ray, and gather their results.

A sweep is a list of :class:`Job`: a name (unique in the sweep), a module-level function
and its keyword arguments. :func:`run_jobs` runs them on one of three backends:

- ``serial`` (the default): one after the other in this process;
- ``processes``: ``workers`` local processes (:class:`concurrent.futures.ProcessPoolExecutor`);
- ``ray``: tasks on the Ray cluster at ``address`` (or ``RAY_ADDRESS``), or else on a
  local Ray started with ``workers`` CPUs and shut down afterwards. Ray is imported only
  here, when that backend runs.

A job's result depends on its function and arguments only (every job builds its own
environment and controller), so the same job gives the same result on every backend,
whatever the number of workers and the order of completion.

With a ``store`` folder, each result is written there as soon as its job finishes
(``<name>.pkl``, written by this process, atomically), so that an interrupted sweep
resumes (``resume=True``): finished jobs are read back instead of run. A worker process
that dies mid-job is retried (Ray's ``max_retries``; for local processes the pool is
rebuilt and the unfinished jobs resubmitted), up to :data:`MAX_RETRIES` times. A job that
raises is reported by name with its error once the rest of the sweep has finished
(:class:`SweepError`); its finished neighbours stay in the store. Ctrl-C stops the
workers and leaves the store as it is, ready for ``resume``.

Command-line tools add the options with :func:`add_arguments` and read them with
:func:`from_args`.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import pickle
import signal
import sys
import traceback
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BACKENDS = ("serial", "processes", "ray")
#: times a job whose worker process died is run again before it counts as failed
MAX_RETRIES = 3
#: format of the files in a store (a job's file holds this, its key and its result)
STORE_VERSION = 1
#: the store's folder inside a command's output folder (removed when the run ends; what an
#: interrupted run leaves for ``--resume``)
JOBS_FOLDER = ".jobs"


@dataclass(frozen=True)
class Job:
    """One independent unit of work: ``fn(**kwargs)``. ``fn`` must be importable by name
    (a module-level function) for the process and Ray backends; ``name`` identifies the
    job in the sweep, in its store file and in error reports."""

    name: str
    fn: Callable[..., Any]
    kwargs: dict[str, Any] = field(default_factory=dict)

    def key(self) -> str:
        """A digest of the function and arguments: a store file is reused by ``resume``
        only for the same job."""
        payload = pickle.dumps((self.fn.__module__, self.fn.__qualname__,
                                sorted(self.kwargs.items())), protocol=4)
        return hashlib.sha256(payload).hexdigest()


@dataclass(frozen=True)
class Execution:
    """Where and how a sweep runs (see the module docstring).

    Attributes:
        backend: ``"serial"``, ``"processes"`` or ``"ray"``.
        workers: processes (``processes``), CPUs of a local Ray, or with a Ray cluster the
            most jobs in flight at once (``None``: all).
        address: a Ray cluster (``"ray://host:10001"``, ``"host:6379"`` or ``"auto"``);
            ``None`` for ``RAY_ADDRESS`` or, if that is unset, a local Ray.
        resume: read back the finished jobs of the store instead of running them.
        progress: show one progress bar over all jobs.
    """

    backend: str = "serial"
    workers: int | None = None
    address: str | None = None
    resume: bool = False
    progress: bool = True

    def __post_init__(self) -> None:
        if self.backend not in BACKENDS:
            raise ValueError(f"backend must be one of {list(BACKENDS)}, got {self.backend!r}")
        if self.workers is not None and (isinstance(self.workers, bool)
                                         or not isinstance(self.workers, int)
                                         or self.workers < 1):
            raise ValueError(f"workers must be an integer >= 1, got {self.workers!r}")
        if self.backend == "serial" and self.workers not in (None, 1):
            raise ValueError(f"workers={self.workers} needs the processes or ray backend "
                             f"(the serial backend runs one job at a time)")
        if self.address is not None and self.backend != "ray":
            raise ValueError(f"address {self.address!r} needs the ray backend")

    @classmethod
    def per_core(cls, jobs: int, *, resume: bool = False, progress: bool = True
                 ) -> Execution:
        """One local worker process per core, at most one per job; serial on one core or
        for one job (a worker costs about a second of start-up: imports, compiled laws)."""
        workers = min(os.cpu_count() or 1, jobs)
        if workers < 2:
            return cls(resume=resume, progress=progress)
        return cls(backend="processes", workers=workers, resume=resume, progress=progress)

    @property
    def ray_address(self) -> str | None:
        """The cluster to connect to: ``address``, else ``RAY_ADDRESS``, else ``None``."""
        return self.address or os.environ.get("RAY_ADDRESS") or None


@dataclass(frozen=True)
class JobFailure:
    """A job that raised (or whose worker died more than :data:`MAX_RETRIES` times)."""

    name: str
    error: str
    traceback: str = ""


class SweepError(RuntimeError):
    """Raised by :func:`run_jobs` after the sweep when some jobs failed; ``failures``
    names them and ``results`` holds the others'."""

    def __init__(self, failures: list[JobFailure], results: dict[str, Any]) -> None:
        self.failures = failures
        self.results = results
        lines = [f"{len(failures)} of {len(failures) + len(results)} jobs failed:"]
        lines += [f"  {f.name}: {f.error}" for f in failures]
        super().__init__("\n".join(lines))


# ------------------------------------------------------------------ command line
def add_arguments(parser: argparse.ArgumentParser, *, store_flag: bool = False,
                  per_core: bool = False) -> None:
    """Add ``--backend``, ``--workers``, ``--address`` and ``--resume`` to ``parser``
    (and ``--jobs-dir`` with ``store_flag``, for tools without an output folder); with
    ``per_core`` the help says that the tool's default is :meth:`Execution.per_core`."""
    group = parser.add_argument_group("execution (docs/scale.md)")
    default = ("one local process per core" if per_core
               else "serial, or processes with --workers above 1")
    group.add_argument("--backend", default=None, choices=None, metavar="{serial,processes,ray}",
                       help=f"where the jobs run (default: {default})")
    group.add_argument("--workers", type=int, default=None,
                       help=f"worker processes, or the CPUs of a local Ray (default: "
                            f"{'one per core' if per_core else '1'}; with a Ray cluster: the "
                            f"most jobs in flight, default all; 1: serial)")
    group.add_argument("--address", default=None,
                       help="Ray cluster to run on (with --backend ray; default: "
                            "RAY_ADDRESS, else a local Ray)")
    group.add_argument("--resume", action="store_true",
                       help="keep the jobs an interrupted run of the same command finished")
    if store_flag:
        group.add_argument("--jobs-dir", type=Path, default=None,
                           help="folder for the finished jobs' results (for --resume)")


def from_args(parser: argparse.ArgumentParser, args: argparse.Namespace,
              progress: bool = True) -> Execution:
    """The :class:`Execution` of parsed :func:`add_arguments` options; a bad combination
    is a usage error (``parser.error``) that names the option and its valid values."""
    backend = args.backend
    if backend is not None and backend not in BACKENDS:
        parser.error(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if args.workers is not None and args.workers < 1:
        parser.error(f"--workers must be an integer >= 1, got {args.workers}")
    if backend is None:
        backend = "processes" if (args.workers or 1) > 1 else "serial"
    if backend == "serial" and (args.workers or 1) > 1:
        parser.error(f"--workers {args.workers} needs --backend processes or ray (serial "
                     f"runs one job at a time)")
    if args.address is not None and backend != "ray":
        parser.error(f"--address {args.address} needs --backend ray (got --backend {backend})")
    workers = args.workers
    if backend == "processes" and workers is None:
        workers = os.cpu_count() or 1
    return Execution(backend=backend, workers=workers, address=args.address,
                     resume=args.resume, progress=progress)


# ------------------------------------------------------------------ the store
def _path(store: Path, job: Job) -> Path:
    safe = "".join(c if c.isalnum() or c in "-_.=" else "_" for c in job.name)
    if safe != job.name:  # keep distinct names distinct after the substitution
        safe += "-" + hashlib.sha256(job.name.encode()).hexdigest()[:8]
    return store / f"{safe}.pkl"


def _load(store: Path, job: Job) -> tuple[bool, Any]:
    """``(True, result)`` if the store holds this job's result, else ``(False, None)``."""
    path = _path(store, job)
    if not path.is_file():
        return False, None
    try:
        with path.open("rb") as f:
            version, key, result = pickle.load(f)
    except (OSError, EOFError, pickle.UnpicklingError, ValueError):
        return False, None  # a file cut short: run the job again
    if version != STORE_VERSION or key != job.key():
        raise ValueError(f"{path} holds the result of a different job than {job.name!r} "
                         f"(other options?); run without --resume to start afresh, or "
                         f"resume with the options of the interrupted run")
    return True, result


def _save(store: Path, job: Job, result: Any) -> None:
    path = _path(store, job)
    tmp = path.with_suffix(".tmp")
    with tmp.open("wb") as f:
        pickle.dump((STORE_VERSION, job.key(), result), f, protocol=pickle.HIGHEST_PROTOCOL)
    os.replace(tmp, path)


def report_stopped(command: str, err: BaseException, store: Path | None,
                   kept: str = "jobs") -> int:
    """Print to stderr why ``command``'s sweep stopped and how to finish it; return the exit
    code (1 after failed jobs, 130 after Ctrl-C). ``err`` is the :class:`SweepError` or
    ``KeyboardInterrupt`` that ended :func:`run_jobs`; ``store`` the folder that keeps the
    finished ``kept`` (``None``: nothing was kept)."""
    where = (f"the finished {kept} are kept in {store}/" if store is not None
             else "nothing was kept (no store folder)")
    resume = "; run the same command with --resume to finish" if store is not None else ""
    if isinstance(err, KeyboardInterrupt):
        print(f"{command}: interrupted; {where}{resume}", file=sys.stderr)
        return 130
    print(f"{command}: {err}\n{where}{resume}, after fixing the cause of the failures",
          file=sys.stderr)
    return 1


def clear_store(store: Path) -> None:
    """Remove a store folder's job files (and the folder, if nothing else is in it)."""
    if not store.is_dir():
        return
    for path in [*store.glob("*.pkl"), *store.glob("*.tmp")]:
        path.unlink()
    try:
        store.rmdir()
    except OSError:
        pass


# ------------------------------------------------------------------ running
def call(fn: Callable[..., Any], kwargs: dict[str, Any]) -> Any:
    """Run one job in a worker: ``fn(**kwargs)``."""
    return fn(**kwargs)


def _failure(job: Job, err: BaseException) -> JobFailure:
    text = f"{type(err).__name__}: {err}"
    tb = "".join(traceback.format_exception(type(err), err, err.__traceback__))
    return JobFailure(job.name, text, tb)


def run_jobs(jobs: Sequence[Job], execution: Execution | None = None, *,
             store: str | Path | None = None, desc: str = "jobs",
             on_result: Callable[[Job, Any], None] | None = None) -> dict[str, Any]:
    """Run ``jobs`` and return ``{name: result}`` in the order of ``jobs``.

    ``store``: folder for the results as they finish (created; needed for
    ``execution.resume``). Without ``resume`` the store's old job files are removed first.
    ``on_result(job, result)`` is called in this process as each job finishes (not for
    jobs read back by ``resume``). Raises :class:`SweepError` after the sweep if a job
    failed, ``ValueError`` for duplicate names or a store of another sweep.
    """
    from tqdm import tqdm

    execution = execution or Execution()
    names = [job.name for job in jobs]
    if len(set(names)) != len(names):
        dup = sorted({n for n in names if names.count(n) > 1})
        raise ValueError(f"job names must be unique in a sweep, repeated: {dup}")
    if execution.resume and store is None:
        raise ValueError("resume needs a store folder for the finished jobs")
    store_path = Path(store) if store is not None else None
    results: dict[str, Any] = {}
    if store_path is not None:
        if execution.resume:
            for job in jobs:
                found, result = _load(store_path, job)
                if found:
                    results[job.name] = result
        else:
            clear_store(store_path)
        store_path.mkdir(parents=True, exist_ok=True)
    todo = [job for job in jobs if job.name not in results]
    failures: list[JobFailure] = []
    bar = tqdm(total=len(jobs), initial=len(results), desc=desc, unit="job",
               disable=not execution.progress)

    def done(job: Job, result: Any) -> None:
        results[job.name] = result
        if store_path is not None:
            _save(store_path, job, result)
        if on_result is not None:
            on_result(job, result)
        bar.set_postfix_str(job.name, refresh=False)
        bar.update()

    def failed(failure: JobFailure) -> None:
        failures.append(failure)
        bar.update()

    try:
        if todo:
            runner = {"serial": _run_serial, "processes": _run_processes,
                      "ray": _run_ray}[execution.backend]
            runner(todo, execution, done, failed)
    finally:
        bar.close()
    ordered = {name: results[name] for name in names if name in results}
    if failures:
        order = {name: i for i, name in enumerate(names)}
        raise SweepError(sorted(failures, key=lambda f: order[f.name]), ordered)
    return ordered


Done = Callable[[Job, Any], None]
Failed = Callable[[JobFailure], None]


def _run_serial(jobs: Iterable[Job], execution: Execution, done: Done, failed: Failed) -> None:
    for job in jobs:
        try:
            result = call(job.fn, job.kwargs)
        except Exception as err:  # noqa: BLE001  (reported by name after the sweep)
            failed(_failure(job, err))
            continue
        done(job, result)


def _ignore_sigint() -> None:
    """Worker initializer: Ctrl-C is the parent's to handle (it stops the workers)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel what has not started and end the running workers."""
    terminate = getattr(pool, "terminate_workers", None)  # Python >= 3.14
    if terminate is not None:
        terminate()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


def _run_processes(jobs: Sequence[Job], execution: Execution, done: Done,
                   failed: Failed) -> None:
    """Local worker processes. A worker that dies breaks the pool
    (:class:`BrokenProcessPool`) and the pool is rebuilt. A pool cannot tell which of the
    jobs it was running killed it, so when several were, they are run again one at a time
    (uncharged); a job whose worker dies while it runs alone is charged, and retried (alone)
    at most :data:`MAX_RETRIES` times."""
    import multiprocessing

    workers = min(execution.workers or os.cpu_count() or 1, len(jobs))
    # fork would copy this process's threads' locks (tqdm, torch); spawn is clean
    context = multiprocessing.get_context("spawn")
    attempts = {job.name: 0 for job in jobs}
    pending = list(jobs)
    suspects: list[Job] = []  # were running when a pool broke under several jobs
    while pending or suspects:
        solo = bool(suspects)
        queue, limit = (suspects, 1) if solo else (pending, workers)
        broken = _pool_round(queue, limit, context, done, failed)
        if len(broken) > 1:  # the culprit is among them: find it by running them alone
            suspects.extend(broken)
            continue
        for job in broken:
            attempts[job.name] += 1
            if attempts[job.name] > MAX_RETRIES:
                failed(JobFailure(job.name, f"its worker process died {attempts[job.name]} "
                                            f"times (killed, or out of memory?)"))
            else:
                queue.insert(0, job)


def _pool_round(queue: list[Job], limit: int, context: Any, done: Done,
                failed: Failed) -> list[Job]:
    """Run jobs from the front of ``queue`` in one pool, at most ``limit`` at a time, until
    the queue is empty or the pool breaks; returns the jobs that were running when it
    broke."""
    pool = ProcessPoolExecutor(max_workers=limit, mp_context=context,
                               initializer=_ignore_sigint)
    # at most one job per worker in flight: a broken pool then holds only the jobs that
    # were running, and Ctrl-C has nothing queued to drain
    in_flight: dict[Future, Job] = {}
    broken: list[Job] = []
    try:
        while (queue and not broken) or in_flight:
            while queue and not broken and len(in_flight) < limit:
                job = queue.pop(0)
                in_flight[pool.submit(call, job.fn, job.kwargs)] = job
            finished, _ = wait(in_flight, return_when=FIRST_COMPLETED)
            for future in finished:
                job = in_flight.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool:
                    broken.append(job)
                    continue
                except Exception as err:  # noqa: BLE001
                    failed(_failure(job, err))
                    continue
                done(job, result)
    except BaseException:
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return broken


def local_ray_options(cpus: int) -> dict[str, Any]:
    """The ``ray.init`` keywords of the local Ray that the ray backend starts: ``cpus``
    CPUs, no dashboard, workers at nice 0. Ray starts its workers at nice 15 so that they
    yield to its own daemons on an oversubscribed node; a local Ray started here has one
    worker per CPU and the workers are the work (nice 0: episodes 8 % faster, the median of
    6 interleaved rounds in docs/scale.md)."""
    return {"num_cpus": cpus, "include_dashboard": False, "logging_level": "WARNING",
            "_system_config": {"worker_niceness": 0}}


def _run_ray(jobs: Sequence[Job], execution: Execution, done: Done, failed: Failed) -> None:
    """Ray tasks (one CPU each, retried :data:`MAX_RETRIES` times if their worker dies).
    Connects to ``execution.ray_address`` or starts a local Ray with ``workers`` CPUs;
    disconnects (and stops the local Ray) at the end."""
    try:
        import ray
    except ImportError as err:
        raise RuntimeError("the ray backend needs Ray: python -m pip install "
                           "'affenv[ray]'") from err

    address = execution.ray_address
    started = not ray.is_initialized()
    if started:
        if address is not None:
            ray.init(address=address, logging_level="WARNING")
        else:
            ray.init(**local_ray_options(execution.workers or os.cpu_count() or 1))
    limit = execution.workers if address is not None and execution.workers else len(jobs)
    task = ray.remote(num_cpus=1, max_retries=MAX_RETRIES, retry_exceptions=False)(call)
    in_flight: dict[Any, Job] = {}
    queue = list(jobs)
    try:
        while queue or in_flight:
            while queue and len(in_flight) < limit:
                job = queue.pop(0)
                in_flight[task.remote(job.fn, job.kwargs)] = job
            ready, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in ready:
                job = in_flight.pop(ref)
                try:
                    result = ray.get(ref)
                except ray.exceptions.RayTaskError as err:  # the job raised
                    cause = err.cause if isinstance(err.cause, BaseException) else err
                    failed(_failure(job, cause))
                    continue
                except ray.exceptions.RayError as err:  # worker died past its retries
                    failed(JobFailure(job.name, f"{type(err).__name__}: {err}"))
                    continue
                done(job, result)
    except BaseException:
        for ref in in_flight:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
