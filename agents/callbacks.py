"""During training: model selection on fixed held-out validation seeds
(:class:`ValidationCostCallback`) and what exploration costs (:class:`TrainingSafetyCallback`).
"""

from __future__ import annotations

import csv
import multiprocessing
import shutil
from collections import deque
from collections.abc import Sequence
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from affenv.envs.batched import NotBatchable
from affenv.envs.rollout import run_batch, run_episode


def episode_cost(env: gym.Env, policy: Any, seed: int) -> tuple[float, bool]:
    """One deterministic episode (:func:`affenv.envs.rollout.run_episode`): the sum of
    ``info["cost"]`` (the evaluation cost, not the clipped training reward) and whether it
    failed."""
    episode = run_episode(env, policy, seed=seed, sum_info=("cost",))
    return float(episode.info_sums["cost"]), episode.failure is not None


#: vector envs kept between validations, by the env's spec and the number of seeds
_VECTOR_ENVS: dict[tuple[str, int], Any] = {}


def validation_costs(env: gym.Env, policy: Any, seeds: Sequence[int]) -> list[float]:
    """:func:`episode_cost` of each seed (the summed evaluation cost), the episodes run side
    by side in the env's native vector env where it has one (the vectorised residual env:
    per row the single env's numbers, tested, and the policy asked row by row, as one
    episode asks it), else one at a time. Side by side costs a validation a quarter of the
    CPU (50 episodes of the 100 Hz residual env with step 10's agent, measured alone on the
    2-core VM: 0.31 s each against 1.25 s)."""
    spec = getattr(env, "spec", None)
    venv = None
    if spec is not None:
        key = (repr(spec), len(seeds))
        venv = _VECTOR_ENVS.get(key)
        if venv is None:
            try:
                venv = gym.make_vec(spec.id, num_envs=len(seeds),
                                    vectorization_mode="vector_entry_point", **spec.kwargs)
            except (NotBatchable, gym.error.Error):
                venv = None
            _VECTOR_ENVS[key] = venv
    if venv is None:
        return [episode_cost(env, policy, s)[0] for s in seeds]
    costs = np.zeros(len(seeds))
    running = np.ones(len(seeds), dtype=bool)
    steps = [0]

    def add(info: dict[str, Any]) -> None:  # each step's cost, to the end of each episode
        if steps[0]:
            costs[running] += np.asarray(info["cost"], dtype=float)[running]
        steps[0] += 1

    def end(i: int) -> None:
        running[i] = False

    run_batch(venv, policy, [int(s) for s in seeds], row_by_row=True, on_step=add,
              on_end=end)
    return costs.tolist()


#: the validation statistics a run may keep its best model by (``run.selection``)
SELECTIONS = ("mean", "geometric")


def geometric_validation_cost(per_step: Any, axis: int = -1) -> Any:
    """The ``"geometric"`` selection statistic: the geometric mean over episodes (``axis``)
    of their cost per agent step plus protocol v2's resolution floor (v2's episode cost
    when the env has v2's start-up window)."""
    from affenv.benchmark.protocol import V2

    return np.exp(np.mean(np.log(np.asarray(per_step, dtype=float) + V2.cost_floor),
                          axis=axis))


_WORKER_ENVS: dict[str, gym.Env] = {}


def _snapshot_costs(model_path: str, algorithm: type, env_specs: list[Any],
                    seeds: list[int]) -> list[float]:
    """In a validation worker process: the summed evaluation cost of each seed of each env
    for the model saved at ``model_path`` (the worker keeps its envs between calls)."""
    import torch

    import affenv  # noqa: F401  (registers the IDs in a spawned process)

    torch.set_num_threads(1)
    model = algorithm.load(model_path, device="cpu")
    costs = []
    for spec in env_specs:
        key = repr(spec)
        if key not in _WORKER_ENVS:
            _WORKER_ENVS[key] = gym.make(spec)
        costs += validation_costs(_WORKER_ENVS[key], model, seeds)
    return costs


