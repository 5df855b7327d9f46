"""The leaderboard: every shipped method under the full protocol, and yours ranked in.

The records of the committed leaderboard run ship with the package
(:data:`LEADERBOARD_FILES`, a gzip-compressed ``scores.json`` per protocol, made by
``python tools/leaderboard.py --protocol ...``). ``affenv-eval --protocol v2 --leaderboard
my_scores.json`` ranks the methods of a user's ``scores.json`` among them without running
any of ours again: on the episodes the user's file holds (all of the protocol's for a full
run), with the same AFFTCFIC and top-reference records for every method. The file is
checked first (:mod:`affenv.benchmark.scores`).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from affenv.benchmark.protocol import EpisodeRecord, get_protocol
from affenv.benchmark.scorecard import BASE, compare, headline, headline_references
from affenv.benchmark.scores import read_scores
from affenv.util.reporting import format_number as num
from affenv.util.reporting import provenance

DATA = Path(__file__).resolve().parent / "data"
#: the shipped leaderboard records of each protocol
LEADERBOARD_FILES = {"v1": DATA / "leaderboard_v1.json.gz", "v2": DATA / "leaderboard_v2.json.gz"}


def shipped(protocol: str) -> list[EpisodeRecord]:
    """The shipped leaderboard records of ``protocol``."""
    path = LEADERBOARD_FILES.get(protocol)
    if path is None or not path.is_file():
        raise ValueError(f"no leaderboard is shipped for protocol {protocol!r}")
    version, complete, records = read_scores(path)
    if version != protocol or not complete:
        raise ValueError(f"{path} is not a complete {protocol} run")
    return records


#: a user's record of a shipped method's name is that method if its cost is ours within this
#: (relative): the pinned costs' tolerance
SAME_COST = 1e-9
#: how far (relative) a reference's cost scored anew may lie from its shipped record
#: (``tools/leaderboard.py --add``, ``tools/rescore_references.py``): a refactor may move
#: costs by round-off, a change of behaviour moves them more and asks for a full rescore
REFERENCE_TOLERANCE = 1e-6


def _same_cost(a: float, b: float) -> bool:
    return abs(a - b) <= SAME_COST * max(abs(a), abs(b))


def merge(ours: list[EpisodeRecord], theirs: list[EpisodeRecord]
          ) -> tuple[list[EpisodeRecord], int, dict[str, str]]:
    """Our records and the user's methods on the user's episodes: ``(records, episodes,
    renamed)``. A user's method named as one of ours (the AFFTCFIC and Oracle records that
    every run scores) whose costs are ours (:data:`SAME_COST`) is ours and is dropped for
    our records; one whose costs differ on any episode is another method under a shipped
    name: it stays, as ``"NAME (yours)"``, listed in ``renamed``."""
    ours_cost = {(r.method, r.task, r.preset, r.seed): r.cost for r in ours}
    ours_names = {r.method for r in ours}
    taken = ours_names | {r.method for r in theirs}
    renamed: dict[str, str] = {}
    for r in theirs:
        if r.method in ours_names and r.method not in renamed:
            key = (r.method, r.task, r.preset, r.seed)
            if key not in ours_cost or not _same_cost(r.cost, ours_cost[key]):
                new = f"{r.method} (yours)"
                while new in taken:
                    new += "'"
                renamed[r.method] = new
                taken.add(new)
    episodes = {(r.task, r.preset, r.seed) for r in theirs}
    kept = [r for r in ours if (r.task, r.preset, r.seed) in episodes]
    added = [dataclasses.replace(r, method=renamed[r.method]) if r.method in renamed else r
             for r in theirs if r.method not in ours_names or r.method in renamed]
    return kept + added, len(episodes), renamed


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
    _, top = headline_references(records)
    protocols = sorted({r.protocol for r in records})
    return "\n".join(lines) + (
        f"\n\nHeadline: interquartile mean of the per-episode normalised score (0 = {BASE}, "
        f"100 = {top}'s typical improvement), stratified bootstrap interval; cells: "
        f"geometric-mean cost ratio to {BASE} on the same seeds [95 % interval], below 1 "
        f"is better. Protocol {', '.join(protocols)}; ranked by {provenance()}.\n")


def rank_user_scores(path: Path, protocol: str) -> str:
    """The leaderboard with the methods of the user's ``scores.json`` ranked in (the file
    checked first: :func:`affenv.benchmark.scores.read_scores`)."""
    version, complete, theirs = read_scores(path)
    if version != protocol:
        raise ValueError(f"{path} holds protocol {version!r} scores, not {protocol!r}")
    ours = shipped(protocol)
    records, episodes, renamed = merge(ours, theirs)
    mine = ({r.method for r in theirs} - {r.method for r in ours}) | set(renamed.values())
    note = ("" if complete else f"On the {episodes} episodes of {path}, a subset: not the "
                                f"full protocol {protocol}.\n\n")
    for name, new in renamed.items():
        note += (f"Your method {name!r} is not the shipped {name} (its costs differ on the "
                 f"same episodes): ranked as {new!r}.\n\n")
    return note + table(records, highlight=mine)


def add_to_shipped(protocol: str, new: list[EpisodeRecord]) -> list[EpisodeRecord]:
    """The shipped records with ``new``'s methods replaced by ``new`` (``tools/leaderboard.py
    --add``). The references that every run scores (the protocol's base and top) must
    reproduce the shipped costs within :data:`REFERENCE_TOLERANCE` (relative), else a
    ``ValueError``."""
    old = shipped(protocol)
    old_cost = {(r.method, r.task, r.preset, r.seed): r.cost for r in old}
    spec = get_protocol(protocol)
    for r in new:
        key = (r.method, r.task, r.preset, r.seed)
        if r.method in (spec.base, spec.top) and not math.isclose(
                old_cost.get(key, r.cost), r.cost, rel_tol=REFERENCE_TOLERANCE):
            raise ValueError(f"{key}: cost {r.cost!r} differs from the shipped "
                             f"{old_cost[key]!r} by more than {REFERENCE_TOLERANCE:g} "
                             f"(relative): rescore every shipped method")
    methods = {r.method for r in new}
    return [r for r in old if r.method not in methods] + new


def imported_records(path: Path, renames: list[str], protocol: str = "v1"
                     ) -> tuple[list[EpisodeRecord], int]:
    """``tools/leaderboard.py --import``: the records of ``path`` (a scores file of
    ``protocol``) whose method ``renames`` (``OLD=NEW``) names, renamed to NEW, and the
    number of episodes checked: NEW's first seed of every task and preset, scored now under
    ``protocol``, must give the imported record (all but ``wall_seconds``), else a
    ``ValueError``."""
    from affenv.benchmark.scoring import score_episode

    mapping = dict(pair.split("=", 1) for pair in renames)
    version, _, records = read_scores(path)
    if version != protocol:
        raise ValueError(f"{path} holds protocol {version}'s records, not {protocol}'s: "
                         f"import it with --protocol {version}")
    unknown = set(mapping) - {r.method for r in records}
    if unknown:
        raise ValueError(f"--rename: {sorted(unknown)} not among {path}'s methods")
    new = [dataclasses.replace(r, method=mapping[r.method]) for r in records
           if r.method in mapping]
    first: dict[tuple[str, str, str], EpisodeRecord] = {}
    for r in sorted(new, key=lambda r: r.seed):
        first.setdefault((r.method, r.task, r.preset), r)
    for r in first.values():
        again = EpisodeRecord.from_dict(score_episode(r.method, r.task, r.preset, r.seed,
                                                      protocol))
        if dataclasses.replace(again, wall_seconds=r.wall_seconds) != r:
            raise ValueError(f"{r.method} {r.task} {r.preset} seed {r.seed}: scored now "
                             f"{again}, imported {r}; not the same method")
    return new, len(first)


def ship(protocol: str, records: list[EpisodeRecord]) -> Path:
    """Write ``records`` (a complete run of ``protocol``) as the shipped leaderboard
    (:data:`LEADERBOARD_FILES`, package data), checked as every scores file is read;
    returns the file."""
    from affenv.benchmark.scores import incomplete_methods, write_scores

    spec = get_protocol(protocol)
    short = sorted(incomplete_methods(records, spec))
    if not records or short:
        raise ValueError(f"the shipped {protocol} leaderboard needs every episode of the "
                         f"protocol for every method; not complete: {short}")
    path = LEADERBOARD_FILES[protocol]
    write_scores(path, spec, records, True)
    read_scores(path)
    return path
