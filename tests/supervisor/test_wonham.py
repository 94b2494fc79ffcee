"""Wonham's textbook examples, against the counts TCT publishes."""

from supervisor import is_controllable, is_nonblocking, language_equal, minimize, supcon, sync
from tests.supervisor.wonham import small_factory, transfer_line


def test_small_factory_plant_matches_tct():
    """Small factory: PLANT = sync(M1, M2) is (4, 8) in TCT."""
    m1, m2, _ = small_factory()
    plant = sync(m1, m2)
    assert (plant.n_states, plant.n_transitions) == (4, 8)


def test_small_factory_supervisor_matches_tct():
    """Small factory with a one-slot buffer: TCT's supcon(PLANT, BUF) is (6, 8)."""
    m1, m2, buffer = small_factory()
    plant = sync(m1, m2)
    sup = supcon(plant, buffer)
    assert (sup.n_states, sup.n_transitions) == (6, 8)
    assert is_controllable(plant, sup) and is_nonblocking(sup)


def test_transfer_line_plant_and_spec_match_tct():
    """Transfer line: PLANT (8, 28); SPEC = sync(E1, E2) lifted to the plant alphabet (12, 67)."""
    machines, (e1, e2) = transfer_line()
    plant = sync(*machines)
    assert (plant.n_states, plant.n_transitions) == (8, 28)
    spec = sync(e1, e2)
    missing = [e for e in plant.events if e not in spec.events]
    lifted = spec.selfloop(missing, [plant.controllable[plant.event_index(e)] for e in missing])
    assert (lifted.n_states, lifted.n_transitions) == (12, 67)


def test_transfer_line_supervisor_matches_tct():
    """Transfer line: TCT reports SUP = supcon(PLANT, SPEC) = (60, 155)."""
    machines, (e1, e2) = transfer_line()
    plant = sync(*machines)
    spec = sync(e1, e2)
    sup = supcon(plant, spec)
    assert (sup.n_states, sup.n_transitions) == (60, 155)
    assert is_controllable(plant, sup) and is_nonblocking(sup)


def test_transfer_line_from_components_equals_monolithic():
    """Components composed on the fly give the same supervisor as the monolithic models."""
    machines, specs = transfer_line()
    on_the_fly = supcon(list(machines), list(specs))
    monolithic = supcon(sync(*machines), sync(*specs))
    assert (on_the_fly.n_states, on_the_fly.n_transitions) == (60, 155)
    assert language_equal(on_the_fly, monolithic)


def test_minimize_keeps_the_transfer_line_supervisor_language():
    machines, specs = transfer_line()
    sup = supcon(list(machines), list(specs))
    small = minimize(sup)
    assert small.n_states <= sup.n_states
    assert language_equal(small, sup)
