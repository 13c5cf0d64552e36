"""The session's runs: every trajectory of tests/cross is simulated once and shared."""

import pytest

from cross_runs import RAFTBOX, Runs


def needs(items: list[pytest.Item]) -> list[tuple[str, str, bool]]:
    """The runs the selected tests use, in their order: (engine, variant, every seed) for the
    comparisons (ensembles), (engine, variant, seed 1 alone) for the others."""
    wanted = []
    for item in items:
        params = item.callspec.params if hasattr(item, "callspec") else {}
        engine, variant = params.get("engine"), params.get("variant")
        if item.originalname == "test_engines_agree":
            wanted += [("box2d", variant, True), ("reference", variant, True)]
        elif item.originalname == "test_results_do_not_depend_on_dt_or_mass":
            wanted += [(engine, "base", True), (engine, variant, True)]
        elif item.originalname == "test_leading_edge_grows_as_t_to_three_quarters":
            wanted.append((engine, variant, False))
        elif item.originalname == "test_disabling_resting_clusters_changes_nothing":
            wanted += [("box2d", "base", True), ("box2d", "disable_resting", True)]
        elif item.originalname == "test_reference_overlaps_stay_below_one_percent":
            wanted.append(("reference", variant, False))
    return list(dict.fromkeys(wanted))


@pytest.fixture(scope="session")
def runs(request, tmp_path_factory):
    if not RAFTBOX.exists():
        pytest.fail(f"{RAFTBOX} is missing: run make first")
    runs = Runs(tmp_path_factory.mktemp("cross"))
    # Queued up front so that the runs of later tests simulate while earlier ones analyse; a run
    # that needs() does not list is simulated when first asked for.
    runs.start(needs(request.session.items))
    yield runs
    runs.close()
