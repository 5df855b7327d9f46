"""Shared fixtures: headless pygame, quiet checker warnings."""

import os

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")

import affenv  # noqa: E402,F401  (registers the environment IDs)
