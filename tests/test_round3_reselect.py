"""studies/round3_reselect.py: selection on the bar's presets uses validation seeds only."""

from __future__ import annotations

import argparse
import importlib

import pytest

reselect = importlib.import_module("studies.round3_reselect")


def test_validation_seeds_parse_and_the_protocols_are_refused():
    assert reselect.validation_seeds("20000-20049") == list(range(20000, 20050))
    with pytest.raises(argparse.ArgumentTypeError, match="overlaps the protocol"):
        reselect.validation_seeds("10090-10110")
    with pytest.raises(argparse.ArgumentTypeError, match="is empty"):
        reselect.validation_seeds("20049-20000")


def test_a_run_without_checkpoints_is_refused_by_name(tmp_path):
    run = tmp_path / "some-run"
    (run / "checkpoints").mkdir(parents=True)
    with pytest.raises(SystemExit, match="some-run"):
        reselect.checkpoints(run, tmp_path / "out")
