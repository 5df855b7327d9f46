"""Learning curves: the validation cost against agent steps, and the numbers read off them.

A run of ``affenv-train`` logs its validation cost (the mean evaluation cost per agent step
over the validation seeds, ``info["cost"]``) at the start (the prior) and every
``eval_freq`` agent steps, in ``eval/evaluations.npz``. For configurations trained with
several seeds:

- :func:`mean_curve`: the mean over the seeds at each evaluation, with a 95 % Student-t
  half-width (the seeds are the samples);
- :func:`area_under_curve`: the curve's mean over ``[0, budget]`` agent steps (trapezoids),
  in cost per agent step: low when a method is good early, the sample-efficiency number;
- :func:`budget_to_reach`: the first evaluation at which the curve is at or below a
  reference cost (for example the constant-gain correction's), ``None`` if never;
- :func:`plot_learning_curves`: the figure, one band per configuration and the references
  as lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from affenv.util.statistics import mean_ci


def _validation_log(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """A run's agent steps ``(n_evals,)`` and validation cost per agent step of each seed
    ``(n_evals, seeds)``, from ``eval/evaluations.npz``."""
    data = np.load(Path(run_dir) / "eval" / "evaluations.npz")
    return data["timesteps"], -data["results"] / data["ep_lengths"]


def validation_curve(run_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """One run's agent steps ``(n_evals,)`` and validation cost per agent step
    ``(n_evals,)`` (the mean over its validation seeds)."""
    log = Path(run_dir) / "eval" / "evaluations.npz"
    if not log.is_file():
        raise FileNotFoundError(f"{log} does not exist: not a run folder of affenv-train, "
                                f"or it has not been evaluated yet")
    steps, costs = _validation_log(run_dir)
    return steps, costs.mean(axis=1)


def validation_curves(run_dirs: list[Path]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per run folder that has a validation log: agent steps and the validation cost per
    agent step of each seed ``(n_evals, seeds)``."""
    return {run_dir.name: _validation_log(run_dir) for run_dir in run_dirs
            if (run_dir / "eval" / "evaluations.npz").exists()}


def mean_curve(curves: list[tuple[np.ndarray, np.ndarray]]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(steps, mean, half_width)`` over runs evaluated at the same agent steps (the
    runs of one configuration); a run that stopped early shortens them all."""
    if not curves:
        raise ValueError("mean_curve needs at least one run")
    n = min(len(steps) for steps, _ in curves)
    steps = curves[0][0][:n]
    for other, _ in curves[1:]:
        if not np.array_equal(other[:n], steps):
            raise ValueError(f"the runs were evaluated at different agent steps: {steps} "
                             f"and {other[:n]}")
    costs = np.array([cost[:n] for _, cost in curves])  # (runs, n)
    stats = [mean_ci(costs[:, k]) for k in range(n)]
    return steps, np.array([m for m, _ in stats]), np.array([h for _, h in stats])


def area_under_curve(steps: np.ndarray, cost: np.ndarray, budget: float) -> float:
    """The mean of the curve over ``[0, budget]`` agent steps (trapezoids between the
    evaluations, the curve cut at ``budget``), in cost per agent step."""
    steps, cost = np.asarray(steps, dtype=float), np.asarray(cost, dtype=float)
    if not budget > 0 or steps[0] != 0 or steps[-1] < budget:
        raise ValueError(f"the curve must start at 0 agent steps and reach the budget "
                         f"({budget}), got steps {steps[0]}..{steps[-1]}")
    inside = steps < budget
    xs = np.append(steps[inside], budget)
    ys = np.append(cost[inside], np.interp(budget, steps, cost))
    return float(np.sum(0.5 * (ys[1:] + ys[:-1]) * np.diff(xs)) / budget)


def budget_to_reach(steps: np.ndarray, cost: np.ndarray, target: float) -> int | None:
    """The agent steps of the first evaluation with ``cost <= target``, ``None`` if none."""
    hits = np.flatnonzero(np.asarray(cost) <= target)
    return int(steps[hits[0]]) if hits.size else None


def plot_learning_curves(configurations: dict[str, list[tuple[np.ndarray, np.ndarray]]],
                         references: dict[str, float], path: Path,
                         title: str = "validation cost during training") -> Path:
    """The validation cost per configuration against agent steps on a log axis (a failing
    policy costs orders of magnitude more than a good one): the geometric mean over its
    runs with a 95 % Student-t band of the log cost (the project's reading of heavy-tailed
    costs; an arithmetic band of 2 or 3 heavy-tailed runs reaches below zero), and the
    ``references`` (name -> cost per agent step) as horizontal lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    for name, curves in configurations.items():
        steps, log_mean, half = mean_curve([(st, np.log(c)) for st, c in curves])
        line, = ax.plot(steps, np.exp(log_mean), label=f"{name} ({len(curves)} seeds)")
        if len(curves) > 1:
            ax.fill_between(steps, np.exp(log_mean - half), np.exp(log_mean + half),
                            color=line.get_color(), alpha=0.15)
    for k, (name, cost) in enumerate(references.items()):
        ax.axhline(cost, color="k", linestyle=("--", ":", "-.")[k % 3], linewidth=1,
                   label=name)
    ax.set_yscale("log")
    ax.set_xlabel("agent steps")
    ax.set_ylabel("validation cost per agent step")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
