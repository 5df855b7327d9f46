"""Round 3 (issue 35): a probe of a force shield on round 3's agents, on validation seeds.

    python studies/round3_shield_probe.py > docs/residual_round3/shield_probe.log

A shielded agent acts as the agent until the first agent step of an episode whose force
reading |tau_e| (the observation's, N) exceeds a limit, and from then to the episode's end
takes its zero action: the constant gains it is centred on (``ConstantGains-v2``), which do
not bounce on the stiff, delayed walls where round 3's agents lose most. The probe scores
step 10's two first seeds with no shield and with limits of 150, 250 and 350 N (below the
observation's 400 N clip) on validation seeds 20000-20049 of the wall's ``hard`` and
``train`` (never a protocol seed), beside ``ConstantGains-v2``.

This is a probe, not a method of the package: protocol scoring runs a residual agent's rows
one ``predict`` call at a time and passes no state, so the shield keeps its per-row latch
by the order of the calls (row ``k mod num_envs``), which holds for
:func:`affenv.envs.rollout.run_batch` with ``row_by_row=True`` and nowhere else. A shield
kept in the package would live in the residual env (the latch in its per-row state).
"""

from __future__ import annotations

import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from affenv.benchmark.methods import Method, register_resolver, resolve

AGENTS = ("ppo-mix-rate100-2m-seed0", "ppo-mix-rate100-2m-seed1")
LIMITS = (None, 150.0, 250.0, 350.0)  # N
PRESETS = (("affenv/ArmWall-v0", "hard"), ("affenv/ArmWall-v0", "train"))
SEEDS = tuple(range(20000, 20050))  # validation seeds
REFERENCE = "ConstantGains-v2"  # the agents' zero action, for reference


class RowOrderShield:
    """``policy`` with a force shield at ``limit`` N, one latch per row of ``env`` (a
    vectorised residual env) kept by the order of row-by-row calls."""

    def __init__(self, policy: Any, limit: float, env: Any) -> None:
        single = env.unwrapped.envs[0]
        names = single.observation_names()
        self.index = [names.index("tau_e_x"), names.index("tau_e_y")]
        self.scale = float(single.settings.force_scale)
        self.policy, self.limit = policy, limit
        self.n, self.calls = env.unwrapped.num_envs, 0
        self.latched = np.zeros(self.n, dtype=bool)

    def predict(self, obs: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        row = self.calls % self.n
        self.calls += 1
        if episode_start is not None and np.asarray(episode_start).any():
            self.latched[row] = False
        force = float(np.hypot(obs[..., self.index[0]], obs[..., self.index[1]]).max())
        self.latched[row] |= force * self.scale > self.limit
        action, state = self.policy.predict(obs, state, episode_start, deterministic)
        return (np.zeros_like(action) if self.latched[row] else action), state


def _shielded(spec: str) -> Method | None:
    agent, sep, limit = spec.rpartition("+shield")
    if not sep:
        return None
    base = resolve(agent)
    return Method(spec, lambda env: RowOrderShield(base.make(env), float(limit), env),
                  base.env_for, f"{base.description}, shielded at {limit} N", batched=True)


register_resolver(_shielded)


def _costs(job: tuple[str, str, str, list[int]]) -> list[float]:
    from affenv.benchmark.scoring import score_batch

    spec, task, preset, seeds = job
    return [r["cost"] for r in score_batch(spec, task, preset, seeds, "v2")]


def main() -> int:
    specs = [agent if limit is None else f"{agent}+shield{limit:g}"
             for agent in AGENTS for limit in LIMITS] + [REFERENCE]
    jobs = [(spec, task, preset, list(SEEDS[c:c + 25]))
            for spec in specs for task, preset in PRESETS for c in (0, 25)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(2) as pool:
        results = list(pool.map(_costs, jobs))
    costs: dict[tuple[str, str], list[float]] = {}
    for (spec, _, preset, _), part in zip(jobs, results, strict=True):
        costs.setdefault((spec, preset), []).extend(part)
    print("| agent | preset | geometric mean | mean | worst 5 of 50 (mean) |")
    print("|---|---|---|---|---|")
    for (spec, preset), c in costs.items():
        c = np.array(c)
        print(f"| {spec} | {preset} | {np.exp(np.log(c).mean()):.4f} | {c.mean():.3f} | "
              f"{np.sort(c)[-5:].mean():.2f} |")
    print(f"\n{time.perf_counter() - t0:.0f} s on 2 processes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
