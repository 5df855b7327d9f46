"""Run a command and report its wall time and the peak memory of its whole process tree.

Peak PSS (proportional set size, summed over the command and all its descendants, Ray's
daemons and workers included) and peak summed RSS, sampled every ``--interval`` s from
``/proc`` (Linux)::

    python tools/peak_memory.py -- python studies/robustness_study.py --seeds 0-9

Used for the measured figures of docs/scale.md; ``/usr/bin/time -v`` reports only the
largest single process, which for a Ray run is not the run's footprint.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path


def _descendants(root: int) -> list[int]:
    """``root`` and every live process below it, from the parent fields of /proc/*/stat."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            # the command name may hold spaces and parentheses: split after the last ')'
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    tree, todo = [], [root]
    while todo:
        pid = todo.pop()
        tree.append(pid)
        todo.extend(children.get(pid, []))
    return tree


def tree_memory(root: int) -> tuple[int, int]:
    """Summed (PSS, RSS) in bytes of ``root`` and its live descendants
    (``/proc/PID/smaps_rollup``; processes that end while being read are skipped)."""
    pss = rss = 0
    for pid in _descendants(root):
        try:
            text = Path(f"/proc/{pid}/smaps_rollup").read_text()
        except OSError:
            continue
        for line in text.splitlines():
            key, _, value = line.partition(":")
            if key in ("Pss", "Rss"):
                kib = int(value.split()[0]) * 1024
                if key == "Pss":
                    pss += kib
                else:
                    rss += kib
    return pss, rss


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--interval", type=float, default=0.5, help="sampling period, s")
    parser.add_argument("command", nargs=argparse.REMAINDER,
                        help="the command to run, after --")
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("give the command to run after --")
    start = time.perf_counter()
    child = subprocess.Popen(command)
    peak_pss = peak_rss = 0
    while child.poll() is None:
        pss, rss = tree_memory(child.pid)
        peak_pss, peak_rss = max(peak_pss, pss), max(peak_rss, rss)
        time.sleep(args.interval)
    wall = time.perf_counter() - start
    print(f"peak_memory: exit {child.returncode}, wall {wall:.1f} s, peak PSS "
          f"{peak_pss / 2**20:.0f} MiB, peak RSS {peak_rss / 2**20:.0f} MiB (process tree)",
          file=sys.stderr)
    return child.returncode


if __name__ == "__main__":
    raise SystemExit(main())
