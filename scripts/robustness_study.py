"""The measured comparison behind ``docs/robustness.md``: presets and a payload sweep.

Runs every controller on the same scenario seeds of each preset (``affenv-eval``'s
``evaluate``: means with 95 % intervals, paired differences against AFFTCFIC, CVaR,
failure rate), then sweeps an unknown payload from 0 to 2 kg (pinned scenarios; the
controllers, the Oracle included, keep the nominal model) and draws
``docs/robustness_payload.png``. Rewrites the block between ``<!-- results:start -->`` and
``<!-- results:end -->`` of ``docs/robustness.md``::

    python scripts/robustness_study.py --seeds 0-29
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm import tqdm

import affenv  # noqa: F401
from affenv.metrics import episode_metrics
from affenv.reporting import jsonable, parse_seeds, write_marked_block
from affenv.rollout import run_episode
from baselines import CONTROLLERS
from baselines.evaluate import evaluate, write_table

PRESET_ORDER = ("nominal", "easy", "medium", "hard")
PAYLOADS = tuple(np.round(np.linspace(0.0, 2.0, 9), 3))
_COLORS = {"PD": "tab:red", "AFIC": "tab:orange", "AFFTCFIC": "tab:blue", "Oracle": "tab:green"}


def payload_sweep(controllers: list[str], progress: bool) -> dict[str, dict[str, list[float]]]:
    env = gym.make("affenv/ArmWall-v0")
    impedance = env.unwrapped.target_impedance
    out: dict[str, dict[str, list[float]]] = {
        n: {"rms_error_after_2s": [], "peak_contact_force": [], "failure": []}
        for n in controllers}
    jobs = [(n, p) for n in controllers for p in PAYLOADS]
    for name, payload in tqdm(jobs, desc="payload sweep", disable=not progress):
        controller = CONTROLLERS[name].from_env(env)
        try:
            rollout = run_episode(env, controller, seed=0,
                                  options={"scenario": {"payload_mass": float(payload)}})
            m = episode_metrics(rollout, impedance)
            out[name]["rms_error_after_2s"].append(m["rms_error_after_2s"])
            out[name]["peak_contact_force"].append(m["peak_contact_force"])
            out[name]["failure"].append(m["failure"])
        except FloatingPointError as err:
            out[name]["rms_error_after_2s"].append(float("nan"))
            out[name]["peak_contact_force"].append(float("nan"))
            out[name]["failure"].append(f"controller diverged: {err}")
    return out


def draw_sweep(sweep: dict[str, dict[str, list[float]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, m in sweep.items():
        axes[0].plot(PAYLOADS, np.array(m["rms_error_after_2s"]) * 1e3, "o-",
                     color=_COLORS.get(name), label=name)
        axes[1].plot(PAYLOADS, m["peak_contact_force"], "o-", color=_COLORS.get(name),
                     label=name)
    axes[0].set_ylabel("RMS |x - x_r| after 2 s (mm)")
    axes[1].set_ylabel("peak contact force (N)")
    for ax in axes:
        ax.set_xlabel("unknown payload at the end-effector (kg)")
        ax.grid(alpha=0.3)
        ax.set_yscale("log")
    axes[0].legend(fontsize=8)
    fig.suptitle("ArmWall-v0 (compliant 5000 N/m), seed 0: robustness to payload mismatch")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", default="0-29", type=parse_seeds)
    parser.add_argument("--presets", nargs="+", default=list(PRESET_ORDER))
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--doc", type=Path, default=Path("docs/robustness.md"))
    parser.add_argument("--figure", type=Path, default=Path("docs/robustness_payload.png"))
    parser.add_argument("--json", type=Path, default=Path("docs/robustness_results.json"))
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    sections: list[str] = []
    raw: dict[str, Any] = {}
    for preset in args.presets:
        results, _ = evaluate(args.controllers, "affenv/ArmWall-v0", {"scenario": preset},
                              args.seeds, progress=not args.no_progress)
        results = jsonable(results)
        raw[preset] = {n: {"metrics": e["metrics"], "robustness": e["robustness"],
                           "per_seed": e["per_seed"]} for n, e in results.items()}
        table = write_table(results, Path("/dev/null"),
                            f"Preset `{preset}`, seeds {args.seeds[0]}-{args.seeds[-1]}")
        sections.append(table.replace("# Preset", "### Preset", 1))
    sweep = payload_sweep(args.controllers, not args.no_progress)
    raw["payload_sweep"] = {"payload_kg": list(PAYLOADS), **sweep}
    draw_sweep(sweep, args.figure)
    elapsed = time.perf_counter() - start
    sweep_rows = ["| payload (kg) | " + " | ".join(
        f"{n} RMS err (mm) / peak F (N)" for n in sweep) + " |",
        "|---|" + "---|" * len(sweep)]
    for i, p in enumerate(PAYLOADS):
        cells = []
        for n in sweep:
            e, f = sweep[n]["rms_error_after_2s"][i], sweep[n]["peak_contact_force"][i]
            fail = " (failed)" if sweep[n]["failure"][i] else ""
            cells.append(f"{e * 1e3:.3g} / {f:.3g}{fail}")
        sweep_rows.append(f"| {p:g} | " + " | ".join(cells) + " |")
    block = "\n".join([
        f"Generated by `python scripts/robustness_study.py --seeds {args.seeds[0]}-"
        f"{args.seeds[-1]}` in {elapsed:.0f} s on a 2-core Xeon (the paper's gains; "
        "ArmWall-v0 with its default compliant wall, 10 s episodes).",
        "",
        *sections,
        "### Unknown payload sweep (seed 0, nominal otherwise)",
        "",
        f"![robustness to payload]({args.figure.name})",
        "",
        *sweep_rows,
    ])
    args.json.write_text(json.dumps(jsonable(raw), indent=1) + "\n")
    write_marked_block(args.doc, block)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
