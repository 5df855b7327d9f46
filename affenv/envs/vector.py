"""A native vector environment for the arm environments: batched observations and info.

``gym.make_vec("affenv/ArmWall-v0", num_envs=64)`` builds :class:`ArmVectorEnv` (the
registered ``vector_entry_point``; ``vectorization_mode="sync"`` or ``"async"`` still give
gymnasium's own vector envs). It returns exactly what gymnasium's ``SyncVectorEnv`` returns
for the same environments (next-step autoreset, the same info keys with their ``_key``
masks, the same values), but builds the batch without going through one ``info`` dict per
sub-environment: each sub-environment's step (the public step contract,
:meth:`ArmContactEnv.advance` and :class:`affenv.parts.record.StepRecord`) yields its plain
floats, which fill one row of a ``(num_envs, ...)`` array; the observation and every
``info`` entry are column ranges of that array. That is where ``SyncVectorEnv`` spends most of
its time on environments this small.

``num_workers > 1`` splits the sub-environments into that many contiguous chunks (environment
``i`` is seeded ``seed + i`` whatever the split): this process steps the first while
``num_workers - 1`` worker processes step the others, one message each way per step. That
is the two-core mode; gymnasium's ``AsyncVectorEnv`` instead runs one process per
sub-environment and pays a message per sub-environment and step.
"""

from __future__ import annotations

import multiprocessing as mp
import pickle
import signal
import traceback
from dataclasses import dataclass
from typing import Any

import cloudpickle
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import CloudpickleWrapper, batch_space

from affenv.envs.arm_env import ArmContactEnv
from affenv.envs.arm_free import ArmFreeEnv
from affenv.envs.arm_human import ArmHumanEnv
from affenv.envs.arm_wall import ArmWallEnv
from affenv.envs.batched import BatchedGroup, batchable
from affenv.envs.groups import EnvGroup
from affenv.parts.observation import OBSERVATION_SIZE
from affenv.parts.record import (
    INFO_SLICES,
    SCALAR_REWARD_TRACKING,
    STEP_SCALARS,
    StepBatch,
)


def _make_group(env_class: type[ArmContactEnv], n: int, kwargs: dict[str, Any],
                batched: bool | None) -> Any:
    """The group that steps ``n`` sub-environments: all arms in one batched world
    (:class:`affenv.envs.batched.BatchedGroup`) where they allow it and ``batched`` is not
    ``False``, else one after the other (:class:`EnvGroup`)."""
    envs = [env_class(**kwargs) for _ in range(n)]
    if batched is False:
        return EnvGroup(envs)
    reason = batchable(envs[0])
    if reason is None:
        return BatchedGroup(envs)
    if batched:
        raise ValueError(f"batched=True, but the batched vector env cannot step these "
                         f"environments: {reason}; pass batched=None (the default) to fall "
                         f"back to stepping them one by one")
    return EnvGroup(envs)


def _worker(conn: Any, payload: CloudpickleWrapper) -> None:
    """A worker process: one :class:`EnvGroup`; one reply (a result or the exception, with its
    traceback) per command, so that the replies stay in step with the commands."""
    # Ctrl-C goes to the main process, which then shuts the workers down.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    env_class, n, kwargs, batched = payload.fn
    try:
        group = _make_group(env_class, n, kwargs, batched)
    except Exception as err:  # reported by the constructor in the main process
        conn.send(_WorkerError(err, traceback.format_exc()))
        return
    conn.send("ready")
    while True:
        try:
            command, args = pickle.loads(conn.recv_bytes())
        except (EOFError, OSError):
            return  # the main process closed the pipe (shut down after an interruption)
        if command == "close":
            group.close()
            conn.send(None)
            return
        try:
            reply = getattr(group, command)(*args)
        except Exception as err:
            reply = _WorkerError(err, traceback.format_exc())
        try:
            conn.send(reply)
        except (EOFError, OSError):
            return
        except Exception as err:  # a result that does not pickle
            conn.send(_WorkerError(err, traceback.format_exc()))


def _dumps(message: Any) -> bytes:
    """pickle, or cloudpickle for what pickle refuses (lambdas, local functions)."""
    try:
        return pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    except (pickle.PicklingError, AttributeError, TypeError):
        return cloudpickle.dumps(message)


@dataclass
class _WorkerError:
    """An exception raised in a worker, with its formatted traceback."""

    error: Exception
    traceback: str


