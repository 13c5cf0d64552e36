"""raftan on a corpus of damaged and hostile trajectories (issue 31; tests/corrupt/make_corpus.py).

Every case goes through ``raftan info``, ``analyze`` and ``export``, in one worker process
that gives each command HANG_S seconds (then faulthandler kills it, with the stack). Each
command must end one of two ways:

- exit 0 with what the clean file gives (the damage missed what is read), or, only where
  every damaged byte lies in data HDF5 keeps without a checksum (raw data, global heaps:
  no reader can tell), with other output;
- exit 2 with one line ``raftan: error: FILE: ...`` within LIMIT_S seconds.

Never a hang, a traceback, a crash or another exit status. The table of outcomes is printed
(docs/reliability.md, "Hostile input: raftan", quotes it). A sample also runs through the
``raftan`` executable, with a time limit.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "corrupt"))
import make_corpus  # noqa: E402

STRIDE = 8              # every 8th byte of the first 4 KiB: 512 single-byte flips
RANDOM_CASES = 60
HANG_S = 60             # a command still running after this is a hang: the worker dies
LIMIT_S = 10.0          # a refusal takes longer than this on a loaded 2-core machine: a fail

_WORKER = textwrap.dedent("""
    import faulthandler, json, sys, time
    from click.testing import CliRunner
    from raftan.cli import main
    for line in sys.stdin:
        job = json.loads(line)
        faulthandler.dump_traceback_later(%d, exit=True)
        start = time.perf_counter()
        r = CliRunner().invoke(main, job["args"], terminal_width=200)
        seconds = time.perf_counter() - start
        faulthandler.cancel_dump_traceback_later()
        out = r.stdout
        if job.get("output"):
            try:
                with open(job["output"], "rb") as fh:
                    out += fh.read().decode("utf-8", "replace")
            except OSError:
                pass
        tb = None
        if r.exception is not None and not isinstance(r.exception, SystemExit):
            import traceback
            tb = "".join(traceback.format_exception(r.exception))[-2000:]
        print(json.dumps({**job, "code": r.exit_code, "stdout": out, "stderr": r.stderr,
                          "traceback": tb, "seconds": seconds}), flush=True)
