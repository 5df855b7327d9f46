"""docs/residual_study.md's comparisons restated on protocol v1, from the shipped leaderboard.

    python studies/residual_on_protocol.py

reads ``affenv/benchmark/data/leaderboard_v1.json.gz`` (``tools/leaderboard.py``: 100
held-out seeds per preset, both tasks) and writes the block ``protocol_v1`` of
docs/residual_study.md: for every learned method and the constant gains, per task and preset, the
geometric-mean cost ratio to AFFTCFIC and to the constant gains with their intervals and
win rates, and the bars in the protocol's terms (an interval entirely below 1).
"""

from __future__ import annotations

from pathlib import Path

from affenv.benchmark.leaderboard import shipped
from affenv.benchmark.scorecard import BASE, compare
from affenv.util.reporting import format_number as num
from affenv.util.reporting import write_marked_block

ROOT = Path(__file__).resolve().parents[1]
CONSTANT = "ConstantGains"
NOT_LEARNED = {"PD", "AFIC", "AFFTCFIC", "AFFTCFIC-tuned", "Oracle"}


def _cell(row: dict | None) -> tuple[str, bool]:
    """``"ratio [low, high], win rate"`` and whether the interval lies below 1."""
    if row is None or "ratio" not in row:
        return "-", False
    r = row["ratio"]
    return (f"{num(r['ratio'])} [{num(r['low'])}, {num(r['high'])}], "
            f"{num(row['win_rate'], spec='.0%')}", r["high"] < 1.0)


def main() -> int:
    records = shipped("v1")
    methods = sorted({r.method for r in records} - NOT_LEARNED)
    against_base, against_constant = compare(records, BASE), compare(records, CONSTANT)
    lines = ["| task | preset | method | ratio to AFFTCFIC [95 %], win rate | "
             "ratio to the constant gains [95 %], win rate | failures | bars met |",
             "|---|---|---|---|---|---|---|"]
    for stratum, rows in against_base.items():
        for method in methods:
            if method not in rows:
                continue
            base_text, base_met = _cell(rows[method])
            constant_text, constant_met = (("(reference)", False) if method == CONSTANT
                                           else _cell(against_constant[stratum].get(method)))
            bars = [name for name, met in (("base", base_met), ("constant", constant_met))
                    if met]
            verdict = ("one episode: no interval" if rows[method]["n"] < 2
                       else ", ".join(bars) or "none")
            lines.append(f"| {stratum[0].split('/')[-1]} | {stratum[1]} | {method} | "
                         f"{base_text} | {constant_text} | {rows[method]['failures']} | "
                         f"{verdict} |")
    block = "\n".join([
        "Restated on protocol v1 (docs/protocol.md): the shipped leaderboard's records, 100 "
        "held-out seeds per preset (10000-10099; `nominal` one), both tasks, the protocol's "
        "cost (no correction-effort term). A bar is met where the geometric-mean cost ratio's "
        "95 % interval lies entirely below 1 (`base`: against AFFTCFIC; `constant`: against "
        "the tuned constant gains). Made by `python studies/residual_on_protocol.py`.", "",
        *lines])
    write_marked_block(ROOT / "docs" / "residual_study.md", block, "protocol_v1")
    print(block)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
