"""``affenv-train``: train a residual RL agent on top of AFFTCFIC (or from scratch).

    affenv-train --algo sac --seed 0 --out runs/           # residual SAC, the standard run
    affenv-train --algo sac --no-base --seed 0 --out runs/ # SAC from scratch, same budget
    affenv-train --algo td3 --seeds 0-2 --workers 3 --out runs/  # 3 seeds side by side
    affenv-train --algo sac --seed 0 --out runs/ --resume  # continue an interrupted run

``--resume`` continues a run folder from its last saved training state (``<run>/resume/``,
every ``run.checkpoint_freq`` agent steps; :mod:`agents.resume`) to the result the unbroken
run would have had, bit for bit (tested).

Each run writes ``<out>/<name>/``: ``model.zip``, ``config.json`` (arguments,
hyperparameters, environment configuration), ``versions.json``, ``eval/evaluations.npz``
(the EvalCallback's log on validation scenario seeds), ``checkpoints/``, ``best/`` and
``report.json`` (training cost and the final score of the agent and the base on held-out
test scenario seeds). Hyperparameters are read from ``agents/hyperparams/<algo>.yaml``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

import numpy as np

from affenv.util import execution as ex
from affenv.util.reporting import jsonable, package_versions
from affenv.util.validation import check_range

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ENV_ID = "affenv/ArmWallResidual-v0"
#: the residual env of each task a run may train on (``run.tasks``; default the wall's)
TASK_ENV_IDS = {"wall": ENV_ID, "human": "affenv/ArmHumanResidual-v0"}
#: environment kwargs of a run without a base: the agent's action is the whole command,
#: up to +-100 N per axis
NO_BASE_KWARGS = {"base": None, "residual": "force", "residual_scale": 1.0}
#: the recommended configuration (docs/residual.md): TD3 setting an impedance correction
RECOMMENDED = "td3_impedance"


def load_hyperparams(algo: str, path: str | Path | None = None) -> dict[str, Any]:
    """The ``run``, ``env`` (residual-env kwargs) and ``algorithm`` sections of a YAML file
    (default ``agents/hyperparams/<algo>.yaml``)."""
    import yaml

    path = Path(path) if path is not None else HYPERPARAMS_DIR / f"{algo}.yaml"
    if not path.is_file():
        raise FileNotFoundError(f"hyperparameter file {path} does not exist (--hyperparams "
                                f"takes a YAML file; shipped: "
                                f"{sorted(f.name for f in HYPERPARAMS_DIR.glob('*.yaml'))})")
    data = yaml.safe_load(path.read_text())
    if not isinstance(data, dict) or "algorithm" not in data:
        raise ValueError(f"{path}: expected a mapping with an 'algorithm' section")
    data.setdefault("run", {})
    data.setdefault("env", {})
    data["path"] = str(path)
    return data


def resolve_env_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """The residual-env kwargs of a run: ``scenario`` defaults to ``"train"``, and
    ``impedance: tuned`` (``constant_correction: tuned``) becomes the tuned constant gains
    (``agents/pretrained/constant_gains.json``; ``tuned-v2``: those retuned under protocol v2,
    ``constant_gains_v2.json``) as the centre of the impedance correction (as the constant
    correction under a force residual)."""
    from agents.constant_gain import GAINS_FILE, GAINS_FILE_V2

    kwargs = {"scenario": "train", **kwargs}
    files = {"tuned": GAINS_FILE, "tuned-v2": GAINS_FILE_V2}
    for key in ("impedance", "constant_correction"):
        if isinstance(kwargs.get(key), str):
            if kwargs[key] not in files:
                raise ValueError(f"{key}: {kwargs[key]!r} names no gains; use 'tuned', "
                                 f"'tuned-v2' or the gains themselves (kp, kd, feedforward)")
            from agents.constant_gain import constant_gain_env_kwargs, load_constant_gains

            kwargs[key] = constant_gain_env_kwargs(
                load_constant_gains(files[kwargs[key]]))["impedance"]
    return kwargs


def run_env_kwargs(hyperparams: dict[str, Any], env_kwargs: dict[str, Any] | None,
                   no_base: bool) -> dict[str, Any]:
    """The residual-env kwargs of a run: the file's ``env`` section, then ``env_kwargs``,
    then the no-base settings, resolved by :func:`resolve_env_kwargs`."""
    kwargs = {**hyperparams.get("env", {}), **(env_kwargs or {})}
    if no_base:
        kwargs.update(NO_BASE_KWARGS)
    return resolve_env_kwargs(kwargs)


def check_env_kwargs(kwargs: dict[str, Any]) -> None:
    """Build the training environment once, so that a bad configuration is a ``ValueError``
    naming it before any run folder, worker or model exists."""
    import gymnasium as gym

    import affenv  # noqa: F401  (registers the IDs)

    try:
        gym.make(ENV_ID, **kwargs).close()
    except (TypeError, ValueError) as err:  # unknown names (TypeError) and bad values
        raise ValueError(f"--env-kwargs: {ENV_ID} with {json.dumps(jsonable(kwargs))}: "
                         f"{err}") from None


def versions() -> dict[str, str]:
    return package_versions(("affenv", "stable-baselines3", "torch", "gymnasium", "numpy",
                             "pymunk"), with_platform=True)


#: hyperparameters that may be a schedule over training (SB3 takes a callable of the
#: progress remaining, 1 at the start and 0 at the end)
SCHEDULED = ("learning_rate", "clip_range")


def schedule(name: str, value: Any) -> Any:
    """``value`` as SB3 takes it: a number stays a number, and the rl-baselines3-zoo string
    ``"lin_<start>"`` becomes :class:`stable_baselines3.common.utils.LinearSchedule` from
    ``start`` at the first agent step to 0 at the last (of the run's ``total_timesteps``; a
    resumed run goes on along the same line, since SB3 computes the progress from its step
    count)."""
    if not isinstance(value, str):
        return value
    from stable_baselines3.common.utils import LinearSchedule

    prefix, _, start = value.partition("_")
    try:
        start_value = float(start) if prefix == "lin" else 0.0
    except ValueError:
        start_value = 0.0
    if not (math.isfinite(start_value) and start_value > 0):
        raise ValueError(f"{name}: expected a positive number or 'lin_<start>' (linear "
                         f"from a positive, finite start to 0 over the run), got {value!r}")
    return LinearSchedule(start_value, 0.0, 1.0)


def make_model(algo: str, env: Any, hyperparams: dict[str, Any], seed: int,
               tensorboard_log: str | None = None, verbose: int = 0) -> Any:
    """An :data:`agents.algorithms.ALGORITHMS` model with the file's hyperparameters
    (``learning_rate`` and ``clip_range`` may be :func:`schedule` strings)."""
    from agents.algorithms import ALGORITHMS

    kwargs = dict(hyperparams["algorithm"])
    for name in SCHEDULED:
        if name in kwargs:
            kwargs[name] = schedule(name, kwargs[name])
    if algo == "td3":
        from stable_baselines3.common.noise import NormalActionNoise

        std = float(hyperparams["run"].get("action_noise_std", 0.1))
        dim = int(np.prod(env.action_space.shape))
        kwargs["action_noise"] = NormalActionNoise(np.zeros(dim), np.full(dim, std))
    return ALGORITHMS[algo](env=env, seed=seed, device="cpu", verbose=verbose,
                            tensorboard_log=tensorboard_log, **kwargs)


def training_env(kwargs: dict[str, Any], n_envs: int, seed: int,
                 tasks: tuple[str, ...] = ("wall",)) -> Any:
    """The SB3 ``VecEnv`` an agent trains on: ``make_vec_env`` of the single residual env
    for one env (as every shipped run), else the vectorised residual env
    (:mod:`agents.residual_vector`: one batched world and base for all ``n_envs``) through
    :class:`agents.sb3_vec.GymnasiumVecEnv`; env ``i`` is reset with seed ``seed + i``
    either way (and the two give the same transitions, tested). Several ``tasks`` make a
    mixture: env ``i`` trains on ``tasks[i % len(tasks)]``."""
    import gymnasium as gym

    from agents.sb3_vec import GymnasiumVecEnv

    if len(tasks) > 1:
        from agents.residual_vector import ArmResidualVectorEnv

        env = GymnasiumVecEnv(ArmResidualVectorEnv(n_envs, task=tasks, **kwargs))
    elif n_envs == 1:
        from stable_baselines3.common.env_util import make_vec_env

        return make_vec_env(TASK_ENV_IDS[tasks[0]], n_envs=1, seed=seed, env_kwargs=kwargs)
    else:
        env = GymnasiumVecEnv(gym.make_vec(TASK_ENV_IDS[tasks[0]], num_envs=n_envs, **kwargs))
    env.seed(seed)
    return env


def per_env_schedule(hyperparams: dict[str, Any], n_envs: int,
                     update_ratio: float | None = None) -> dict[str, Any]:
    """``hyperparams`` for ``n_envs`` parallel envs, with ``update_ratio`` gradient updates
    per collected transition (agent step; default: the file's ``gradient_steps`` /
    ``train_freq``, one env's learning per agent step). ``train_freq`` (vector steps between
    update rounds) becomes f' = max(1, f // n_envs), so that the transitions between two
    rounds stay about one env's, and ``gradient_steps`` g' = ratio f' n_envs: TD3's 4 and 4
    become 1 and 4 with 4 envs, or 1 and 2 with ``update_ratio=0.5``. Off-policy algorithms
    only (PPO's rollout is per env already)."""
    hp = {**hyperparams, "run": dict(hyperparams.get("run", {}), n_envs=int(n_envs)),
          "algorithm": dict(hyperparams.get("algorithm", {}))}
    algorithm = hp["algorithm"]
    if "n_steps" in algorithm or (n_envs == 1 and update_ratio is None):
        return hp
    freq = algorithm.get("train_freq", 1)
    steps = algorithm.get("gradient_steps", 1)
    if not (isinstance(freq, int) and isinstance(steps, int) and steps > 0):
        raise ValueError(f"--n-envs rescales an integer train_freq and a positive integer "
                         f"gradient_steps; the file has train_freq={freq!r}, "
                         f"gradient_steps={steps!r}")
    # from the decimal text: Fraction(0.1) is the binary float's 3602879701896397/2**55
    ratio = Fraction(steps, freq) if update_ratio is None else Fraction(str(update_ratio))
    if ratio <= 0:
        raise ValueError(f"update_ratio must be > 0 (gradient updates per agent step), "
                         f"got {update_ratio!r}")
    new_freq = max(1, freq // n_envs)
    updates = ratio * new_freq * n_envs
    if updates.denominator != 1:
        raise ValueError(f"--n-envs {n_envs}: {float(ratio):g} updates per transition "
                         f"need {float(updates):g} gradient steps per round of "
                         f"train_freq={new_freq}; choose n_envs and --update-ratio whose "
                         f"product with train_freq is a whole number")
    algorithm["train_freq"], algorithm["gradient_steps"] = new_freq, int(updates)
    return hp


def _cpu_seconds() -> tuple[float, float]:
    """CPU seconds (user + system) of this process and of its finished child processes
    (the asynchronous validation worker, once it has been shut down)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime, children.ru_utime + children.ru_stime


def _run_settings(hp: dict[str, Any], total_timesteps: int | None, seed: int,
                  n_test: int | None) -> tuple[dict[str, Any], int, int, tuple[str, ...]]:
    """The run section of ``hp`` with ``total_timesteps`` applied, the number of envs, of
    validation seeds (per task) and the tasks trained on, each checked (a ``ValueError``
    naming the setting)."""
    from agents.evaluation import TEST_SEEDS, TRAIN_SEED_LIMIT, VALIDATION_SEEDS

    run_cfg = dict(hp.get("run", {}))
    if total_timesteps is not None:
        run_cfg["total_timesteps"] = total_timesteps
    run_cfg["total_timesteps"] = check_range("total_timesteps", run_cfg.get("total_timesteps"),
                                             1, integer=True, why=" (agent steps to train)")
    n_envs = int(run_cfg.get("n_envs", 1))
    if not (0 <= seed and seed + n_envs <= TRAIN_SEED_LIMIT):
        raise ValueError(f"training seeds seed..seed+n_envs-1 must lie below "
                         f"{TRAIN_SEED_LIMIT} (held-out scenario seeds start there)")
    if n_test is not None:
        check_range("n_test", n_test, 1, len(TEST_SEEDS), integer=True,
                    why=" (the number of held-out test seeds to score)")
    n_val = check_range("n_eval_episodes", run_cfg.get("n_eval_episodes", 10), 1,
                        len(VALIDATION_SEEDS), integer=True,
                        why=" (validation seeds for model selection)")
    tasks = run_cfg.get("tasks", ["wall"])
    tasks = (tasks,) if isinstance(tasks, str) else tuple(tasks)
    if not tasks or any(t not in TASK_ENV_IDS for t in tasks) or len(set(tasks)) < len(tasks):
        raise ValueError(f"run.tasks must be distinct tasks of {sorted(TASK_ENV_IDS)}, got "
                         f"{run_cfg.get('tasks')!r}")
    if len(tasks) > 1 and n_envs < len(tasks):
        raise ValueError(f"run.tasks {list(tasks)}: a mixture needs n_envs >= {len(tasks)} "
                         f"(env i trains on task i mod {len(tasks)}), got n_envs={n_envs}")
    from agents.callbacks import SELECTIONS

    if run_cfg.get("selection", "mean") not in SELECTIONS:
        raise ValueError(f"run.selection must be 'mean' or 'geometric' (the validation "
                         f"statistic that picks the best model), got "
                         f"{run_cfg['selection']!r}")
    return run_cfg, n_envs, n_val, tasks


def train(algo: str = "sac", *, seed: int = 0, out: str | Path = "runs",
          name: str | None = None, hyperparams: dict[str, Any] | None = None,
          total_timesteps: int | None = None, env_kwargs: dict[str, Any] | None = None,
          no_base: bool = False, tensorboard: bool = False, progress_bar: bool = True,
          final_eval: bool = True, n_test: int | None = None, overwrite: bool = False,
          resume: bool = False, verbose: int = 0) -> dict[str, Any]:
    """Train one agent and write its run folder; returns the report (``report.json``).

    A run folder that already holds files is refused unless ``overwrite`` (then emptied
    first), so that two runs never mix in one folder; ``resume`` continues one from its
    saved training state (:mod:`agents.resume`) to the unbroken run's result."""
    import torch

    import affenv  # noqa: F401  (registers the IDs)
    from agents import resume as saved
    from agents.algorithms import ALGORITHMS
    from agents.evaluation import TEST_SEEDS, VALIDATION_SEEDS

    torch.set_num_threads(1)
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {', '.join(ALGORITHMS)}, got {algo!r}")
    hp = hyperparams if hyperparams is not None else load_hyperparams(algo)
    run_cfg, n_envs, n_val, tasks = _run_settings(hp, total_timesteps, seed, n_test)
    kwargs = run_env_kwargs(hp, env_kwargs, no_base)
    check_env_kwargs(kwargs)
    name = name or f"{algo}_{'scratch' if no_base else 'residual'}_seed{seed}"
    run_dir = Path(out) / name
    resuming = _open_run_folder(run_dir, resume, overwrite)

    train_env = training_env(kwargs, n_envs, seed, tasks)
    val_seeds = VALIDATION_SEEDS[:n_val]
    eval_envs, val_scenario = _validation_envs(kwargs, run_cfg, tasks)
    if resuming:
        model, log, state = saved.restore(run_dir, ALGORITHMS[algo], train_env)
    else:
        log, state = saved.ActionLog(train_env), None
        model = make_model(algo, log, hp, seed, verbose=verbose,
                           tensorboard_log=str(run_dir / "tb") if tensorboard else None)
    callbacks, saver = _callbacks(run_cfg, n_envs, eval_envs, val_seeds, run_dir, log)
    if not resuming:  # a resumed run keeps the files its start wrote
        config = {
            "algo": algo, "seed": seed, "env_id": TASK_ENV_IDS[tasks[0]], "tasks": list(tasks),
            "env_kwargs": kwargs, "no_base": no_base, "hyperparams": hp, "run": run_cfg,
            "train_scenarios": f"scenario={kwargs['scenario']!r}, reset seeds "
                               f"{seed}..{seed + n_envs - 1} then continuing streams",
            "validation_seeds": list(val_seeds), "validation_scenario": val_scenario,
            "torch_threads": torch.get_num_threads(),
            "env_config": train_env.env_method("config", indices=0)[0]}
        (run_dir / "config.json").write_text(json.dumps(jsonable(config), indent=2) + "\n")
        (run_dir / "versions.json").write_text(json.dumps(versions(), indent=2) + "\n")

    start, cpu_start = time.perf_counter(), _cpu_seconds()
    resumed_at = int(model.num_timesteps) if resuming else None
    if state is not None:  # last: building anything may draw random numbers
        saved.resume(model, saver, state)
    model.learn(total_timesteps=int(run_cfg["total_timesteps"]) - int(model.num_timesteps),
                callback=callbacks, progress_bar=progress_bar,
                reset_num_timesteps=not resuming)
    train_seconds = time.perf_counter() - start
    # CPU time is the budget that does not depend on what else shares the machine
    train_cpu, validation_cpu = np.subtract(_cpu_seconds(), cpu_start).tolist()
    model.save(run_dir / "model.zip")
    for env in (train_env, *eval_envs):
        env.close()

    report: dict[str, Any] = {
        "name": name, "algo": algo, "seed": seed, "no_base": no_base,
        "total_timesteps": int(model.num_timesteps), "train_seconds": train_seconds,
        "agent_steps_per_second": model.num_timesteps / train_seconds,
        "train_cpu_seconds": train_cpu, "validation_cpu_seconds": validation_cpu,
        "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores",
        "training_safety": saver.others[-1].summary(),  # TrainingSafetyCallback
        **({} if resumed_at is None else {"resumed_at": resumed_at})}
    if final_eval:
        test_seeds = TEST_SEEDS[: n_test or len(TEST_SEEDS)]
        reports = {task: held_out_report(kwargs, model, test_seeds, progress_bar,
                                         TASK_ENV_IDS[task]) for task in tasks}
        report.update(reports[tasks[0]] if len(tasks) == 1 else {"tasks": reports})
    (run_dir / "report.json").write_text(json.dumps(jsonable(report), indent=2) + "\n")
    return report


def _open_run_folder(run_dir: Path, resume: bool, overwrite: bool) -> bool:
    """Whether ``run_dir`` resumes its saved training state (``resume``); else it is made
    ready for a new run (:func:`prepare_run_dir`), and a folder with files but no saved
    state to resume is refused unless ``overwrite``."""
    from agents import resume as saved

    if resume and saved.has_state(run_dir):
        return True
    if resume and not overwrite and run_dir.is_dir() and any(run_dir.iterdir()):
        raise FileExistsError(
            f"run folder {run_dir} has no saved training state to resume "
            f"({saved.RESUME_DIR}/: saved every run.checkpoint_freq agent steps, so the run "
            f"stopped before its first); pass --overwrite to start it again")
    prepare_run_dir(run_dir, overwrite)
    return False


def _validation_envs(kwargs: dict[str, Any], run_cfg: dict[str, Any],
                     tasks: tuple[str, ...]) -> tuple[list[Any], Any]:
    """One validation env per task, and the scenario they draw: ``run.validation_scenario``
    (default: the training one), so that a run may train on a reweighted mixture and still
    be selected on the distribution it is judged on."""
    import gymnasium as gym

    scenario = run_cfg.get("validation_scenario", kwargs["scenario"])
    envs = [gym.make(TASK_ENV_IDS[task], **{**kwargs, "scenario": scenario}) for task in tasks]
    return envs, scenario


def _callbacks(run_cfg: dict[str, Any], n_envs: int, eval_envs: list[Any], val_seeds: Any,
               run_dir: Path, log: Any) -> tuple[Any, Any]:
    """Model selection on the validation seeds of each task's env, periodic checkpoints,
    the training episodes' safety log and, last, the saver of the training state (which
    knows the others: their state is saved with it); the list and the saver."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback

    from agents.callbacks import TrainingSafetyCallback, ValidationCostCallback
    from agents.resume import RESUME_DIR, TrainingStateCallback

    eval_freq = max(int(run_cfg.get("eval_freq", 10_000)) // n_envs, 1)
    callbacks = CallbackList([
        ValidationCostCallback(eval_envs, val_seeds, eval_freq=eval_freq,
                               log_path=run_dir / "eval", best_model_save_path=run_dir / "best",
                               asynchronous=bool(run_cfg.get("async_validation", True)),
                               selection=str(run_cfg.get("selection", "mean"))),
        CheckpointCallback(max(int(run_cfg.get("checkpoint_freq", 20_000)) // n_envs, 1),
                           str(run_dir / "checkpoints"), name_prefix="model"),
        TrainingSafetyCallback(run_dir / "training_episodes.csv"),
    ])
    saver = TrainingStateCallback(run_dir / RESUME_DIR,
                                  int(run_cfg.get("checkpoint_freq", 20_000)), log,
                                  list(callbacks.callbacks))
    callbacks.callbacks.append(saver)
    return callbacks, saver


def held_out_report(kwargs: dict[str, Any], model: Any, seeds: Any,
                    progress_bar: bool = False, env_id: str = ENV_ID) -> dict[str, Any]:
    """The trained model against the base alone on held-out test ``seeds`` and on the
    nominal case of the residual env ``env_id`` (the ``report.json`` entries of a run)."""
    from agents.compare import base_reference
    from agents.evaluation import evaluate_on_seeds, paired_comparison

    t0 = time.perf_counter()
    agent = evaluate_on_seeds(kwargs, model, seeds, progress=progress_bar, desc="agent",
                              env_id=env_id)
    base_kwargs, zero = base_reference(kwargs)
    base = evaluate_on_seeds(base_kwargs, zero, seeds, progress=progress_bar, desc="base",
                             env_id=env_id)
    nominal = {
        "agent": evaluate_on_seeds(kwargs, model, [0], scenario="nominal",
                                   env_id=env_id)["per_seed"][0],
        "base": evaluate_on_seeds(base_kwargs, zero, [0], scenario="nominal",
                                  env_id=env_id)["per_seed"][0],
    }
    return {"test_seeds": list(seeds), "agent": agent, "base": base, "nominal": nominal,
            "paired_cost": paired_comparison(agent["per_seed"], base["per_seed"]),
            "nominal_cost_diff": nominal["agent"]["cost"] - nominal["base"]["cost"],
            "eval_seconds": time.perf_counter() - t0}


def prepare_run_dir(run_dir: Path, overwrite: bool) -> Path:
    """Create ``run_dir``; refuse one that holds files unless ``overwrite`` (then empty it)."""
    import shutil

    if run_dir.exists() and not run_dir.is_dir():
        raise ValueError(f"run folder {run_dir} exists and is not a folder")
    if run_dir.is_dir() and any(run_dir.iterdir()):
        if not overwrite:
            raise FileExistsError(f"run folder {run_dir} already holds a run; choose another "
                                  f"--name or --out, or pass --overwrite to replace it")
        shutil.rmtree(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    return run_dir


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="affenv-train", description=__doc__.split("\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--algo", choices=["sac", "td3", "ppo", "crossq"], default="sac")
    p.add_argument("--hyperparams", default=None,
                   help="YAML file (default: agents/hyperparams/<algo>.yaml)")
    p.add_argument("--timesteps", type=int, default=None,
                   help="agent steps (default: the file's run.total_timesteps)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--seeds", type=_seeds, default=None,
                   help='several training seeds, e.g. "0-2": one run folder each '
                        '(<name>_seed<N>), run side by side on --backend/--workers; '
                        'overrides --seed')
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
    p.add_argument("--n-test", type=int, default=None,
                   help="held-out test seeds (1 to 20, agents.evaluation.TEST_SEEDS)")
    p.add_argument("--overwrite", action="store_true",
                   help="replace an existing run folder of the same name")
    p.add_argument("--n-envs", type=int, default=None,
                   help="parallel training envs in one vectorised residual env (one batched "
                        "world and base); train_freq and gradient_steps are rescaled to the "
                        "same updates per agent step (default: the file's run.n_envs)")
    p.add_argument("--update-ratio", type=float, default=None,
                   help="gradient updates per agent step (collected transition); default: "
                        "the file's gradient_steps / train_freq (TD3: 1). With --n-envs 4, "
                        "0.5 gives train_freq 1 and gradient_steps 2")
    p.add_argument("--verbose", type=int, default=0)
    ex.add_arguments(p)
    return p


def _seeds(text: str) -> list[int]:
    from baselines.evaluate import parse_seeds

    return parse_seeds(text)


def run_names(args: argparse.Namespace) -> list[tuple[int, str]]:
    """``(seed, run folder name)`` of each run of ``--seeds``."""
    stem = args.name or f"{args.algo}_{'scratch' if args.no_base else 'residual'}"
    return [(seed, f"{stem}_seed{seed}") for seed in args.seeds]


def summary_line(report: dict[str, Any]) -> str:
    """One line on a finished run: steps, speed and (with the final evaluation) the test
    cost against the base."""
    line = (f"{report['name']}: {report['total_timesteps']} steps in "
            f"{report['train_seconds']:.0f} s ({report['agent_steps_per_second']:.0f} steps/s)")
    for task, part in report.get("tasks", {"": report}).items():
        if "paired_cost" in part:
            pc = part["paired_cost"]
            line += (f"; {task + ' ' if task else ''}test cost agent "
                     f"{part['agent']['summary']['cost']:.3f} vs base "
                     f"{part['base']['summary']['cost']:.3f}, paired diff "
                     f"{pc['mean_diff']:+.3f} ± {pc['ci95']:.3f}, win rate {pc['win_rate']:.2f}")
    return line


def main_seeds(parser: argparse.ArgumentParser, args: argparse.Namespace,
               hp: dict[str, Any]) -> int:
    """``--seeds``: one training run per seed, each in its own run folder, as jobs of one
    sweep; ``--resume`` keeps the finished runs and continues the others from their saved
    training state."""
    execution = ex.from_args(parser, args, progress=not args.no_progress)
    out = Path(args.out)
    names = run_names(args)
    if not (args.overwrite or args.resume):
        for _, name in names:
            folder = out / name
            if folder.is_dir() and any(folder.iterdir()):
                parser.error(f"run folder {folder} already holds a run; choose another --name "
                             f"or --out, pass --overwrite to replace it, or --resume to "
                             f"finish an interrupted --seeds run")
    # absolute: a Ray worker need not start in this folder
    common = dict(algo=args.algo, out=str(out.resolve()), hyperparams=hp,
                  total_timesteps=args.timesteps, env_kwargs=args.env_kwargs,
                  no_base=args.no_base, tensorboard=args.tensorboard, progress_bar=False,
                  final_eval=not args.no_final_eval, n_test=args.n_test, overwrite=True,
                  resume=args.resume, verbose=args.verbose)
    jobs = [ex.Job(name, train, {**common, "seed": seed, "name": name})
            for seed, name in names]
    stem = names[0][1].rsplit("_seed", 1)[0]
    store = out / f".{stem}.jobs"
    try:
        reports = ex.run_jobs(jobs, execution, store=store, desc="affenv-train")
    except (ex.SweepError, KeyboardInterrupt) as err:
        for report in getattr(err, "results", {}).values():
            print(summary_line(report))
        return ex.report_stopped("affenv-train", err, store, kept="runs")
    ex.clear_store(store)
    for report in reports.values():
        print(summary_line(report))
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from agents.evaluation import TEST_SEEDS

    if args.n_test is not None:  # train() checks it too; here before any folder or worker
        try:
            check_range("--n-test", args.n_test, 1, len(TEST_SEEDS), integer=True,
                        why=" (the held-out test seeds)")
        except ValueError as err:
            parser.error(str(err))
    if args.timesteps is not None:
        try:
            check_range("--timesteps", args.timesteps, 1, integer=True,
                        why=" (agent steps to train)")
        except ValueError as err:
            parser.error(str(err))
    if not isinstance(args.env_kwargs, dict):
        parser.error(f"--env-kwargs must be a JSON object, got {args.env_kwargs!r}")
    if args.seeds is None:
        for flag in ("backend", "workers", "address"):
            if getattr(args, flag) is not None:
                parser.error(f"--{flag} runs several trainings side by side: give --seeds")
    try:
        hp = load_hyperparams(args.algo, args.hyperparams)
        if args.n_envs is not None:
            check_range("--n-envs", args.n_envs, 1, 64, integer=True,
                        why=" (parallel training envs)")
        if args.n_envs is not None or args.update_ratio is not None:
            hp = per_env_schedule(hp, int(hp.get("run", {}).get("n_envs", 1))
                                  if args.n_envs is None else args.n_envs, args.update_ratio)
        # here too, not only in train(): a --seeds run would fail in its workers
        check_env_kwargs(run_env_kwargs(hp, args.env_kwargs, args.no_base))
        if args.seeds is not None:
            return main_seeds(parser, args, hp)
        report = train(args.algo, seed=args.seed, out=args.out, name=args.name, hyperparams=hp,
                       total_timesteps=args.timesteps, env_kwargs=args.env_kwargs,
                       no_base=args.no_base, tensorboard=args.tensorboard,
                       progress_bar=not args.no_progress, final_eval=not args.no_final_eval,
                       n_test=args.n_test, overwrite=args.overwrite, resume=args.resume,
                       verbose=args.verbose)
    except (FileExistsError, FileNotFoundError, ValueError) as err:
        parser.error(str(err))
    print(summary_line(report))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
