"""docs/tutorial.ipynb executed cell by cell, as a reader's Jupyter would run it (from docs/,
the repository's params/ beside it), so that the tutorial never rots; and committed without
outputs, so the repository holds no stale figures."""
from __future__ import annotations

from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "docs" / "tutorial.ipynb"


def test_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert code and all(not c.outputs and c.execution_count is None for c in code)


@pytest.mark.skipif(not (ROOT / "raftbox").exists(), reason="./raftbox is not built (make)")
def test_tutorial_runs(tmp_path):
    (tmp_path / "params").symlink_to(ROOT / "params")
    docs = tmp_path / "docs"
    docs.mkdir()
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=180, kernel_name="python3",
                            resources={"metadata": {"path": str(docs)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    text = "".join(o.get("text", "") for o in outputs if o.output_type == "stream")
    # phi_theta, profiles, fronts, snapshots, the two peaks: every figure drawn as an image.
    assert len(images) == 5, [o.output_type for o in outputs]
    assert "jammed: True" in text and "band at the wall: False" in text and "dgamma (k/d)" in text
    assert sorted(p.name for p in docs.glob("*.h5")) == ["tutorial-dgamma12.h5",
                                                         "tutorial-dgamma3.h5"]
