"""docs/python-api.md's examples, run in order as a reader would type them, and the API
calls they rest on (raftan.simulate.run_raftbox, raftan.plots.run_figures,
raftan.sweep.study.read_table) where the page cannot show their edges."""
from __future__ import annotations

import contextlib
import io
import os
import re
import signal
import threading
import time
from pathlib import Path

import h5py
import pytest

from raftan.plots import FIGURES
from raftan.simulate import RaftboxError, run_raftbox
from raftan.sweep.study import read_table

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "python-api.md"
QUICK = str(ROOT / "params" / "quick.ini")

needs_raftbox = pytest.mark.skipif(not (ROOT / "raftbox").exists(),
                                   reason="./raftbox is not built (make)")


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```", text, flags=re.M | re.S)


@needs_raftbox
def test_the_pages_examples_run(tmp_path, monkeypatch):
    (tmp_path / "params").symlink_to(ROOT / "params")
    (tmp_path / "docs").symlink_to(ROOT / "docs")
    monkeypatch.chdir(tmp_path)
    blocks = python_blocks(PAGE.read_text())
    assert len(blocks) >= 5
    namespace: dict = {}
    for block in blocks:
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(block, str(PAGE), "exec"), namespace)  # noqa: S102  (the page's own code)
        # Comment lines closing a block show what it prints.
        lines, shown = block.rstrip().splitlines(), []
        while lines and lines[-1].startswith("# "):
            shown.insert(0, lines.pop()[2:])
        if shown:
            assert out.getvalue().splitlines() == shown, block
    res, figs, rows = namespace["res"], namespace["figs"], namespace["rows"]
    assert res.jamming.jammed and res.n_cracks >= 3 and not res.wall["reached"], res.jamming
    assert 0.6 < res.jamming.phi_star < 0.84 and res.R_star > 0 and res.W_star > 0
    assert tuple(figs) == FIGURES and (tmp_path / "profiles.png").stat().st_size > 10_000
    assert len(rows) == 24 and namespace["doc"]["status"] == "ok"


def test_read_table_types_the_columns(tmp_path):
    """Numbers float, empty fields None, text as it is; a folder means its results.csv."""
    (tmp_path / "results.csv").write_text('system.seed,status,N,error,variant\n'
                                          '1,ok,7,,\n2,failed,,"raftbox exit 2: x",rough\n')
    rows = read_table(tmp_path)
    assert rows == [{"system.seed": 1.0, "status": "ok", "N": 7.0, "error": None,
                     "variant": None},
                    {"system.seed": 2.0, "status": "failed", "N": None,
                     "error": "raftbox exit 2: x", "variant": "rough"}]


@needs_raftbox
def test_run_raftbox_refuses_as_raftbox_does(tmp_path):
    """Bad input: raftbox's one line and exit status, nothing written; an existing output
    without force; a missing executable named as the argument."""
    with pytest.raises(RaftboxError) as bad:
        run_raftbox(QUICK, tmp_path / "x.h5", {"system.phi_init": 0.9})
    assert bad.value.exit_status == 2 and "system.phi_init" in str(bad.value)
    assert "\n" not in str(bad.value) and not (tmp_path / "x.h5").exists()
    (tmp_path / "y.h5").write_bytes(b"")
    with pytest.raises(RaftboxError) as exists:
        run_raftbox(QUICK, tmp_path / "y.h5", {"system.radius": 10})
    assert exists.value.exit_status == 2 and "--force" in str(exists.value)
    with pytest.raises(RaftboxError, match=r"raftbox='/no/such': not an executable file"):
        run_raftbox(QUICK, tmp_path / "z.h5", raftbox="/no/such")


@needs_raftbox
def test_an_interrupt_stops_raftbox_cleanly(tmp_path):
    """A KeyboardInterrupt while raftbox runs (what a notebook's interrupt raises, in this
    process only) is passed on as SIGINT: raftbox closes the file with its frames, marked
    interrupted and resumable, and the interrupt goes on up."""
    out = tmp_path / "cut.h5"

    def interrupt_once_writing() -> None:
        deadline = time.monotonic() + 60
        while not out.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGINT)

    # A test run started in the background by a non-interactive shell inherits SIGINT
    # ignored, so Python raises no KeyboardInterrupt: hold the handler a terminal's has.
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        threading.Thread(target=interrupt_once_writing, daemon=True).start()
        with pytest.raises(KeyboardInterrupt):
            run_raftbox(QUICK, out, {"run.frames": 200}, threads=1)
    finally:
        signal.signal(signal.SIGINT, previous)
    with h5py.File(out, "r") as f:
        assert f["checkpoint"].attrs["completed"] == 0
        assert "SIGINT" in str(f["checkpoint"].attrs["stop_reason"])
