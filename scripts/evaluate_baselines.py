"""Reproduce the paper's simulation study: see ``affenv-eval --help``.

A thin wrapper so the script runs from a checkout (``python scripts/evaluate_baselines.py``);
the installed console entry point ``affenv-eval`` calls the same function.
"""

from baselines.evaluate import main

if __name__ == "__main__":
    raise SystemExit(main())
