"""The agents as benchmark methods (:mod:`affenv.benchmark.methods`).

``register()`` is this package's ``affenv.methods`` entry point. It registers the tuned
constant-gain correction (``ConstantGains``: the zero action of the impedance residual env
centred on the tuned gains) and every shipped agent by name (``td3-scratch-60k-seed1``,
...), and a resolver for an ``affenv-train`` run folder or its ``model.zip`` (the run's
``config.json`` names the algorithm and the environment it was trained in). Each acts in
the residual env of the task (``affenv/ArmWallResidual-v0``, ``affenv/ArmHumanResidual-v0``)
with the kwargs it was trained with, at its own agent rate; the protocol sets the scenario,
the duration and ``record=True`` (the physics-rate trace it scores).
"""

from __future__ import annotations

import json
from functools import lru_cache, partial
from pathlib import Path
from typing import Any

from affenv.benchmark.methods import Method, register_resolver
from affenv.benchmark.methods import register as register_method

#: the residual env of each protocol task
RESIDUAL_ENV = {"affenv/ArmWall-v0": "affenv/ArmWallResidual-v0",
                "affenv/ArmHuman-v0": "affenv/ArmHumanResidual-v0"}
#: the env kwargs a protocol episode sets itself
_SET_BY_PROTOCOL = ("scenario", "duration", "dt", "record")


def _residual_env(env_kwargs: dict[str, Any], task: str) -> tuple[str, dict[str, Any]]:
    if task not in RESIDUAL_ENV:
        raise ValueError(f"no residual environment for task {task!r}; known: "
                         f"{sorted(RESIDUAL_ENV)}")
    kwargs = {k: v for k, v in env_kwargs.items() if k not in _SET_BY_PROTOCOL}
    kwargs.pop("task", None)
    return RESIDUAL_ENV[task], kwargs


@lru_cache(maxsize=16)
def _load_model(algo: str, path: str) -> Any:
    from agents.algorithms import ALGORITHMS

    return ALGORITHMS[algo].load(path, device="cpu")


def _model_policy(algo: str, path: str, env: Any) -> Any:
    return _load_model(algo, path)


def _zero_policy(env: Any) -> Any:
    from agents.constant_gain import constant_gain_policy

    return constant_gain_policy()


def _constant_gains_env(task: str, gains_file: Path | None = None
                        ) -> tuple[str, dict[str, Any]]:
    from agents.constant_gain import constant_gain_env_kwargs, load_constant_gains

    return _residual_env(constant_gain_env_kwargs(load_constant_gains(gains_file)), task)


def _env_of(env_kwargs: dict[str, Any], task: str) -> tuple[str, dict[str, Any]]:
    return _residual_env(env_kwargs, task)


def run_method(name: str, model: Path, config: dict[str, Any]) -> Method:
    """The method of a trained model file and the ``config.json`` it was trained with."""
    for key in ("algo", "env_kwargs"):
        if key not in config:
            raise ValueError(f"{name}: its config.json has no {key!r} (the algorithm and the "
                             f"env kwargs an affenv-train run records)")
    return Method(name, partial(_model_policy, config["algo"], str(model)),
                  partial(_env_of, dict(config["env_kwargs"])),
                  f"{config['algo'].upper()} in the residual env, {model}", batched=True)


def resolve_run(spec: str) -> Method | None:
    """An ``affenv-train`` run folder or ``.zip`` (``None`` if ``spec`` is neither)."""
    path = Path(spec)
    if path.suffix == ".zip" or path.is_dir():
        folder = path.parent if path.suffix == ".zip" else path
        model = path if path.suffix == ".zip" else path / "model.zip"
        if not model.is_file():
            raise ValueError(f"method {spec!r}: no model file {model}")
        config = folder / "config.json"
        if not config.is_file():
            raise ValueError(f"method {spec!r}: no {config} beside the model (the env "
                             f"configuration it was trained with, written by affenv-train)")
        return run_method(spec, model, json.loads(config.read_text()))
    return None


def register() -> None:
    """Register the constant gains, the shipped agents and the run-folder resolver."""
    from agents import pretrained
    from agents.constant_gain import GAINS_FILE_V2

    register_method(Method("ConstantGains", _zero_policy, _constant_gains_env,
                           "the tuned constant-gain impedance correction on AFFTCFIC",
                           batched=True))
    register_method(Method("ConstantGains-v2", _zero_policy,
                           partial(_constant_gains_env, gains_file=GAINS_FILE_V2),
                           "the constant-gain correction retuned under protocol v2's start "
                           "and actuation", batched=True))
    for name in pretrained.names():
        register_method(run_method(name, pretrained.PRETRAINED_DIR / name / "model.zip",
                                   pretrained.config(name)))
    register_resolver(resolve_run)
