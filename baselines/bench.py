"""``affenv-bench``: speed of the environments and controllers against a peer and a floor.

Each case runs in its own subprocess (so its peak resident memory is its own), warms up,
then times ``--repeats`` repeats and reports the median. Cases:

=================  =====================================================================
``reacher``        Gymnasium's MuJoCo ``Reacher-v5`` through ``gym.make``, random actions
                   (the peer; needs the ``bench`` extra: ``pip install -e ".[bench]"``).
``pymunk_floor``   a bare pymunk loop of the same arm in wall contact: step, read the
                   joint state, write torques, nothing else (the floor).
``armwall``        ``affenv/ArmWall-v0`` through ``gym.make``, random actions.
``paired``         ArmWall-v0 and Reacher-v5 alternating repeat by repeat in one process
                   (order swapped every pair), so that a steady drift of the machine's
                   speed cancels out of the ratio.
``closed_loop``    one environment, each controller's ``predict`` plus ``step``.
``batched``        64 environments with a batched AFFTCFIC: gymnasium's ``sync`` and
                   ``async`` vector envs, affenv's ``native`` vector env (one process, and
                   ``native_workers``: 2 processes synchronised every step) and
                   ``two_processes`` (2 processes, each 32 envs and its own controller).
``residual``       the residual environment, agent steps per second (random actions).
``table``          the rows of issue 12's table, each timed in alternation with Reacher-v5
                   in one process and reported as a ratio to it (as ``paired``): ArmWall-v0
                   with random actions, AFFTCFIC in closed loop, the residual env with
                   AFFTCFIC inside (zero action, physics steps), 64 envs of the native
                   vector env with the batched AFFTCFIC.
``first_call``     the compile cost of the compiled laws: a newcomer's first AFFTCFIC
                   ``predict`` with an empty numba cache, and with the cache filled.
=================  =====================================================================

Speeds: env steps per second (``steps_per_s``) and, for closed loops, simulated seconds
per wall-clock second (``realtime_factor``). Ratios against Reacher-v5 and the floor are
computed from medians measured in the same run. Each case records the machine's load average
(``os.getloadavg``) before and after it (``load``), since a shared machine moves every figure.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from affenv.util.reporting import provenance

CASES = ("reacher", "pymunk_floor", "armwall", "paired", "closed_loop", "batched", "residual",
         "table", "first_call", "batch_world")
CLOSED_LOOP_CONTROLLERS = ("PD", "AFIC", "AFFTCFIC", "Oracle")


def _median_rate(run: Callable[[], float], repeats: int) -> tuple[float, list[float]]:
    run()  # warm-up
    rates = [run() for _ in range(repeats)]
    return statistics.median(rates), rates


def _random_env_runner(env_id: str, steps: int, **kwargs: Any) -> Callable[[], float]:
    """A function that runs ``steps`` random-action steps of ``env_id`` and returns steps/s."""
    import gymnasium as gym

    import affenv  # noqa: F401

    env = gym.make(env_id, **kwargs)
    env.reset(seed=0)
    env.action_space.seed(0)
    actions = [env.action_space.sample() for _ in range(steps)]
    if env_id.startswith("affenv"):
        actions = [np.asarray(a * 0.02, dtype=np.float32) for a in actions]  # +-20 N

    def run() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for a in actions:
            _, _, terminated, truncated, _ = env.step(a)
            if terminated or truncated:
                env.reset()
        return steps / (time.perf_counter() - t0)

    return run


def _random_env_rate(env_id: str, steps: int, repeats: int, **kwargs: Any) -> dict[str, Any]:
    median, rates = _median_rate(_random_env_runner(env_id, steps, **kwargs), repeats)
    return {"steps_per_s": median, "repeats": rates}


def case_reacher(steps: int, repeats: int) -> dict[str, Any]:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"skipped": "mujoco not installed: pip install -e '.[bench]'"}
    return _random_env_rate("Reacher-v5", steps, repeats)


def case_pymunk_floor(steps: int, repeats: int) -> dict[str, Any]:
    """The paper's arm (1 m, 1 kg links) pressed against a rigid wall, in bare pymunk.

    The tip starts touching the wall at (0.8, 0.7) m; constant joint torques hold it there
    (gravity compensation plus ``J^T (20, 0)`` N, into the wall).
    """
    import pymunk

    from affenv.sim.model import ArmParameters, inverse_kinematics, jacobian, joint_gravity

    params = ArmParameters()
    radius, wall_x = 0.02, 0.82
    q = inverse_kinematics((wall_x - radius, 0.7), params, elbow_sign=-1)
    torque = joint_gravity(q, params) + jacobian(q, params).T @ np.array([20.0, 0.0])
    tau1, tau2 = float(torque[0]), float(torque[1])
    space = pymunk.Space()
    space.gravity = (0.0, -params.gravity)
    space.collision_slop = 1e-4
    link1 = pymunk.Body(1.0, 0.25)
    link1.center_of_gravity = (0.5, 0.0)
    link2 = pymunk.Body(1.0, 0.25)
    link2.center_of_gravity = (0.5, 0.0)
    q1, q2 = float(q[0]), float(q[1])
    link1.angle = q1
    link2.position = (np.cos(q1), np.sin(q1))
    link2.angle = q1 + q2
    tip = pymunk.Circle(link2, radius, offset=(1.0, 0.0))
    wall = pymunk.Segment(space.static_body, (wall_x, -5), (wall_x, 5), 0.0)
    space.add(link1, link2, tip, wall)
    for joint in (pymunk.PivotJoint(space.static_body, link1, (0, 0), (0, 0)),
                  pymunk.PivotJoint(link1, link2, (1.0, 0), (0, 0))):
        joint.error_bias = 0.0
        space.add(joint)

    def run() -> float:
        t0 = time.perf_counter()
        for _ in range(steps):
            a1 = link1.angle
            _state = (a1, link2.angle - a1, link1.angular_velocity, link2.angular_velocity)
            link1.torque = tau1 - tau2
            link2.torque = tau2
            space.step(1e-3)
        return steps / (time.perf_counter() - t0)

    median, rates = _median_rate(run, repeats)
    tip_x = link2.local_to_world((1.0, 0.0)).x
    return {"steps_per_s": median, "repeats": rates,
            "in_contact": bool(tip_x + radius >= wall_x - 1e-3)}


def case_batch_world(steps: int, repeats: int, n_envs: int = 64) -> dict[str, Any]:
    """``n_envs`` arms on compliant walls: one :class:`affenv.sim.batch_world.BatchArmWorld`
    against one :class:`affenv.sim.world.ArmWorld` per arm (the peer), timed alternately repeat
    by repeat, the same torques (gravity compensation plus ``J^T (20, 0)`` N into the wall,
    computed once) and the tip state from the joint state at every step, as an env does;
    arm-steps per second."""
    from affenv.sim.batch_world import BatchArmWorld
    from affenv.sim.model import (
        ArmParameters,
        inverse_kinematics,
        jacobian,
        joint_gravity,
        kinematics_scalar,
    )
    from affenv.sim.world import ArmWorld, WallParameters

    params = ArmParameters()
    l1, l2 = params.link_lengths
    wall = WallParameters(model="compliant", position=0.8)
    q = inverse_kinematics((0.79, 0.7), params, elbow_sign=-1)
    torque = joint_gravity(q, params) + jacobian(q, params).T @ np.array([20.0, 0.0])
    torques = np.tile(torque, (n_envs, 1))
    start = (float(q[0]), float(q[1])), (0.0, 0.0)
    singles = [ArmWorld(params, wall, 1e-3) for _ in range(n_envs)]
    batch = BatchArmWorld([params] * n_envs, [wall] * n_envs, 1e-3)

    def run_singles() -> float:
        for w in singles:
            w.set_joint_state(*start)
        t0 = time.perf_counter()
        for _ in range(steps):
            for w in singles:
                q1, q2, dq1, dq2 = w.joint_state()
                tip = kinematics_scalar(q1, q2, dq1, dq2, l1, l2)[:4]
                w.step(float(torque[0]), float(torque[1]), None, tip)
        return n_envs * steps / (time.perf_counter() - t0)

    def run_batch() -> float:
        for i in range(n_envs):
            batch.set_arm(i, params, wall, *start)
        t0 = time.perf_counter()
        for _ in range(steps):
            state = batch.joint_state()
            q1, q12 = state[:, 0], state[:, 0] + state[:, 1]
            c1, s1, c12, s12 = np.cos(q1), np.sin(q1), np.cos(q12), np.sin(q12)
            w1, w12 = state[:, 2], state[:, 2] + state[:, 3]
            tip = np.stack([l1 * c1 + l2 * c12, l1 * s1 + l2 * s12,
                            -l1 * s1 * w1 - l2 * s12 * w12, l1 * c1 * w1 + l2 * c12 * w12],
                           axis=1)
            batch.step(torques, tip)
        return n_envs * steps / (time.perf_counter() - t0)

    run_singles(), run_batch()  # warm-up
    pairs = [(run_singles(), run_batch()) for _ in range(repeats)]
    ratios = [b / a for a, b in pairs]
    return {"n_arms": n_envs, "steps": steps,
            "separate_arm_steps_per_s": statistics.median(a for a, _ in pairs),
            "batch_arm_steps_per_s": statistics.median(b for _, b in pairs),
            "batch_vs_separate_median": statistics.median(ratios), "ratios": ratios,
            "in_contact": int(batch.in_contact.sum())}


def case_armwall(steps: int, repeats: int) -> dict[str, Any]:
    return _random_env_rate("affenv/ArmWall-v0", steps, repeats)


def case_paired(steps: int, repeats: int) -> dict[str, Any]:
    """ArmWall-v0 and Reacher-v5 timed alternately in one process, repeat by repeat.

    The VM's speed drifts by tens of percent within minutes; a ratio of two cases timed a
    minute apart inherits that drift. Here each ArmWall repeat is divided by the Reacher
    repeat next to it, the order alternating from pair to pair (Reacher first, then ArmWall
    first) so that a steady drift does not favour either, and the median of those ratios is
    reported.
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"skipped": "mujoco not installed: pip install -e '.[bench]'"}
    runners = {env_id: _random_env_runner(env_id, steps)
               for env_id in ("Reacher-v5", "affenv/ArmWall-v0")}
    for run in runners.values():
        run()  # warm-up
    pairs = []
    for k in range(repeats):
        if k % 2 == 0:
            reacher = runners["Reacher-v5"]()
            armwall = runners["affenv/ArmWall-v0"]()
        else:
            armwall = runners["affenv/ArmWall-v0"]()
            reacher = runners["Reacher-v5"]()
        pairs.append((reacher, armwall))
    ratios = [armwall / reacher for reacher, armwall in pairs]
    return {"ratio_median": statistics.median(ratios), "ratios": ratios,
            "reacher_steps_per_s": [r for r, _ in pairs],
            "armwall_steps_per_s": [a for _, a in pairs]}


