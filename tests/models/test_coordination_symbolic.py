"""The symbolic engine of the coordination supervisor against the explicit one."""

import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from assignment.scenarios import fully_assigned
from models import hex_focal_plane
from models.coordination import coordination_supervisor, replay
from models.plans import replay_plan
from supervisor import language_equal, modular
from tests.models.strategies import assigned_planes
from tests.supervisor.live_bdds import live_bdds, without_garbage_collection

pytest.importorskip("dd.cudd")


def planes():
    return assigned_planes(5, ["oas", "random", "drainage"], [20.0, 30.0, 45.0])


@settings(max_examples=25)
@given(planes())
def test_symbolic_and_explicit_engines_agree_and_schedules_replay_clean(case):
    plane, a, resolution = case
    explicit = coordination_supervisor(plane, a, resolution_deg=resolution)
    symbolic = coordination_supervisor(plane, a, resolution_deg=resolution, engine="symbolic")
    assert (symbolic.status, symbolic.states, symbolic.transitions) == (
        explicit.status, explicit.states, explicit.transitions)
    assert symbolic.largest_component == explicit.largest_component
    assert symbolic.modular_states == explicit.modular_states
    if symbolic.status != "ok":
        assert symbolic.reason
        return
    for mine, theirs in zip(symbolic.components, explicit.components):
        assert mine.engine == "symbolic" and theirs.engine == "explicit"
        if theirs.states <= 20_000:
            assert language_equal(mine.supervisor.to_explicit(), theirs.supervisor)
    schedule = symbolic.schedule()
    shortest = sum(len(c.supervisor.shortest_accepted_string()) for c in symbolic.components)
    assert shortest == len(explicit.schedule()) <= len(schedule)   # both shortest
    report = replay(plane, schedule)
    assert report.collisions == [] and report.at_target


def test_no_complete_coordination_is_status_empty_not_zero_states():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=1)   # crossing fixed paths block each other
    result = coordination_supervisor(plane, a, resolution_deg=15, engine="symbolic")
    assert result.status == "empty" and result.states == 0
    assert "no complete coordination" in result.reason
    with pytest.raises(ValueError, match="empty"):
        result.schedule()


def test_auto_engine_goes_symbolic_past_the_threshold(monkeypatch):
    plane = hex_focal_plane(4)
    _, a = fully_assigned(plane, seed=1)
    monkeypatch.setattr(modular, "AUTO_SYMBOLIC_ABOVE", 1000)
    result = coordination_supervisor(plane, a, resolution_deg=15, engine="auto")
    engines = {c.engine for c in result.components}
    big = [c for c in result.components if c.plant_states > 1000]
    assert big and all(c.engine == "symbolic" for c in big)
    assert engines <= {"explicit", "symbolic"}
    assert result.states == coordination_supervisor(plane, a, resolution_deg=15).states


def test_auto_without_cudd_falls_back_to_explicit_with_a_warning(monkeypatch):
    plane = hex_focal_plane(3)
    _, a = fully_assigned(plane, seed=0)
    monkeypatch.setattr(modular, "cudd_available", lambda: False)
    with pytest.warns(RuntimeWarning, match="pip install dd"):
        result = coordination_supervisor(plane, a, resolution_deg=30, engine="auto")
    assert all(c.engine == "explicit" for c in result.components)


