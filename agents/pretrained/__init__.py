"""Shipped residual agents: trained models and the configuration that rebuilds their env.

    from agents import pretrained

    pretrained.names()                       # the shipped agents
    pretrained.info("td3-impedance-seed1")   # kind, base, action space, steps, seed
    model, make_env = pretrained.load()      # the recommended one
    env = make_env(scenario="hard")          # "train", "nominal", "easy", "medium", "hard"
    base = make_env(scenario="hard", base_only=True)   # the same env, the base alone
    action, _ = model.predict(obs, deterministic=True)

Each agent is a folder ``agents/pretrained/<name>/`` with ``model.zip`` (stable-baselines3;
weights and optimiser state, no replay buffer) and ``config.json`` (the algorithm, the
residual-env kwargs it was trained with, the training command and cost). ``index.json``
names the recommended agent. ``constant_gains.json`` holds the tuned constant-gain
correction (:mod:`agents.constant_gain`).

SB3 model files are pickles: loading one runs code from it. Load only files you trust (the
ones shipped here, or your own).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym

PRETRAINED_DIR = Path(__file__).resolve().parent
ENV_ID = "affenv/ArmWallResidual-v0"


def _index() -> dict[str, Any]:
    path = PRETRAINED_DIR / "index.json"
    return json.loads(path.read_text()) if path.is_file() else {"recommended": None}


def names() -> list[str]:
    """The names of the shipped agents (folders with a ``model.zip``), sorted."""
    return sorted(p.parent.name for p in PRETRAINED_DIR.glob("*/model.zip"))


def recommended() -> str:
    """The name of the recommended agent (``index.json``)."""
    name = _index().get("recommended")
    if not name:
        raise LookupError("no recommended agent is shipped (agents/pretrained/index.json)")
    return name


def config(name: str) -> dict[str, Any]:
    """The ``config.json`` of a shipped agent."""
    folder = PRETRAINED_DIR / name
    if not (folder / "model.zip").is_file():
        raise ValueError(f"no shipped agent {name!r}; shipped: {names()}")
    return json.loads((folder / "config.json").read_text())


@dataclass(frozen=True)
class AgentInfo:
    """What a shipped agent is (:func:`info`)."""

    name: str
    #: ``"residual"`` (a correction on top of ``base``) or ``"scratch"`` (no base: the
    #: action is the whole command)
    kind: str
    #: the base controller (a :data:`baselines.CONTROLLERS` name), None from scratch
    base: str | None
    #: the residual env's ``residual=`` mode (``"force"`` or ``"impedance"``)
    residual: str
    #: the action space part, as its repr (its class, bounds and centre gains)
    action_space: str
    #: the SB3 algorithm (``agents.algorithms.ALGORITHMS`` key)
    algo: str
    #: agent steps trained (the run's budget, or where a stopped run ended)
    agent_steps: int
    #: the agent step of the validation-selected checkpoint that is shipped
    selected_at_step: int
    #: the training seed (``affenv-train --seed``)
    training_seed: int
    #: the mean cost per agent step on the validation seeds at ``selected_at_step`` (the
    #: geometric mean, plus protocol v2's floor, for a run selected by it: ``selection``)
    validation_cost: float
    #: the residual tasks it was trained on (``"wall"``, ``"human"``: a mixture of both)
    tasks: tuple[str, ...]
    #: the validation statistic that selected the checkpoint (``"mean"`` or ``"geometric"``)
    selection: str
    #: whether :func:`recommended` names it
    recommended: bool
    #: the scenario distribution it trained on (``"train"``, or a list of preset names: a
    #: mixture, a name repeated to weight it)
    train_scenario: str | tuple[str, ...] = "train"


def info(name: str) -> AgentInfo:
    """What the shipped agent ``name`` is, read from the env its configuration builds (the
    base and the action space as the residual env resolves them) and its ``config.json``."""
    cfg = config(name)
    env = env_maker(cfg["env_kwargs"])(duration=0.1)
    try:
        env_cfg = env.unwrapped.config()
    finally:
        env.close()
    return AgentInfo(
        name=name, kind="scratch" if env_cfg["base"] is None else "residual",
        base=env_cfg["base"], residual=env_cfg["residual"],
        action_space=env_cfg["action_space"], algo=cfg["algo"],
        agent_steps=int(cfg["total_timesteps"]), selected_at_step=int(cfg["selected_at_step"]),
        training_seed=int(cfg["training_seed"]), validation_cost=float(cfg["validation_cost"]),
        tasks=tuple(cfg.get("tasks", ("wall",))), selection=str(cfg.get("selection", "mean")),
        recommended=name == _index().get("recommended"),
        train_scenario=_scenario_name(cfg.get("train_scenario", "train")))


def _scenario_name(spec: Any) -> str | tuple[str, ...]:
    return tuple(spec) if isinstance(spec, list) else str(spec)


def env_maker(env_kwargs: dict[str, Any]) -> Callable[..., gym.Env]:
    """``make_env(**overrides)``: the residual env with ``env_kwargs``, overridden by
    ``overrides`` (e.g. ``scenario="hard"``, ``base_only=True``, ``record=True``).

    For an agent trained from scratch (``base=None``), ``base_only=True`` gives the same
    env with the benchmark's base, AFFTCFIC, alone: the reference it is compared with."""
    import affenv  # noqa: F401  (registers the IDs)

    def make_env(**overrides: Any) -> gym.Env:
        from agents.evaluation import base_kwargs_of

        kwargs = {**env_kwargs, **overrides}
        return gym.make(ENV_ID, **(base_kwargs_of(kwargs) if kwargs.get("base_only")
                                   else kwargs))

    return make_env


def load(name: str | None = None) -> tuple[Any, Callable[..., gym.Env]]:
    """``(model, make_env)`` of the named shipped agent (default: the recommended one).

    ``make_env(**overrides)`` builds the residual env exactly as the agent was trained
    (training distribution ``scenario="train"``); pass ``scenario=`` for a preset and
    ``base_only=True`` for the base alone in the same env.
    """
    from agents.algorithms import ALGORITHMS

    name = name or recommended()
    cfg = config(name)
    model = ALGORITHMS[cfg["algo"]].load(PRETRAINED_DIR / name / "model.zip", device="cpu")
    return model, env_maker(cfg["env_kwargs"])
