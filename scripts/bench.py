"""Speed benchmark: see ``affenv-bench --help`` (the installed console entry point)."""

from affenv.bench import main

if __name__ == "__main__":
    raise SystemExit(main())
