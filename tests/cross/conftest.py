"""The session's runs: every trajectory of tests/cross is simulated once and shared."""

import pytest

from cross_runs import RAFTBOX, Runs


@pytest.fixture(scope="session")
def runs(tmp_path_factory) -> Runs:
    if not RAFTBOX.exists():
        pytest.fail(f"{RAFTBOX} is missing: run make first")
    return Runs(tmp_path_factory.mktemp("cross"))
