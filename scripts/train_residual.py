"""Train a residual RL agent (the same as the ``affenv-train`` console entry).

    python scripts/train_residual.py --algo sac --seed 0 --out runs/
"""

from agents.train import main

if __name__ == "__main__":
    raise SystemExit(main())
