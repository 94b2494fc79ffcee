"""Every bad input of the catalogue gets its clear error, with no traceback."""

import pytest

from benchmarks.bad_inputs import CASES, run_case
from supervisor.budget import set_memory_budget


@pytest.fixture(autouse=True)
def _default_budget():
    yield
    set_memory_budget(None)  # a case may set --max-memory in this process


def test_the_catalogue_covers_the_reported_cases():
    assert len(CASES) >= 60
    assert len({(c.group, c.name) for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"{c.group}: {c.name}")
def test_bad_input_gets_a_clear_error(case, tmp_path):
    outcome = run_case(case, tmp_path)
    assert not outcome.traceback, outcome.message
    assert outcome.status == case.status, outcome.message
    assert case.expect in outcome.message
