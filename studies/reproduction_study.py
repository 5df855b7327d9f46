"""The measured comparison behind ``docs/reproduction.md``: walls, dt, sensitivity, claims.

Runs every controller on the paper's scenario for a soft, a medium (the default) and a
rigid wall at dt = 1e-3 and 5e-4 s, the sensitivity of AFFTCFIC to the choices the paper
leaves open, and checks the paper's claims. Writes the tables between the markers
``<!-- results:start -->`` and ``<!-- results:end -->`` of ``docs/reproduction.md`` (or
prints them with ``--print``) and the raw numbers to ``--json``::

    python studies/reproduction_study.py --json docs/reproduction_results.json
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import affenv  # noqa: F401
from affenv.benchmark.metrics import episode_metrics
from affenv.envs.rollout import PolicyDiverged, run_episode
from affenv.parts.observation import FIELD_SLICES
from affenv.util.reporting import format_number, write_marked_block
from baselines import AFFTCFIC, AFIC, PD, AFFTCFICConfig, AFICConfig, Oracle

WALLS: dict[str, dict[str, Any]] = {
    "soft (1000 N/m)": {"wall": "compliant", "wall_stiffness": 1000.0, "wall_damping": 20.0},
    "medium (5000 N/m, default)": {"wall": "compliant", "wall_stiffness": 5000.0,
                                   "wall_damping": 50.0},
    "rigid (pymunk contact)": {"wall": "rigid"},
}
CONTROLLERS: dict[str, Callable[[gym.Env], Any]] = {
    "PD": PD.from_env,
    "AFIC": AFIC.from_env,
    "AFFTCFIC": AFFTCFIC.from_env,
    "Oracle": Oracle.from_env,
}
# AFFTCFIC variants for the sensitivity study: label -> config changes.
SENSITIVITY: dict[str, dict[str, Any]] = {
    "paper defaults (5 rules, K_r 0.1, iota1)": {},
    "3 rules": {"n_rules": 3},
    "9 rules": {"n_rules": 9},
    "rule widths x0.5": {"width_factor": 0.5},
    "rule widths x2": {"width_factor": 2.0},
    "K_r = 0": {"kr": 0.0},
    "K_r = 1 N": {"kr": 1.0},
    "Gamma = 5": {"gamma": 5.0},
    "Gamma = 80": {"gamma": 80.0},
    "differentiator output phi2 (literal text)": {"differentiator_output": "phi2"},
    "fast differentiator R1 = 50, R2 = 5": {"r1": 50.0, "r2": 5.0},
    "tau_e feed-forward 0.5": {"force_feedforward": 0.5},
    "tau_e feed-forward 0": {"force_feedforward": 0.0},
    "fast differentiator + tau_e feed-forward 0.5": {"r1": 50.0, "r2": 5.0,
                                                     "force_feedforward": 0.5},
}
FAST = {"r1": 50.0, "r2": 5.0}
LOST = 0.1  # m: a max |x - x_r| after 2 s above this means the controller lost the task
DT_KEYS = ("rms_error_x_after_2s", "rms_error_y_after_2s", "peak_contact_force",
           "mean_contact_force", "rms_control", "rms_impedance_residual")


class TrackDesired:
    """A policy that sees ``x_d`` where the observation holds ``x_r``: the controller then
    tracks the desired trajectory and ignores the impedance reference (a reading of the
    paper's PD in which it pushes into the wall with its full stiffness)."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.array(observation, copy=True)
        for ref, desired in (("x_r", "x_d"), ("xdot_r", "xdot_d"), ("xddot_r", "xddot_d")):
            obs[..., FIELD_SLICES[ref]] = obs[..., FIELD_SLICES[desired]]
        return self.inner.predict(obs, state, episode_start, deterministic)


def run(env_kwargs: dict[str, Any], factory: Callable[[gym.Env], Any]) -> dict[str, Any]:
    env = gym.make("affenv/ArmWall-v0", **env_kwargs)
    controller = factory(env)
    try:
        rollout = run_episode(env, controller, seed=0)
    except PolicyDiverged as err:
        return {"failure": f"controller state diverged: {err}"}
    m = episode_metrics(rollout, env.unwrapped.target_impedance)
    if "x_1c" in rollout.diagnostics:
        alpha, x1c = rollout.diagnostics["alpha"], rollout.diagnostics["x_1c"]
        m["filter_error_rms"] = float(np.sqrt(np.mean((x1c - alpha) ** 2)))
        m["alpha_rms"] = float(np.sqrt(np.mean(alpha**2)))
    m["lost"] = bool(m["max_error_x_after_2s"] > LOST or m["max_error_y_after_2s"] > LOST)
    return m


def fmt(v: Any, scale: float = 1.0, digits: int = 3) -> str:
    return format_number(v, scale, f".{digits}g", infinite="never")


def main_table(results: dict[str, dict[str, dict[str, Any]]], dt: str) -> list[str]:
    lines = ["| wall | controller | RMS e_x >2s (mm) | RMS e_y >2s (mm) | max e >2s (mm) "
             "| first in 5 mm (s) | stays in 5 mm (s) | peak F (N) | mean F (N) "
             "| F overshoot (N) | in contact (s) | RMS tau (N) | peak tau (N) | sat. | lost |",
             "|" + "---|" * 15]
    for wall, by_ctrl in results.items():
        for name, m in by_ctrl[dt].items():
            if "rms_error_x" not in m:
                lines.append(f"| {wall} | {name} | {m['failure']} |" + " |" * 12)
                continue
            max_e = max(m["max_error_x_after_2s"], m["max_error_y_after_2s"])
            lines.append(
                f"| {wall} | {name} | {fmt(m['rms_error_x_after_2s'], 1e3)} "
                f"| {fmt(m['rms_error_y_after_2s'], 1e3)} | {fmt(max_e, 1e3)} "
                f"| {fmt(m['first_within_5mm'])} | {fmt(m['settling_time'])} "
                f"| {fmt(m['peak_contact_force'])} | {fmt(m['mean_contact_force'])} "
                f"| {fmt(m['force_overshoot'])} | {fmt(m['contact_fraction'] * 10.0)} "
                f"| {fmt(m['rms_control'])} "
                f"| {fmt(m['peak_control'])} | {m['saturation_count']} | {fmt(m['lost'])} |")
    return lines


def dt_table(results: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    lines = ["| wall | controller | " + " | ".join(DT_KEYS) + " |",
             "|" + "---|" * (len(DT_KEYS) + 2)]
    for wall, by_ctrl in results.items():
        for name in by_ctrl["1e-3"]:
            a, b = by_ctrl["1e-3"][name], by_ctrl["5e-4"][name]
            cells = []
            for key in DT_KEYS:
                va, vb = a.get(key), b.get(key)
                if not isinstance(va, (int, float)) or not isinstance(vb, (int, float)) \
                        or not (math.isfinite(va) and math.isfinite(vb)):
                    cells.append("-")
                    continue
                rel = (vb - va) / abs(va) if va else 0.0
                flag = " **" if abs(rel) > 0.05 else ""
                cells.append(f"{fmt(va)} / {fmt(vb)} ({rel:+.1%}){flag}")
            lines.append(f"| {wall} | {name} | " + " | ".join(cells) + " |")
    return lines


def sensitivity_table(sens: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    lines = ["| wall | AFFTCFIC variant | RMS e_x >2s (mm) | RMS e_y >2s (mm) | max e >2s (mm) "
             "| first in 5 mm (s) | peak F (N) | RMS tau (N) | RMS(x_1c - alpha) (m/s; % of "
             "RMS alpha) | lost |",
             "|" + "---|" * 10]
    for wall, by_variant in sens.items():
        for label, m in by_variant.items():
            if "rms_error_x" not in m:
                lines.append(f"| {wall} | {label} | {m['failure']} |" + " |" * 7)
                continue
            max_e = max(m["max_error_x_after_2s"], m["max_error_y_after_2s"])
            lines.append(
                f"| {wall} | {label} | {fmt(m['rms_error_x_after_2s'], 1e3)} "
                f"| {fmt(m['rms_error_y_after_2s'], 1e3)} | {fmt(max_e, 1e3)} "
                f"| {fmt(m['first_within_5mm'])} | {fmt(m['peak_contact_force'])} "
                f"| {fmt(m['rms_control'])} | {fmt(m.get('filter_error_rms'))}; "
                f"{m['filter_error_rms'] / m['alpha_rms']:.0%} "
                f"| {fmt(m['lost'])} |")
    return lines


def claims(results: dict[str, dict[str, dict[str, Any]]]) -> list[str]:
    lines = ["| wall | claim | holds? | numbers |", "|---|---|---|---|"]
    for wall, by_ctrl in results.items():
        r = by_ctrl["1e-3"]
        if any("rms_error_x" not in r[n] for n in ("PD", "AFIC", "AFFTCFIC")):
            lines.append(f"| {wall} | all | not evaluable | a controller diverged |")
            continue

        e = {n: math.hypot(r[n]["rms_error_x_after_2s"], r[n]["rms_error_y_after_2s"])
             for n in ("PD", "AFIC", "AFFTCFIC")}
        best = min(e, key=e.get)
        lines.append(
            f"| {wall} | AFFTCFIC tracks more accurately than AFIC and PD (RMS |x - x_r| "
            f"after 2 s) | {'yes' if best == 'AFFTCFIC' else 'no'} | "
            + ", ".join(f"{n} {v * 1e3:.3g} mm" for n, v in e.items()) + " |")
        conv = {n: r[n]["first_within_5mm"] for n in ("PD", "AFIC", "AFFTCFIC")}
        fastest = min(conv, key=conv.get)
        lines.append(
            f"| {wall} | AFFTCFIC converges faster (first time within 5 mm) | "
            f"{'yes' if fastest == 'AFFTCFIC' and math.isfinite(conv[fastest]) else 'no'} | "
            + ", ".join(f"{n} {fmt(v)} s" for n, v in conv.items()) + " |")
        peak = {n: r[n]["peak_contact_force"] for n in ("PD", "AFIC", "AFFTCFIC")}
        lines.append(
            f"| {wall} | PD has the largest collision force | "
            f"{'yes' if max(peak, key=peak.get) == 'PD' else 'no'} | "
            + ", ".join(f"{n} {v:.3g} N" for n, v in peak.items()) + " |")
        ctrl = {n: r[n]["rms_control"] for n in ("PD", "AFIC", "AFFTCFIC")}
        peak_ctrl = {n: r[n]["peak_control"] for n in ("PD", "AFIC", "AFFTCFIC")}
        lines.append(
            f"| {wall} | PD has the largest control input (RMS; peak) | "
            f"{'yes' if max(ctrl, key=ctrl.get) == 'PD' else 'no'}; "
            f"{'yes' if max(peak_ctrl, key=peak_ctrl.get) == 'PD' else 'no'} | "
            + ", ".join(f"{n} {ctrl[n]:.3g}; {peak_ctrl[n]:.3g} N" for n in ctrl) + " |")
        m = r["AFFTCFIC"]
        ratio = m["filter_error_rms"] / m["alpha_rms"]
        lines.append(
            f"| {wall} | x_1c approximates alpha well | {'yes' if ratio < 0.1 else 'no'} | "
            f"RMS(x_1c - alpha) = {m['filter_error_rms']:.3g} m/s, "
            f"{ratio:.1%} of RMS(alpha) |")
    return lines


def approach_afic() -> dict[str, float]:
    """AFFTCFIC without its finite-time terms and with a fast differentiator vs AFIC."""
    env = gym.make("affenv/ArmWall-v0")
    x_afic = run_episode(env, AFIC.from_env(env), seed=0)["x"]
    out = {}
    for label, cfg in (("paper AFFTCFIC", AFFTCFICConfig()),
                       ("S1=S2=K_r=h1=0, R1=50, R2=5",
                        AFFTCFICConfig(s1=0.0, s2=0.0, kr=0.0, h1=0.0, r1=50.0, r2=5.0))):
        x = run_episode(env, AFFTCFIC.from_env(env, cfg), seed=0)["x"]
        out[label] = float(np.sqrt(np.mean(np.sum((x - x_afic) ** 2, axis=1))))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--doc", type=Path, default=Path("docs/reproduction.md"))
    parser.add_argument("--json", type=Path, default=None)
    parser.add_argument("--print", action="store_true", help="print instead of editing --doc")
    args = parser.parse_args(argv)
    start = time.perf_counter()

    jobs = [(wall, dt, name) for wall in WALLS for dt in ("1e-3", "5e-4") for name in CONTROLLERS]
    results: dict[str, dict[str, dict[str, Any]]] = {w: {"1e-3": {}, "5e-4": {}} for w in WALLS}
    for wall, dt, name in tqdm(jobs, desc="walls x dt x controllers"):
        results[wall][dt][name] = run(WALLS[wall] | {"dt": float(dt)}, CONTROLLERS[name])

    sens: dict[str, dict[str, dict[str, Any]]] = {}
    sens_jobs = [(w, label) for w in ("medium (5000 N/m, default)", "rigid (pymunk contact)")
                 for label in SENSITIVITY]
    for wall, label in tqdm(sens_jobs, desc="AFFTCFIC sensitivity"):
        cfg = AFFTCFICConfig(**SENSITIVITY[label])
        sens.setdefault(wall, {})[label] = run(
            WALLS[wall], lambda env, cfg=cfg: AFFTCFIC.from_env(env, cfg))
    afic_ff0 = run(WALLS["rigid (pymunk contact)"],
                   lambda env: AFIC.from_env(env, AFICConfig(force_feedforward=0.0)))
    approach = approach_afic()
    pd_desired = {w: run(WALLS[w], lambda env: TrackDesired(PD.from_env(env))) for w in WALLS}
    # The same without the discontinuous sign terms (K_r sign(v2), h1 sign(xi1)), and also
    # without the finite-time terms S |v|^beta sign(v), whose slope is unbounded at 0.
    fast_dt = {label: {dt: run(WALLS["medium (5000 N/m, default)"] | {"dt": float(dt)},
                               lambda env, cfg=cfg: AFFTCFIC.from_env(env, cfg))
                       for dt in ("1e-3", "5e-4")}
               for label, cfg in (("R1 = 50, R2 = 5", AFFTCFICConfig(**FAST)),
                                  ("R1 = 50, R2 = 5, K_r = h1 = 0",
                                   AFFTCFICConfig(**FAST, kr=0.0, h1=0.0)),
                                  ("R1 = 50, R2 = 5, K_r = h1 = S1 = S2 = 0",
                                   AFFTCFICConfig(**FAST, kr=0.0, h1=0.0, s1=0.0, s2=0.0)))}
    elapsed = time.perf_counter() - start

    lines = [
        "Generated by `python studies/reproduction_study.py --json docs/reproduction_results."
        f"json` ({elapsed:.0f} s on a 2-core Xeon; seed 0, 10 s, the paper's gains unless "
        "stated). Errors are |x - x_r|; '>2s' after the first 2 s; 'lost' means max |x - x_r| "
        f"after 2 s above {LOST * 1e3:.0f} mm.",
        "",
        "### Controllers and walls (dt = 1e-3 s)",
        "",
        *main_table(results, "1e-3"),
        "",
        "### The paper's claims, checked (dt = 1e-3 s)",
        "",
        *claims(results),
        "",
        "### Sensitivity to dt: 1e-3 s / 5e-4 s (relative change; ** beyond 5 %)",
        "",
        *dt_table(results),
        "",
        "### AFFTCFIC sensitivity to the open decisions",
        "",
        *sensitivity_table(sens),
        "",
        "AFIC on the rigid wall with the tau_e feed-forward removed "
        f"(`AFICConfig(force_feedforward=0)`): RMS e_x/e_y after 2 s "
        f"{fmt(afic_ff0.get('rms_error_x_after_2s'), 1e3)} / "
        f"{fmt(afic_ff0.get('rms_error_y_after_2s'), 1e3)} mm, peak F "
        f"{fmt(afic_ff0.get('peak_contact_force'))} N, peak tau "
        f"{fmt(afic_ff0.get('peak_control'))} N.",
        "",
        "### PD tracking x_d instead of x_r (an alternative reading of the paper's PD)",
        "",
        "| wall | peak F (N) | mean F (N) | RMS tau (N) | peak tau (N) |",
        "|---|---|---|---|---|",
        *[f"| {w} | {fmt(m.get('peak_contact_force'))} | {fmt(m.get('mean_contact_force'))} "
          f"| {fmt(m.get('rms_control'))} | {fmt(m.get('peak_control'))} |"
          for w, m in pd_desired.items()],
        "",
        "### dt sensitivity of AFFTCFIC with the fast differentiator (medium wall)",
        "",
        "| variant | metric | dt = 1e-3 | dt = 5e-4 | change |",
        "|---|---|---|---|---|",
        *[f"| {label} | {k} | {fmt(by_dt['1e-3'][k])} | {fmt(by_dt['5e-4'][k])} | "
          f"{(by_dt['5e-4'][k] - by_dt['1e-3'][k]) / abs(by_dt['1e-3'][k]):+.1%} |"
          for label, by_dt in fast_dt.items() for k in DT_KEYS],
        "",
        "### AFFTCFIC reduces to AFIC",
        "",
        "RMS over the run of |x_AFFTCFIC - x_AFIC| (medium wall): "
        + "; ".join(f"{k}: {v * 1e3:.3g} mm" for k, v in approach.items()) + ".",
    ]
    block = "\n".join(lines)
    if args.json:
        args.json.write_text(json.dumps({"walls": results, "sensitivity": sens,
                                         "afic_rigid_no_feedforward": afic_ff0,
                                         "pd_tracking_desired": pd_desired,
                                         "afftcfic_fast_differentiator_dt": fast_dt,
                                         "approach_afic_rms_m": approach},
                                        indent=1, default=str) + "\n")
    if args.print:
        print(block)
        return 0
    write_marked_block(args.doc, block)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
