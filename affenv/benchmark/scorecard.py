"""Statistics that decide on heavy-tailed costs, the scorecard and its figures.

Per task and preset, every method against a reference on the same seeds
(:func:`compare`): the **geometric-mean cost ratio** (the mean of the paired log ratios
mapped back, with its 95 % Student-t interval; below 1 favours the method), the win rate
(ties count half), the failures and the **probability of improvement** (the share of
(method seed, reference seed) pairs where the method costs less, ties counting half).

**The headline** (:func:`headline`): per episode, the normalised score
``100 * log(c_AFFTCFIC / c_method) / mean_seeds log(c_AFFTCFIC / c_top)`` (0 = AFFTCFIC's
cost on that seed, 100 = an improvement as large as the top reference's typical one in that
task and preset; the top is the protocol's, :func:`headline_references`: v2's
``Oracle-true-plant``, v1's ``Oracle``); the method's headline is the interquartile mean
of these scores over every task, preset and seed, with a stratified bootstrap (rliable's)
interval (strata: task x preset, each weighted equally; the deterministic ``nominal``
episode stands for its stratum).
Why it is robust to the heavy tail: a seed where a cost blows up by 50x moves its log ratio
by log 50 = 3.9, not by 50x, and the interquartile mean ignores the best and worst quarter
of the episodes, where such seeds land.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from affenv.benchmark.protocol import COMPONENTS, EpisodeRecord, Protocol, get_protocol
from affenv.util.reporting import format_number as num
from affenv.util.reporting import provenance
from affenv.util.statistics import (
    iqm,
    mean_ci,
    paired_difference,
    paired_ratio,
    probability_of_improvement,
    stratified_bootstrap,
)

#: the reference every method is compared with (every protocol's ``base``)
BASE = "AFFTCFIC"


def headline_references(records: list[EpisodeRecord]) -> tuple[str, str]:
    """``(base, top)`` of the headline's scale: those of the records' one protocol."""
    versions = {r.protocol for r in records}
    if len(versions) != 1:
        raise ValueError(f"records of one protocol are compared, got {sorted(versions)}")
    protocol = get_protocol(versions.pop())
    return protocol.base, protocol.top
#: the headline's bootstrap repetitions
BOOTSTRAP_REPS = 2000


def by_stratum(records: list[EpisodeRecord]) -> dict[tuple[str, str], dict[str, dict[int, float]]]:
    """``{(task, preset): {method: {seed: cost}}}``."""
    out: dict[tuple[str, str], dict[str, dict[int, float]]] = defaultdict(
        lambda: defaultdict(dict))
    for r in records:
        out[(r.task, r.preset)][r.method][r.seed] = r.cost
    return out


def _paired(costs: dict[str, dict[int, float]], a: str, b: str
            ) -> tuple[np.ndarray, np.ndarray]:
    seeds = sorted(set(costs[a]) & set(costs[b]))
    return (np.array([costs[a][s] for s in seeds]), np.array([costs[b][s] for s in seeds]))


def compare(records: list[EpisodeRecord], reference: str) -> dict[tuple[str, str], Any]:
    """``{(task, preset): {method: statistics against reference}}`` (see the module)."""
    out: dict[tuple[str, str], Any] = {}
    failures = defaultdict(int)
    for r in records:
        failures[(r.task, r.preset, r.method)] += int(r.failure)
    for stratum, costs in by_stratum(records).items():
        rows: dict[str, Any] = {}
        for method, seeds in costs.items():
            mean, half = mean_ci(list(seeds.values()))
            row: dict[str, Any] = {"n": len(seeds), "mean_cost": mean, "mean_cost_ci95": half,
                                   "failures": failures[(*stratum, method)]}
            if method != reference and reference in costs:
                a, b = _paired(costs, method, reference)
                row.update(ratio=paired_ratio(a, b),
                           win_rate=paired_difference(a, b)["win_rate"],
                           probability_of_improvement=probability_of_improvement(a, b))
            rows[method] = row
        out[stratum] = rows
    return out


def normalised_scores(records: list[EpisodeRecord]) -> tuple[dict[str, np.ndarray],
                                                             list[tuple[str, str]]]:
    """Per method, the normalised scores as a matrix ``(seeds, strata)`` (see the module),
    and the strata; a stratum without both the protocol's base and top is left out."""
    base_name, top_name = headline_references(records)
    strata = by_stratum(records)
    kept = [s for s, costs in strata.items() if base_name in costs and top_name in costs]
    if not kept:
        raise ValueError(f"the headline needs {base_name} and {top_name} on the same episodes")
    rows = max(len(strata[s][base_name]) for s in kept)
    methods = sorted({m for s in kept for m in strata[s]})
    scores = {m: np.full((rows, len(kept)), math.nan) for m in methods}
    for j, stratum in enumerate(kept):
        costs = strata[stratum]
        base, top = _paired(costs, top_name, base_name)[::-1]
        scale = float(np.mean(np.log(base / top)))
        if not scale > 0:
            raise ValueError(f"{top_name} does not improve on {base_name} in {stratum}: the "
                             f"headline's scale is undefined there")
        for method in methods:
            if method not in costs:
                continue
            c, ref = _paired(costs, method, base_name)
            column = 100.0 * np.log(ref / c) / scale
            # a deterministic stratum's one episode stands for the stratum
            scores[method][:, j] = np.resize(column, rows)
    return scores, kept


