"""``affenv-train``: train a residual RL agent on top of AFFTCFIC (or from scratch).

    affenv-train --algo sac --seed 0 --out runs/           # residual SAC, the standard run
    affenv-train --algo sac --no-base --seed 0 --out runs/ # SAC from scratch, same budget

Each run writes ``<out>/<name>/``: ``model.zip``, ``config.json`` (arguments,
hyperparameters, environment configuration), ``versions.json``, ``eval/evaluations.npz``
(the EvalCallback's log on validation scenario seeds), ``checkpoints/``, ``best/`` and
``report.json`` (training cost and the final score of the agent and the base on held-out
test scenario seeds). Hyperparameters are read from ``agents/hyperparams/<algo>.yaml``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

from affenv.reporting import jsonable, package_versions

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ENV_ID = "affenv/ArmWallResidual-v0"
#: environment kwargs of a run without a base: the agent's action is the whole command,
#: up to +-100 N per axis
NO_BASE_KWARGS = {"base": None, "residual_scale": 1.0}


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict[str, Any]:
    """The ``run`` and ``algorithm`` sections of an algorithm's YAML file."""
    import yaml

    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yaml"
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or "algorithm" not in data:
        raise ValueError(f"{path}: expected a mapping with an 'algorithm' section")
    data.setdefault("run", {})
    data["path"] = str(path)
    return data


def versions() -> dict[str, str]:
    return package_versions(("affenv", "stable-baselines3", "torch", "gymnasium", "numpy",
                             "pymunk"), with_platform=True)


def make_model(algo: str, env: Any, hyperparams: dict[str, Any], seed: int,
               tensorboard_log: str | None = None, verbose: int = 0) -> Any:
    """An :data:`agents.algorithms.ALGORITHMS` model with the file's hyperparameters."""
    from agents.algorithms import ALGORITHMS

    kwargs = dict(hyperparams["algorithm"])
    if algo == "td3":
        from stable_baselines3.common.noise import NormalActionNoise

        std = float(hyperparams["run"].get("action_noise_std", 0.1))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(2), np.full(2, std))
    return ALGORITHMS[algo](env=env, seed=seed, device="cpu", verbose=verbose,
                            tensorboard_log=tensorboard_log, **kwargs)


