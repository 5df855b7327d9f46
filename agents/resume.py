"""Resume an interrupted training run to the same result as an unbroken one.

A run's training state is saved every ``run.checkpoint_freq`` agent steps, at the start of a
rollout (when the last update is done and nothing of the next is collected) in
``<run>/resume/``: the model (weights, optimisers, step counters and the last observation,
SB3's ``save``), the replay buffer of an off-policy learner, the random states of torch,
numpy and Python, the callbacks' state (the validation log and best cost, the training
episodes' safety log, each callback's call count) and the **action log**: every batch of
actions the learner sent to the training env.

The training env itself is not pickled (the vectorised residual env's batched world holds
pymunk's C handles, and pymunk does not pickle the solver's warm start): a resumed run builds
it anew with the same seed and replays the action log through it, which rebuilds every
row's episode, scenario draws and autoresets exactly, as the single env's snapshots replay
an episode (:meth:`affenv.envs.arm_env.ArmContactEnv.__setstate__`). Replaying costs the
physics of the steps done so far (no learning), a few minutes for 10^6 agent steps.

Asynchronous validation is not waited for: a saved state holds the snapshots still being
scored, which a resumed run scores again (the numbers do not depend on when they arrive).
"""

from __future__ import annotations

import pickle
import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.vec_env import VecEnvWrapper

#: the training state's folder inside a run folder
RESUME_DIR = "resume"
_FILES = ("model.zip", "actions.npy", "state.pkl")


class ActionLog(VecEnvWrapper):
    """A ``VecEnv`` that keeps every batch of actions sent to ``venv`` (float32 copies;
    ``actions`` continues an earlier log), and can :meth:`replay` them into a new env."""

    def __init__(self, venv: Any, actions: list[np.ndarray] | None = None) -> None:
        super().__init__(venv)
        self.actions: list[np.ndarray] = list(actions or [])

    def reset(self) -> Any:
        return self.venv.reset()

    def step_async(self, actions: np.ndarray) -> None:
        self.actions.append(np.array(actions, dtype=np.float32, copy=True))
        self.venv.step_async(actions)

    def step_wait(self) -> Any:
        return self.venv.step_wait()

    def replay(self) -> None:
        """Reset the env (as ``learn`` did at the start) and step it through the log."""
        self.venv.reset()
        for actions in self.actions:
            self.venv.step_async(actions)
            self.venv.step_wait()


# numpy's legacy global generator: SB3 draws from it (replay-buffer samples, PPO's
# minibatches, action noise)
def _random_states() -> dict[str, Any]:
    return {"torch": torch.get_rng_state(), "numpy": np.random.get_state(),  # noqa: NPY002
            "python": random.getstate()}


def _set_random_states(states: dict[str, Any]) -> None:
    torch.set_rng_state(states["torch"])
    np.random.set_state(states["numpy"])  # noqa: NPY002
    random.setstate(states["python"])


class TrainingStateCallback(BaseCallback):
    """Save the training state in ``folder`` at the first rollout start at or after every
    ``every`` agent steps (the module docstring says what is saved). ``callbacks`` are the
    run's other callbacks: their ``state()`` and call counts are saved with it."""

    def __init__(self, folder: str | Path, every: int, log: ActionLog,
                 callbacks: list[BaseCallback]) -> None:
        super().__init__()
        self.folder = Path(folder)
        self.every = int(every)
        self.log = log
        self.others = callbacks
        self.next_save = self.every

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        if self.num_timesteps >= self.next_save:
            self.next_save = (self.num_timesteps // self.every + 1) * self.every
            self.save()

    def save(self) -> None:
        """Write the state; each file is replaced only once the new one is complete."""
        for callback in self.others:
            before_save = getattr(callback, "before_save", None)
            if callable(before_save):
                before_save()
        self.folder.mkdir(parents=True, exist_ok=True)
        model = self.model
        state = {
            "random": _random_states(),
            # SB3's load seeds the action space again: its draws (a uniform warm-up) go on
            "action_space": model.action_space.np_random.bit_generator.state,
            "next_save": self.next_save,
            "callbacks": [{"n_calls": c.n_calls, "state": c.state()
                           if callable(getattr(c, "state", None)) else None}
                          for c in self.others],
        }
        staged = self.folder / "staged"
        staged.mkdir(exist_ok=True)
        model.save(staged / "model.zip")
        np.save(staged / "actions.npy", np.stack(self.log.actions))
        if isinstance(model, OffPolicyAlgorithm):
            model.save_replay_buffer(staged / "replay_buffer.pkl")
        (staged / "state.pkl").write_bytes(pickle.dumps(state))
        for path in staged.iterdir():
            path.replace(self.folder / path.name)
        staged.rmdir()


def has_state(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a saved training state."""
    return all((Path(run_dir) / RESUME_DIR / name).is_file() for name in _FILES)


def restore(run_dir: Path, algorithm: type, env: Any) -> tuple[Any, ActionLog, dict[str, Any]]:
    """The model of ``run_dir``'s saved state on a new training ``env`` (the run's env
    built anew, same seed), the env wrapped in its :class:`ActionLog` and replayed, and the
    rest of the state (for :func:`resume`, to call just before ``learn``)."""
    folder = Path(run_dir) / RESUME_DIR
    log = ActionLog(env, list(np.load(folder / "actions.npy")))
    log.replay()
    # force_reset=False: SB3 would reset the env at the next learn, and drop the last
    # observation the saved run continues from
    model = algorithm.load(folder / "model.zip", env=log, device="cpu", force_reset=False)
    if isinstance(model, OffPolicyAlgorithm):
        model.load_replay_buffer(folder / "replay_buffer.pkl")
    return model, log, pickle.loads((folder / "state.pkl").read_bytes())


def resume(model: Any, saver: TrainingStateCallback, state: dict[str, Any]) -> None:
    """Just before ``learn``: the run's callbacks and random states as saved
    (:func:`resume_callbacks`, then :func:`resume_random_states`: building anything may
    draw random numbers)."""
    resume_callbacks(saver, state)
    resume_random_states(model, state)


def resume_callbacks(saver: TrainingStateCallback, state: dict[str, Any]) -> None:
    """Give the run's callbacks (``saver.others``, in the saved order) their saved call
    counts and state, and ``saver`` its next save."""
    if len(saver.others) != len(state["callbacks"]):
        raise ValueError("the run's callbacks do not match its saved training state")
    for callback, saved in zip(saver.others, state["callbacks"], strict=True):
        callback.n_calls = saved["n_calls"]
        if saved["state"] is not None:
            callback.load_state(saved["state"])
    saver.next_save = state["next_save"]


def resume_random_states(model: Any, state: dict[str, Any]) -> None:
    """Put torch's, numpy's, Python's and the action space's random states back where they
    were saved."""
    _set_random_states(state["random"])
    model.action_space.np_random.bit_generator.state = state["action_space"]
