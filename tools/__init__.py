"""Maintenance tools of the affenv repository (not shipped): run as ``python tools/<name>.py``;
tests import them as modules (pytest puts the repository root on ``sys.path``)."""