def train(algo: str = "sac", *, seed: int = 0, out: str | Path = "runs",
          name: str | None = None, hyperparams: dict[str, Any] | None = None,
          total_timesteps: int | None = None, env_kwargs: dict[str, Any] | None = None,
          no_base: bool = False, tensorboard: bool = False, progress_bar: bool = True,
          final_eval: bool = True, n_test: int | None = None, verbose: int = 0
          ) -> dict[str, Any]:
    """Train one agent and write its run folder; returns the report (``report.json``)."""
    import torch
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
    from stable_baselines3.common.env_util import make_vec_env

    import affenv  # noqa: F401  (registers the IDs)
    from agents.algorithms import ZeroPolicy
    from agents.callbacks import HeldOutEvalCallback, SeedCycle
    from agents.evaluation import (
        TEST_SEEDS,
        TRAIN_SEED_LIMIT,
        VALIDATION_SEEDS,
        evaluate_on_seeds,
        paired_comparison,
    )

    torch.set_num_threads(1)
    if algo not in ("sac", "td3", "ppo"):
        raise ValueError(f"algo must be sac, td3 or ppo, got {algo!r}")
    hp = hyperparams if hyperparams is not None else load_hyperparams(algo)
    run_cfg = dict(hp.get("run", {}))
    if total_timesteps is not None:
        run_cfg["total_timesteps"] = int(total_timesteps)
    n_envs = int(run_cfg.get("n_envs", 1))
    if not (0 <= seed and seed + n_envs <= TRAIN_SEED_LIMIT):
        raise ValueError(f"training seeds seed..seed+n_envs-1 must lie below "
                         f"{TRAIN_SEED_LIMIT} (held-out scenario seeds start there)")
    kwargs = dict(env_kwargs or {})
    if no_base:
        kwargs.update(NO_BASE_KWARGS)
    name = name or f"{algo}_{'scratch' if no_base else 'residual'}_seed{seed}"
    run_dir = Path(out) / name
    run_dir.mkdir(parents=True, exist_ok=True)

    train_env = make_vec_env(ENV_ID, n_envs=n_envs, seed=seed,
                             env_kwargs={**kwargs, "scenarios": "train"})
    n_val = int(run_cfg.get("n_eval_episodes", 4))
    val_seeds = VALIDATION_SEEDS[:n_val]
    eval_env = make_vec_env(ENV_ID, n_envs=1, seed=0, env_kwargs={**kwargs, "scenarios": "train"},
                            wrapper_class=SeedCycle, wrapper_kwargs={"seeds": val_seeds})
    model = make_model(algo, train_env, hp, seed,
                       tensorboard_log=str(run_dir / "tb") if tensorboard else None,
                       verbose=verbose)
    eval_freq = max(int(run_cfg.get("eval_freq", 10_000)) // n_envs, 1)
    callbacks = CallbackList([
        HeldOutEvalCallback(eval_env, n_eval_episodes=len(val_seeds), eval_freq=eval_freq,
                            log_path=str(run_dir / "eval"),
                            best_model_save_path=str(run_dir / "best"),
                            deterministic=True, verbose=0),
        CheckpointCallback(max(int(run_cfg.get("checkpoint_freq", 20_000)) // n_envs, 1),
                           str(run_dir / "checkpoints"), name_prefix="model"),
    ])
    config = {
        "algo": algo, "seed": seed, "env_id": ENV_ID, "env_kwargs": kwargs,
        "no_base": no_base, "hyperparams": hp, "run": run_cfg,
        "train_scenarios": f"scenarios='train', reset seeds {seed}..{seed + n_envs - 1} "
                           f"then continuing streams",
        "validation_seeds": list(val_seeds), "torch_threads": torch.get_num_threads(),
        "env_config": train_env.env_method("config", indices=0)[0],
    }
    (run_dir / "config.json").write_text(json.dumps(jsonable(config), indent=2) + "\n")
    (run_dir / "versions.json").write_text(json.dumps(versions(), indent=2) + "\n")

    start = time.perf_counter()
    model.learn(total_timesteps=int(run_cfg["total_timesteps"]), callback=callbacks,
                progress_bar=progress_bar)
    train_seconds = time.perf_counter() - start
    model.save(run_dir / "model.zip")
    train_env.close()
    eval_env.close()

    report: dict[str, Any] = {
        "name": name, "algo": algo, "seed": seed, "no_base": no_base,
        "total_timesteps": int(model.num_timesteps),
        "train_seconds": train_seconds,
        "agent_steps_per_second": model.num_timesteps / train_seconds,
        "machine": f"{platform.processor() or platform.machine()}, "
                   f"{__import__('os').cpu_count()} cores",
    }
    if final_eval:
        seeds = TEST_SEEDS[: n_test or len(TEST_SEEDS)]
        t0 = time.perf_counter()
        agent = evaluate_on_seeds(kwargs, model, seeds, progress=progress_bar, desc="agent")
        base_kwargs = {k: v for k, v in kwargs.items() if k not in NO_BASE_KWARGS}
        base = evaluate_on_seeds(base_kwargs, ZeroPolicy(), seeds, progress=progress_bar,
                                 desc="base")
        report.update(
            test_seeds=list(seeds), agent=agent, base=base,
            paired_cost=paired_comparison(agent["per_seed"], base["per_seed"]),
            nominal_cost_diff=agent["nominal"]["cost"] - base["nominal"]["cost"],
            eval_seconds=time.perf_counter() - t0,
        )
    (run_dir / "report.json").write_text(json.dumps(jsonable(report), indent=2) + "\n")
    return report


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="affenv-train", description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=["sac", "td3", "ppo"], default="sac")
    p.add_argument("--hyperparams", default=None,
                   help="YAML file (default: agents/hyperparams/<algo>.yaml)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="agent steps (default: the file's run.total_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs", help="parent folder of the run folder")
    p.add_argument("--name", default=None, help="run folder name")
    p.add_argument("--env-kwargs", type=json.loads, default={},
                   help="JSON dict of residual-env kwargs, e.g. "
                        "'{\"observe_base_command\": false}'")
    p.add_argument("--no-base", action="store_true",
                   help="learn from scratch: no base controller, action = whole command")
    p.add_argument("--tensorboard", action="store_true", help="log to <run>/tb")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--no-final-eval", action="store_true",
                   help="skip the held-out test evaluation in report.json")
    p.add_argument("--n-test", type=int, default=None, help="held-out test seeds (max 20)")
    p.add_argument("--verbose", type=int, default=0)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    hp = load_hyperparams(args.algo, args.hyperparams)
    report = train(args.algo, seed=args.seed, out=args.out, name=args.name, hyperparams=hp,
                   total_timesteps=args.timesteps, env_kwargs=args.env_kwargs,
                   no_base=args.no_base, tensorboard=args.tensorboard,
                   progress_bar=not args.no_progress, final_eval=not args.no_final_eval,
                   n_test=args.n_test, verbose=args.verbose)
    line = (f"{report['name']}: {report['total_timesteps']} steps in "
            f"{report['train_seconds']:.0f} s ({report['agent_steps_per_second']:.0f} steps/s)")
    if "paired_cost" in report:
        pc = report["paired_cost"]
        line += (f"; test cost agent {report['agent']['summary']['cost']:.3f} vs base "
                 f"{report['base']['summary']['cost']:.3f}, paired diff {pc['mean_diff']:+.3f} "
                 f"± {pc['ci95']:.3f}, win rate {pc['win_rate']:.2f}")
    print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