class ValidationCostCallback(BaseCallback):
    """Every ``eval_freq`` calls, score the policy on ``seeds`` of ``env`` by the
    *evaluation cost* (``info["cost"]``, what the docs report) and keep the best model.

    ``env`` may be several envs (one per task of a mixture, the same episode length): each
    is scored on every seed. ``selection`` says which model is kept: ``"mean"`` the least
    mean episode cost over every episode (as every shipped run); ``"geometric"`` the least
    geometric mean over every episode of the cost per agent step plus protocol v2's
    resolution floor (v2's episode cost when the env has v2's start-up window), the
    statistic the benchmark judges by: the mean is ruled by a few heavy-tailed episodes and,
    in a mixture, by the task of the larger costs (the wall's are ten times the human's),
    where the geometric mean counts each episode by its relative change.

    Writes ``<log_path>/evaluations.npz`` in :class:`EvalCallback`'s layout (``timesteps``;
    ``results`` = minus each episode's summed cost, env by env, so ``-results / agent
    steps`` is the cost per agent step; ``ep_lengths``; and ``tasks``, each env's residual
    task) and ``<best_model_save_path>/best_model.zip``.

    ``asynchronous=True`` scores each snapshot in a separate worker process while training
    goes on (the model is saved at the evaluation step and scored by a rebuilt copy of
    ``env``, ``gym.make(env.spec)``), so that validation no longer stalls training. The
    numbers, the best model and the training itself are the same as with the synchronous
    callback: the policy is deterministic, the worker scores the same weights on the same
    seeds, and validation never touches the training env or the model's random state (a
    test checks it). Results are taken in evaluation order; training end waits for the
    last ones.
    """

    def __init__(self, env: gym.Env | Sequence[gym.Env], seeds: Any, eval_freq: int,
                 log_path: str | Path, best_model_save_path: str | Path, verbose: int = 0,
                 asynchronous: bool = False, selection: str = "mean") -> None:
        super().__init__(verbose)
        if selection not in SELECTIONS:
            raise ValueError(f"selection must be 'mean' or 'geometric', got {selection!r}")
        self.selection = selection
        self.envs = [env] if isinstance(env, gym.Env) else list(env)
        if not self.envs:
            raise ValueError("ValidationCostCallback needs at least one env")
        if asynchronous and any(getattr(e, "spec", None) is None for e in self.envs):
            raise ValueError("asynchronous validation rebuilds the env from env.spec: make "
                             "the env with gym.make")
        self.asynchronous = bool(asynchronous)
        self._pool: ProcessPoolExecutor | None = None
        self._pending: deque[tuple[int, Path, Future]] = deque()
        self.seeds = [int(s) for s in seeds]
        if not self.seeds:
            raise ValueError("ValidationCostCallback needs at least one seed")
        self.eval_freq = int(eval_freq)
        self.log_path = Path(log_path)
        self.best_path = Path(best_model_save_path)
        self.best_cost = np.inf
        self.timesteps: list[int] = []
        self.results: list[list[float]] = []
        self._resumed = False
        self._to_resubmit: list[tuple[int, bytes]] = []

    # the training state (agents.resume): the log and the best cost so far, and the
    # snapshots still being scored (their bytes: a snapshot file is deleted once scored)
    def state(self) -> dict[str, Any]:
        return {"timesteps": list(self.timesteps), "results": [list(r) for r in self.results],
                "best_cost": self.best_cost,
                "pending": [(t, path.read_bytes()) for t, path, _ in self._pending]}

    def load_state(self, state: dict[str, Any]) -> None:
        self.timesteps, self.results = list(state["timesteps"]), list(state["results"])
        self.best_cost = state["best_cost"]
        self._resumed = True
        self._to_resubmit = list(state.get("pending", []))

    def evaluate(self) -> float | None:
        """Score the current policy: synchronously, the mean cost per episode over the
        seeds (logged, a new best saved); asynchronously, submit it (``None``)."""
        if self.asynchronous:
            self._submit()
            return None
        costs = [c for env in self.envs for c in validation_costs(env, self.model, self.seeds)]
        return self._record(int(self.num_timesteps), costs, None)

    def _submit(self, snapshot: bytes | None = None, timesteps: int | None = None) -> None:
        """Save the model (or write ``snapshot``, a saved model's bytes, of ``timesteps``)
        and score it in the worker."""
        if self._pool is None:
            # spawn, not fork: the training process holds torch's thread pools
            self._pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"))
        snapshots = self.best_path / "snapshots"
        snapshots.mkdir(parents=True, exist_ok=True)
        timesteps = int(self.num_timesteps) if timesteps is None else int(timesteps)
        path = snapshots / f"model_{timesteps}.zip"
        if snapshot is None:
            self.model.save(path)
        else:
            path.write_bytes(snapshot)
        future = self._pool.submit(_snapshot_costs, str(path), type(self.model),
                                   [env.spec for env in self.envs], self.seeds)
        self._pending.append((timesteps, path, future))

    def _collect(self, wait: bool) -> None:
        """Record finished snapshot scores, in evaluation order."""
        while self._pending and (wait or self._pending[0][2].done()):
            timesteps, path, future = self._pending.popleft()
            self._record(timesteps, future.result(), path)

    def _record(self, timesteps: int, costs: list[float], snapshot: Path | None) -> float:
        self.timesteps.append(timesteps)
        self.results.append([-c for c in costs])
        self.log_path.mkdir(parents=True, exist_ok=True)
        steps = int(self.envs[0].unwrapped.episode_steps)
        np.savez(self.log_path / "evaluations.npz", timesteps=np.array(self.timesteps),
                 results=np.array(self.results),
                 ep_lengths=np.full((len(self.timesteps), len(costs)), steps),
                 tasks=np.array([str(getattr(e.unwrapped, "task", "")) for e in self.envs]))
        if self.selection == "mean":
            mean = float(np.mean(costs))
            self.logger.record("eval/validation_cost", mean / steps)
        else:
            mean = float(geometric_validation_cost(np.asarray(costs) / steps))
            self.logger.record("eval/validation_geometric_cost", mean)
        if mean < self.best_cost:
            self.best_cost = mean
            self.best_path.mkdir(parents=True, exist_ok=True)
            if snapshot is None:
                self.model.save(self.best_path / "best_model.zip")
            else:
                shutil.copyfile(snapshot, self.best_path / "best_model.zip")
        if snapshot is not None:
            snapshot.unlink()
        return mean

    def _on_training_start(self) -> None:
        if not self._resumed:
            self.evaluate()  # the starting point: the zero action (the prior)
        for timesteps, snapshot in self._to_resubmit:  # scored again, in their order
            self._submit(snapshot, timesteps)
        self._to_resubmit = []

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            self.evaluate()
        self._collect(wait=False)
        return True

    def _on_training_end(self) -> None:
        self._collect(wait=True)
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
            shutil.rmtree(self.best_path / "snapshots", ignore_errors=True)


