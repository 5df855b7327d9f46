"""Every scores file a command reads is checked before anything is ranked
(``affenv.benchmark.scores``): a tampered or broken file gets an error naming the record
and the rule; a user's method under a shipped name is ranked apart, visibly."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from affenv.benchmark import V1
from affenv.benchmark import leaderboard as leaderboard_module
from affenv.benchmark.protocol import EpisodeRecord
from affenv.benchmark.scores import ScoresFileError, check_scores, read_scores, write_scores

WALL = "affenv/ArmWall-v0"


def _records(method, costs, preset="hard"):
    return [EpisodeRecord(protocol="v1", method=method, task=WALL, preset=preset,
                          seed=10_000 + i, cost=float(c), cost_tracking=float(c),
                          cost_force=0.0, failure=False, failure_reason=None,
                          completed_steps=10_000, rms_error_x_after_2s=0.0,
                          rms_error_y_after_2s=0.0, peak_contact_force=0.0, impacts=0,
                          contact_time=0.0)
            for i, c in enumerate(costs)]


BASE_COSTS = np.linspace(2.0, 6.0, 10)


def _valid_payload(tmp_path):
    path = tmp_path / "mine.json"
    write_scores(path, V1, _records("Mine", BASE_COSTS / 3) + _records("AFFTCFIC", BASE_COSTS)
                 + _records("Oracle", BASE_COSTS / 4), complete=False)
    return json.loads(path.read_text())


def _tamper_record(index, **changes):
    def change(payload):
        payload["records"][index].update(changes)
    return change


def _drop_field(name):
    def change(payload):
        del payload["records"][0][name]
    return change


def _duplicate(payload):
    payload["records"].append(dict(payload["records"][3]))


def _failed_below_charge(payload):
    payload["records"][0].update(failure=True, failure_reason="joint speed above 200.0 rad/s",
                                 completed_steps=5_000, cost=3.0)


def _complete_claimed(payload):
    payload["seeds_complete"] = True


TAMPERED = {
    "negative cost": (_tamper_record(0, cost=-1.0), r"record 0 .*cost -1.0 must be finite "
                                                    r"and >= 0"),
    "NaN cost, not failed": (_tamper_record(2, cost=None), r"record 2 .*cost nan must be "
                                                           r"finite"),
    "seed not the protocol's": (_tamper_record(1, seed=42), r"seed 42 is not one of protocol "
                                                            r"v1's seeds of 'hard'"),
    "nominal's other seed": (_tamper_record(1, preset="nominal"), r"deterministic preset "
                                                                  r"'nominal' has the one seed"),
    "unknown preset": (_tamper_record(0, preset="brutal"), r"preset 'brutal' is not one"),
    "unknown task": (_tamper_record(0, task="affenv/ArmFree-v0"), r"task 'affenv/ArmFree-v0'"),
    "duplicate episode": (_duplicate, r"the same \(method, task, preset, seed\) as record 3"),
    "record of another protocol": (_tamper_record(0, protocol="v0"), r"protocol 'v0' in a "
                                                                     r"protocol v1 file"),
    "missing field": (_drop_field("completed_steps"), r"missing \['completed_steps'\]"),
    "unknown field": (_tamper_record(0, score=1.0), r"unknown \['score'\]"),
    "wrong type": (_tamper_record(0, seed="10000"), r"field 'seed' must be int"),
    "bool as a number": (_tamper_record(0, impacts=True), r"field 'impacts' must be int"),
    "short episode, not failed": (_tamper_record(0, completed_steps=9_000),
                                  r"completes all 10000 physics steps, this one says 9000"),
    "failed, no reason": (_tamper_record(0, failure=True, cost=200.0, completed_steps=0),
                          r"must name its failure_reason"),
    "failed, below its charge": (_failed_below_charge, r"below the failure charge 50.0 of "
                                                       r"the 5000 physics steps"),
    "complete claimed": (_complete_claimed, r"'seeds_complete' is true, but method 'Mine' "
                                            r"holds 10 of protocol v1's 802"),
}


@pytest.mark.parametrize("kind", list(TAMPERED))
def test_a_tampered_scores_file_is_refused_naming_the_record_and_the_rule(kind, tmp_path):
    tamper, message = TAMPERED[kind]
    payload = _valid_payload(tmp_path)
    check_scores(payload)  # untampered: fine
    tamper(payload)
    with pytest.raises(ScoresFileError, match=message):
        check_scores(payload, "mine.json")


@pytest.mark.parametrize("text, message", [
    ("{", "not JSON"),
    ('{"records": []}', "not a scores.json"),
    ('{"protocol": "v9", "records": [{}]}', "unknown protocol 'v9'"),
    ('{"protocol": "v1", "records": []}', "non-empty list"),
    ('{"protocol": "v1", "seeds_complete": "yes", "records": [{}]}', "true or false"),
    ('{"protocol": "v1", "records": [3]}', "record 0: a record must be a JSON object"),
])
def test_a_file_that_is_no_scores_file_is_refused(text, message, tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(ScoresFileError, match=message):
        read_scores(path)


def test_a_diverged_policys_record_is_valid(tmp_path):
    """The record the scorer writes for a policy that diverged: a failure with no trace,
    NaN terms, the whole episode at the failure cost."""
    payload = _valid_payload(tmp_path)
    payload["records"][0].update(failure=True, failure_reason="policy diverged: x",
                                 completed_steps=0, cost=100.0, cost_tracking=None,
                                 cost_force=None)
    _, _, records = check_scores(payload)
    assert math.isnan(records[0].cost_tracking)


def test_a_gz_scores_file_holds_the_same_records_in_the_same_bytes(tmp_path):
    """The shipped leaderboards are gzip-compressed scores files: the same records read
    back, the same bytes for the same records (no time stamp), a broken file named."""
    records = _records("AFFTCFIC", BASE_COSTS) + _records("PD", BASE_COSTS * 2)
    a, b = tmp_path / "a.json.gz", tmp_path / "b.json.gz"
    write_scores(a, V1, records, complete=False)
    write_scores(b, V1, records, complete=False)
    assert a.read_bytes() == b.read_bytes()
    assert read_scores(a) == ("v1", False, records)
    (tmp_path / "c.json.gz").write_bytes(b"not gzip")
    with pytest.raises(ScoresFileError, match="c.json.gz: not JSON"):
        read_scores(tmp_path / "c.json.gz")
    from affenv.benchmark.leaderboard import LEADERBOARD_FILES, shipped

    assert all(path.suffix == ".gz" and path.is_file() for path in LEADERBOARD_FILES.values())
    assert "td3-scratch-seed2" not in {r.method for r in shipped("v2")}  # the duplicate


def test_shipping_a_leaderboard_needs_every_episode_of_every_method(tmp_path, monkeypatch):
    from affenv.benchmark import leaderboard

    monkeypatch.setitem(leaderboard.LEADERBOARD_FILES, "v1", tmp_path / "board.json.gz")
    full = [EpisodeRecord(protocol="v1", method=m, task=t, preset=p, seed=s, cost=1.0,
                          cost_tracking=1.0, cost_force=0.0, failure=False,
                          failure_reason=None, completed_steps=V1.physics_steps,
                          rms_error_x_after_2s=0.0, rms_error_y_after_2s=0.0,
                          peak_contact_force=0.0, impacts=0, contact_time=0.0)
            for m in ("A", "B") for t, p, s in V1.episodes()]
    assert leaderboard.ship("v1", full) == tmp_path / "board.json.gz"
    assert read_scores(tmp_path / "board.json.gz") == ("v1", True, full)
    with pytest.raises(ValueError, match=r"not complete: \['B'\]"):
        leaderboard.ship("v1", full[:-1])


@pytest.fixture
def shipped_small(tmp_path, monkeypatch):
    ours = (_records("AFFTCFIC", BASE_COSTS) + _records("Oracle", BASE_COSTS / 4)
            + _records("PD", BASE_COSTS * 2))
    path = tmp_path / "leaderboard_v1.json"
    write_scores(path, V1, ours, complete=False)
    # the shipped file of this test is a subset: shipped() asks for a complete run
    monkeypatch.setattr(leaderboard_module, "shipped", lambda protocol: ours)
    return ours


def _leaderboard(path, capsys):
    from baselines.evaluate import main

    code = main(["--protocol", "v1", "--leaderboard", str(path)])
    return code, capsys.readouterr()


def test_the_leaderboard_command_refuses_a_tampered_file_before_ranking(tmp_path, capsys,
                                                                        shipped_small):
    payload = _valid_payload(tmp_path)
    payload["records"][4]["cost"] = -0.5
    path = tmp_path / "tampered.json"
    path.write_text(json.dumps(payload))
    with pytest.raises(SystemExit) as stop:
        _leaderboard(path, capsys)
    assert stop.value.code == 2
    out, err = capsys.readouterr()
    assert "| rank |" not in out
    assert "record 4 ('Mine', 'affenv/ArmWall-v0', 'hard', 10004)" in err
    assert "must be finite and >= 0" in err


def test_a_users_method_under_a_shipped_name_is_ranked_apart(tmp_path, capsys,
                                                             shipped_small):
    """The user's own AFFTCFIC and Oracle records (every run scores them) equal ours and
    are ours; a user's 'PD' with other costs is another method: a separate row, marked."""
    path = tmp_path / "mine.json"
    write_scores(path, V1, _records("Mine", BASE_COSTS / 3) + _records("AFFTCFIC", BASE_COSTS)
                 + _records("Oracle", BASE_COSTS / 4) + _records("PD", BASE_COSTS / 2),
                 complete=False)
    code, captured = _leaderboard(path, capsys)
    assert code == 0
    rows = [line.split("|")[2].strip() for line in captured.out.splitlines()
            if line.startswith("| ") and "rank" not in line]
    assert rows == ["Oracle", "**Mine**", "**PD (yours)**", "AFFTCFIC", "PD"]
    assert "Your method 'PD' is not the shipped PD" in captured.out
