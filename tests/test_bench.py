"""affenv-bench in a tiny configuration, so that the benchmark cannot rot."""

from __future__ import annotations

import importlib.util
import json

import pytest

from baselines import bench


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
def test_bench_tiny_run_writes_expected_json(tmp_path):
    cases = ["pymunk_floor", "armwall", "paired", "closed_loop", "residual"]
    if importlib.util.find_spec("mujoco") is not None:
        cases.insert(0, "reacher")
    out = tmp_path / "bench.json"
    assert bench.main(["--cases", *cases, "--steps", "50", "--repeats", "1",
                       "--json", str(out)]) == 0
    report = json.loads(out.read_text())
    assert {"machine", "steps", "repeats", "results", "summary"} <= set(report)
    assert report["machine"]["cores"] >= 1
    results = report["results"]
    for case in ("pymunk_floor", "armwall") + (("reacher",) if "reacher" in cases else ()):
        assert results[case]["steps_per_s"] > 0, results[case]
        assert results[case]["peak_rss_mib"] > 0
    assert results["pymunk_floor"]["in_contact"]
    for name in bench.CLOSED_LOOP_CONTROLLERS:
        assert results["closed_loop"][name]["realtime_factor"] > 0
    assert "skipped" in results["residual"] or results["residual"]["steps_per_s"] > 0
    paired = results["paired"]
    assert "skipped" in paired or (len(paired["ratios"]) == 1 and paired["ratio_median"] > 0)
    assert "armwall_vs_floor" in report["summary"]
    if "reacher" in cases:
        assert report["summary"]["armwall_vs_reacher"] > 0


@pytest.mark.slow  # processes or a study: out of the quick loop (kills no mutation)
@pytest.mark.parametrize("n_envs", [4])
def test_bench_batched_case_all_modes(n_envs):
    result = bench.run_case_in_subprocess("batched", steps=20, repeats=1, n_envs=n_envs)
    assert "error" not in result, result
    assert result["n_envs"] == n_envs
    for mode in bench.BATCHED_MODES:
        assert result[mode]["realtime_factor"] > 0
    assert result["two_processes"]["envs_per_worker"] == n_envs // 2


def test_bench_table_case_reports_every_row_as_a_ratio():
    pytest.importorskip("mujoco")
    result = bench.run_case_in_subprocess("table", steps=40, repeats=2, n_envs=4,
                                          batched_steps=5)
    assert "error" not in result, result
    assert set(result["rows"]) == set(bench.TABLE_ROWS)
    for row in result["rows"].values():
        assert len(row["ratios"]) == 2 and row["ratio_median"] > 0
        assert row["target"] > 0
    assert len(result["load"]["before"]) == 3
    summary = bench.summarise({"table": result})
    assert all(f"target_table_{row}" in summary for row in bench.TABLE_ROWS)


@pytest.mark.slow
def test_bench_first_call_case_compiles_then_loads():
    result = bench.run_case_in_subprocess("first_call", steps=1, repeats=1)
    assert "error" not in result, result
    assert result["warm_cache_hits"] == 1  # the one AFFTCFIC kernel, loaded from the cache
    assert result["cold_s_median"] > result["warm_s_median"] > 0
