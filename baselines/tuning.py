"""Tuning a baseline's gains on training seeds under a protocol (optuna's TPE sampler).

The objective is what the protocol's statistics judge: the mean log episode cost (the log of
the geometric mean) over ``seeds`` of the ``train`` preset of every task, each seed's
episodes run side by side in the task's native vector env (the scorer's
:func:`affenv.benchmark.scoring.score_batch`). Seeds must lie below 10000: the held-out
protocol seeds start there. ``studies/tune_baselines.py`` is the command; the tuned gains
are the variants of :data:`baselines.registry.VARIANTS`, with the run's record in
``docs/tuning/baselines_<protocol>.json``.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

from baselines.oracle import OracleConfig
from baselines.pd import PDConfig

#: computed torque's search (wn rad/s, zeta) and start (the Oracle's defaults): the nominal
#: law and the top of v2's scale get the same
_CT_SPACE = {"wn": (3.0, 200.0, True), "zeta": (0.2, 3.0, False)}
_CT_START = {"wn": 30.0, "zeta": 1.0}
#: name -> (base controller, config from the trial's parameters, search space, start point)
#: search spaces: (low, high, log scale); the start point is the untuned law's gains
SEARCHES: dict[str, tuple[str, Callable[[dict[str, float]], Any],
                          dict[str, tuple[float, float, bool]], dict[str, float]]] = {
    "PD-tuned": (
        "PD",
        lambda p: PDConfig(k1=(p["k1_x"], p["k1_y"]), k2=(p["k2_x"], p["k2_y"]),
                           gravity_compensation=True, force_feedforward=True),
        {"k1_x": (50.0, 20_000.0, True), "k1_y": (50.0, 20_000.0, True),
         "k2_x": (1.0, 2_000.0, True), "k2_y": (1.0, 2_000.0, True)},
        {"k1_x": 800.0, "k1_y": 800.0, "k2_x": 200.0, "k2_y": 200.0},
    ),
    "CT-tuned": (
        "Oracle",
        lambda p: OracleConfig(wn=p["wn"], zeta=p["zeta"]),
        _CT_SPACE, _CT_START,
    ),
    # the top of v2's scale gets the same search and budget as the law it tops
    "Oracle-true-plant": (
        "Oracle",
        lambda p: OracleConfig(wn=p["wn"], zeta=p["zeta"], model="true"),
        _CT_SPACE, _CT_START,
    ),
}


def tune(name: str, seeds: list[int], n_trials: int = 40, protocol: str = "v2",
         sampler_seed: int = 0, progress: bool = False) -> dict[str, Any]:
    """Tune the variant ``name`` of :data:`SEARCHES` on ``seeds`` (below 10000) of every
    task's ``train`` preset under ``protocol``: its best parameters, objective (mean log
    cost), the start point's objective, and every trial."""
    import optuna

    from affenv.benchmark.methods import Method, register
    from affenv.benchmark.protocol import get_protocol
    from affenv.benchmark.scoring import score_batch
    from baselines import CONTROLLERS

    if name not in SEARCHES:
        raise ValueError(f"no search for {name!r}; known: {sorted(SEARCHES)}")
    if not seeds or any(not 0 <= s < 10_000 for s in seeds):
        raise ValueError(f"seeds must be training seeds in 0 .. 9999, got {seeds}")
    spec = get_protocol(protocol)
    base, config_of, space, start = SEARCHES[name]
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    trial_name = f"_tuning-{name}"

    def objective(trial: optuna.Trial) -> float:
        params = {k: trial.suggest_float(k, low, high, log=log)
                  for k, (low, high, log) in space.items()}
        config = config_of(params)
        register(Method(trial_name, lambda env, c=config: CONTROLLERS[base].from_env(env, c),
                        batched=True))
        costs = [r["cost"] for task in spec.tasks
                 for r in score_batch(trial_name, task, "train", list(seeds), spec.version)]
        return float(sum(math.log(c) for c in costs) / len(costs))

    study = optuna.create_study(direction="minimize",
                                sampler=optuna.samplers.TPESampler(seed=sampler_seed))
    study.enqueue_trial(start)
    t0 = time.perf_counter()
    study.optimize(objective, n_trials=n_trials, show_progress_bar=progress)
    return {
        "variant": name, "base": base, "protocol": spec.version,
        "config": dataclasses.asdict(config_of(study.best_params)),
        "params": study.best_params, "objective": study.best_value,
        "start_objective": study.trials[0].value, "start": start,
        "search_space": {k: list(v) for k, v in space.items()},
        "seeds": list(seeds), "tasks": list(spec.tasks), "preset": "train",
        "episodes_per_trial": len(seeds) * len(spec.tasks), "n_trials": n_trials,
        "sampler": f"optuna TPESampler(seed={sampler_seed})",
        "tune_seconds": time.perf_counter() - t0,
        "trials": [{"params": t.params, "value": t.value} for t in study.trials],
    }
