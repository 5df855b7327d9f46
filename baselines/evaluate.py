"""``affenv-eval``: run the baseline controllers on a scenario and write figures and tables.

Reproduces the paper's simulation study (Figs. 4 to 8) by default::

    affenv-eval --out results/

writes ``results/fig4_tracking.png`` (x and y against x_d and x_r), ``fig5_errors.png``
(x - x_r), ``fig6_force.png`` (contact force), ``fig7_control.png`` (control input tau),
``fig8_alpha.png`` (AFFTCFIC's alpha against x_1c), ``metrics.json`` (controller name ->
metrics, with the configuration used) and ``metrics.md``. Figures show the first seed.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import affenv
from affenv.metrics import aggregate, cvar, episode_metrics, paired_difference
from affenv.reporting import jsonable, package_versions
from affenv.rollout import Rollout, run_episode
from baselines import CONTROLLERS

DEFAULT_CONTROLLERS = ("PD", "AFIC", "AFFTCFIC", "Oracle")
# Columns of metrics.md: (key, header, format).
TABLE_COLUMNS = (
    ("rms_error_x", "RMS e_x (mm)", 1e3),
    ("rms_error_y", "RMS e_y (mm)", 1e3),
    ("rms_error_x_after_2s", "RMS e_x >2s (mm)", 1e3),
    ("rms_error_y_after_2s", "RMS e_y >2s (mm)", 1e3),
    ("max_error_x_after_2s", "max e_x >2s (mm)", 1e3),
    ("max_error_y_after_2s", "max e_y >2s (mm)", 1e3),
    ("settling_time", "settle 5mm (s)", 1.0),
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
_COLORS = {"PD": "tab:red", "AFIC": "tab:orange", "AFFTCFIC": "tab:blue", "Oracle": "tab:green"}


def parse_seeds(text: str) -> list[int]:
    """``"0"``, ``"0,3,5"`` or ``"0-29"`` (inclusive) into a list of seeds."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        if "-" in part[1:]:
            lo, hi = part.split("-", 1) if not part.startswith("-") else (part, part)
            lo_i, hi_i = int(lo), int(hi)
            if hi_i < lo_i:
                raise argparse.ArgumentTypeError(f"--seeds range {part!r} is empty")
            seeds.extend(range(lo_i, hi_i + 1))
        else:
            seeds.append(int(part))
    if not seeds or any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f"--seeds must list non-negative integers, got {text!r}")
    return seeds


def resolve_controllers(names: list[str]) -> list[str]:
    by_lower = {k.lower(): k for k in CONTROLLERS}
    out = []
    for name in names:
        key = by_lower.get(name.lower())
        if key is None:
            raise argparse.ArgumentTypeError(
                f"unknown controller {name!r}; choose from {sorted(CONTROLLERS)}")
        out.append(key)
    return out


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="affenv-eval", description=__doc__.split("\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--controllers", nargs="+", default=list(DEFAULT_CONTROLLERS),
                        help=f"controllers to run, from {sorted(CONTROLLERS)}")
    parser.add_argument("--env", default="affenv/ArmWall-v0", help="environment ID")
    parser.add_argument("--env-kwargs", default="{}", type=json.loads,
                        help='JSON dict of environment kwargs, e.g. \'{"wall": "compliant"}\'')
    parser.add_argument("--seeds", default="0", type=parse_seeds,
                        help='seeds: "0", "0,1,2" or "0-29"')
    parser.add_argument("--scenario", default=None,
                        help="scenario preset drawn per seed: nominal, easy, medium, hard")
    parser.add_argument("--reference", default="AFFTCFIC",
                        help="controller the paired differences are taken against")
    parser.add_argument("--dt", type=float, default=None, help="physics time step (s)")
    parser.add_argument("--duration", type=float, default=None, help="episode length (s)")
    parser.add_argument("--out", type=Path, default=Path("results"), help="output folder")
    parser.add_argument("--no-figures", action="store_true", help="write metrics only")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    return parser