def closed_loop_runner(controller_name: str, steps: int) -> Callable[[], float]:
    """A function that runs ``steps`` closed-loop steps of one baseline on
    ``affenv/ArmWall-v0`` (``predict`` plus ``step``, from a reset) and returns simulated
    seconds per wall second."""
    import gymnasium as gym

    import affenv  # noqa: F401
    from baselines import CONTROLLERS

    env = gym.make("affenv/ArmWall-v0")
    controller = CONTROLLERS[controller_name].from_env(env)

    def run() -> float:
        obs, _ = env.reset(seed=0)
        controller.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            action, _ = controller.predict(obs)
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                obs, _ = env.reset()
                controller.reset()
        return steps * env.unwrapped.dt / (time.perf_counter() - t0)

    return run


def case_closed_loop(steps: int, repeats: int, controller: str | None = None
                     ) -> dict[str, Any]:
    """Each controller's closed loop; with ``controller``, that one only (the parent runs one
    subprocess per controller, so that each peak memory is its own)."""
    out: dict[str, Any] = {}
    for name in (controller,) if controller else CLOSED_LOOP_CONTROLLERS:
        run = closed_loop_runner(name, steps)
        median, rates = _median_rate(run, repeats)
        out[name] = {"realtime_factor": median, "repeats": rates}
    return out


