"""The committed list of semantic mutations that the quick suite must kill.

Each entry plants one deliberate bug as one exact textual replacement in one file of the
package: ``old`` must occur exactly once in ``path`` (``tests/test_mutation_list.py`` checks
this for the current code, so the list cannot rot silently when the code is edited: update
the entry's text with the code). ``tools/mutation_check.py`` applies them one at a time to a
copy of the repository and runs the quick suite; ``docs/testing.md`` has the latest table.

Entries are grouped by subject; ``why`` says what the bug means physically. The first 20
are the bugs of the issue "Tests that catch a wrong law" (the 13 the suite already killed
and the 7 it did not), written against the current code; the rest are added.
"""

from __future__ import annotations

from typing import NamedTuple


class Mutation(NamedTuple):
    name: str
    path: str
    old: str
    new: str
    why: str


MUTATIONS: tuple[Mutation, ...] = (
    # ---------------------------------------------------------------- the list
    Mutation(
        "contact_force_sign", "affenv/sim/world.py",
        "return -contact_x, -contact_y, wall_contact",
        "return contact_x, contact_y, wall_contact",
        "tau_e reported as the force on the arm instead of the force the arm exerts"),
    Mutation(
        "impedance_damping_stiffness_swapped", "affenv/parts/impedance.py",
        "self._b = impedance.damping.ravel().tolist()\n"
        "        self._k = impedance.stiffness.ravel().tolist()",
        "self._b = impedance.stiffness.ravel().tolist()\n"
        "        self._k = impedance.damping.ravel().tolist()",
        "B_d and K_d swapped in the impedance reference (3)"),
    Mutation(
        "impedance_reference_ignores_force", "affenv/parts/task.py",
        "reference.step(tau_e_measured, dt)", "reference.step((0.0, 0.0), dt)",
        "tau_e dropped from (3): x_r never yields to the wall"),
    Mutation(
        "force_mapped_with_jacobian", "affenv/parts/actuators.py",
        "t1 = j11 * u0 + j21 * u1\n        t2 = j12 * u0 + j22 * u1",
        "t1 = j11 * u0 + j12 * u1\n        t2 = j21 * u0 + j22 * u1",
        "Cartesian force mapped to joint torques with J instead of J^T"),
    Mutation(
        "signed_power_unsigned", "baselines/laws.py",
        "return math.copysign(abs(v) ** beta, v) if v != 0.0 else 0.0",
        "return abs(v) ** beta",
        "the finite-time power |v|^beta without its sign (floats; the compiled law too)"),
    Mutation(
        "levant_gains_swapped", "baselines/levant.py",
        "float(r1), float(r2), float(dt), dim, \\",
        "float(r2), float(r1), float(dt), dim, \\",
        "R1 and R2 of the differentiator (7) swapped"),
    Mutation(
        "weight_rate_sign", "baselines/laws.py",
        "return (v2 * feature + sigma * weight) * -gamma",
        "return (v2 * feature + sigma * weight) * gamma",
        "the updating laws (17)-(19) with the opposite sign"),
    Mutation(
        "pd_without_derivative", "baselines/pd.py",
        "force = [-k1 * (a.x - a.x_r) - k2 * (a.xdot - a.xdot_r)",
        "force = [-k1 * (a.x - a.x_r)",
        "PD without its damping term"),
    Mutation(
        "reward_without_effort", "affenv/parts/task.py",
        "reward = tracking + effort", "reward = tracking",
        "the base env's reward without its effort term"),
    Mutation(
        "residual_half_scaled", "agents/action_spaces.py",
        "return _HeldForce(action * self.bound, action)",
        "return _HeldForce(0.5 * action * self.bound, action)",
        "the agent's residual applied at half its documented scale"),
    Mutation(
        "payload_ignored", "affenv/sim/model.py",
        "mp = self.payload_mass", "mp = 0.0",
        "the end-effector payload left out of the plant"),
    Mutation(
        "rms_after_2s_over_all_time", "affenv/benchmark/metrics.py",
        'm[f"rms_error_{name}_after_2s"] = _rms(err[late, axis])',
        'm[f"rms_error_{name}_after_2s"] = _rms(err[:, axis])',
        "the 'after 2 s' RMS error taken over the whole run"),
    Mutation(
        "autoreset_returns_previous_observation", "affenv/envs/groups.py",
        "_, info = self.envs[i].reset()\n            self.restart(i)\n",
        "_, info = self.envs[i].reset()\n",
        "the vector env's autoreset step returns the last observation of the old episode"),
    Mutation(
        "afic_estimate_subtracted", "baselines/afic.py",
        "tau = [-k2 * w + ff * a.tau_e + e - z", "tau = [-k2 * w + ff * a.tau_e - e - z",
        "AFIC's fuzzy estimate Dhat alpha_dot + Chat alpha + Ghat subtracted from the force"),
    Mutation(
        "fused_update_sign", "baselines/laws.py",
        "weights[j, k] = w + dt * weight_rate(", "weights[j, k] = w - dt * weight_rate(",
        "the Euler step of the updating laws taken backwards (the compiled fused path)"),
    Mutation(
        "residual_change_penalty_on_action", "agents/residual_env.py",
        "zip(effective, effective - prev_effective, strict=True)",
        "zip(effective, effective, strict=True)",
        "the residual change penalty computed on a instead of a - a_prev"),
    Mutation(
        "residual_force_cost_over_scale_once", "affenv/parts/cost.py",
        "if in_contact else 0.0) / (force_scale * force_scale)",
        "if in_contact else 0.0) / force_scale",
        "the residual env's contact-force cost divided by force_scale, not its square"),
    Mutation(
        "tracking_reward_without_y", "affenv/parts/task.py",
        "return (-tracking_weight * (ex * ex + ey * ey),",
        "return (-tracking_weight * (ex * ex),",
        "the base env's tracking reward without the y error"),
    Mutation(
        "compensation_driven_by_alpha_minus_x1c", "baselines/laws.py",
        "compensation_rate(xi1, st[D_X1C + j] - alpha, k1,",
        "compensation_rate(xi1, alpha - st[D_X1C + j], k1,",
        "AFFTCFIC's compensation signal (12) driven by alpha - x_1c instead of x_1c - alpha"),
    Mutation(
        "fused_terms_signals_swapped", "baselines/laws.py",
        "= phi[BASIS_D, s] * s_d[j]\n"
        "            out[2 * n_rules + 2 * s + j] = phi[BASIS_C, s] * s_c[j]",
        "= phi[BASIS_D, s] * s_c[j]\n"
        "            out[2 * n_rules + 2 * s + j] = phi[BASIS_C, s] * s_d[j]",
        "the fused FLS terms multiply Dhat by x_1c and Chat by xdot_1c"),
    # ---------------------------------------------------------------- added: AFFTCFIC
    Mutation(
        "afftcfic_fls_inputs_swapped", "baselines/laws.py",
        "s_c, s_d = x1c, x1c_dot", "s_c, s_d = x1c_dot, x1c",
        "AFFTCFIC passes xdot_1c as s_C and x_1c as s_D (inputs and signals of (16))"),
    Mutation(
        "afftcfic_kr_sign", "baselines/laws.py",
        "- kr * sign(v2)", "+ kr * sign(v2)",
        "the robust term K_r sign(v2) of (16) with the wrong sign"),
    Mutation(
        "afftcfic_without_s2", "baselines/laws.py",
        "- s2 * signed_power(v2, beta) - kr", "- kr",
        "the finite-time term S2 v2^beta dropped from (16)"),
    Mutation(
        "afftcfic_without_v1_coupling", "baselines/laws.py",
        "OBS_TAU_E + j]) + e - v1", "OBS_TAU_E + j]) + e",
        "the backstepping coupling -v1 dropped from (16)"),
    Mutation(
        "afftcfic_s1_sign", "baselines/laws.py",
        "xdot_r - p[P_S1 + j] * signed_power(v1, beta)",
        "xdot_r + p[P_S1 + j] * signed_power(v1, beta)",
        "the finite-time term of the virtual control (11) with the wrong sign"),
    Mutation(
        "afftcfic_v1_ignores_xi1", "baselines/laws.py",
        "v1 = z1 - xi1", "v1 = z1 + 0.0 * xi1",
        "v1 = z1 (the compensation signal never enters the law)"),
    Mutation(
        "afftcfic_without_force_feedforward", "baselines/laws.py",
        "tau = (-k2 * z2 + ff * np.float64(o[OBS_TAU_E + j])",
        "tau = (-k2 * z2 + 0.0 * np.float64(o[OBS_TAU_E + j])",
        "the +tau_e feed-forward of (16) dropped"),
    Mutation(
        "levant_derivative_is_phi2", "baselines/laws.py",
        "return phi1, (iota1 if derivative_is_iota1 else phi2), iota1",
        "return phi1, phi2, iota1",
        "xdot_1c taken as phi2 (the literal text) instead of iota1 (Lemma 4)"),
    Mutation(
        "levant_linear_not_sqrt", "baselines/laws.py",
        "return -r1 * sqrt(abs(err)) * sign(err) + phi2",
        "return -r1 * abs(err) * sign(err) + phi2",
        "Delta of (7) without its square root"),
    Mutation(
        "levant_phi2_sign", "baselines/laws.py",
        "phi2 - dt * r2 * sign(phi2 - iota1)", "phi2 + dt * r2 * sign(phi2 - iota1)",
        "phi2_dot of (7) with the wrong sign"),
    Mutation(
        "levant_starts_at_zero", "baselines/laws.py",
        "return alpha, 0.0", "return 0.0, 0.0",
        "the filter starts at x_1c = 0 instead of alpha(0)"),
    Mutation(
        "compensation_h1_sign", "baselines/laws.py",
        "return -k1 * xi1 + xi2 + filter_error - h1 * sign(xi1)",
        "return -k1 * xi1 + xi2 + filter_error + h1 * sign(xi1)",
        "the h1 sign(xi1) term of (12) with the wrong sign"),
    Mutation(
        "compensation_without_k1", "baselines/laws.py",
        "return -k1 * xi1 + xi2 + filter_error - h1 * sign(xi1)",
        "return xi2 + filter_error - h1 * sign(xi1)",
        "the -K1 xi1 term of (12) dropped"),
    # ---------------------------------------------------------------- added: FLS and AFIC
    Mutation(
        "sigma_leakage_dropped", "baselines/laws.py",
        "(v2 * feature + sigma * weight)", "(v2 * feature + 0.0 * weight)",
        "the sigma-modification of (17)-(19) dropped"),
    Mutation(
        "fused_basis_width_halved", "baselines/fuzzy.py",
        "inv_w = np.array([[1.0 / b.mean_width] for b in bases])",
        "inv_w = np.array([[2.0 / b.mean_width] for b in bases])",
        "the fused basis bank uses half the documented Gaussian widths"),
    Mutation(
        "basis_mean_offset_sign", "baselines/fuzzy.py",
        "self.mean_offset = float(-np.sum(offsets / scales) / dim)",
        "self.mean_offset = float(np.sum(offsets / scales) / dim)",
        "the rule centres' offsets applied with the wrong sign"),
    Mutation(
        "afic_alpha_dot_without_reference_acceleration", "baselines/afic.py",
        "alpha_dot = [-k1 * (a.xdot - a.xdot_r) + a.xddot_r",
        "alpha_dot = [-k1 * (a.xdot - a.xdot_r)",
        "AFIC's alpha_dot without xddot_r"),
    Mutation(
        "afic_without_z1_coupling", "baselines/afic.py",
        "tau = [-k2 * w + ff * a.tau_e + e - z", "tau = [-k2 * w + ff * a.tau_e + e",
        "AFIC's backstepping coupling -z1 dropped"),
    Mutation(
        "oracle_without_gravity", "affenv/sim/model.py",
        "    g2 = m2 * lc2 * params.gravity * c12\n"
        "    g1 = (m1 * lc1 + m2 * l1) * params.gravity * c1 + g2",
        "    g2 = 0.0 * c12\n"
        "    g1 = 0.0 * c1",
        "the Oracle without its gravity term"),
    Mutation(
        "scenario_stiffness_drawn_uniformly", "affenv/parts/scenarios.py",
        "values[\"wall_stiffness\"] = math.exp(rng.uniform(lo, hi))",
        "values[\"wall_stiffness\"] = float(rng.uniform(*self.wall_stiffness))",
        "a preset's wall stiffness drawn uniformly instead of log-uniformly (same range)"),
    Mutation(
        "scenario_bias_axes_drawn_as_one", "affenv/parts/scenarios.py",
        "\"force_bias\": (u(self.force_bias), u(self.force_bias)),",
        "\"force_bias\": (u(self.force_bias),) * 2,",
        "a preset's force bias drawn once for both axes (same range)"),
    # ---------------------------------------------------------------- added: residual env
    Mutation(
        "residual_tracking_cost_against_x_d", "affenv/parts/cost.py",
        "ex, ey = x0 - x_r0, x1 - x_r1",
        "ex, ey = x0 - x_d0, x1 - x_d1",
        "the one cost's tracking term (protocol and residual envs) against x_d, not x_r"),
    Mutation(
        "residual_acceleration_not_over_dt", "affenv/parts/cost.py",
        "xddot0, xddot1 = (xdot0 - xdot_prev0) / dt, (xdot1 - xdot_prev1) / dt",
        "xddot0, xddot1 = xdot0 - xdot_prev0, xdot1 - xdot_prev1",
        "the backward-difference acceleration of every impedance residual not divided by dt"),
    # ---------------------------------------------------------------- added: residual round 2
    Mutation(
        "prior_deviation_rewarded", "agents/algorithms.py",
        "return q - self.prior_weight * scale * (actions ** 2).sum(dim=1, keepdim=True)",
        "return q + self.prior_weight * scale * (actions ** 2).sum(dim=1, keepdim=True)",
        "the actor loss's deviation term pushing away from the prior instead of towards it"),
    Mutation(
        "jump_start_one_step_late", "agents/algorithms.py",
        "prior = steps < h", "prior = steps <= h",
        "the prior acting one agent step beyond the hand-over point"),
    Mutation(
        "training_peak_force_last_step", "agents/residual_env.py",
        "run.peak_force = max(run.peak_force, math.hypot(tau_e[0], tau_e[1]))",
        "run.peak_force = math.hypot(tau_e[0], tau_e[1])",
        "an agent step's peak contact force taken from its last physics step only"),
    # ---------------------------------------------------------------- added: reliability (issue 32)
    Mutation(
        "failure_charges_failing_step", "affenv/benchmark/scoring.py",
        "cut = slice(0, len(rollout.t) - 1)", "cut = slice(0, len(rollout.t))",
        "a failed task-env episode charged the failing step's own (last finite) values"),
    Mutation(
        "failure_missing_one_step_short", "affenv/benchmark/protocol.py",
        "missing = steps - completed if rollout.failure is not None else 0",
        "missing = steps - completed - 1 if rollout.failure is not None else 0",
        "the failure cost charged for one physics step fewer than the steps not completed"),
    Mutation(
        "batch_row_one_sample_short", "affenv/benchmark/scoring.py",
        "rows = slice(0, int(run.steps[i]) + 1)", "rows = slice(0, int(run.steps[i]))",
        "a batch row's trace cut one sample before its end (a completed step lost)"),
    Mutation(
        "diverged_policy_charged_nothing", "affenv/benchmark/scoring.py",
        "cost=protocol.failure_cost + protocol.cost_floor, cost_tracking=nan",
        "cost=protocol.cost_floor, cost_tracking=nan",
        "a policy that diverged charged nothing instead of the whole episode's failure cost"),
    Mutation(
        "single_episode_env_error_as_divergence", "affenv/benchmark/scoring.py",
        "except PolicyDiverged as err:  # the policy's own state diverged",
        "except FloatingPointError as err:  # the policy's own state diverged",
        "a floating-point error of the environment (a bug) scored as the policy's failure"),
    Mutation(
        "batch_reruns_on_env_floating_point_error", "affenv/envs/rollout.py",
        "        obs, _, terminated, truncated, info = venv.step(action)\n",
        "        try:\n"
        "            obs, _, terminated, truncated, info = venv.step(action)\n"
        "        except FloatingPointError as err:  # the batch reruns one at a time\n"
        "            raise PolicyDiverged(str(err)) from err\n",
        "a bug of the batched env hidden by a rerun one episode at a time"),
    Mutation(
        "residual_batch_falls_back_on_any_value_error", "affenv/benchmark/scoring.py",
        "except NotBatchable:  # e.g. a base without per-row state",
        "except ValueError:  # e.g. a base without per-row state",
        "any error of the vectorised residual env's constructor hidden by the fallback"),
    Mutation(
        "scores_negative_cost_accepted", "affenv/benchmark/scores.py",
        "if not (math.isfinite(r.cost) and r.cost >= 0):", "if not math.isfinite(r.cost):",
        "a scores file with a negative cost ranked"),
    Mutation(
        "scores_duplicates_accepted", "affenv/benchmark/scores.py",
        "if episode in seen:", "if episode in ():",
        "a scores file with the same episode twice ranked"),
    Mutation(
        "scores_any_protocol_seed_for_nominal", "affenv/benchmark/scores.py",
        "if r.seed not in seeds:", "if r.seed not in protocol.seeds:",
        "the deterministic preset's other seeds accepted"),
    Mutation(
        "scores_failure_below_its_charge_accepted", "affenv/benchmark/scores.py",
        "if r.cost < charge * (1 - 1e-12):", "if r.cost < 0:",
        "a failed episode cheaper than the failure charge of its steps not completed ranked"),
    Mutation(
        "shipped_name_clash_dropped", "affenv/benchmark/leaderboard.py",
        "if key not in ours_cost or not _same_cost(r.cost, ours_cost[key]):", "if False:",
        "a user's method named as a shipped one silently replaced by the shipped records"),
    Mutation(
        "snapshot_layout_unchecked", "affenv/envs/arm_env.py",
        "if layout != SNAPSHOT_LAYOUT:", "if False:",
        "a snapshot of another layout loaded (and failing at the next step)"),
    # ---------------------------------------------------------------- added: protocol v2 (issue 33)
    Mutation(
        "v2_startup_charged", "affenv/benchmark/protocol.py",
        "track, force = track[charged], force[charged]", "track, force = track, force",
        "v2's start-up window charged in the cost instead of reported beside it"),
    Mutation(
        "v2_floor_missing", "affenv/benchmark/protocol.py",
        "return EpisodeCost(cost=total / steps + protocol.cost_floor,",
        "return EpisodeCost(cost=total / steps,",
        "v2's resolution floor left out of the cost (the components no longer add up)"),
    Mutation(
        "v2_impact_window_one_step_long", "affenv/benchmark/protocol.py",
        "after_onset[first:first + width] = True", "after_onset[first:first + width + 1] = True",
        "an impact window one physics step longer than the protocol's 100 ms"),
    Mutation(
        "true_plant_oracle_reads_the_nominal_arm", "baselines/oracle.py",
        "self._set_params(self._plants())", "self._set_params(self.params)",
        "the top of v2's scale computing torque from the nominal arm, not the episode's plant"),
    Mutation(
        "pd_gravity_compensation_sign", "baselines/pd.py",
        "force = [force[0] + gx, force[1] + gy]", "force = [force[0] - gx, force[1] - gy]",
        "PD-tuned's gravity compensation pushing with gravity instead of against it"),
)
