"""End to end: a raftbox quick run (params/quick.ini) analysed by the raftan CLI.

Skipped only when ./raftbox has not been built (``make``).
"""

import json
import os
import subprocess

import numpy as np
import pytest
from click.testing import CliRunner

from raftan.cli import main
from raftan.fronts import find_jamming

from raftan_fixtures import repo_root
from test_raftan_cli import lookup, unconditional_json_keys

RAFTBOX = os.path.join(repo_root(), "raftbox")
QUICK = os.path.join(repo_root(), "params", "quick.ini")

pytestmark = pytest.mark.skipif(not os.access(RAFTBOX, os.X_OK),
                                reason="./raftbox not built (run make)")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("e2e") / "quick.h5"
    subprocess.run([RAFTBOX, QUICK, "-o", str(out), "--quiet"], check=True, timeout=900,
                   cwd=repo_root())
    return out


@pytest.fixture(scope="module")
def quick_doc(quick_run, tmp_path_factory):
    js = tmp_path_factory.mktemp("e2e_json") / "quick.json"
    r = CliRunner().invoke(main, ["analyze", str(quick_run), "--json", str(js)])
    assert r.exit_code == 0, r.output + r.stderr
    return json.loads(js.read_text())


def test_jamming_found(quick_doc):
    j = quick_doc["jamming"]
    assert quick_doc["status"] == "ok" and j["jammed"]
    assert quick_doc["series"]["time"][0] < j["t_star"] < quick_doc["series"]["time"][-1]
    assert 0.6 < j["phi_star"] < 0.9
    assert 0 < j["W_star"] < j["R_star"]


def test_jamming_time_steady_when_the_run_is_cut_shorter(quick_doc):
    """The shipped quick.ini run jams with the default settings, t* at the end of the peak's
    second rise (about 37 tau; the first rise ends on a shoulder at about 12 tau, the
    plateau is reached at about 32), and the same run stopped at 0.6 or 0.8 of its length
    in ln t past t* finds t* within its 68% interval."""
    j = quick_doc["jamming"]
    assert j["jammed"] and 25 < j["t_star"] < 50
    assert j["t_star_lo"] <= j["t_star_hi"] and j["creep_ratio"] < 0.25
    t = np.array(quick_doc["series"]["time"])
    peak = np.array(quick_doc["series"]["phi_peak"], dtype=float)
    x_star, x_end = np.log(j["t_star"]), np.log(t[-1])
    for part in (0.6, 0.8):
        n = int(np.searchsorted(np.log(t), x_star + part * (x_end - x_star)))
        cut = find_jamming(t[:n], peak[:n], quick_doc["phi_0"])
        assert cut.jammed, part
        assert j["t_star_lo"] <= cut.t_star <= j["t_star_hi"], part


def test_cracks_present_and_steady_after_jamming(quick_doc):
    """N(t) > 0 from t* on, and steady: from 2 t* on every count is within 40% of the median
    of those counts (the quick raft is small, R* ~ 17 d and W* ~ 6 d). Faces are fitted, and
    the headline alpha is over cracks that have both."""
    c = quick_doc["cracks"]
    assert c["N"] > 0 and c["N_min"] > 0
    t_star = quick_doc["jamming"]["t_star"]
    later = [n for t, n in zip(c["times"], c["N_series"]) if t >= 2 * t_star]
    assert len(later) >= 5
    median = sorted(later)[len(later) // 2]
    assert all(abs(n - median) <= 0.4 * median for n in later)
    a = quick_doc["alpha"]
    assert a["n_faces"] > 0 and 0 < a["n_cracks_measured"] <= a["N"]
    assert a["n_faces"] >= 2 * a["n_cracks_measured"]
    assert 0 < a["mean_deg"] < 90


def test_exponents_near_three_quarters(quick_doc):
    e = quick_doc["exponents"]
    assert e["R_s"]["exponent"] == pytest.approx(0.75, abs=0.01)
    for k in ("R_L", "R_T"):
        assert e[k]["exponent"] == pytest.approx(0.75, abs=0.05), k
    assert e["W"]["exponent"] == pytest.approx(0.75, abs=0.1)


def test_json_has_every_documented_key(quick_doc):
    for k in unconditional_json_keys():     # quick.ini has no run.stress: no stress block
        lookup(quick_doc, k)


def test_info_and_self_compare(quick_run):
    r = CliRunner().invoke(main, ["info", str(quick_run)])
    assert r.exit_code == 0 and "raftbox" in r.output
    r = CliRunner().invoke(main, ["compare", str(quick_run), str(quick_run)])
    assert r.exit_code == 0, r.output