def test_symbolic_without_cudd_says_how_to_install(monkeypatch):
    import builtins
    real_import = builtins.__import__

    def no_dd(name, *args, **kwargs):
        if name.startswith("dd"):
            raise ImportError("no dd here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_dd)
    with pytest.raises(ImportError, match="pip install dd"):
        coordination_supervisor(hex_focal_plane(2), fully_assigned(hex_focal_plane(2), seed=0)[1],
                                resolution_deg=30, engine="symbolic")


def test_node_limit_is_over_limit_status():
    plane = hex_focal_plane(4)
    _, a = fully_assigned(plane, seed=1)
    result = coordination_supervisor(plane, a, resolution_deg=15, engine="symbolic",
                                     max_nodes=50, witness=False)
    assert result.status == "over_limit" and "max_nodes=50" in result.reason


@settings(max_examples=25, deadline=None)
@given(planes())
def test_past_the_limit_a_witness_is_a_coordination_of_the_exact_supervisor(case):
    """With a node limit every component passes, the witness search answers: its schedule
    is accepted by every component's exact supervisor (so the plane's supervisor is not
    empty), replays without a collision, and its plan too; it answers nothing where the
    exact supervisor is empty."""
    plane, a, resolution = case
    exact = coordination_supervisor(plane, a, resolution_deg=resolution, engine="symbolic")
    limited = coordination_supervisor(plane, a, resolution_deg=resolution, engine="symbolic",
                                      max_nodes=1, pair_check=False)
    event(limited.status)
    if exact.status == "empty":
        assert limited.status in ("empty", "over_limit")
    if limited.status != "nonempty":
        return
    assert exact.status == "ok" and limited.states == 0 and "size is unknown" in limited.reason
    witnessed = {c.positioners: c.witness for c in limited.components if c.witness}
    for component in exact.components:
        if component.positioners in witnessed:
            assert component.supervisor.accepts(witnessed[component.positioners])
    assert replay(plane, limited.schedule()).collisions == []
    timed = limited.plan()
    assert replay_plan(plane, timed, a.poses).collisions == []


@pytest.mark.parametrize("max_nodes, status", [(None, "ok"), (1, "nonempty")])
def test_a_plane_leaves_no_bdd_to_the_garbage_collector(max_nodes, status):
    """The BDDs of the neighbourhood checks and of the components, stopped or not, are
    freed by reference counts once the result goes (tests/supervisor/live_bdds.py says
    why)."""
    plane = hex_focal_plane(4)
    _, a = fully_assigned(plane, seed=1)
    with without_garbage_collection():
        before = live_bdds()
        result = coordination_supervisor(plane, a, resolution_deg=30, engine="symbolic",
                                         max_nodes=max_nodes, pair_check=False)
        assert result.status == status
        del result
        assert live_bdds() == before


def test_unknown_engine_is_refused():
    with pytest.raises(ValueError, match="engine"):
        coordination_supervisor(hex_focal_plane(2), fully_assigned(hex_focal_plane(2),
                                                                   seed=0)[1], engine="bdd")


@settings(max_examples=40)
@given(planes())
def test_the_pair_check_never_changes_the_answer(case):
    """A pair that blocks alone empties the plane's supervisor: checking pairs first gives the
    same status and sizes as synthesizing every component (it only says so sooner)."""
    plane, a, resolution = case
    checked = coordination_supervisor(plane, a, resolution_deg=resolution)
    full = coordination_supervisor(plane, a, resolution_deg=resolution, pair_check=False)
    assert (checked.status, checked.states, checked.transitions) == (
        full.status, full.states, full.transitions)
    if "block each other" in checked.reason:
        assert full.status == "empty"


@settings(max_examples=8, deadline=None)
@given(st.integers(0, 10 ** 6), st.sampled_from(["path", "routes"]))
def test_the_neighbourhood_check_never_changes_the_answer(seed, model):
    """A positioner and its neighbours that block alone empty the plane's supervisor (here
    checked in components of any size, and before the pairs, so that it is what answers)."""
    from models import coordination

    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=seed)
    options = dict(resolution_deg=30, model=model, pair_check=False, engine="auto")
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(coordination, "NEIGHBOURHOOD_CHECK_FROM", 3)
        checked = coordination_supervisor(plane, a, **options)
    full = coordination_supervisor(plane, a, neighbourhood_check=False, **options)
    assert (checked.status, checked.states, checked.transitions) == (
        full.status, full.states, full.transitions)
    event(f"blocking neighbourhoods: {len(checked.blocking_groups)}")
    for group in checked.blocking_groups:
        assert "no complete coordination among themselves" in checked.reason
        assert len(group.positioners) >= 3 and set(group.unreached) <= set(group.positioners)
        assert full.status == "empty"


def test_a_blocking_neighbourhood_is_named_with_who_never_arrives():
    """19 positioners, seed 2: every pair has a coordination, but 6 never arrives with its
    neighbours 5, 15, 16 and 17; the component's own synthesis finds 6 stuck too."""
    from models import coordination

    plane = hex_focal_plane(19)
    _, a = fully_assigned(plane, seed=2)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(coordination, "NEIGHBOURHOOD_CHECK_FROM", 3)
        checked = coordination_supervisor(plane, a, model="routes", engine="auto")
    assert checked.status == "empty" and checked.components == []
    assert checked.blocking_pairs == []
    assert (5, 6, 15, 16, 17) in [g.positioners for g in checked.blocking_groups]
    assert all(g.unreached == (6,) for g in checked.blocking_groups)
    assert "6 never arrives" in checked.reason
    full = coordination_supervisor(plane, a, model="routes", engine="auto",
                                   neighbourhood_check=False)
    empty = [c for c in full.components if c.status == "empty"]
    assert full.status == "empty" and [c.unreached for c in empty] == [(6,)]


def test_a_blocking_pair_is_named_without_synthesizing_the_component():
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=1)
    checked = coordination_supervisor(plane, a, resolution_deg=15)
    assert checked.status == "empty" and "block each other" in checked.reason
    assert checked.components == []                  # the component was never synthesized
    full = coordination_supervisor(plane, a, resolution_deg=15, pair_check=False,
                                   engine="symbolic")
    assert full.status == "empty" and full.components[0].status == "empty"


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_the_string_retraced_through_the_search_is_accepted_and_replays_clean(seed):
    """Where the supervisor is the reachable set, the search that found it is kept, and a
    string back from a marked state through it is accepted (as the macro string is)."""
    plane = hex_focal_plane(7)
    _, a = fully_assigned(plane, seed=seed)
    result = coordination_supervisor(plane, a, resolution_deg=30, model="routes",
                                     engine="symbolic")
    assert result.status == "ok"
    for component in result.components:
        sup = component.supervisor
        retraced = sup._retraced_string()
        assert retraced is not None and sup.accepts(retraced)
        assert sup.accepts(sup._macro_string())
        assert sup.accepted_string(max_expansions=0) == retraced
