"""The constant-gain correction: the non-learning reference of every residual table.

The same impedance correction that the agents set (``residual="impedance"``,
:class:`agents.action_spaces.ImpedanceCorrection`), with gains that never change:
``K_p``, ``K_d`` and ``f_ff`` per axis, tuned once on training seeds by optuna's TPE
sampler (seeded) to minimise the mean evaluation cost. ``studies/tune_constant_gains.py``
runs the tuning and writes ``agents/pretrained/constant_gains.json``, which
:func:`load_constant_gains` reads. It runs as the zero action of an impedance env centred
on those gains (:func:`constant_gain_env_kwargs`), the same env the recommended agent
corrects.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

import numpy as np

from agents.action_spaces import ImpedanceCorrection
from agents.policies import ZeroPolicy

GAINS_FILE = Path(__file__).resolve().parent / "pretrained" / "constant_gains.json"
#: the gains retuned under protocol v2's start and actuation (``ConstantGains-v2``)
GAINS_FILE_V2 = GAINS_FILE.with_name("constant_gains_v2.json")
#: the untuned prior: the feedback law of the issue that motivated the impedance space
PRIOR = {"kp": (1000.0, 1000.0), "kd": (50.0, 50.0), "feedforward": (0.0, 0.0)}
#: the search space of the tuning, per axis: K_p (N/m), K_d (N s/m), f_ff (N)
SEARCH_SPACE = {"kp": (0.0, 2000.0), "kd": (0.0, 100.0), "feedforward": (-30.0, 30.0)}


def constant_gain_env_kwargs(gains: dict[str, Any] | None = None) -> dict[str, Any]:
    """Residual-env kwargs of an impedance correction centred on ``gains`` (default: the
    tuned ones): its zero action is the constant-gain correction."""
    gains = gains if gains is not None else load_constant_gains()
    centre = ImpedanceCorrection(kp=gains["kp"], kd=gains["kd"],
                                 feedforward=gains["feedforward"])
    return {"residual": "impedance", "impedance": {"kp": list(centre.kp),
                                                   "kd": list(centre.kd),
                                                   "feedforward": list(centre.feedforward)}}


def constant_gain_policy() -> ZeroPolicy:
    """The constant-gain correction's policy in :func:`constant_gain_env_kwargs`' env."""
    return ZeroPolicy(6)


def load_constant_gains(path: str | Path | None = None) -> dict[str, Any]:
    """The tuned gains (``kp``, ``kd``, ``feedforward``) and how they were found."""
    path = Path(path) if path is not None else GAINS_FILE
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: run studies/tune_constant_gains.py")
    return json.loads(path.read_text())


def tune(seeds: list[int], n_trials: int = 40, sampler_seed: int = 0,
         scenario: str = "train", progress: bool = False,
         task_kwargs: dict[str, Any] | None = None) -> dict[str, Any]:
    """Tune the constant gains on ``seeds`` of ``scenario`` with optuna's TPE sampler
    (``task_kwargs``: the task env's kwargs besides the scenario, e.g. a protocol's start
    and torque limit).

    Search space (:data:`SEARCH_SPACE`, per axis): ``K_p`` in [0, 2000] N/m, ``K_d`` in
    [0, 100] N s/m, ``f_ff`` in [-30, 30] N. The first trial is :data:`PRIOR`. Objective:
    the mean evaluation cost per agent step over ``seeds``.
    """
    import optuna

    from agents.evaluation import evaluate_on_seeds

    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def gains_of(params: dict[str, float]) -> dict[str, Any]:
        return {"kp": (params["kp_x"], params["kp_y"]), "kd": (params["kd_x"], params["kd_y"]),
                "feedforward": (params["ff_x"], params["ff_y"])}

    def objective(trial: optuna.Trial) -> float:
        params = {f"{key}_{a}": trial.suggest_float(f"{key}_{a}", *SEARCH_SPACE[name])
                  for key, name in (("kp", "kp"), ("kd", "kd"), ("ff", "feedforward"))
                  for a in "xy"}
        res = evaluate_on_seeds({**constant_gain_env_kwargs(gains_of(params)),
                                 **(task_kwargs or {})},
                                constant_gain_policy(), seeds, scenario=scenario)
        return float(np.mean([r["cost"] for r in res["per_seed"]]))

    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    study.enqueue_trial({"kp_x": PRIOR["kp"][0], "kp_y": PRIOR["kp"][1],
                         "kd_x": PRIOR["kd"][0], "kd_y": PRIOR["kd"][1],
                         "ff_x": 0.0, "ff_y": 0.0})
    start = time.perf_counter()
    study.optimize(objective, n_trials=n_trials, show_progress_bar=progress)
    best = gains_of(study.best_params)
    return {
        **best, "objective": study.best_value, "prior_objective": study.trials[0].value,
        "seeds": list(seeds), "scenario": scenario, "n_trials": n_trials,
        "task_kwargs": dict(task_kwargs or {}),
        "sampler": f"optuna TPESampler(seed={sampler_seed})",
        "tune_seconds": time.perf_counter() - start,
        "trials": [{"params": t.params, "value": t.value} for t in study.trials],
    }
