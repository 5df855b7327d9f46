"""The documentation site builds with warnings as errors (dead internal links and renamed
API names fail it), and the numbers the docs quote from the code are the code's."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


@pytest.mark.slow  # the whole site: every page, the API and five environment animations
def test_the_site_builds_with_warnings_as_errors(tmp_path):
    pytest.importorskip("sphinx", reason="the site needs the docs extra")
    done = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b",
                           "html", "-d", str(tmp_path / "doctrees"), str(DOCS),
                           str(tmp_path / "html")], capture_output=True, text=True,
                          timeout=1200)
    assert done.returncode == 0, done.stderr[-5000:]
    html = tmp_path / "html"
    import affenv

    for env_id in affenv.ENV_IDS:  # a generated page and its animation per registered ID
        name = env_id.split("/")[-1]
        assert (html / "environments" / f"{name}.html").is_file()
        assert (html / "_images" / f"{name}.gif").is_file() or \
            (html / "environments" / f"{name}.gif").is_file()
    api = (html / "api" / "generated").glob("*.html")
    assert {p.stem for p in api} >= {"affenv", "affenv.benchmark", "baselines", "agents"}


def test_the_api_reference_covers_every_package():
    text = (DOCS / "api" / "index.md").read_text()
    assert all(f"   {package}\n" in text for package in ("affenv", "baselines", "agents"))
    assert ":recursive:" in text  # every module below them, affenv.benchmark included


def test_every_registered_id_is_documented_and_every_documented_id_registered():
    import affenv

    named = set()
    for page in [ROOT / "README.md", *DOCS.glob("*.md"), *DOCS.glob("guides/*.md")]:
        named |= set(re.findall(r"affenv/Arm\w+-v\d+", page.read_text()))
    assert named <= set(affenv.ENV_IDS), sorted(named - set(affenv.ENV_IDS))
    environments = (DOCS / "environments.md").read_text()
    assert [i for i in affenv.ENV_IDS if i not in environments] == []


def test_the_mutation_count_the_docs_quote_is_the_lists():
    mutations = importlib.import_module("tools.mutations").MUTATIONS
    text = (DOCS / "testing.md").read_text()
    quoted = re.search(r"`tools/mutations.py`\s*\(one exact textual replacement in a package "
                       r"file; (\d+) entries", text)
    assert quoted and int(quoted.group(1)) == len(mutations)


def test_the_protocol_episode_count_the_docs_quote_is_the_protocols():
    from affenv.benchmark.protocol import V1, V2

    for page, protocol in (("leaderboard.md", V1), ("leaderboard_v2.md", V2)):
        quoted = re.search(r"\((\d+) ten-second episodes per", (DOCS / page).read_text())
        assert quoted and int(quoted.group(1)) == len(protocol.episodes()), page


def _trained_under_v2(method: str) -> bool:
    from agents import pretrained

    return method in pretrained.names() and \
        pretrained.config(method)["env_kwargs"].get("startup_window", 0.0) > 0.0


def test_the_leaderboard_pages_rank_every_registered_method():
    from affenv.benchmark.methods import registered

    for page in ("leaderboard.md", "leaderboard_v2.md"):
        block = (DOCS / page).read_text().split("<!-- leaderboard:start -->")[1]
        ranked = set(re.findall(r"^\| \d+ \| ([^|]+?) \|", block, flags=re.M))
        missing = sorted(set(registered()) - ranked)
        # v1 was frozen before the v2-only references existed, and agents trained under
        # v2's cost (a start-up window) are ranked on v2 only (leaderboard.md says so)
        if page == "leaderboard.md":
            missing = [m for m in missing if m not in ("ConstantGains-v2", "Oracle-true-plant",
                                                       "PD-tuned", "CT-tuned")
                       and not _trained_under_v2(m)]
        assert missing == [], (page, missing)