def headline(records: list[EpisodeRecord], reps: int = BOOTSTRAP_REPS, seed: int = 0
             ) -> dict[str, dict[str, float]]:
    """Per method: the IQM of the normalised scores and its 95 % stratified-bootstrap
    interval (:func:`affenv.util.statistics.stratified_bootstrap`), ``{"iqm", "low", "high"}``;
    methods missing an episode of a kept stratum get NaN."""
    scores, _ = normalised_scores(records)
    out = {m: {"iqm": math.nan, "low": math.nan, "high": math.nan} for m in scores}
    for m, matrix in scores.items():
        if np.all(np.isfinite(matrix)):
            # each method's own draws from the same seed: its interval depends on its
            # scores alone
            low, high = stratified_bootstrap(matrix, iqm, reps=reps, seed=seed)
            out[m] = {"iqm": iqm(matrix), "low": low, "high": high}
    return out


def performance_profile(records: list[EpisodeRecord], taus: np.ndarray
                        ) -> dict[str, np.ndarray]:
    """Per method, the share of its episodes with cost below each ``tau``."""
    costs = defaultdict(list)
    for r in records:
        costs[r.method].append(r.cost)
    return {m: np.array([np.mean(np.asarray(c) < t) for t in taus]) for m, c in costs.items()}


def write_scorecard(path: Path, records: list[EpisodeRecord], protocol: str, complete: bool,
                    references: list[str], command: str) -> str:
    """``scorecard.md``: the headline ranking, then per task and preset each method's mean
    cost and its statistics against every reference."""
    lines = [f"# Scorecard, protocol {protocol}", ""]
    if not complete:
        lines += ["**Not the full protocol**: a subset of its tasks, presets or seeds "
                  f"(`--tasks`, `--presets`, `--seeds`); no number here is a {protocol} "
                  "result.", ""]
    lines += [f"Command: `{command}` ({provenance(protocol)})", ""]
    try:
        base, top_name = headline_references(records)
        top = headline(records)
        lines += ["## Headline", "", "Interquartile mean of the per-episode normalised score "
                  f"(0 = {base}, 100 = {top_name}'s typical improvement; stratified bootstrap 95 % "
                  "interval over task x preset strata).", "",
                  "| rank | method | headline score | 95 % interval |", "|---|---|---|---|"]
        ranked = sorted(top.items(), key=lambda kv: -kv[1]["iqm"]
                        if math.isfinite(kv[1]["iqm"]) else math.inf)
        for i, (m, h) in enumerate(ranked, 1):
            lines.append(f"| {i} | {m} | {num(h['iqm'], spec='.1f')} | "
                         f"[{num(h['low'], spec='.1f')}, {num(h['high'], spec='.1f')}] |")
        lines.append("")
    except ValueError as err:
        lines += [f"No headline: {err}.", ""]
    for reference in references:
        stats = compare(records, reference)
        lines += [f"## Against {reference}", "",
                  "| task | preset | method | n | mean cost | geo-mean cost ratio [95 %] | "
                  "win rate | P(improvement) | failures |", "|---|---|---|---|---|---|---|---|---|"]
        for (task, preset), rows in stats.items():
            for method, row in rows.items():
                ratio = row.get("ratio")
                ratio_text = ("(reference)" if method == reference else "-" if ratio is None
                              else f"{num(ratio['ratio'])} [{num(ratio['low'])}, "
                                   f"{num(ratio['high'])}]")
                lines.append(
                    f"| {task.split('/')[-1]} | {preset} | {method} | {row['n']} | "
                    f"{num(row['mean_cost'])} ± {num(row['mean_cost_ci95'], spec='.2g')} | "
                    f"{ratio_text} | {num(row.get('win_rate', math.nan), spec='.0%')} | "
                    f"{num(row.get('probability_of_improvement', math.nan), spec='.2f')} | "
                    f"{row['failures']} |")
        lines.append("")
    spec = get_protocol(protocol)
    if spec.has_components:
        lines += components_section(records, spec)
    lines += ["Cost: the protocol's episode cost (affenv.benchmark.protocol: tracking against "
              "x_r over 2 cm and the impedance residual in contact over 40 N, squared, per "
              "physics step, plus 100 per step a failed episode did not complete"
              + (f"; the start on the trajectory within {spec.start_noise * 1e3:g} mm, "
                 f"{spec.torque_limit:g} N m per joint, a floor of "
                 f"({spec.resolution * 1e3:g} mm / 2 cm)^2 = {spec.cost_floor:g}"
                 if spec.has_components else "") + "). Ratios "
              "are geometric means of the paired per-seed ratios with a Student-t interval; "
              "win rate: the share of seeds where the method costs less (ties half); "
              "P(improvement): rliable's probability of improvement over all seed pairs.", ""]
    text = "\n".join(lines) + "\n"
    path.write_text(text)
    return text


