"""``affenv-eval``: run the baseline controllers on a scenario and write figures and tables.

Reproduces the paper's simulation study (Figs. 4 to 8) by default::

    affenv-eval --out results/

writes ``results/fig4_tracking.png`` (x and y against x_d and x_r), ``fig5_errors.png``
(x - x_r, with the millimetre errors after 2 s in a second panel), ``fig6_force.png``
(contact force), ``fig7_control.png`` (control input tau), ``fig8_alpha.png`` (AFFTCFIC's
alpha against x_1c), ``metrics.json`` (controller name -> metrics, with the configuration
used) and ``metrics.md``. Figures show the first seed. Besides the paper's three controllers
and the Oracle, the default run has ``AFFTCFIC-tuned``, the paper's controller with the
faster differentiator documented in docs/reproduction.md (``R1 = 50``, ``R2 = 5``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from functools import partial
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import affenv
from affenv.benchmark.methods import Method
from affenv.benchmark.metrics import IMPACT_GAP, count_impacts, episode_metrics
from affenv.benchmark.scoring import run_method_episode
from affenv.envs.rollout import PolicyDiverged, Rollout
from affenv.util import execution as ex
from affenv.util.execution import JOBS_FOLDER, Execution, Job, SweepError, run_jobs
from affenv.util.reporting import (  # noqa: F401  (parse_seeds, write_marked_block: re-exported)
    format_estimate,
    format_number,
    jsonable,
    package_versions,
    parse_seeds,
    provenance,
    write_marked_block,
)
from affenv.util.statistics import aggregate, cvar, paired_difference
from baselines.registry import VARIANTS, build_controller, controller_color, controller_names

DEFAULT_CONTROLLERS = ("PD", "AFIC", "AFFTCFIC", "AFFTCFIC-tuned", "Oracle")
#: the environments affenv-eval runs: those whose action is the Cartesian force (N) the
#: baselines compute (a residual environment's action is the residual in [-1, 1])
EVAL_ENV_IDS = [env_id for env_id in affenv.ENV_IDS if "Residual" not in env_id]
# Columns of metrics.md: (key, header, format).
TABLE_COLUMNS = (
    ("rms_error_x", "RMS e_x (mm)", 1e3),
    ("rms_error_y", "RMS e_y (mm)", 1e3),
    ("rms_error_x_after_2s", "RMS e_x >2s (mm)", 1e3),
    ("rms_error_y_after_2s", "RMS e_y >2s (mm)", 1e3),
    ("max_error_x_after_2s", "max e_x >2s (mm)", 1e3),
    ("max_error_y_after_2s", "max e_y >2s (mm)", 1e3),
    ("settling_time", "settle 5mm (s)", 1.0),
    ("impacts", "impacts", 1.0),
    ("contact_time", "in contact (s)", 1.0),
    ("peak_contact_force", "peak F (N)", 1.0),
    ("mean_contact_force", "mean F (N)", 1.0),
    ("force_overshoot", "F overshoot (N)", 1.0),
    ("rms_impedance_residual", "RMS imp. resid. (N)", 1.0),
    ("rms_control", "RMS tau (N)", 1.0),
    ("peak_control", "peak tau (N)", 1.0),
    ("saturation_count", "sat. steps", 1.0),
    ("failures", "failures", 1.0),
    ("wall_seconds_per_sim_second", "wall s / sim s", 1.0),
)
def resolve_controllers(names: list[str]) -> list[str]:
    by_lower = {k.lower(): k for k in controller_names()}
    out = []
    for name in names:
        key = by_lower.get(name.lower())
        if key is None:
            raise argparse.ArgumentTypeError(
                f"unknown controller {name!r}; choose from {controller_names()}")
        if key not in out:
            out.append(key)
    return out


def variant_notes(results: dict[str, Any]) -> list[str]:
    """metrics.md's sentence for each variant in ``results``."""
    notes = []
    for name in results:
        variant = VARIANTS.get(name)
        if variant is None:
            continue
        if variant.base not in results:
            notes.append(variant.note_without_base)
            continue
        values = {}
        for who, key in (("base", variant.base), ("variant", name)):
            m = results[key]["metrics"]
            for name, key, spec in (("impacts", "impacts", ".3g"),
                                    ("contact", "contact_time", ".2f"),
                                    ("peak", "peak_contact_force", ".0f")):
                values[f"{who}_{name}"] = format_number(m.get(key), 1.0, spec, snap_below=SNAP)
        notes.append(variant.note.format(**values))
    return notes


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="affenv-eval", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--controllers", nargs="+", default=list(DEFAULT_CONTROLLERS),
                        help=f"controllers to run, from {controller_names()}")
    parser.add_argument("--env", default="affenv/ArmWall-v0",
                        help=f"environment ID, one of {EVAL_ENV_IDS} (residual environments: "
                             f"affenv-eval-residual)")
    parser.add_argument("--env-kwargs", default="{}", type=json.loads,
                        help='JSON dict of environment kwargs, e.g. \'{"wall": "compliant"}\'')
    parser.add_argument("--seeds", default="0", type=parse_seeds,
                        help='seeds: "0", "0,1,2" or "0-29"')
    parser.add_argument("--scenario", default=None,
                        help="scenario preset drawn per seed: nominal, easy, medium, hard")
    parser.add_argument("--reference", default=None,
                        help="controller the paired differences are taken against, one of "
                             "--controllers (default: AFFTCFIC if run, else the first)")
    parser.add_argument("--dt", type=float, default=None, help="physics time step (s)")
    parser.add_argument("--duration", type=float, default=None, help="episode length (s)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="write metrics only")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    ex.add_arguments(parser, per_core=True)
    parser.epilog = ("Without --backend and --workers, the episodes run in one local process "
                     "per core (at most one per episode); --workers 1 runs them here, one "
                     "after the other. Every backend gives the same results. "
                     "affenv-eval --protocol v1 --methods ... scores methods under the "
                     "benchmark protocol instead (affenv-eval --protocol v1 --help).")
    return parser


def episode_job(controller: str, env_id: str, env_kwargs: dict[str, Any], seed: int,
                keep_rollout: bool = False) -> dict[str, Any]:
    """One evaluation episode, a job of :mod:`affenv.util.execution`: ``controller`` (a name
    of :func:`controller_names`) in a fresh ``env_id(**env_kwargs)`` from ``reset(seed)``,
    run by the benchmark's episode runner. Returns ``{"metrics": ..., "rollout": ...}``
    (the rollout only with ``keep_rollout`` and if the controller did not diverge)."""
    method = Method(controller, partial(build_controller, controller))
    try:
        run = run_method_episode(method, env_id, env_kwargs, seed)
    except PolicyDiverged as err:  # the controller's own state diverged
        return {"metrics": {"failure": f"controller diverged: {err}", "seed": seed},
                "rollout": None}
    rollout = run.episode
    metrics = episode_metrics(rollout, run.impedance)
    metrics["impacts"] = count_impacts(rollout["in_contact"], rollout.dt)
    metrics["contact_time"] = float(np.count_nonzero(rollout["in_contact"][1:]) * rollout.dt)
    metrics["seed"] = seed
    return {"metrics": metrics, "rollout": rollout if keep_rollout else None}


def job_name(controller: str, seed: int, tag: str = "") -> str:
    """The name of an evaluation episode in a sweep (and of its file in the store)."""
    return f"{tag}{controller}_seed{seed}"


def evaluation_jobs(controllers: list[str], env_id: str, env_kwargs: dict[str, Any],
                    seeds: list[int], rollouts: bool = True, tag: str = "") -> list[Job]:
    """The episodes of :func:`evaluate`: every controller on every seed (the first seed's
    rollout kept with ``rollouts``); ``tag`` prefixes their names."""
    return [Job(job_name(name, seed, tag), episode_job,
                {"controller": name, "env_id": env_id, "env_kwargs": env_kwargs,
                 "seed": seed, "keep_rollout": rollouts and seed == seeds[0]})
            for name in controllers for seed in seeds]


def collect_evaluation(controllers: list[str], env_id: str, env_kwargs: dict[str, Any],
                       seeds: list[int], done: dict[str, Any], reference: str = "AFFTCFIC",
                       tag: str = "", rollouts: bool = True
                       ) -> tuple[dict[str, Any], dict[str, Rollout]]:
    """:func:`evaluate`'s results from the finished jobs ``done`` (job name -> result of
    :func:`episode_job`) of :func:`evaluation_jobs` with the same arguments."""
    env = gym.make(env_id, **env_kwargs)
    built = {name: build_controller(name, env) for name in controllers}
    env.reset(seed=seeds[-1])  # the configuration records the last episode's scenario
    env_config = env.unwrapped.config()
    env.close()
    results: dict[str, Any] = {}
    first: dict[str, Rollout] = {}
    for name in controllers:
        runs = [done[job_name(name, seed, tag)]["metrics"] for seed in seeds]
        if rollouts:
            rollout = done[job_name(name, seeds[0], tag)]["rollout"]
            # the first seed diverged: the first later one that did not (run here again)
            for seed, run in zip(seeds[1:], runs[1:], strict=True):
                if rollout is not None:
                    break
                if "rms_error_x" in run:
                    rollout = episode_job(name, env_id, env_kwargs, seed, True)["rollout"]
            if rollout is not None:
                first[name] = rollout
        ok = [r for r in runs if "rms_error_x" in r]
        summary = aggregate(ok) if ok else {"n_seeds": 0}
        summary["failures"] = sum(1 for r in runs if r.get("failure"))
        results[name] = {
            "metrics": summary,
            "per_seed": runs,
            "controller": name,
            "base_controller": VARIANTS[name].base if name in VARIANTS else name,
            "controller_config": built[name].config if hasattr(built[name], "config") else None,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "env_config": env_config,
            "seeds": seeds,
        }
    add_robustness(results, reference if reference in results else controllers[0])
    return results, first


def evaluate(controllers: list[str], env_id: str, env_kwargs: dict[str, Any],
             seeds: list[int], progress: bool = True, reference: str = "AFFTCFIC",
             execution: Execution | None = None, store: Path | None = None,
             rollouts: bool = True) -> tuple[dict[str, Any], dict[str, Rollout]]:
    """Run every controller on every seed, one job per episode on ``execution`` (default:
    serially here; ``store``: folder for the finished jobs, see
    :func:`affenv.util.execution.run_jobs`). Returns (metrics by controller, the first
    seed's rollout by controller; empty without ``rollouts``)."""
    if execution is None:
        execution = Execution(progress=progress)
    jobs = evaluation_jobs(controllers, env_id, env_kwargs, seeds, rollouts)
    done = run_jobs(jobs, execution, store=store, desc="affenv-eval")
    return collect_evaluation(controllers, env_id, env_kwargs, seeds, done, reference,
                              rollouts=rollouts)


ROBUST_KEYS = ("rms_error_after_2s", "peak_contact_force")


def add_robustness(results: dict[str, Any], reference: str) -> None:
    """Per controller: failure rate, CVaR (worst 10 %) of the error after 2 s, and paired
    differences against ``reference`` on the same seeds (a failed seed counts as inf)."""
    def column(name: str, key: str) -> np.ndarray:
        return np.array([r.get(key, math.inf) if not r.get("failure") else math.inf
                         for r in results[name]["per_seed"]], dtype=float)

    for name, entry in results.items():
        runs = entry["per_seed"]
        robust: dict[str, Any] = {
            "failure_rate": sum(1 for r in runs if r.get("failure")) / len(runs),
            "cvar10_rms_error_after_2s": cvar(column(name, "rms_error_after_2s"), 0.1),
            "reference": reference,
        }
        if name != reference and reference in results:
            robust["paired_vs_reference"] = {
                key: paired_difference(column(name, key), column(reference, key))
                for key in ROBUST_KEYS}
        entry["robustness"] = robust


#: differences below this are the rounding noise of identical seeds: printed as 0
SNAP = 1e-12


def write_table(results: dict[str, Any], path: Path, title: str) -> str:
    header = "| controller | " + " | ".join(h for _, h, _ in TABLE_COLUMNS) + " |"
    lines = [f"# {title}", "", header, "|" + "---|" * (len(TABLE_COLUMNS) + 1)]
    for name, entry in results.items():
        m = entry["metrics"]
        cells = []
        for key, _, scale in TABLE_COLUMNS:
            v = m.get(key, math.nan)
            if key == "failures" and isinstance(v, (int, float)) and math.isfinite(v):
                cells.append(str(int(v)))
                continue
            # Identical seeds give a spread of rounding noise only: print no interval.
            noise = 1e-9 * max(1.0, abs(v)) if isinstance(v, (int, float)) else 0.0
            cells.append(format_estimate(v, m.get(f"{key}_ci95"), scale, missing=None,
                                         min_half_width=noise))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "| controller | failure rate | CVaR10 RMS error >2s (mm) | paired "
              "difference in RMS error >2s (mm, 95 % CI) | win rate | paired difference in "
              "peak force (N) |", "|---|---|---|---|---|---|"]
    for name, entry in results.items():
        rb = entry.get("robustness", {})
        paired = rb.get("paired_vs_reference")
        if paired:
            e, f = paired["rms_error_after_2s"], paired["peak_contact_force"]
            diff = (format_estimate(e["mean"], e["ci95"], 1e3, "+.3g", snap_below=SNAP)
                    + f" vs {rb['reference']}",
                    format_number(e["win_rate"], 1.0, ".0%", snap_below=SNAP),
                    format_estimate(f["mean"], f["ci95"], 1.0, "+.3g", snap_below=SNAP))
        else:
            diff = ("(reference)", "-", "-")
        cv = rb.get("cvar10_rms_error_after_2s", math.nan)
        failure_rate = format_number(rb.get("failure_rate"), 1.0, ".0%", snap_below=SNAP)
        cvar = format_number(cv, 1e3, ".3g", snap_below=SNAP)
        lines.append(f"| {name} | {failure_rate} | {cvar} | " + " | ".join(diff) + " |")
    lines += ["", "Errors are x - x_r (end-effector against the impedance reference); "
              "'>2s' after the first 2 s; settle: time after which |x - x_r| stays within 5 mm; "
              "forces are |tau_e|; ± is a 95 % Student-t interval over seeds; "
              "paired differences are controller minus reference on the same seeds "
              "(negative: better than the reference), win rate the share of seeds where the "
              "controller is lower (ties count half); CVaR10 is the mean of the worst 10 % "
              "of seeds; impacts: times contact begins after at least "
              f"{1e3 * IMPACT_GAP:g} ms off the wall.", "", f"Made by {provenance()}."]
    notes = variant_notes(results)
    if notes:
        lines += ["", *notes]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