def _concatenate(batches: list[StepBatch], offsets: list[int]) -> StepBatch:
    if len(batches) == 1:
        return batches[0]
    return StepBatch(
        np.concatenate([b.values for b in batches]),
        np.concatenate([b.rewards for b in batches]),
        np.concatenate([b.terminations for b in batches]),
        np.concatenate([b.truncations for b in batches]),
        np.concatenate([b.scalars for b in batches]),
        [f for b in batches for f in b.failures],
        np.concatenate([b.stepped for b in batches]),
        [(offset + i, info) for b, offset in zip(batches, offsets, strict=True)
         for i, info in b.reset_infos],
    )


class ArmVectorEnv(VectorEnv):
    """``num_envs`` copies of one arm environment with batched observations and info.

    Args:
        num_envs: number of sub-environments (>= 1).
        env_class: the environment class (default :class:`affenv.envs.ArmWallEnv`).
        num_workers: processes that step them, this one included (default 1: no worker).
        batched: ``None`` (default): the arms of each process's sub-environments share one
            pymunk space and compiled kernels step them together
            (:mod:`affenv.envs.batched`; the same numbers) where the environments allow it
            (free space or the compliant wall, a named trajectory, no rendering), else they
            step one by one; ``True``: batched or an error; ``False``: one by one.
        render_mode: ``None``, ``"rgb_array"`` (``render()`` returns one frame per
            sub-environment) or ``"human"`` (every sub-environment draws each step).
        **kwargs: keyword arguments of every sub-environment (see the environment's class).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP,
                "render_modes": ["human", "rgb_array"]}

    def __init__(self, num_envs: int, env_class: type[ArmContactEnv] | None = None,
                 num_workers: int = 1, render_mode: str | None = None,
                 batched: bool | None = None, **kwargs: Any) -> None:
        if env_class is None:
            env_class = ArmWallEnv
        if not (isinstance(num_envs, (int, np.integer)) and num_envs >= 1):
            raise ValueError(f"num_envs must be an integer >= 1, got {num_envs!r}")
        if not (isinstance(num_workers, (int, np.integer)) and 1 <= num_workers <= num_envs):
            raise ValueError(f"num_workers must be an integer in [1, num_envs = {num_envs}], "
                             f"got {num_workers!r}")
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got "
                             f"{render_mode!r}")
        if not (isinstance(env_class, type) and issubclass(env_class, ArmContactEnv)
                and env_class.step is ArmContactEnv.step):
            raise ValueError(f"env_class must be an ArmContactEnv subclass that keeps its step "
                             f"(the vector env steps it through advance), got {env_class!r}")
        self.num_envs = int(num_envs)
        self.num_workers = int(num_workers)
        self.render_mode = render_mode
        kwargs = dict(kwargs, render_mode=render_mode)
        sizes = [len(c) for c in np.array_split(np.arange(self.num_envs), self.num_workers)]
        self._offsets = [int(v) for v in np.cumsum([0, *sizes[:-1]])]
        self._sizes = sizes
        # Chunk 0 is stepped here while the worker processes step the others.
        if batched not in (None, True, False):
            raise ValueError(f"batched must be None, True or False, got {batched!r}")
        self._group = _make_group(env_class, sizes[0], kwargs, batched)
        self.batched = type(self._group) is not EnvGroup
        probe = self._group.envs[0]
        self._pipes: list[Any] = []
        self._processes: list[Any] = []
        self._closed_workers = True
        self._broken: str | None = None
        if self.num_workers > 1:
            ctx = mp.get_context("spawn")
            for size in sizes[1:]:
                parent, child = ctx.Pipe()
                # cloudpickle, as gymnasium's AsyncVectorEnv: kwargs may hold lambdas.
                process = ctx.Process(target=_worker, daemon=True, args=(
                    child, CloudpickleWrapper((env_class, size, kwargs, batched))))
                process.start()
                child.close()
                self._pipes.append(parent)
                self._processes.append(process)
            self._closed_workers = False
            try:
                self._receive_all()  # "ready", or the error a worker's construction raised
            except Exception:
                self.close_extras()
                raise
        self.single_observation_space = probe.observation_space
        self.single_action_space = probe.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = dict(self.metadata, render_fps=probe.metadata["render_fps"])
        self.spec = None

    # ------------------------------------------------------------------ plumbing
    def _run(self, command: str, payloads: list[tuple[Any, ...]]) -> list[Any]:
        """``command`` on every chunk: the workers' start first, chunk 0 runs meanwhile.

        Every worker's reply is read even if chunk 0 or a worker fails, so that the next
        command gets its own replies; the first error is then raised. An interruption
        (Ctrl-C) while workers are busy leaves their replies unaccounted for: the workers
        are then shut down and the env refuses further calls.
        """
        if self.closed:
            raise RuntimeError("the vector env is closed")
        if self._broken:
            raise RuntimeError(f"the vector env is unusable: {self._broken}; make a new one")
        # Serialised before anything is sent, so that a payload that does not pickle fails
        # here for every worker alike (cloudpickle, as for the constructor, for lambdas).
        messages = [_dumps((command, payload)) for payload in payloads[1:]]
        try:
            for k, (pipe, message) in enumerate(zip(self._pipes, messages, strict=True)):
                try:
                    pipe.send_bytes(message)
                except OSError as err:
                    raise self._exited(k, err) from err
            error: Exception | None = None
            try:
                local = getattr(self._group, command)(*payloads[0])
            except Exception as err:
                error = err
            try:
                replies = self._receive_all()
            except Exception as err:
                error = error or err
        except BaseException as err:  # an interruption, or a worker gone mid-command
            if self._pipes:
                self._broken = f"{type(err).__name__} during {command!r}"
                self._shutdown_workers(graceful=False)
            raise
        if self._broken:
            self._shutdown_workers(graceful=False)
        if error is not None:
            raise error
        return [local, *replies]

    def _exited(self, k: int, cause: BaseException) -> RuntimeError:
        self._broken = f"worker {k + 1} exited"
        self._processes[k].join(timeout=1)
        err = RuntimeError(f"vector env worker {k + 1} exited (exit code "
                           f"{self._processes[k].exitcode})")
        err.__cause__ = cause
        return err

    def _receive_all(self) -> list[Any]:
        replies, error = [], None
        for k, pipe in enumerate(self._pipes):
            try:
                reply = pipe.recv()
            except (EOFError, OSError) as err:
                raise self._exited(k, err) from err
            if isinstance(reply, _WorkerError):
                if error is None:
                    error = reply.error
                    if reply.traceback and hasattr(error, "add_note"):  # Python >= 3.11
                        error.add_note(f"in vector env worker {k + 1}:\n{reply.traceback}")
                continue
            replies.append(reply)
        if error is not None:
            raise error
        return replies

    def _chunks(self, values: list[Any] | np.ndarray | None) -> list[Any]:
        if values is None:
            return [None] * self.num_workers
        return [values[o:o + s] for o, s in zip(self._offsets, self._sizes, strict=True)]

    def _assemble(self, batch: StepBatch, step: bool) -> tuple[np.ndarray, dict[str, Any]]:
        obs = batch.values[:, :OBSERVATION_SIZE].astype(np.float32)
        # What the resets report (their t, in_contact, ..., scenario), merged as gymnasium
        # merges infos. After reset() that is the whole info.
        info: dict[str, Any] = {}
        for i, reset_info in batch.reset_infos:
            info = self._add_info(info, reset_info, i)
        if not step:
            return obs, info
        n = self.num_envs
        every = np.ones(n, dtype=bool)
        values, scalars = batch.values, batch.scalars
        # A reset row's values are its state after the reset: those of its reset info.
        for key, columns in INFO_SLICES.items():
            info[key], info[f"_{key}"] = values[:, columns], every.copy()
        for j, (key, dtype) in enumerate(STEP_SCALARS[:SCALAR_REWARD_TRACKING]):
            info[key], info[f"_{key}"] = scalars[:, j].astype(dtype), every.copy()
        failure = np.full(n, None, dtype=object)
        failure[:] = batch.failures
        info["failure"], info["_failure"] = failure, every.copy()
        if batch.stepped.any():
            for j, (key, dtype) in enumerate(STEP_SCALARS[SCALAR_REWARD_TRACKING:],
                                            start=SCALAR_REWARD_TRACKING):
                # A reset row has no reward terms (0, masked out), as in SyncVectorEnv.
                info[key], info[f"_{key}"] = scalars[:, j].astype(dtype), batch.stepped.copy()
        return obs, info

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | list[int | None] | None = None,
              options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the sub-environments; ``seed`` as in gymnasium (an int seeds env ``i`` with
        ``seed + i``); ``options["reset_mask"]`` (bool, ``(num_envs,)``) resets only those."""
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed must be an int, None or a list of num_envs = "
                                 f"{self.num_envs} seeds, got {len(seeds)}")
        options = dict(options) if options is not None else None
        mask = None
        if options is not None and "reset_mask" in options:
            mask = options.pop("reset_mask")
            if not (isinstance(mask, np.ndarray) and mask.dtype == np.bool_
                    and mask.shape == (self.num_envs,) and mask.any()):
                raise ValueError(f"options['reset_mask'] must be a bool array of shape "
                                 f"({self.num_envs},) with at least one True entry")
        batches = self._run("reset", [(s, options, m) for s, m in
                                      zip(self._chunks(seeds), self._chunks(mask), strict=True)])
        return self._assemble(_concatenate(batches, self._offsets), step=False)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                          dict[str, Any]]:
        """One step of every sub-environment; ``actions`` of shape ``(num_envs, 2)``."""
        actions = np.asarray(actions)  # each row reaches its env as given, as in SyncVectorEnv
        if actions.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape ({self.num_envs}, 2), got "
                             f"{actions.shape}")
        # Checked here, before any sub-environment steps (they would raise one by one).
        try:
            finite = bool(np.isfinite(actions.astype(float)).all())
        except (TypeError, ValueError):
            raise ValueError(f"actions must be numbers, got dtype {actions.dtype}") from None
        if not finite:
            rows = np.flatnonzero(~np.isfinite(actions.astype(float)).all(axis=1)).tolist()
            raise ValueError(f"actions must be finite (no NaN or inf); rows {rows} are not")
        batch = _concatenate(self._run("step", [(a,) for a in self._chunks(actions)]),
                             self._offsets)
        obs, info = self._assemble(batch, step=True)
        return obs, batch.rewards, batch.terminations, batch.truncations, info

    def render(self) -> tuple[Any, ...]:
        """Each sub-environment's ``render()``: a frame per sub-environment for
        ``render_mode="rgb_array"`` (as ``SyncVectorEnv``)."""
        return tuple(frame for part in self._run("render", [()] * self.num_workers)
                     for frame in part)

    def call(self, name: str, *args: Any, **kwargs: Any) -> tuple[Any, ...]:
        """``getattr(env, name)(*args, **kwargs)`` (or the attribute itself if it is not
        callable) for every sub-environment, as ``SyncVectorEnv.call``."""
        return tuple(v for part in self._run("call", [(name, args, kwargs)] * self.num_workers)
                     for v in part)

    def get_attr(self, name: str) -> tuple[Any, ...]:
        """The attribute ``name`` of every sub-environment."""
        return self.call(name)

    def set_attr(self, name: str, values: Any) -> None:
        """Set ``name`` on every sub-environment: one value for all, or one per environment."""
        if not isinstance(values, (list, tuple)):
            values = [values] * self.num_envs
        if len(values) != self.num_envs:
            raise ValueError(f"set_attr needs one value or num_envs = {self.num_envs} values, "
                             f"got {len(values)}")
        self._run("set_attr", [(name, list(chunk)) for chunk in self._chunks(list(values))])

    def close_extras(self, **kwargs: Any) -> None:
        self._group.close()
        self._shutdown_workers(graceful=True)

    def _shutdown_workers(self, graceful: bool) -> None:
        if self._closed_workers:
            return
        self._closed_workers = True
        for pipe in self._pipes:
            if graceful:
                try:
                    pipe.send_bytes(_dumps(("close", None)))
                    pipe.recv()
                except (OSError, EOFError):
                    pass
            pipe.close()
        for process in self._processes:
            process.join(timeout=5 if graceful else 0.5)
            if process.is_alive():
                process.terminate()
                process.join(timeout=5)

    @property
    def envs(self) -> list[ArmContactEnv]:
        """The sub-environments in this process (all of them if ``num_workers = 1``)."""
        return self._group.envs


class ArmWallVectorEnv(ArmVectorEnv):
    """``gym.make_vec("affenv/ArmWall-v0", num_envs)``: :class:`ArmVectorEnv` of ArmWall."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, env_class=ArmWallEnv, **kwargs)


class ArmFreeVectorEnv(ArmVectorEnv):
    """``gym.make_vec("affenv/ArmFree-v0", num_envs)``: :class:`ArmVectorEnv` of ArmFree."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, env_class=ArmFreeEnv, **kwargs)


class ArmHumanVectorEnv(ArmVectorEnv):
    """``gym.make_vec("affenv/ArmHuman-v0", num_envs)``: :class:`ArmVectorEnv` of ArmHuman."""

    def __init__(self, num_envs: int = 1, **kwargs: Any) -> None:
        super().__init__(num_envs, env_class=ArmHumanEnv, **kwargs)
