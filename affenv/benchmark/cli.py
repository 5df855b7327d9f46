"""``affenv-eval --protocol [v2 | v1]``: score any method under a frozen protocol. ::

    affenv-eval --protocol --methods PD-tuned AFFTCFIC my_ctrl.py:MyController \\
        td3-jump-start-seed1 --out scores/        # v2, the default
    affenv-eval --protocol v2 --methods PD --tasks affenv/ArmWall-v0 --presets hard \\
        --seeds 10000-10019 --out quick/          # a quick look, marked as not the protocol
    affenv-eval --protocol v1 --methods ...       # the frozen v1 (its leaderboard stands)

writes ``scores/scores.json`` (one record per method, task, preset and seed),
``scores/scorecard.md`` and the figures (``performance_profile.png``, ``ratios.png``; v2
also ``components.png``). AFFTCFIC and the protocol's top reference (v2:
Oracle-true-plant; v1: Oracle) are always scored too: every method is compared with
AFFTCFIC, and the headline score runs from AFFTCFIC (0) to the top (100). Finished episodes
are kept in ``scores/.jobs`` until the run ends, so ``--resume`` finishes an interrupted run.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

from affenv.benchmark.leaderboard import rank_user_scores
from affenv.benchmark.methods import check, registered, resolve
from affenv.benchmark.protocol import DEFAULT_PROTOCOL, PROTOCOLS, get_protocol
from affenv.benchmark.scorecard import BASE, write_figures, write_scorecard
from affenv.benchmark.scores import write_scores
from affenv.benchmark.scoring import BATCH_SIZE, make_env, score
from affenv.util import execution as ex
from affenv.util.reporting import parse_seeds


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="affenv-eval --protocol",
                                     description=__doc__.split("\n")[0],
                                     formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    parser.add_argument("--protocol", nargs="?", const=DEFAULT_PROTOCOL, default=DEFAULT_PROTOCOL,
                        help=f"one of {sorted(PROTOCOLS)} (v1 is frozen and kept: its "
                             f"leaderboard stands)")
    parser.add_argument("--methods", nargs="+", default=None,
                        help="registered names, module:attr, path/to/file.py:attr, or an "
                             "affenv-train run folder or model.zip")
    parser.add_argument("--tasks", nargs="+", default=None, help="a subset of the tasks")
    parser.add_argument("--presets", nargs="+", default=None, help="a subset of the presets")
    parser.add_argument("--seeds", type=parse_seeds, default=None,
                        help='a subset of the held-out seeds, e.g. "10000-10019"')
    parser.add_argument("--reference", nargs="+", default=[],
                        help=f"methods to compare with besides {BASE} (among --methods)")
    parser.add_argument("--out", type=Path, default=Path("scores"), help="output folder")
    parser.add_argument("--leaderboard", type=Path, default=None, metavar="SCORES_JSON",
                        help="print the shipped leaderboard with the methods of this "
                             "scores.json ranked in (runs no episode)")
    parser.add_argument("--batch-size", type=int, default=BATCH_SIZE,
                        help="seeds per job of a method that acts on batches (run side by "
                             "side in the task's vector env; 1: one episode per job)")
    parser.add_argument("--no-figures", action="store_true", help="scores and scorecard only")
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    ex.add_arguments(parser, per_core=True)
    return parser


def _subset(parser: argparse.ArgumentParser, flag: str, chosen: list | None,
            valid: tuple) -> tuple:
    if chosen is None:
        return valid
    unknown = [c for c in chosen if c not in valid]
    if unknown:
        parser.error(f"{flag}: unknown {unknown}; valid: {list(valid)}")
    return tuple(dict.fromkeys(chosen))


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        protocol = get_protocol(args.protocol)
    except ValueError as err:
        parser.error(f"--protocol: {err}")
    if args.leaderboard is not None:
        if args.methods:
            parser.error("--leaderboard ranks a finished scores.json: give it without --methods")
        try:
            print(rank_user_scores(args.leaderboard, protocol.version))
        except (OSError, ValueError) as err:
            parser.error(f"--leaderboard {args.leaderboard}: {err}")
        return 0
    if not args.methods:
        parser.error("--methods: give at least one method (or --leaderboard SCORES_JSON)")
    if args.batch_size < 1:
        parser.error(f"--batch-size must be an integer >= 1, got {args.batch_size}")
    tasks = _subset(parser, "--tasks", args.tasks, protocol.tasks)
    presets = _subset(parser, "--presets", args.presets, protocol.presets)
    seeds = _subset(parser, "--seeds", args.seeds, protocol.seeds)
    complete = (tasks, presets, seeds) == (protocol.tasks, protocol.presets, protocol.seeds)
    specs = list(dict.fromkeys(args.methods))
    try:
        methods = {spec: resolve(spec) for spec in specs}
        for name in (protocol.base, protocol.top):  # the comparisons and the headline
            if all(m.name != name for m in methods.values()):
                methods[name] = resolve(name)
        for method in methods.values():
            check(method, tasks[0], make_env)
    except ValueError as err:
        parser.error(f"--methods: {err}")
    names = [m.name for m in methods.values()]
    references = [BASE] + [r for r in args.reference if r != BASE]
    for ref in references[1:]:
        if ref not in names:
            parser.error(f"--reference {ref} is not among the methods {names}; registered: "
                         f"{sorted(registered())}")
    execution = ex.from_args(parser, args, progress=not args.no_progress)
    episodes = protocol.episodes(tasks, presets, seeds)
    if args.backend is None and args.workers is None:
        execution = ex.Execution.per_core(len(methods) * len(episodes), resume=args.resume,
                                          progress=not args.no_progress)
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / ex.JOBS_FOLDER
    start = time.perf_counter()
    try:
        records = score(list(methods), protocol, episodes, execution, store, args.batch_size)
    except (ex.SweepError, KeyboardInterrupt) as err:
        return ex.report_stopped("affenv-eval --protocol", err, store)
    write_scores(args.out / "scores.json", protocol, records, complete)
    command = "affenv-eval " + " ".join(shlex.quote(a) for a in argv)
    write_scorecard(args.out / "scorecard.md", records, protocol.version, complete,
                    references, command)
    if not args.no_figures:
        write_figures(args.out, records)
    ex.clear_store(store)
    print(f"{len(records)} episodes of {len(methods)} methods under protocol "
          f"{protocol.version}{'' if complete else ' (a subset: not the full protocol)'}; "
          f"wrote {args.out}/ in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
