"""In-memory exchange with libFAUDES (the ``faudes`` package on PyPI, optional).

``.gen`` files (:mod:`supervisor.genfile`) carry automata between the two tools on disk;
these functions do it in one Python process, for differential tests, benchmarks, or a
researcher who mixes both. ``faudes`` is imported when a function is called; without it
the call raises an ImportError that says how to install it. Controllability crosses over;
libFAUDES's System has no place here for our observable and forcible flags.
"""

from __future__ import annotations

from typing import Any

from supervisor.automaton import Automaton

__all__ = ["from_faudes", "lift", "to_faudes"]

_INSTALL = "the libFAUDES bridge needs the faudes package: pip install faudes"


def _faudes() -> Any:
    try:
        import faudes
    except ImportError:
        raise ImportError(_INSTALL) from None
    return faudes


def to_faudes(automaton: Automaton) -> Any:
    """A ``faudes.System`` with states ``q0, q1, ...`` (state ``k`` as ``q{k}``), the same
    alphabet, controllability, initial and marked states."""
    faudes = _faudes()
    names = [f"q{k}" for k in range(automaton.n_states)]
    events = automaton.events
    delta = [(names[s], events[e], names[d]) for s, e, d in zip(
        automaton.src.tolist(), automaton.event.tolist(), automaton.dst.tolist())]
    inits = [names[automaton.init]] if automaton.n_states else []
    marked = [names[k] for k in range(automaton.n_states) if automaton.marked[k]]
    return faudes.System.FromLists(names, list(events), list(automaton.controllable_events),
                                   delta, inits, marked)


def from_faudes(system: Any) -> Automaton:
    """Our automaton of a ``faudes.System`` (its alphabet in the system's order, its
    controllability and state names); a system without an initial state gives the empty
    automaton."""
    states, events, controllable, delta, inits, marked = system.ToLists()
    if not inits:
        chosen = set(controllable)
        return Automaton.empty(events, [e in chosen for e in events])
    return Automaton.from_transitions(delta, init=inits[0], marked=marked,
                                      controllable=controllable, events=events, states=states)


def lift(spec: Any, plant: Any) -> Any:
    """A copy of the libFAUDES system ``spec`` over the alphabet of ``plant`` (libFAUDES's
    synthesis wants equal alphabets: ``InvProject`` self-loops the missing events), with the
    plant's controllability."""
    faudes = _faudes()
    lifted = faudes.System(spec)
    faudes.InvProject(lifted, plant.Alphabet())
    for e in plant.Alphabet():
        name = plant.EventName(e)
        if plant.Controllable(name):
            lifted.SetControllable(name)
    return lifted
