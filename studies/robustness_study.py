"""The measured comparison behind ``docs/robustness.md``: presets and a payload sweep.

Runs every controller on the same scenario seeds of each preset (``affenv-eval``'s
``evaluate``: means with 95 % intervals, paired differences against AFFTCFIC, CVaR,
failure rate), then sweeps an unknown payload from 0 to 2 kg (pinned scenarios; the
controllers, the Oracle included, keep the nominal model) and draws
``docs/robustness_payload.png``. Rewrites the block between ``<!-- results:start -->`` and
``<!-- results:end -->`` of ``docs/robustness.md``::

    python studies/robustness_study.py --seeds 0-29
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import affenv  # noqa: F401
from affenv.benchmark.metrics import episode_metrics
from affenv.envs.rollout import PolicyDiverged, run_episode
from affenv.util import execution as ex
from affenv.util.execution import Job, run_jobs
from affenv.util.reporting import jsonable, parse_seeds, write_marked_block
from baselines import CONTROLLERS
from baselines.evaluate import collect_evaluation, evaluation_jobs, write_table
from baselines.registry import controller_color

PRESET_ORDER = ("nominal", "easy", "medium", "hard")
PAYLOADS = tuple(np.round(np.linspace(0.0, 2.0, 9), 3))


def payload_job(controller: str, payload: float) -> dict[str, Any]:
    """One episode of the payload sweep (a job of :mod:`affenv.util.execution`): seed 0 of
    ``affenv/ArmWall-v0`` with the unknown ``payload`` (kg) pinned, the controller built
    for the nominal model."""
    env = gym.make("affenv/ArmWall-v0")
    impedance = env.unwrapped.target_impedance
    built = CONTROLLERS[controller].from_env(env)
    try:
        rollout = run_episode(env, built, seed=0,
                              options={"scenario": {"payload_mass": float(payload)}})
        m = episode_metrics(rollout, impedance)
        return {"rms_error_after_2s": m["rms_error_after_2s"],
                "peak_contact_force": m["peak_contact_force"], "failure": m["failure"]}
    except PolicyDiverged as err:
        return {"rms_error_after_2s": float("nan"), "peak_contact_force": float("nan"),
                "failure": f"controller diverged: {err}"}
    finally:
        env.close()


def payload_jobs(controllers: list[str]) -> list[Job]:
    """Every controller at every payload of :data:`PAYLOADS`."""
    return [Job(f"payload_{name}_{payload:g}kg", payload_job,
                {"controller": name, "payload": float(payload)})
            for name in controllers for payload in PAYLOADS]


def payload_sweep(controllers: list[str], done: dict[str, Any]
                  ) -> dict[str, dict[str, list[float]]]:
    """The sweep's curves from the finished :func:`payload_jobs`."""
    out: dict[str, dict[str, list[float]]] = {}
    for job in payload_jobs(controllers):
        name = job.kwargs["controller"]
        curves = out.setdefault(name, {"rms_error_after_2s": [], "peak_contact_force": [],
                                       "failure": []})
        for key, value in done[job.name].items():
            curves[key].append(value)
    return out


def draw_sweep(sweep: dict[str, dict[str, list[float]]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, m in sweep.items():
        axes[0].plot(PAYLOADS, np.array(m["rms_error_after_2s"]) * 1e3, "o-",
                     color=controller_color(name), label=name)
        axes[1].plot(PAYLOADS, m["peak_contact_force"], "o-", color=controller_color(name),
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


def _execution_flags(args: argparse.Namespace) -> str:
    """The execution options of the command line, as typed (for the doc's header)."""
    flags = f" --backend {args.backend}" if args.backend else ""
    return flags + (f" --workers {args.workers}" if args.workers else "")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", default="0-29", type=parse_seeds)
    parser.add_argument("--presets", nargs="+", default=list(PRESET_ORDER))
    parser.add_argument("--controllers", nargs="+", default=list(CONTROLLERS))
    parser.add_argument("--doc", type=Path, default=Path("docs/robustness.md"))
    parser.add_argument("--figure", type=Path, default=Path("docs/robustness_payload.png"))
    parser.add_argument("--json", type=Path, default=Path("docs/robustness_results.json"))
    parser.add_argument("--no-progress", action="store_true")
    ex.add_arguments(parser, store_flag=True)
    args = parser.parse_args(argv)
    execution = ex.from_args(parser, args, progress=not args.no_progress)
    store = args.jobs_dir or args.json.with_name(args.json.stem + ".jobs")
    start = time.perf_counter()
    # every episode of the study is one job of one sweep: one progress bar, all workers busy
    jobs = [job for preset in args.presets
            for job in evaluation_jobs(args.controllers, "affenv/ArmWall-v0",
                                       {"scenario": preset}, args.seeds, rollouts=False,
                                       tag=f"{preset}_")]
    jobs += payload_jobs(args.controllers)
    try:
        done = run_jobs(jobs, execution, store=store, desc="robustness study")
    except (ex.SweepError, KeyboardInterrupt) as err:
        return ex.report_stopped("robustness_study.py", err, store)
    sections: list[str] = []
    raw: dict[str, Any] = {}
    for preset in args.presets:
        results, _ = collect_evaluation(args.controllers, "affenv/ArmWall-v0",
                                        {"scenario": preset}, args.seeds, done,
                                        tag=f"{preset}_", rollouts=False)
        results = jsonable(results)
        raw[preset] = {n: {"metrics": e["metrics"], "robustness": e["robustness"],
                           "per_seed": e["per_seed"]} for n, e in results.items()}
        table = write_table(results, Path("/dev/null"),
                            f"Preset `{preset}`, seeds {args.seeds[0]}-{args.seeds[-1]}")
        sections.append(table.replace("# Preset", "### Preset", 1))
    sweep = payload_sweep(args.controllers, done)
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
        f"Generated by `python studies/robustness_study.py --seeds {args.seeds[0]}-"
        f"{args.seeds[-1]}{_execution_flags(args)}` in {elapsed:.0f} s on a 2-core Xeon "
        "(the tables are the same on every backend; the paper's gains; "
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
    ex.clear_store(store)
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