def component_shares(records: list[EpisodeRecord]) -> dict[str, dict[str, float]]:
    """Per method, each component's mean share of an episode's cost (the mean over its
    episodes of ``cost_<component> / cost``; they add up to 1), and ``startup``: the
    start-up's cost (not charged) over the cost, the same way."""
    names = (*COMPONENTS, "startup")
    shares: dict[str, list[np.ndarray]] = defaultdict(list)
    for r in records:
        parts = np.array([getattr(r, f"cost_{name}") for name in names])
        shares[r.method].append(parts / r.cost)
    return {m: dict(zip(names, np.mean(v, axis=0).tolist(), strict=True))
            for m, v in shares.items()}


def safety_counts(records: list[EpisodeRecord]) -> dict[str, dict[str, float]]:
    """Per method: episodes, failures, episodes with the contact force above the
    protocol's limit at any step (``over_limit``), the largest peak contact force (N)."""
    out: dict[str, dict[str, float]] = {}
    for r in records:
        row = out.setdefault(r.method, {"episodes": 0, "failures": 0, "over_limit": 0,
                                        "peak_force": 0.0})
        row["episodes"] += 1
        row["failures"] += int(r.failure)
        row["over_limit"] += int(r.time_above_force_limit > 0)
        if math.isfinite(r.peak_contact_force):
            row["peak_force"] = max(row["peak_force"], r.peak_contact_force)
    return out


def components_section(records: list[EpisodeRecord], protocol: Protocol) -> list[str]:
    """The scorecard's lines on the cost's components and on safety."""
    shares, safety = component_shares(records), safety_counts(records)
    lines = ["## Components and safety", "",
             "Mean share of an episode's cost per component (after the start-up's "
             f"{protocol.startup_window:g} s; impact: {protocol.impact_window * 1e3:g} ms "
             "from each contact onset; contact: the rest of contact, tracking and force; "
             "free: the rest's tracking; failure: 100 per step not completed; resolution: the "
             "floor); startup: the start-up's cost beside the cost, as a share of it; "
             f"and safety: episodes with the contact force above {protocol.force_limit:g} N "
             "at any step, failures, the largest peak force.", "",
             "| method | " + " | ".join(COMPONENTS) + " | startup | over "
             f"{protocol.force_limit:g} N | failures | peak force (N) |",
             "|---|" + "---|" * (len(COMPONENTS) + 4)]
    for method in sorted(shares, key=lambda m: -shares[m]["free"]):
        s, k = shares[method], safety[method]
        lines.append(f"| {method} | " + " | ".join(f"{s[c]:.0%}" for c in COMPONENTS)
                     + f" | {s['startup']:.0%} | {k['over_limit']} of {k['episodes']} | "
                       f"{k['failures']} | "
                       f"{num(k['peak_force'], spec='.0f')} |")
    return lines + [""]


