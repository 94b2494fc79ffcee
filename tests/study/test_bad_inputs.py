"""Every bad input of the catalogue gets its clear error, with no traceback."""

import pytest

from benchmarks.bad_inputs import CASES, run_case
from fibersct import runner
from supervisor.budget import set_memory_budget


@pytest.fixture(autouse=True)
def _default_budget():
    yield
    set_memory_budget(None)  # a case may set --max-memory in this process


@pytest.fixture(autouse=True)
def _short_scheduler_wait(monkeypatch):
    """The unreachable scheduler gives up after 1 s, not the run's 10 s (the same error)."""
    monkeypatch.setattr(runner, "SCHEDULER_CONNECT_S", 1.0)


def test_the_catalogue_covers_the_reported_cases():
    assert len(CASES) >= 60
    assert len({(c.group, c.name) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.group}: {c.name}")
def test_bad_input_gets_a_clear_error(case, tmp_path):
    outcome = run_case(case, tmp_path)
    assert not outcome.traceback, outcome.message
    assert outcome.status == case.status, outcome.message
    assert case.expect in outcome.message
