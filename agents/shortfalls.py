"""Where the base controller falls short: one episode of AFFTCFIC alone per scenario factor.

    python -m agents.shortfalls

prints a markdown table (the one in ``docs/residual.md``): the evaluation cost (whole run,
first 2 s: the adaptation transient, after 2 s), the RMS tracking error after 2 s, the
peak contact force and the RMS impedance residual in contact, for the nominal scenario
and each factor of the training distribution varied alone at the ends of its range, plus
a stiff wall (5e4 N/m) and a rigid wall outside the distribution.
"""

from __future__ import annotations

import argparse

import gymnasium as gym

from affenv.benchmark.metrics import trace_step_costs
from agents.evaluation import run_scored_episode
from agents.policies import ZeroPolicy

FACTORS: tuple[tuple[str, dict], ...] = (
    ("nominal (paper)", {}),
    ("payload 0.75 kg", {"payload_mass": 0.75}),
    ("payload 1.5 kg", {"payload_mass": 1.5}),
    ("wall 3e3 N/m", {"wall_stiffness": 3e3}),
    ("wall 2e4 N/m", {"wall_stiffness": 2e4}),
    ("wall at 0.76 m", {"wall_x": 0.76}),
    ("wall at 0.82 m", {"wall_x": 0.82}),
    ("start noise 3 cm (seed 1)", {"start_noise": 0.03}),
    ("outside: wall 5e4 N/m", {"wall_stiffness": 5e4}),
    ("outside: rigid wall", {"wall": "rigid"}),
)


def window_costs(env, rollout) -> tuple[float, float]:
    """Mean cost per physics step before and after t = 2 s."""
    u = env.unwrapped
    track, force = trace_step_costs(rollout, u.target_impedance, u.settings.error_scale,
                                    u.settings.force_scale)
    cost = track + u.settings.force_weight * force
    early = rollout.t[1:] <= 2.0
    return float(cost[early].mean()), float(cost[~early].mean())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m agents.shortfalls", description=__doc__)
    p.add_argument("--base", default="AFFTCFIC")
    args = p.parse_args(argv)
    lines = ["| scenario | cost | cost t < 2 s | cost t > 2 s | RMS e_x >2s (mm) | "
             "RMS e_y >2s (mm) | peak F (N) | RMS imp. resid. (N) |", "|" + "---|" * 8]
    for name, kwargs in FACTORS:
        scenario = dict(kwargs)  # scenario parameters; the wall model and start noise are
        env_kwargs = {k: scenario.pop(k) for k in ("wall", "start_noise") if k in scenario}
        env = gym.make("affenv/ArmWallResidual-v0", record=True, base=args.base, **env_kwargs)
        m = run_scored_episode(env, ZeroPolicy(), seed=1, options={"scenario": scenario})
        early, late = window_costs(env, env.unwrapped.physics_rollout())
        lines.append(
            f"| {name} | {m['cost']:.3g} | {early:.3g} | {late:.3g} | "
            f"{m['rms_error_x_after_2s'] * 1e3:.3g} | {m['rms_error_y_after_2s'] * 1e3:.3g} | "
            f"{m['peak_contact_force']:.3g} | {m['rms_impedance_residual']:.3g} |")
        env.close()
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