def _batched_controller(envs: Any) -> Any:
    """The batched AFFTCFIC with the period and force bound of the vector env ``envs``."""
    from baselines import AFFTCFIC

    return AFFTCFIC.from_env(envs)


def _vector_loop(envs: Any, controller: Any, steps: int) -> float:
    """``steps`` batched predict + vector step from a reset; returns wall seconds."""
    obs, _ = envs.reset(seed=0)
    controller.reset()
    t0 = time.perf_counter()
    for _ in range(steps):
        action, _ = controller.predict(obs)
        obs, *_ = envs.step(action)
    return time.perf_counter() - t0


def _make_vector(n_envs: int, mode: str) -> Any:
    import gymnasium as gym

    import affenv  # noqa: F401

    if mode in ("sync", "async"):  # gymnasium's own vector envs
        return gym.make_vec("affenv/ArmWall-v0", num_envs=n_envs, vectorization_mode=mode)
    workers = 2 if mode == "native_workers" else 1
    return gym.make_vec("affenv/ArmWall-v0", num_envs=n_envs, num_workers=workers)


def _process_worker(conn: Any, n_envs: int, steps: int) -> None:
    """A process with its own native vector env and batched controller: one loop per 'go'."""
    envs = _make_vector(n_envs, "native")
    controller = _batched_controller(envs)
    while conn.recv() == "go":
        conn.send(_vector_loop(envs, controller, steps))
    envs.close()