# ------------------------------------------------------------------ figures
#: the errors of Fig. 5's second panel are those after this time (s), in mm
ZOOM_AFTER = 2.0
#: Fig. 5's second panel is linear within +- this (mm) and logarithmic beyond
ZOOM_LINEAR_MM = 10.0
#: Fig. 7's left panels show the start transient up to this time (s)
START_TRANSIENT = 0.5
#: Fig. 7's moving averages (s) over the step-to-step chatter: after the start transient
#: and in it
SMOOTHING = 0.02
START_SMOOTHING = 0.005


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _color(name: str) -> str | None:
    return controller_color(name)


def _legend_outside(fig, handles=None, labels=None) -> None:
    """One legend for the figure, to the right of the axes (it covers no data)."""
    if handles is None:
        handles, labels = fig.axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize=8, frameon=False)


def _moving_average(values: np.ndarray, window: int) -> np.ndarray:
    """Centred moving average over ``window`` samples (shorter at the ends)."""
    if window <= 1 or values.size < window:
        return values
    kernel = np.ones(window)
    total = np.convolve(values, kernel, mode="same")
    count = np.convolve(np.ones_like(values), kernel, mode="same")
    return total / count


def figure_tracking(rollouts: dict[str, Rollout], wall_x: float | None = None):
    """Fig. 4: x and y of every controller against its x_r and the shared x_d."""
    from matplotlib.lines import Line2D

    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(9.5, 6), sharex=True, layout="constrained")
    any_roll = next(iter(rollouts.values()))
    for axis, ax in enumerate(axes):
        ax.plot(any_roll.t, any_roll["x_d"][:, axis], "k--", lw=1.2)
        for name, r in rollouts.items():
            c = _color(name)
            ax.plot(r.t, r["x_r"][:, axis], ":", color=c, lw=1.0)
            ax.plot(r.t, r["x"][:, axis], color=c, lw=1.3)
        if axis == 0 and wall_x is not None:
            ax.axhline(wall_x, color="0.5", lw=3, alpha=0.35)
        ax.set_ylabel(f"{'xy'[axis]} (m)")
        ax.grid(alpha=0.3)
    axes[0].set_title("Fig. 4: tracking (solid: x, dotted: x_r, dashed: x_d)")
    axes[-1].set_xlabel("t (s)")
    handles = [Line2D([], [], color=_color(n), lw=1.6) for n in rollouts]
    labels = list(rollouts)
    handles += [Line2D([], [], color="k", lw=1.3), Line2D([], [], color="k", ls=":"),
                Line2D([], [], color="k", ls="--")]
    labels += ["x (end-effector)", "x_r (reference)", "x_d (desired)"]
    if wall_x is not None:
        handles.append(Line2D([], [], color="0.5", lw=3, alpha=0.35))
        labels.append(f"wall, x = {wall_x:g} m")
    _legend_outside(fig, handles, labels)
    return fig


