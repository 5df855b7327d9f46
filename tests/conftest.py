"""Shared fixtures: headless pygame, quiet checker warnings."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import affenv  # noqa: E402,F401  (registers the environment IDs)

# ------------------------------------------------------------------ the quick loop's budget
#: seconds one quick (not ``slow``) test may take (setup, call and teardown) on the 2-core
#: machine: the slowest quick test took 6.2 s when this was set (docs/testing.md)
QUICK_TEST_BUDGET = 8.0
#: seconds all quick tests may take together: on two workers, with the ~10 s of start-up
#: and collection, a quick loop under 90 s
QUICK_LOOP_BUDGET = 160.0
_SHOWN = 12


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    """The slowest quick tests against their budget, at the end of every run that has quick
    tests (so that CI's output shows growth when it happens); over budget is marked, not
    failed: a timing is no test of correctness (the brief keeps speed targets in
    benchmarks), and a loaded machine must not turn the suite red."""
    per_test: dict[str, float] = {}
    for reports in terminalreporter.stats.values():
        for report in reports:
            nodeid = getattr(report, "nodeid", None)
            keywords = getattr(report, "keywords", {}) or {}
            if not nodeid or "slow" in keywords or not hasattr(report, "duration"):
                continue
            per_test[nodeid] = per_test.get(nodeid, 0.0) + float(report.duration)
    if not per_test:
        return
    total = sum(per_test.values())
    over = {n: d for n, d in per_test.items() if d > QUICK_TEST_BUDGET}
    write = terminalreporter.write_line
    terminalreporter.section("quick-loop budget")
    write(f"{len(per_test)} quick tests took {total:.0f} s together (budget "
          f"{QUICK_LOOP_BUDGET:.0f} s){'  OVER BUDGET' if total > QUICK_LOOP_BUDGET else ''}; "
          f"each may take {QUICK_TEST_BUDGET:.0f} s: {len(over)} over")
    for nodeid, seconds in sorted(per_test.items(), key=lambda kv: -kv[1])[:_SHOWN]:
        mark = "  OVER BUDGET" if seconds > QUICK_TEST_BUDGET else ""
        write(f"{seconds:6.2f} s  {nodeid}{mark}")
