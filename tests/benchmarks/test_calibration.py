"""The machine-speed reference of the benchmarks measures a real synthesis."""

import pytest

from assignment.scenarios import fully_assigned
from benchmarks.calibration import REFERENCE, reference_seconds
from models import hex_focal_plane
from models.coordination import coordination_supervisor
from supervisor.symbolic import cudd_available


@pytest.mark.skipif(not cudd_available(), reason="dd.cudd is not installed")
def test_the_reference_case_synthesizes_a_supervisor():
    plane = hex_focal_plane(REFERENCE["n"])
    _, assignment = fully_assigned(plane, seed=REFERENCE["seed"])
    result = coordination_supervisor(plane, assignment, model="routes", engine="symbolic")
    assert result.status == "ok" and result.states > 0
    assert all(c.engine == "symbolic" for c in result.components)
    assert reference_seconds(repeats=1) > 0