def write_components_figure(out: Path, records: list[EpisodeRecord]) -> Path:
    """``components.png``: per method, the mean component shares of its episodes' cost as
    a stacked bar, one panel per task (why a method ranks where it does)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    tasks = list(dict.fromkeys(r.task for r in records))
    fig, axes = plt.subplots(1, len(tasks), figsize=(5.2 * len(tasks) + 1.5, 0.5 + 0.32 *
                                                     len({r.method for r in records}) + 1.2),
                             sharey=True, squeeze=False, layout="constrained")
    order = None
    for ax, task in zip(axes[0], tasks, strict=True):
        shares = component_shares([r for r in records if r.task == task])
        if order is None:
            order = sorted(shares, key=lambda m: shares[m]["free"])
        left = np.zeros(len(order))
        for i, name in enumerate(COMPONENTS):
            width = np.array([shares.get(m, {}).get(name, 0.0) for m in order])
            ax.barh(range(len(order)), width, left=left, color=f"C{i}", label=name)
            left += width
        ax.set_xlim(0, 1)
        ax.set_title(task.split("/")[-1], fontsize=10)
        ax.set_xlabel("mean share of an episode's cost")
    axes[0, 0].set_yticks(range(len(order)), order, fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=len(COMPONENTS), fontsize=8,
               frameon=False)
    path = out / "components.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_figures(out: Path, records: list[EpisodeRecord], reference: str = BASE
                  ) -> list[Path]:
    """``performance_profile.png`` (share of episodes below each cost) and
    ``ratios.png`` (per task and preset, each method's geometric-mean ratio to
    ``reference`` with its interval), and for a protocol with components
    ``components.png`` (:func:`write_components_figure`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    costs = np.array([r.cost for r in records])
    positive = costs[costs > 0]
    taus = np.geomspace(max(positive.min(), 1e-3), costs.max() * 1.01, 200)
    profile = performance_profile(records, taus)
    colors = {m: f"C{i}" for i, m in enumerate(profile)}  # one colour per method, both figures
    # ten colours repeat, so every ten methods change the line style; the legend sits beside
    # the axes in columns of at most 20, which a leaderboard of dozens of methods needs
    line_styles = ["-", "--", "-.", ":"]
    columns = -(-len(profile) // 20)
    fig, ax = plt.subplots(figsize=(7.5 + 2.6 * columns, 4.5), layout="constrained")
    for i, (method, share) in enumerate(profile.items()):
        ax.step(taus, share, where="post", label=method, color=colors[method],
                linestyle=line_styles[(i // 10) % len(line_styles)])
    ax.set_xscale("log")
    ax.set_xlabel("episode cost tau")
    ax.set_ylabel("share of episodes with cost < tau")
    ax.set_title("Performance profile (all tasks, presets, seeds)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5), ncols=columns)
    paths = [out / "performance_profile.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)

    stats = compare(records, reference)
    tasks = list(dict.fromkeys(task for task, _ in stats))
    presets = list(dict.fromkeys(preset for _, preset in stats))
    methods = [m for m in colors if m != reference]
    markers = ["o", "s", "^", "D"]  # as the line styles above: the colours repeat every ten
    columns = -(-len(methods) // 20)
    fig, axes = plt.subplots(1, len(tasks), figsize=(4.2 * len(tasks) + 2.6 * columns, 5.0),
                             sharey=True, squeeze=False, layout="constrained")
    for ax, task in zip(axes[0], tasks, strict=True):
        for j, method in enumerate(methods):
            offset = 0.6 * (j - (len(methods) - 1) / 2) / max(len(methods), 1)
            for i, preset in enumerate(presets):
                row = stats.get((task, preset), {}).get(method)
                if row is None or "ratio" not in row:
                    continue
                r = row["ratio"]
                ax.errorbar(r["ratio"], i + offset,
                            xerr=[[r["ratio"] - r["low"]], [r["high"] - r["ratio"]]],
                            fmt=markers[(j // 10) % len(markers)], ms=4, color=colors[method],
                            label=method if i == 0 else None)
        ax.axvline(1.0, color="0.4", lw=1)
        ax.set_xscale("log")
        low, high = ax.get_xlim()
        # labelled ticks that do not run into each other over a range of many decades
        steps = ((0.001, 0.01, 0.1, 1, 10, 100) if high / low > 1000 else
                 (0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20))
        ticks = [v for v in steps if low <= v <= high]
        ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_title(task.split("/")[-1], fontsize=10)
        ax.set_xlabel(f"cost ratio to {reference}")
        ax.grid(alpha=0.3, axis="x")
    axes[0, 0].set_yticks(range(len(presets)), presets)
    axes[0, 0].invert_yaxis()
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right lower", fontsize=7, frameon=False,
               ncols=columns)
    fig.suptitle(f"Geometric-mean cost ratio to {reference} per preset (95 % interval; "
                 f"< 1 is better)", fontsize=10)
    paths.append(out / "ratios.png")
    fig.savefig(paths[1], dpi=110)
    plt.close(fig)
    if get_protocol(records[0].protocol).has_components:
        paths.append(write_components_figure(out, records))
    return paths
