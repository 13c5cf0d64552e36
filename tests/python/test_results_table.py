"""docs/reproduce.md's results table is the committed 200 d report's (generated, never
edited by hand), and the generator puts exactly the report's claims and verdicts there."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from raftan.reproduce.results_table import END, block, splice

ROOT = Path(__file__).resolve().parents[2]
REPORT = ROOT / "docs" / "reproduce-200" / "report.json"


def test_the_pages_table_is_the_committed_reports():
    if not REPORT.exists():
        pytest.skip("no committed report at docs/reproduce-200 (make paper writes it)")
    text = (ROOT / "docs" / "reproduce.md").read_text(encoding="utf-8")
    assert splice(text, block(REPORT, ROOT / "docs")) == text, "run make results-table"
    # One generated copy: the README links to it.
    assert END not in (ROOT / "README.md").read_text(encoding="utf-8")


def test_generated_block_carries_each_claim_and_verdict(tmp_path):
    doc = {"title": "t", "about": [], "claims": [
        {"key": "a", "claim": "R_L ~ t^(3/4)", "paper": "Fig. 2b", "rule": "r", "runs": 3,
         "verdict": "holds", "checks": [{"label": "dgamma 3", "measured": "0.77 ± 0.01",
                                         "verdict": "holds", "why": ""}]},
        {"key": "b", "claim": "no new cracks | after t*", "paper": "text", "rule": "r",
         "runs": 2, "verdict": "does not hold",
         "checks": [{"label": "dgamma 3", "measured": "7 born", "verdict": "does not hold",
                     "why": ""}, {"label": "dgamma 6", "measured": "5 born",
                                  "verdict": "does not hold", "why": ""}]}]}
    report = tmp_path / "docs" / "report.json"
    report.parent.mkdir()
    report.write_text(json.dumps(doc))
    new = block(report, tmp_path)
    rows = new.splitlines()[3:-1]
    assert len(rows) == 2
    assert rows[0].endswith("| holds |") and "0.77 ± 0.01" in rows[0]
    assert rows[1].endswith("| does not hold |") and "no new cracks \\| after t*" in rows[1]
    assert "dgamma 3: 7 born<br>dgamma 6: 5 born" in rows[1]
    readme = f"# x\n\nbefore\n{new.splitlines()[0]}\nstale table\n{END}\nafter\n"
    spliced = splice(readme, new)
    assert "stale table" not in spliced and spliced.endswith("after\n")
    assert spliced.startswith("# x\n\nbefore\n") and new in spliced
    with pytest.raises(ValueError):
        splice("# no markers\n", new)
