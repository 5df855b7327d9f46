"""Speed benchmark: see ``affenv-bench --help`` (the installed console entry point)."""

from baselines.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