#: a training episode whose contact force exceeds this (N) counts as unsafe
UNSAFE_CONTACT_FORCE = 100.0
_EPISODE_FIELDS = ("end_timestep", "env", "agent_steps", "cost", "failure",
                   "peak_contact_force")


class TrainingSafetyCallback(BaseCallback):
    """What exploration costs, from the training episodes themselves (safe-control-gym
    counts constraint violations during learning for the same reason): per finished
    episode of every sub-environment, its agent steps, its evaluation cost (the sum of
    ``info["cost"]``, the failure penalty included), whether it failed and its peak contact
    force (the largest ``info["peak_contact_force"]``, N). The training env must be the
    residual env (its ``info`` has both keys).

    At the end (and with each saved training state) writes ``path`` (CSV, one row per
    finished episode) and keeps :meth:`summary`.
    """

    def __init__(self, path: str | Path, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.path = Path(path)
        self.episodes: list[dict[str, Any]] = []
        self.total_cost = 0.0
        self._running: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    # the training state (agents.resume): the finished episodes and the running ones
    def state(self) -> dict[str, Any]:
        return {"episodes": list(self.episodes), "total_cost": self.total_cost,
                "running": (self._cost.copy(), self._peak.copy(), self._steps.copy())}

    def load_state(self, state: dict[str, Any]) -> None:
        self.episodes, self.total_cost = list(state["episodes"]), state["total_cost"]
        self._running = state["running"]

    def _on_training_start(self) -> None:
        if self._running is not None:
            self._cost, self._peak, self._steps = (a.copy() for a in self._running)
            return
        n = self.training_env.num_envs
        self._cost = np.zeros(n)
        self._peak = np.zeros(n)
        self._steps = np.zeros(n, dtype=int)

    def _on_step(self) -> bool:
        infos, dones = self.locals["infos"], self.locals["dones"]
        for i, info in enumerate(infos):
            cost = float(info["cost"])
            self.total_cost += cost
            self._cost[i] += cost
            self._peak[i] = max(self._peak[i], float(info["peak_contact_force"]))
            self._steps[i] += 1
            if dones[i]:
                self.episodes.append({
                    "end_timestep": int(self.num_timesteps), "env": i,
                    "agent_steps": int(self._steps[i]), "cost": float(self._cost[i]),
                    "failure": bool(info.get("failure")),
                    "peak_contact_force": float(self._peak[i])})
                self._cost[i] = self._peak[i] = 0.0
                self._steps[i] = 0
        return True

    def before_save(self) -> None:
        """With each saved training state (agents.resume): the log so far, so that a run
        stopped for good still has it up to its last save."""
        self._on_training_end()

    def _on_training_end(self) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=_EPISODE_FIELDS)
            writer.writeheader()
            writer.writerows(self.episodes)

    def summary(self) -> dict[str, Any]:
        """The training-time safety of the run: finished episodes, failures, the peak
        contact force (N), the episodes whose peak exceeds :data:`UNSAFE_CONTACT_FORCE`,
        and the total training cost (the sum of ``info["cost"]`` over every agent step,
        unfinished episodes included)."""
        peaks = [e["peak_contact_force"] for e in self.episodes]
        return {"episodes": len(self.episodes),
                "failures": sum(e["failure"] for e in self.episodes),
                "peak_contact_force": max(peaks, default=0.0),
                "episodes_over_100N": sum(p > UNSAFE_CONTACT_FORCE for p in peaks),
                "total_training_cost": self.total_cost}