def evaluate(controllers: list[str], env_id: str, env_kwargs: dict[str, Any],
             seeds: list[int], progress: bool = True, reference: str = "AFFTCFIC"
             ) -> tuple[dict[str, Any], dict[str, Rollout]]:
    """Run every controller on every seed. Returns (metrics by controller, the first
    seed's rollout by controller)."""
    env = gym.make(env_id, **env_kwargs)
    impedance = env.unwrapped.target_impedance
    results: dict[str, Any] = {}
    first: dict[str, Rollout] = {}
    jobs = [(name, seed) for name in controllers for seed in seeds]
    per_seed: dict[str, list[dict[str, Any]]] = {name: [] for name in controllers}
    built = {name: CONTROLLERS[name].from_env(env) for name in controllers}
    bar = tqdm(jobs, desc="affenv-eval", unit="episode", disable=not progress)
    for name, seed in bar:
        bar.set_postfix_str(f"{name} seed {seed}")
        controller = built[name]
        controller.reset()
        try:
            rollout = run_episode(env, controller, seed=seed)
        except FloatingPointError as err:  # the controller's own state diverged
            rollout = None
            failure = f"controller diverged: {err}"
        if rollout is not None:
            metrics = episode_metrics(rollout, impedance)
            first.setdefault(name, rollout)
        else:
            metrics = {"failure": failure}
        metrics["seed"] = seed
        per_seed[name].append(metrics)
    env_config = env.unwrapped.config()
    env.close()
    for name in controllers:
        runs = per_seed[name]
        ok = [r for r in runs if "rms_error_x" in r]
        summary = aggregate(ok) if ok else {"n_seeds": 0}
        summary["failures"] = sum(1 for r in runs if r.get("failure"))
        results[name] = {
            "metrics": summary,
            "per_seed": runs,
            "controller": name,
            "controller_config": built[name].config if hasattr(built[name], "config") else None,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "env_config": env_config,
            "seeds": seeds,
        }
    add_robustness(results, reference if reference in results else controllers[0])
    return results, first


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


def write_marked_block(path: Path, body: str, name: str = "results") -> None:
    """Replace what stands between ``<!-- {name}:start -->`` and ``<!-- {name}:end -->`` in
    the Markdown file ``path`` with ``body`` (appending the markers if they are missing), so
    that a study script can regenerate its section of a document."""
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    doc = path.read_text() if path.exists() else ""
    block = f"{start}\n{body.strip()}\n{end}"
    if start in doc and end in doc:
        head, rest = doc.split(start, 1)
        doc = head + block + rest.split(end, 1)[1]
    else:
        doc = doc.rstrip() + "\n\n" + block + "\n"
    path.write_text(doc)


def _num(value: Any, scale: float, spec: str) -> str:
    """``value * scale`` formatted with ``spec``; non-numbers (NaN stored as text) as is."""
    if isinstance(value, (int, float)) and math.isfinite(value):
        if abs(value) < 1e-12:  # rounding noise of identical seeds
            value = 0.0
        return format(value * scale, spec)
    if value is None or value == "nan" or (isinstance(value, float) and math.isnan(value)):
        return "-"
    return str(value)


