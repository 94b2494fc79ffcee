"""Positioner moves can be undone, so a coordination supervisor is its reachable part: the
twin of every move, the collision masks' monotony, and the shortcut against the full
fixpoint and the explicit engine."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assignment.scenarios import fully_assigned
from models import hex_focal_plane
from models.automata import MODELS, positioner_automaton
from models.collisions import collision_mask
from models.coordination import _undoable, coordination_supervisor

pytest.importorskip("dd.cudd")

from supervisor.symbolic import symbolic_supcon  # noqa: E402


@settings(max_examples=30, deadline=None)
@given(st.sampled_from(MODELS), st.floats(-170.0, 170.0), st.floats(-170.0, -10.0),
       st.sampled_from([20.0, 30.0, 45.0]))
def test_every_move_has_a_twin_that_undoes_it(model, alpha, beta, resolution):
    a = positioner_automaton(hex_focal_plane(7), 0, (alpha, beta), resolution, model)
    twin = a.twin
    assert twin is not None
    moving = np.flatnonzero(a.move_of_state[:, 0] >= 0)
    assert np.array_equal(np.flatnonzero(twin >= 0), moving)
    assert np.array_equal(a.move_of_state[twin[moving]], a.move_of_state[moving][:, ::-1])
    assert np.array_equal(a.state_region[twin[moving]], a.state_region[moving])
    assert np.array_equal(twin[twin[moving]], moving)


def test_an_automaton_whose_move_cannot_be_undone_has_no_twin():
    a = positioner_automaton(hex_focal_plane(7), 0, (60.0, -100.0), 30.0)
    state = int(np.flatnonzero(a.move_of_state[:, 0] >= 0)[-1])
    # the last moving state's region is moved elsewhere: its twin no longer matches
    region = a.state_region.copy()
    region[state] = 0
    broken = type(a)(a.positioner, a.model, a.automaton, a.waypoints, a.segments, region,
                     a.move_of_state, a.center_mm, a.spec, a.step_mm)
    assert broken.twin is None


def _inputs(n, seed, model, resolution):
    plane = hex_focal_plane(n)
    _, a = fully_assigned(plane, seed=seed)
    automata = [positioner_automaton(plane, i, a.poses[i], resolution, model)
                for i in range(n)]
    exclusions = [(i, j, collision_mask(automata[i], automata[j]))
                  for i, j in plane.neighbours.tolist()]
    return automata, [e for e in exclusions if e[2].any()]


@settings(max_examples=12, deadline=None)
@given(st.integers(2, 7), st.integers(0, 10 ** 6), st.sampled_from(("path", "routes")),
       st.sampled_from([30.0, 45.0]))
def test_collision_masks_keep_the_promise_and_the_shortcut_equals_the_full_fixpoint(
        n, seed, model, resolution):
    automata, exclusions = _inputs(n, seed, model, resolution)
    assert _undoable(automata, exclusions)
    plants = [p.automaton for p in automata]
    full = symbolic_supcon(plants, [], exclusions=exclusions)
    fast = symbolic_supcon(plants, [], exclusions=exclusions, reversible=True)
    assert (fast.n_states, fast.n_transitions) == (full.n_states, full.n_transitions)


def test_a_sweep_that_excludes_less_than_its_end_breaks_the_promise():
    automata, exclusions = _inputs(7, 1, "path", 30.0)
    k, l, mask = exclusions[0]
    a = automata[k]
    moving = np.flatnonzero(a.move_of_state[:, 0] >= 0)
    end_hits = mask[a.move_of_state[moving, 1]].any(axis=1)
    state = int(moving[np.flatnonzero(end_hits)[0]])
    doctored = mask.copy()
    doctored[state] = False               # the sweep misses what its end hits
    assert not _undoable(automata, [(k, l, doctored)] + exclusions[1:])


@pytest.mark.parametrize(("model", "n", "seed"), [("path", 7, 4), ("routes", 4, 2)])
def test_the_symbolic_shortcut_agrees_with_the_explicit_engine_on_a_full_plane(model, n,
                                                                              seed):
    plane = hex_focal_plane(n)
    _, a = fully_assigned(plane, seed=seed)
    explicit = coordination_supervisor(plane, a, resolution_deg=45, model=model)
    symbolic = coordination_supervisor(plane, a, resolution_deg=45, model=model,
                                       engine="symbolic")
    assert explicit.status == "ok"
    assert (symbolic.status, symbolic.states, symbolic.transitions) == \
        (explicit.status, explicit.states, explicit.transitions)
