"""affenv-eval end to end on a short scenario: files, keys and figures."""

import json

import pytest

from baselines.evaluate import main, parse_seeds


def test_parse_seeds():
    assert parse_seeds("0") == [0]
    assert parse_seeds("0-3") == [0, 1, 2, 3]
    assert parse_seeds("1,4,7") == [1, 4, 7]


def test_evaluate_writes_figures_and_metrics(tmp_path, capsys):
    out = tmp_path / "res"
    # --workers 1: the outputs, without worker start-up (the per-core default is tested in
    # tests/test_faults.py)
    code = main(["--duration", "0.6", "--seeds", "0-1", "--out", str(out), "--no-progress",
                 "--workers", "1"])
    assert code == 0
    for name in ("fig4_tracking", "fig5_errors", "fig6_force", "fig7_control", "fig8_alpha"):
        path = out / f"{name}.png"
        assert path.exists() and path.stat().st_size > 10_000
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics) == {"PD", "AFIC", "AFFTCFIC", "AFFTCFIC-tuned", "Oracle"}
    entry = metrics["AFFTCFIC"]
    assert entry["metrics"]["n_seeds"] == 2 and len(entry["per_seed"]) == 2
    assert entry["controller_config"]["k1"] == 6.0
    assert entry["env_config"]["dt"] == 1e-3
    assert "| AFFTCFIC |" in (out / "metrics.md").read_text()
    assert "wrote" in capsys.readouterr().out


def test_evaluate_rejects_bad_input(tmp_path):
    with pytest.raises(SystemExit):
        main(["--controllers", "LQR", "--out", str(tmp_path)])
    with pytest.raises(SystemExit):
        main(["--env-kwargs", '{"wall_stiffness": -1}', "--out", str(tmp_path),
              "--no-progress"])
