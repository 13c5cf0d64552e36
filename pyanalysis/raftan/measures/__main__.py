"""``python -m raftan.measures DOC``: rewrite the JSON key list of DOC (docs/analysis.md)
from the registered measures, the list the tests hold the document to."""

from __future__ import annotations

import sys
from pathlib import Path

from . import registry

if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: python -m raftan.measures docs/analysis.md")
    doc = Path(sys.argv[1])
    doc.write_text(registry.with_json_keys(doc.read_text()))