def write_table(results: dict[str, Any], path: Path, title: str) -> str:
    header = "| controller | " + " | ".join(h for _, h, _ in TABLE_COLUMNS) + " |"
    lines = [f"# {title}", "", header, "|" + "---|" * (len(TABLE_COLUMNS) + 1)]
    for name, entry in results.items():
        m = entry["metrics"]
        cells = []
        for key, _, scale in TABLE_COLUMNS:
            v = m.get(key, math.nan)
            if isinstance(v, (int, float)) and math.isfinite(v):
                text = f"{v * scale:.3g}" if key != "failures" else str(int(v))
                ci = m.get(f"{key}_ci95")
                # Identical seeds give a spread of rounding noise only: print no interval.
                if isinstance(ci, (int, float)) and ci > 1e-9 * max(1.0, abs(v)):
                    text += f" ± {ci * scale:.2g}"
            else:
                text = str(v)
            cells.append(text)
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += ["", "| controller | failure rate | CVaR10 RMS error >2s (mm) | paired "
              "difference in RMS error >2s (mm, 95 % CI) | win rate | paired difference in "
              "peak force (N) |", "|---|---|---|---|---|---|"]
    for name, entry in results.items():
        rb = entry.get("robustness", {})
        paired = rb.get("paired_vs_reference")
        if paired:
            e, f = paired["rms_error_after_2s"], paired["peak_contact_force"]
            diff = (f"{_num(e['mean'], 1e3, '+.3g')} ± {_num(e['ci95'], 1e3, '.2g')} vs "
                    f"{rb['reference']}", _num(e["win_rate"], 1.0, ".0%"),
                    f"{_num(f['mean'], 1.0, '+.3g')} ± {_num(f['ci95'], 1.0, '.2g')}")
        else:
            diff = ("(reference)", "-", "-")
        cv = rb.get("cvar10_rms_error_after_2s", math.nan)
        lines.append(f"| {name} | {_num(rb.get('failure_rate'), 1.0, '.0%')} | "
                     f"{_num(cv, 1e3, '.3g')} | " + " | ".join(diff) + " |")
    lines += ["", "Errors are x - x_r (end-effector against the impedance reference); "
              "'>2s' after the first 2 s; settle: time after which |x - x_r| stays within 5 mm; "
              "forces are |tau_e|; ± is a 95 % normal-approximation interval over seeds; "
              "paired differences are controller minus reference on the same seeds "
              "(negative: better than the reference); CVaR10 is the mean of the worst 10 % "
              "of seeds."]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def write_figures(rollouts: dict[str, Rollout], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []

    def save(fig, name):
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    any_roll = next(iter(rollouts.values()))
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for axis, ax in enumerate(axes):
        ax.plot(any_roll.t, any_roll["x_d"][:, axis], "k--", lw=1.2, label="x_d")
        for name, r in rollouts.items():
            c = _COLORS.get(name)
            ax.plot(r.t, r["x_r"][:, axis], ":", color=c, lw=1.0, label=f"x_r ({name})")
            ax.plot(r.t, r["x"][:, axis], color=c, lw=1.3, label=name)
        ax.set_ylabel(f"{'xy'[axis]} (m)")
        ax.grid(alpha=0.3)
    axes[0].set_title("Fig. 4: tracking (solid: x, dotted: x_r, dashed: x_d)")
    axes[0].legend(fontsize=7, ncol=3)
    axes[-1].set_xlabel("t (s)")
    save(fig, "fig4_tracking.png")

    def per_axis(title: str, ylabel: str, signal, filename: str) -> None:
        """One panel per Cartesian axis, one line per controller; ``signal(r, axis)``
        returns the (t, values) to draw."""
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for axis, ax in enumerate(axes):
            for name, r in rollouts.items():
                ax.plot(*signal(r, axis), color=_COLORS.get(name), label=name)
            ax.set_ylabel(ylabel.format(a="xy"[axis]))
            ax.grid(alpha=0.3)
        axes[0].set_title(title)
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("t (s)")
        save(fig, filename)

    per_axis("Fig. 5: tracking error x - x_r", "{a} - {a}_r (m)",
             lambda r, axis: (r.t, r["x"][:, axis] - r["x_r"][:, axis]), "fig5_errors.png")

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name, r in rollouts.items():
        ax.plot(r.t, r["tau_e"][:, 0], color=_COLORS.get(name), label=name)
    ax.set_title("Fig. 6: contact force tau_e along x")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tau_e,x (N)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "fig6_force.png")

    # The first sample is the reset, before any command.
    per_axis("Fig. 7: control input (Cartesian force)", "tau_{a} (N)",
             lambda r, axis: (r.t[1:], r["tau"][1:, axis]), "fig7_control.png")

    filtered = {n: r for n, r in rollouts.items() if "x_1c" in r.diagnostics}
    if filtered:
        name, r = next(iter(filtered.items()))
        t = r.t[:-1] if len(r.diagnostics["alpha"]) == len(r.t) - 1 else r.t
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for axis, ax in enumerate(axes):
            ax.plot(t, r.diagnostics["alpha"][:, axis], "k", lw=1.2, label="alpha")
            ax.plot(t, r.diagnostics["x_1c"][:, axis], "--", color="tab:blue", label="x_1c")
            ax.set_ylabel(f"axis {'xy'[axis]} (m/s)")
            ax.grid(alpha=0.3)
        axes[0].set_title(f"Fig. 8: virtual control alpha and filtered x_1c ({name})")
        axes[0].legend(fontsize=8)
        axes[-1].set_xlabel("t (s)")
        save(fig, "fig8_alpha.png")
    return paths


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        controllers = resolve_controllers(args.controllers)
        reference = resolve_controllers([args.reference])[0]
    except argparse.ArgumentTypeError as err:
        parser.error(str(err))
    if not isinstance(args.env_kwargs, dict):
        parser.error("--env-kwargs must be a JSON object")
    if args.env not in affenv.ENV_IDS:
        parser.error(f"--env must be one of {affenv.ENV_IDS}, got {args.env!r}")
    env_kwargs = dict(args.env_kwargs)
    if args.dt is not None:
        env_kwargs["dt"] = args.dt
    if args.duration is not None:
        env_kwargs["duration"] = args.duration
    if args.scenario is not None:
        env_kwargs["scenario"] = args.scenario
    args.out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    try:
        results, first = evaluate(controllers, args.env, env_kwargs, args.seeds,
                                  progress=not args.no_progress,
                                  reference=reference)
    except ValueError as err:  # bad environment kwargs name the parameter
        parser.error(str(err))
    results = jsonable(results)
    for entry in results.values():
        entry["versions"] = package_versions()
    (args.out / "metrics.json").write_text(json.dumps(results, indent=2) + "\n")
    title = f"{args.env} {json.dumps(env_kwargs)} seeds {args.seeds[0]}..{args.seeds[-1]}"
    table = write_table(results, args.out / "metrics.md", title)
    if not args.no_figures and first:
        write_figures(first, args.out)
    print(table)
    print(f"wrote {args.out}/ in {time.perf_counter() - start:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
