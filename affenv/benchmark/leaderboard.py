"""The leaderboard: every shipped method under the full protocol, and yours ranked in.

The records of the committed leaderboard run ship with the package
(:data:`LEADERBOARD_FILES`, a ``scores.json`` per protocol, made by
``python scripts/leaderboard.py``). ``affenv-eval --protocol v1 --leaderboard
my_scores.json`` ranks the methods of a user's ``scores.json`` among them without running
any of ours again: on the episodes the user's file holds (all of v1's for a full run), with
the same AFFTCFIC and Oracle records for every method.
"""

from __future__ import annotations

import math
from pathlib import Path

from affenv.benchmark.protocol import EpisodeRecord
from affenv.benchmark.scorecard import BASE, TOP, compare, headline
from affenv.benchmark.scoring import read_scores
from affenv.reporting import format_number as num

DATA = Path(__file__).resolve().parent / "data"
#: the shipped leaderboard records of each protocol
LEADERBOARD_FILES = {"v1": DATA / "leaderboard_v1.json"}


def shipped(protocol: str) -> list[EpisodeRecord]:
    """The shipped leaderboard records of ``protocol``."""
    path = LEADERBOARD_FILES.get(protocol)
    if path is None or not path.is_file():
        raise ValueError(f"no leaderboard is shipped for protocol {protocol!r}")
    version, complete, records = read_scores(path)
    if version != protocol or not complete:
        raise ValueError(f"{path} is not a complete {protocol} run")
    return records


def merge(ours: list[EpisodeRecord], theirs: list[EpisodeRecord]
          ) -> tuple[list[EpisodeRecord], int]:
    """Our records and the user's methods on the user's episodes: ``(records, episodes)``.
    The user's own AFFTCFIC, Oracle or other shipped method records are dropped for ours
    (the same episodes give the same costs; ours are the reference)."""
    ours_names = {r.method for r in ours}
    episodes = {(r.task, r.preset, r.seed) for r in theirs}
    kept = [r for r in ours if (r.task, r.preset, r.seed) in episodes]
    added = [r for r in theirs if r.method not in ours_names]
    return kept + added, len(episodes)


def table(records: list[EpisodeRecord], highlight: set[str] = frozenset()) -> str:
    """The leaderboard in Markdown: one row per method, ranked by the headline score, with
    its interval and the geometric-mean cost ratio to AFFTCFIC per task and preset."""
    scores = headline(records)
    ratios = compare(records, BASE)
    strata = list(ratios)
    header = ["rank", "method", "headline [95 %]",
              *(f"{t.split('/')[-1].removesuffix('-v0')} {p}" for t, p in strata)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    ranked = sorted(scores, key=lambda m: -scores[m]["iqm"] if math.isfinite(scores[m]["iqm"])
                    else math.inf)
    for rank, method in enumerate(ranked, 1):
        h = scores[method]
        cells = []
        for stratum in strata:
            row = ratios[stratum].get(method, {})
            r = row.get("ratio")
            cells.append("1" if method == BASE else "-" if r is None else
                         f"{num(r['ratio'])} [{num(r['low'])}, {num(r['high'])}]")
        name = f"**{method}**" if method in highlight else method
        lines.append(f"| {rank} | {name} | {num(h['iqm'], spec='.1f')} "
                     f"[{num(h['low'], spec='.1f')}, {num(h['high'], spec='.1f')}] | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines) + (
        f"\n\nHeadline: interquartile mean of the per-episode normalised score (0 = {BASE}, "
        f"100 = the {TOP}'s typical improvement), stratified bootstrap interval; cells: "
        f"geometric-mean cost ratio to {BASE} on the same seeds [95 % interval], below 1 "
        f"is better.\n")


def rank_user_scores(path: Path, protocol: str) -> str:
    """The leaderboard with the methods of the user's ``scores.json`` ranked in."""
    version, complete, theirs = read_scores(path)
    if version != protocol:
        raise ValueError(f"{path} holds protocol {version!r} scores, not {protocol!r}")
    ours = shipped(protocol)
    records, episodes = merge(ours, theirs)
    mine = {r.method for r in theirs} - {r.method for r in ours}
    note = ("" if complete else f"On the {episodes} episodes of {path}, a subset: not the "
                                f"full protocol {protocol}.\n\n")
    return note + table(records, highlight=mine)