#: the batched case's modes: gymnasium's two vector envs, the native one in one process and
#: with one worker process per step, and two independent processes (each half the envs and
#: its own controller, as a sweep over seeds would split its episodes)
BATCHED_MODES = ("sync", "async", "native", "native_workers", "two_processes")


def case_batched(steps: int, repeats: int, n_envs: int = 64, workers: int = 2
                 ) -> dict[str, Any]:
    """Batched AFFTCFIC on ``n_envs`` environments, aggregate simulated s per wall s.

    ``sync`` / ``async``: gymnasium's ``SyncVectorEnv`` / ``AsyncVectorEnv`` (one subprocess
    per environment), the controller in the main process. ``native``: affenv's
    :class:`~affenv.envs.vector.ArmVectorEnv` (``gym.make_vec``'s default for the ID), one
    process. ``native_workers``: the same with ``num_workers=2`` (this process steps half the
    envs while a worker steps the other half, synchronised every step). ``two_processes``:
    ``workers`` processes, each a native vector env of ``n_envs / workers`` with its own
    batched controller, started together; wall time from the start signal to the last end.
    """
    import multiprocessing as mp

    out: dict[str, Any] = {"n_envs": n_envs}
    for mode in BATCHED_MODES[:4]:
        envs = _make_vector(n_envs, mode)
        controller = _batched_controller(envs)
        # simulated seconds per repeat: the controller's period is the env step
        sim_seconds = steps * n_envs * controller.dt

        def run(envs=envs, controller=controller, sim_seconds=sim_seconds) -> float:
            return sim_seconds / _vector_loop(envs, controller, steps)

        median, rates = _median_rate(run, repeats)
        envs.close()
        out[mode] = {"realtime_factor": median, "repeats": rates}

    if n_envs % workers == 0:
        ctx = mp.get_context("spawn")
        pipes, procs = [], []
        for _ in range(workers):
            parent, child = ctx.Pipe()
            proc = ctx.Process(target=_process_worker, args=(child, n_envs // workers, steps))
            proc.start()
            pipes.append(parent)
            procs.append(proc)

        def run_workers() -> float:
            t0 = time.perf_counter()
            for p in pipes:
                p.send("go")
            for p in pipes:
                p.recv()
            return sim_seconds / (time.perf_counter() - t0)

        median, rates = _median_rate(run_workers, repeats)
        for p in pipes:
            p.send("stop")
        for proc in procs:
            proc.join()
        out["two_processes"] = {"realtime_factor": median, "repeats": rates,
                                "workers": workers, "envs_per_worker": n_envs // workers}
    return out


def case_residual(steps: int, repeats: int) -> dict[str, Any]:
    return _random_env_rate("affenv/ArmWallResidual-v0", steps, repeats) | {
        "note": "agent steps per second, base controller inside"}


def _closed_loop_steps_runner(steps: int) -> Callable[[], float]:
    """AFFTCFIC in closed loop on ArmWall-v0 (``gym.make``): env steps per second."""
    run = closed_loop_runner("AFFTCFIC", steps)
    import gymnasium as gym

    import affenv  # noqa: F401

    dt = gym.make("affenv/ArmWall-v0").unwrapped.dt
    return lambda: run() / dt


def _residual_physics_runner(physics_steps: int) -> Callable[[], float]:
    """The residual env (AFFTCFIC inside, ``gym.make``) with the zero action: physics steps
    (base-controller calls) per second."""
    import gymnasium as gym

    import affenv  # noqa: F401

    env = gym.make("affenv/ArmWallResidual-v0")
    n_inner = env.unwrapped.n_inner
    agent_steps = max(1, physics_steps // n_inner)
    zero = np.zeros(env.action_space.shape, dtype=np.float32)

    def run() -> float:
        env.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(agent_steps):
            _, _, terminated, truncated, _ = env.step(zero)
            if terminated or truncated:
                env.reset()
        return agent_steps * n_inner / (time.perf_counter() - t0)

    return run


def _residual_vector_runner(physics_steps: int, n_envs: int = 16) -> Callable[[], float]:
    """The vectorised residual env (``gym.make_vec``, ``n_envs`` residual envs, one batched
    world and AFFTCFIC) with the zero action: physics steps per second over all envs."""
    import gymnasium as gym

    import affenv  # noqa: F401

    envs = gym.make_vec("affenv/ArmWallResidual-v0", num_envs=n_envs)
    n_inner = envs.unwrapped.envs[0].n_inner
    agent_steps = max(1, physics_steps // (n_inner * n_envs))
    zero = np.zeros(envs.action_space.shape, dtype=np.float32)

    def run() -> float:
        envs.reset(seed=0)
        t0 = time.perf_counter()
        for _ in range(agent_steps):
            envs.step(zero)  # next-step autoreset: a 10 s episode ends in 500 steps anyway
        return agent_steps * n_inner * n_envs / (time.perf_counter() - t0)

    return run


def _native_batched_runner(vector_steps: int, n_envs: int) -> Callable[[], float]:
    """``n_envs`` envs of the native vector env with the batched AFFTCFIC: env steps per
    second (aggregate)."""
    envs = _make_vector(n_envs, "native")
    controller = _batched_controller(envs)
    return lambda: vector_steps * n_envs / _vector_loop(envs, controller, vector_steps)


#: issue 12's table: row name -> what is counted
TABLE_ROWS = {
    "armwall": "ArmWall-v0, random actions, gym.make: env steps/s",
    "afftcfic_closed_loop": "AFFTCFIC in closed loop: env steps/s",
    "residual_physics": "residual env (AFFTCFIC inside, zero action): physics steps/s",
    "native_batched": "64 envs, native vector env, batched AFFTCFIC, one process: env steps/s",
    "residual_vector_physics": "16 residual envs, vectorised residual env (one batched world "
                               "and AFFTCFIC), zero action: physics steps/s",
}
#: its targets, as ratios to Reacher-v5 steps/s (issue 24: 10x for the batched AFFTCFIC on
#: 64 envs, 4x for the vectorised residual env with 16; the others from earlier rounds)
TABLE_TARGETS = {"armwall": 2.0, "afftcfic_closed_loop": 0.9, "residual_physics": 0.75,
                 "native_batched": 10.0, "residual_vector_physics": 4.0}


def case_table(steps: int, repeats: int, n_envs: int = 64, batched_steps: int = 1000
               ) -> dict[str, Any]:
    """Every row of :data:`TABLE_ROWS` as a ratio to Reacher-v5, timed as ``paired`` does.

    For each repeat and each row, one Reacher-v5 repeat and one repeat of the row run back to
    back (the order swapped every other pair), and the row's ratio is the median of its
    per-pair ratios; the rows take turns, so all of them see the same stretch of the
    machine's speed. ``steps`` env steps per repeat (physics steps for the residual env),
    ``batched_steps`` vector steps of ``n_envs`` envs for the batched row.
    """
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"skipped": "mujoco not installed: pip install -e '.[bench]'"}
    reacher = _random_env_runner("Reacher-v5", steps)
    runners = {"armwall": _random_env_runner("affenv/ArmWall-v0", steps),
               "afftcfic_closed_loop": _closed_loop_steps_runner(steps),
               "residual_physics": _residual_physics_runner(steps),
               "native_batched": _native_batched_runner(batched_steps, n_envs),
               "residual_vector_physics": _residual_vector_runner(4 * steps)}
    reacher()
    for run in runners.values():
        run()  # warm-up (and the compiled laws' first call)
    pairs: dict[str, list[tuple[float, float]]] = {row: [] for row in runners}
    k = 0
    for _ in range(repeats):
        for row, run in runners.items():
            if k % 2 == 0:
                r = reacher()
                w = run()
            else:
                w = run()
                r = reacher()
            pairs[row].append((r, w))
            k += 1
    out: dict[str, Any] = {"n_envs": n_envs, "rows": {}}
    for row, values in pairs.items():
        ratios = [w / r for r, w in values]
        out["rows"][row] = {
            "what": TABLE_ROWS[row], "ratio_median": statistics.median(ratios),
            "ratios": ratios, "steps_per_s": statistics.median(w for _, w in values),
            "reacher_steps_per_s": [r for r, _ in values],
            "steps_per_s_repeats": [w for _, w in values],
            "target": TABLE_TARGETS[row]}
    out["reacher_steps_per_s_median"] = statistics.median(
        r for values in pairs.values() for r, _ in values)
    return out


_FIRST_CALL = """
import time
t0 = time.perf_counter()
import numpy as np
from baselines import AFFTCFIC, laws
t1 = time.perf_counter()
controller = AFFTCFIC()
obs = np.full(22, 0.5, dtype=np.float32)
controller.predict(obs)
t2 = time.perf_counter()
controller.predict(obs)
t3 = time.perf_counter()
kernels = laws.compiled()
hits = sum(sum(f.stats.cache_hits.values())
           for f in (kernels.afftcfic,))
print(t1 - t0, t2 - t1, t3 - t2, hits)
"""


def case_first_call(steps: int, repeats: int) -> dict[str, Any]:
    """The first ``predict`` of AFFTCFIC in a fresh interpreter, with an empty numba cache
    (a newcomer's very first run: compilation) and then with the cache it left (every later
    run: loading), ``repeats`` times each, in a temporary ``NUMBA_CACHE_DIR``."""
    import tempfile

    out: dict[str, Any] = {"cold_s": [], "warm_s": [], "import_s": [], "second_call_us": []}
    for _ in range(repeats):
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            for key in ("cold_s", "warm_s"):
                proc = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env,
                                      capture_output=True, text=True, check=True)
                imp, first, second, hits = proc.stdout.split()
                out[key].append(float(first))
                if key == "warm_s":
                    out["import_s"].append(float(imp))
                    out["second_call_us"].append(float(second) * 1e6)
                    out["warm_cache_hits"] = int(hits)
    for key in ("cold_s", "warm_s", "import_s", "second_call_us"):
        out[key + "_median"] = statistics.median(out[key])
    return out


_CASE_FUNCS = {
    "reacher": case_reacher,
    "pymunk_floor": case_pymunk_floor,
    "armwall": case_armwall,
    "paired": case_paired,
    "closed_loop": case_closed_loop,
    "batched": case_batched,
    "residual": case_residual,
    "table": case_table,
    "first_call": case_first_call,
    "batch_world": case_batch_world,
}


def run_case_in_subprocess(case: str, steps: int, repeats: int, n_envs: int = 64,
                           batched_steps: int = 1000) -> dict[str, Any]:
    """Run one case in a fresh interpreter; adds its peak resident memory in MiB and the load
    average before and after it.

    The peak is that of the case's own process (``ru_maxrss``); for ``batched`` the worker
    processes of the async modes are reported separately as ``children_peak_rss_mib``.
    ``closed_loop`` runs one interpreter per controller (``peak_rss_mib`` then per
    controller).
    """
    if case == "closed_loop":
        out: dict[str, Any] = {"load": {"before": os.getloadavg()}}
        for name in CLOSED_LOOP_CONTROLLERS:
            result = _run_child(case, steps, repeats, n_envs, batched_steps, name)
            out[name] = result.get(name, result) | {"peak_rss_mib": result.get("peak_rss_mib")}
        out["load"]["after"] = os.getloadavg()
        return out
    before = os.getloadavg()
    result = _run_child(case, steps, repeats, n_envs, batched_steps)
    result["load"] = {"before": before, "after": os.getloadavg()}
    return result


def _run_child(case: str, steps: int, repeats: int, n_envs: int, batched_steps: int,
               controller: str | None = None) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "baselines.bench", "--case", case, "--steps", str(steps),
           "--repeats", str(repeats), "--n-envs", str(n_envs),
           "--batched-steps", str(batched_steps)]
    if controller:
        cmd += ["--controller", controller]
    env = dict(os.environ, OMP_NUM_THREADS="1", SDL_VIDEODRIVER="dummy")
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "platform": platform.platform()}


def summarise(results: dict[str, Any]) -> dict[str, Any]:
    """Ratios against the peer and the floor, and the issue's targets."""
    def rate(case: str) -> float | None:
        r = results.get(case, {})
        return r.get("steps_per_s")

    armwall, reacher, floor = rate("armwall"), rate("reacher"), rate("pymunk_floor")
    s: dict[str, Any] = {}
    if armwall and reacher:
        s["armwall_vs_reacher"] = armwall / reacher
    paired = results.get("paired", {}).get("ratio_median")
    if paired:
        s["armwall_vs_reacher_paired"] = paired
    if paired or (armwall and reacher):
        # The paired ratio (alternating repeats in one process) is the one drift biases least.
        s["target_armwall_2x_reacher"] = (paired or armwall / reacher) >= 2.0
    if armwall and floor:
        s["armwall_vs_floor"] = armwall / floor
    cl = results.get("closed_loop", {})
    if "AFFTCFIC" in cl:
        s["target_afftcfic_20x_realtime"] = cl["AFFTCFIC"]["realtime_factor"] >= 20.0
    if "PD" in cl:
        s["target_pd_40x_realtime"] = cl["PD"]["realtime_factor"] >= 40.0
    for name, v in cl.items():
        if isinstance(v, dict) and "realtime_factor" in v and floor:
            # one closed-loop step against one bare pymunk step
            s[f"closed_loop_{name}_vs_floor"] = v["realtime_factor"] * 1e3 / floor
    table = results.get("table", {}).get("rows", {})
    for row, v in table.items():  # issue 12's targets, ratios to Reacher-v5
        s[f"table_{row}_vs_reacher"] = v["ratio_median"]
        s[f"target_table_{row}"] = v["ratio_median"] >= v["target"]
    bw = results.get("batch_world", {})
    if "batch_vs_separate_median" in bw:
        s["batch_world_vs_separate_worlds"] = bw["batch_vs_separate_median"]
    b = results.get("batched", {})
    if "native" in b:
        native = b["native"]["realtime_factor"]
        sync = b["sync"]["realtime_factor"]
        s["batched_native_vs_sync"] = native / sync
        # The one-core target, met (or not) by the native vector env; gymnasium's sync too.
        s["target_batched_50x_realtime_native"] = native >= 50.0
        s["batched_50x_realtime_gymnasium_sync"] = sync >= 50.0
        # The two-core target: per-step-synchronised modes, and independent processes.
        s["async_faster_than_sync"] = b["async"]["realtime_factor"] > sync
        s["native_workers_faster_than_native"] = b["native_workers"]["realtime_factor"] > native
        if "two_processes" in b:
            s["two_processes_faster_than_native"] = b["two_processes"]["realtime_factor"] > native
    return s


def format_table(results: dict[str, Any]) -> str:
    rows = ["| case | speed (median) | peak RSS (MiB) |", "|---|---|---|"]
    for case, r in results.items():
        if not isinstance(r, dict):
            continue
        mem = r.get("peak_rss_mib")
        mem_s = f"{mem:.0f}" if mem else "-"
        if "skipped" in r or "error" in r:
            rows.append(f"| {case} | {r.get('skipped') or r.get('error')} | {mem_s} |")
        elif "ratio_median" in r:
            rows.append(f"| {case}: ArmWall-v0 / Reacher-v5, alternating repeats | "
                        f"{r['ratio_median']:.2f} (median of {len(r['ratios'])} pairs) | "
                        f"{mem_s} |")
        elif "steps_per_s" in r:
            rows.append(f"| {case} | {r['steps_per_s']:,.0f} env steps/s | {mem_s} |")
        elif "rows" in r:
            for v in r["rows"].values():
                rows.append(f"| {case}: {v['what']} | {v['ratio_median']:.2f} x Reacher-v5 "
                            f"(target {v['target']}; {v['steps_per_s']:,.0f}/s) | {mem_s} |")
        elif "batch_vs_separate_median" in r:
            rows.append(f"| {case}: {r['n_arms']} arms on compliant walls, one space / one "
                        f"ArmWorld each, alternating repeats | "
                        f"{r['batch_vs_separate_median']:.1f}x ("
                        f"{r['batch_arm_steps_per_s']:,.0f} / "
                        f"{r['separate_arm_steps_per_s']:,.0f} arm-steps/s) | {mem_s} |")
        elif "cold_s_median" in r:
            rows.append(f"| {case}: first AFFTCFIC predict, empty numba cache / cached | "
                        f"{r['cold_s_median']:.2f} s / {r['warm_s_median']:.3f} s | {mem_s} |")
        else:
            for sub, v in r.items():
                if isinstance(v, dict) and "realtime_factor" in v:
                    sub_mem = v.get("peak_rss_mib")
                    rows.append(f"| {case}: {sub} | {v['realtime_factor']:,.1f}x real time "
                                f"| {f'{sub_mem:.0f}' if sub_mem else mem_s} |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="affenv-bench", description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--steps", type=int, default=10_000,
                        help="steps per timed repeat (closed loops: 10 s at dt = 1e-3)")
    parser.add_argument("--repeats", type=int, default=5, help="timed repeats per case")
    parser.add_argument("--n-envs", type=int, default=64,
                        help="environments of the batched case (default 64)")
    parser.add_argument("--batched-steps", type=int, default=1000,
                        help="vector steps per timed repeat of the batched case (default 1000: "
                             "64 simulated s with 64 envs)")
    parser.add_argument("--json", type=Path, default=None, help="also write results here")
    parser.add_argument("--case", choices=CASES, help=argparse.SUPPRESS)
    parser.add_argument("--controller", choices=CLOSED_LOOP_CONTROLLERS, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.steps < 1 or args.repeats < 1 or args.batched_steps < 1 or args.n_envs < 2:
        parser.error("--steps, --batched-steps and --repeats must be >= 1, --n-envs >= 2")
    if args.case:  # child process: one case, JSON on the last line
        func = _CASE_FUNCS[args.case]
        if args.case in ("batched", "batch_world"):
            result = func(args.steps, args.repeats, n_envs=args.n_envs)
        elif args.case == "table":
            result = func(args.steps, args.repeats, n_envs=args.n_envs,
                          batched_steps=args.batched_steps)
        elif args.case == "closed_loop":
            result = func(args.steps, args.repeats, controller=args.controller)
        else:
            result = func(args.steps, args.repeats)
        result["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        if args.case == "batched":  # the async workers' largest peak
            result["children_peak_rss_mib"] = children
        print(json.dumps(result))
        return 0
    results = {}
    for case in args.cases:
        print(f"running {case} ...", file=sys.stderr, flush=True)
        steps = args.batched_steps if case == "batched" else args.steps
        results[case] = run_case_in_subprocess(case, steps, args.repeats, args.n_envs,
                                               args.batched_steps)
    report = {"made_by": provenance(), "machine": _machine(), "steps": args.steps,
              "batched_steps": args.batched_steps,
              "repeats": args.repeats, "n_envs": args.n_envs,
              "results": results, "summary": summarise(results)}
    print(format_table(results))
    print(json.dumps(report["summary"], indent=2))
    if args.json:
        args.json.write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