def figure_errors(rollouts: dict[str, Rollout]):
    """Fig. 5: x - x_r over the run (m) and, where the run is longer than
    :data:`ZOOM_AFTER`, after it in mm on a scale set by those late errors."""
    plt = _pyplot()
    end = max(float(r.t[-1]) for r in rollouts.values())
    zoom = end > ZOOM_AFTER + 0.1
    fig, axes = plt.subplots(2, 2 if zoom else 1, figsize=(12 if zoom else 9.5, 6),
                             sharex="col", squeeze=False, layout="constrained",
                             width_ratios=[1, 1.4] if zoom else None)
    for axis in range(2):
        ax = axes[axis, 0]
        for name, r in rollouts.items():
            ax.plot(r.t, r["x"][:, axis] - r["x_r"][:, axis], color=_color(name), label=name)
        ax.set_ylabel(f"{'xy'[axis]} - {'xy'[axis]}_r (m)")
        ax.grid(alpha=0.3)
        if not zoom:
            continue
        ax.axvspan(ZOOM_AFTER, end, color="0.9", zorder=0)
        ax = axes[axis, 1]
        late_max = 0.0
        for name, r in rollouts.items():
            late = r.t >= ZOOM_AFTER
            err_mm = 1e3 * (r["x"][late, axis] - r["x_r"][late, axis])
            ax.plot(r.t[late], err_mm, color=_color(name), lw=1.0)
            late_max = max(late_max, float(np.abs(err_mm).max()) if err_mm.size else 0.0)
        ax.axhline(0.0, color="0.5", lw=0.6, zorder=0)
        ax.set_xlim(ZOOM_AFTER, end)
        bound = 1.08 * late_max if late_max > 0 else 1.0
        if bound > 2 * ZOOM_LINEAR_MM:  # millimetres stay readable next to centimetres
            ax.set_yscale("symlog", linthresh=ZOOM_LINEAR_MM, linscale=1.5)
            ticks = [v for v in (5, 10, 20, 50, 100, 200, 500, 1000) if v <= bound]
            ax.set_yticks([-v for v in ticks[::-1]] + [0] + ticks)
            ax.set_yticklabels([f"{-v:g}" for v in ticks[::-1]] + ["0"]
                               + [f"{v:g}" for v in ticks])
            ax.minorticks_off()
        ax.set_ylim(-bound, bound)
        ax.set_ylabel(f"{'xy'[axis]} - {'xy'[axis]}_r (mm)")
        ax.grid(alpha=0.3)
    fig.suptitle("Fig. 5: tracking error x - x_r")
    if zoom:
        axes[0, 0].set_title("whole run (m)", fontsize=10)
        axes[0, 1].set_title(f"after {ZOOM_AFTER:g} s, shaded on the left (mm; linear within "
                             f"+-{ZOOM_LINEAR_MM:g} mm, logarithmic beyond)", fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    _legend_outside(fig)
    return fig


def figure_force(rollouts: dict[str, Rollout]):
    """Fig. 6: the contact force along x."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(9.5, 3.6), layout="constrained")
    for name, r in rollouts.items():
        ax.plot(r.t, r["tau_e"][:, 0], color=_color(name), label=name, lw=1.2)
    ax.set_title("Fig. 6: contact force tau_e along x")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tau_e,x (N)")
    ax.grid(alpha=0.3)
    _legend_outside(fig)
    return fig


def figure_control(rollouts: dict[str, Rollout]):
    """Fig. 7: the control input tau. Each controller's signal at every step is drawn faint
    underneath (AFFTCFIC's chatters by about +-10 N, the tuned variant's more) and its
    moving average on top, so that no chatter band hides the smooth controllers. Left: the
    start transient (a short average); right: the rest of the run."""
    plt = _pyplot()
    end = max(float(r.t[-1]) for r in rollouts.values())
    split = end > START_TRANSIENT + 0.1
    panels = ([(0.0, START_TRANSIENT, START_SMOOTHING), (START_TRANSIENT, end, SMOOTHING)]
              if split else [(0.0, end, START_SMOOTHING)])
    fig, axes = plt.subplots(2, len(panels), figsize=(12 if split else 9.5, 6),
                             sharex="col", squeeze=False, layout="constrained",
                             width_ratios=[1, 3] if split else None)
    for axis in range(2):
        for col, (lo, hi, smoothing) in enumerate(panels):
            ax = axes[axis, col]
            for i, (name, r) in enumerate(rollouts.items()):
                t, tau = r.t[1:], r["tau"][1:, axis]  # the first sample is the reset
                shown = (t >= lo) & (t <= hi)
                window = max(1, round(smoothing / r.dt))
                ax.plot(t[shown], tau[shown], color=_color(name), lw=0.5, alpha=0.25,
                        zorder=1, label=f"_raw {name}")
                # the first controllers (the paper's PD and AFIC) on top where lines coincide
                ax.plot(t[shown], _moving_average(tau, window)[shown], color=_color(name),
                        lw=1.3, zorder=3 + 0.1 * (len(rollouts) - i), label=name)
            ax.set_xlim(lo, hi)
            ax.grid(alpha=0.3)
        axes[axis, 0].set_ylabel(f"tau_{'xy'[axis]} (N)")
    fig.suptitle("Fig. 7: control input tau (Cartesian force); faint: every step, solid: "
                 "moving average")
    if split:
        axes[0, 0].set_title(f"start, 0-{START_TRANSIENT:g} s ({1e3 * START_SMOOTHING:g} ms "
                             f"average)", fontsize=10)
        axes[0, 1].set_title(f"from {START_TRANSIENT:g} s ({1e3 * SMOOTHING:g} ms average)",
                             fontsize=10)
    for ax in axes[-1]:
        ax.set_xlabel("t (s)")
    _legend_outside(fig)
    return fig


def figure_alpha(rollouts: dict[str, Rollout]):
    """Fig. 8: the virtual control alpha against the command filter's x_1c, one column
    per controller that has a command filter; ``None`` if none has."""
    filtered = {n: r for n, r in rollouts.items() if "x_1c" in r.diagnostics}
    if not filtered:
        return None
    plt = _pyplot()
    cols = len(filtered)
    fig, axes = plt.subplots(2, cols, figsize=(5.5 * cols + 1.5, 6), sharex=True,
                             squeeze=False, layout="constrained")
    for col, (name, r) in enumerate(filtered.items()):
        alpha, x_1c = r.diagnostics["alpha"], r.diagnostics["x_1c"]
        t = r.t[:-1] if len(alpha) == len(r.t) - 1 else r.t
        gap = np.sqrt(np.mean((x_1c - alpha) ** 2)) / max(np.sqrt(np.mean(alpha ** 2)), 1e-12)
        for axis in range(2):
            ax = axes[axis, col]
            ax.plot(t, alpha[:, axis], "k", lw=1.2, label="alpha")
            ax.plot(t, x_1c[:, axis], "--", color=_color(name) or "tab:blue",
                    label="x_1c (dashed)")
            ax.set_ylabel(f"axis {'xy'[axis]} (m/s)")
            ax.grid(alpha=0.3)
        axes[0, col].set_title(f"{name}: RMS(x_1c - alpha) = {gap:.0%} of RMS(alpha)",
                               fontsize=10)
        axes[-1, col].set_xlabel("t (s)")
    fig.suptitle("Fig. 8: virtual control alpha and filtered x_1c")
    _legend_outside(fig)
    return fig


#: Figs. 4 to 8: file name, figure function, whether it takes the wall position; the
#: costliest first (Figs. 7, 8 and 5 have four panels), so that parallel drawing balances
FIGURES = (("fig7_control.png", "figure_control", False),
           ("fig8_alpha.png", "figure_alpha", False),
           ("fig5_errors.png", "figure_errors", False),
           ("fig4_tracking.png", "figure_tracking", True),
           ("fig6_force.png", "figure_force", False))


def draw_figure(rollouts: dict[str, Rollout], out: Path, name: str,
                wall_x: float | None = None) -> Path | None:
    """Draw and save the figure ``name`` of :data:`FIGURES` (None if it has nothing to show,
    as Fig. 8 without a command-filtered controller)."""
    _, function, takes_wall = next(f for f in FIGURES if f[0] == name)
    args = (rollouts, wall_x) if takes_wall else (rollouts,)
    fig = globals()[function](*args)
    if fig is None:
        return None
    path = out / name
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


_held_figure_input: tuple[dict[str, Rollout], Path, float | None] | None = None


def _hold_figure_input(rollouts: dict[str, Rollout], out: Path, wall_x: float | None) -> None:
    global _held_figure_input
    _held_figure_input = (rollouts, out, wall_x)


def _draw_held_figure(name: str) -> Path | None:
    rollouts, out, wall_x = _held_figure_input
    return draw_figure(rollouts, out, name, wall_x)


def write_figures(rollouts: dict[str, Rollout], out: Path, wall_x: float | None = None,
                  workers: int | None = None) -> list[Path]:
    """Figs. 4 to 8 of the first seed's rollouts, as PNG files in ``out``, in Fig. order.

    Drawing takes most of a short run's time and is matplotlib's Python (text and axes
    layout, not the lines: decimating the 10,000-sample series saved nothing), so the
    figures are drawn by ``workers`` forked processes (default: one per core, at most one
    per figure); serially where ``fork`` is not available or ``workers`` is 1."""
    names = [name for name, _, _ in FIGURES]
    import multiprocessing
    import os

    workers = min(len(names), workers or os.cpu_count() or 1)
    if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
        from concurrent.futures import ProcessPoolExecutor

        # forked, the workers get the rollouts by inheritance (initargs are not pickled)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=_hold_figure_input,
                                 initargs=(rollouts, out, wall_x)) as pool:
            paths = list(pool.map(_draw_held_figure, names))
    else:
        paths = [draw_figure(rollouts, out, name, wall_x) for name in names]
    return sorted(p for p in paths if p is not None)


def _check_environment(parser: argparse.ArgumentParser, env_id: str,
                       env_kwargs: dict[str, Any]) -> float | None:
    """Build the environment once, so that bad kwargs are a usage error before any output
    exists; returns its wall position (m) or None."""
    try:
        env = gym.make(env_id, **env_kwargs)
    except (ValueError, TypeError) as err:  # bad values name the parameter; unknown names
        parser.error(f"--env {env_id} with {json.dumps(env_kwargs)}: {err}")
    wall = getattr(env.unwrapped, "wall", None)
    env.close()
    return None if wall is None else float(wall.position)


def _prepare_output(parser: argparse.ArgumentParser, out: Path) -> list[Path]:
    """Create the output folder (and check that it is writable) before the run, so that an
    unusable ``--out`` fails at once. Returns the folders created, for removal if the run
    fails."""
    if out.exists() and not out.is_dir():
        parser.error(f"--out {out}: exists and is not a folder")
    created = [p for p in (out, *out.parents) if not p.exists()]
    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as err:
        _remove_empty(created)
        parser.error(f"--out {out}: cannot write there ({err.strerror or err})")
    return created


def _remove_empty(folders: list[Path]) -> None:
    for folder in folders:  # deepest first
        try:
            folder.rmdir()
        except OSError:
            pass


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if any(a == "--protocol" or a.startswith("--protocol=") for a in argv):
        from affenv.benchmark.cli import main as protocol_main  # the benchmark protocol

        return protocol_main(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        controllers = resolve_controllers(args.controllers)
        reference = (None if args.reference is None
                     else resolve_controllers([args.reference])[0])
    except argparse.ArgumentTypeError as err:
        parser.error(str(err))
    if reference is None:
        reference = "AFFTCFIC" if "AFFTCFIC" in controllers else controllers[0]
    elif reference not in controllers:
        parser.error(f"--reference {reference} is not among --controllers {controllers}; add "
                     f"it to --controllers or choose one of them")
    if not isinstance(args.env_kwargs, dict):
        parser.error("--env-kwargs must be a JSON object")
    if args.env not in EVAL_ENV_IDS:
        if args.env in affenv.ENV_IDS:  # a residual environment: its action is no force
            parser.error(f"--env {args.env} is a residual-RL environment (its action is a "
                         f"residual in [-1, 1], not the force the baselines compute); evaluate "
                         f"agents on it with affenv-eval-residual. valid: {EVAL_ENV_IDS}")
        parser.error(f"--env must be one of {EVAL_ENV_IDS}, got {args.env!r}")
    env_kwargs = dict(args.env_kwargs)
    if args.dt is not None:
        env_kwargs["dt"] = args.dt
    if args.duration is not None:
        env_kwargs["duration"] = args.duration
    if args.scenario is not None:
        env_kwargs["scenario"] = args.scenario
    execution = ex.from_args(parser, args, progress=not args.no_progress)
    if args.backend is None and args.workers is None:  # the episodes use every core
        execution = Execution.per_core(len(controllers) * len(args.seeds),
                                       resume=args.resume, progress=not args.no_progress)
    wall_x = _check_environment(parser, args.env, env_kwargs)
    created = _prepare_output(parser, args.out)
    store = args.out / JOBS_FOLDER
    start = time.perf_counter()
    try:
        results, first = evaluate(controllers, args.env, env_kwargs, args.seeds,
                                  reference=reference, execution=execution, store=store,
                                  rollouts=not args.no_figures)
        results = jsonable(results)
        for entry in results.values():
            entry["versions"] = package_versions()
        (args.out / "metrics.json").write_text(json.dumps(results, indent=2) + "\n")
        title = f"{args.env} {json.dumps(env_kwargs)} seeds {args.seeds[0]}..{args.seeds[-1]}"
        table = write_table(results, args.out / "metrics.md", title)
        if not args.no_figures and first:
            write_figures(first, args.out, wall_x)
    except (SweepError, KeyboardInterrupt) as err:
        return ex.report_stopped("affenv-eval", err, store)
    except BaseException:
        _remove_empty(created)  # a run that wrote nothing leaves no folder behind
        raise
    ex.clear_store(store)
    print(table)
    print(f"wrote {args.out}/ in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