""" % HANG_S)


def _jobs(case_path: Path, work: Path) -> list[dict]:
    p = str(case_path)
    out = str(work / (case_path.name + ".xyz"))
    return [
        {"command": "info", "file": p, "args": ["info", p, "--json"]},
        {"command": "analyze", "file": p, "args": ["analyze", p, "-q", "--json", "-"]},
        {"command": "export", "file": p, "output": out,
         "args": ["export", p, "-o", out, "--format", "xyz", "-q", "--force",
                  "--no-observables"]},
    ]


def _run_worker(jobs: list[dict]) -> list[dict]:
    proc = subprocess.run([sys.executable, "-c", _WORKER],
                          input="".join(json.dumps(j) + "\n" for j in jobs),
                          capture_output=True, text=True, timeout=HANG_S + 30 * len(jobs))
    results = [json.loads(line) for line in proc.stdout.splitlines() if line.startswith("{")]
    if proc.returncode != 0:
        after = results[-1]["args"] if results else None
        pytest.fail(f"worker died (exit {proc.returncode}: a hang or a crash) after {after}: "
                    f"{proc.stderr[-3000:]}")
    return results


def _normal(text: str, *paths: str) -> str:
    """``text`` with each of ``paths`` (the file read, and the clean file it was copied
    from, which its parameters name) written FILE."""
    for p in paths:
        text = text.replace(p, "FILE")
    return text


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    work = tmp_path_factory.mktemp("corpus")
    bases = {"clean": make_corpus.clean_run(ROOT / "raftbox", work)}
    cases = make_corpus.build(bases["clean"], work / "cases", STRIDE, RANDOM_CASES)
    killed = make_corpus.killed_run(ROOT / "raftbox", work)
    if killed is not None:
        bases["killed"] = killed
        cases += make_corpus.swmr_flips(killed, work / "cases")
    jobs = [{**j, "base": name} for name, path in bases.items() for j in _jobs(path, work)]
    for c in cases:
        base = "killed" if c.kind == "swmr-flip" else "clean"
        for j in _jobs(c.path, work):
            jobs.append({**j, "case": c.name, "kind": c.kind, "offsets": c.offsets,
                         "base": base})
    results = _run_worker(jobs)
    n = 3 * len(bases)
    reference = {(r["base"], r["command"]): r for r in results[:n]}
    assert all(r["code"] == 0 for r in reference.values()), reference
    return {"cases": cases, "reference": reference, "results": results[n:],
            "regions": {name: make_corpus.unchecksummed_regions(path)
                        for name, path in bases.items()}}


def _outcome(r: dict, ref: dict, regions: list[tuple[int, int]]) -> str:
    """same, unchecksummed (exit 0, other output, damage only where HDF5 keeps no checksum),
    refused, or a failure described."""
    if r["traceback"]:
        return f"traceback: {r['traceback']}"
    if r["code"] == 0:
        paths = (r["file"], ref["file"])
        same = all(_normal(r[k], *paths) == _normal(ref[k], *paths)
                   for k in ("stdout", "stderr"))
        if same:
            return "same"
        if r["kind"] != "crafted" and all(any(a <= o < b for a, b in regions)
                                          for o in r["offsets"]):
            return "unchecksummed"
        return "exit 0 with other output, damage outside raw data"
    lines = r["stderr"].strip().splitlines()
    if r["code"] != 2:
        return f"exit {r['code']}: {r['stderr'][-500:]}"
    if len(lines) != 1 or not lines[0].startswith(f"raftan: error: {r['file']}: "):
        return f"not one line naming the file: {lines}"
    if r["seconds"] > LIMIT_S:
        return f"refused after {r['seconds']:.1f} s"
    return "refused"


def test_every_damaged_or_hostile_file_is_read_right_or_refused(corpus):
    table: Counter = Counter()
    failures = []
    for r in corpus["results"]:
        outcome = _outcome(r, corpus["reference"][(r["base"], r["command"])],
                           corpus["regions"][r["base"]])
        table[(r["kind"], r["command"], outcome if outcome in (
            "same", "unchecksummed", "refused") else "FAIL")] += 1
        if outcome not in ("same", "unchecksummed", "refused"):
            failures.append(f"{r['case']} {r['command']}: {outcome}")
        elif r["kind"] == "crafted" and outcome != "refused" and not (
                r["command"] == "info" and r["case"].startswith("crafted-position")):
            # (info reads no frame: a damaged position is not what it reads)
            failures.append(f"{r['case']} {r['command']}: {outcome}, not refused")
    print("\ncorpus outcomes (kind, command, outcome: count):")
    for key in sorted(table):
        print("  ", *key, table[key])
    slowest = max(corpus["results"], key=lambda r: r["seconds"])
    print(f"slowest: {slowest['case']} {slowest['command']} {slowest['seconds']:.2f} s")
    if "killed" not in corpus["regions"]:
        print("no swmr-flip cases: raftbox finished before it could be killed")
    assert not failures, "\n".join(failures[:20])


def test_crafted_cases_name_what_is_wrong(corpus):
    """Each crafted file is refused by the check meant for it, not by a later accident."""
    expected = {
        "diameter-1.7e308": "damaged diameters", "diameter-1e6": "damaged diameters",
        "diameter-nan": "not all finite", "position-nan": "damaged frame 2",
        "position-outside": "beyond the wall", "frames-complete-negative": "frames_complete",
        "phi-rcp-text": "surfactant.phi_rcp", "declared-400M-disks": "declares shape",
        "declared-2^40-frames": "declares shape", "external-storage": "external file",
        "external-storage-fifo": "external file", "external-link": "external link",
        "external-link-fifo": "external link", "virtual-dataset": "virtual dataset",
        "unknown-filter": "filter 32000", "huge-chunk": "chunks of",
        "input-fifo": "not a regular file", "time-backwards": "damaged times",
        "particle-count": "particle_count", "radius-text": "system.radius",
    }
    seen = {}
    for r in corpus["results"]:
        name = r["case"].removeprefix("crafted-")
        if name in expected and r["command"] in ("analyze", "export"):
            seen[(name, r["command"])] = r["stderr"]
    for (name, command), err in seen.items():
        assert expected[name] in err, (name, command, err)
    assert len(seen) == 2 * len(expected)


def test_a_sample_through_the_executable(corpus):
    """The installed ``raftan``: one line, exit 2, within seconds, for a crafted file of each
    kind and the first refused flips."""
    raftan = Path(sys.executable).parent / "raftan"
    refused = [r for r in corpus["results"] if r["kind"] == "flip" and r["code"] == 2
               and r["command"] == "analyze"][:4]
    names = ["crafted-diameter-1e6", "crafted-external-link-fifo", "crafted-input-fifo",
             "crafted-declared-400M-disks", "crafted-root-header"]
    paths = [c.path for c in corpus["cases"] if c.name in names] + [Path(r["file"])
                                                                    for r in refused]
    for p in paths:
        r = subprocess.run([str(raftan), "analyze", str(p), "-q"], capture_output=True,
                           text=True, timeout=60)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1, (p, r.stderr)
        assert lines[0].startswith(f"raftan: error: {p}: "), lines
