"""Supervisor synthesis: the supremal controllable nonblocking sublanguage (Ramadge–Wonham)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from supervisor.automaton import Automaton
from supervisor.composition import PLANT, SPEC, compose
from supervisor.problem import Exclusion, SynthesisProblem
from supervisor.reachability import accessible_mask, coaccessible_mask, reachable_mask

__all__ = ["supcon", "is_controllable", "is_nonblocking", "controllable_nonblocking_states"]


def controllable_nonblocking_states(automaton: Automaton, bad: np.ndarray) -> np.ndarray:
    """The largest set of states, free of ``bad``, closed under uncontrollable successors
    and in which every state reaches a marked state without leaving the set.

    The fixpoint alternates two whole-graph passes until nothing changes: remove the states
    that reach a removed state through uncontrollable transitions (backward search), then
    keep the states that reach a marked state inside the set (backward search).
    """
    n = automaton.n_states
    good = ~np.asarray(bad, dtype=bool)
    src, dst = automaton.src, automaton.dst
    uncontrollable = None  # the uncontrollable edges, extracted only once something is removed
    while True:
        if good.all():
            good_next = good.copy()
        else:
            if uncontrollable is None:
                edge = ~automaton.controllable[automaton.event]
                uncontrollable = (src[edge], dst[edge])
                del edge
            good_next = ~reachable_mask(n, uncontrollable[1], uncontrollable[0], ~good)
        if good_next.all():  # nothing removed: search the whole graph, without copies
            good_next = reachable_mask(n, dst, src, automaton.marked)
        else:
            inside = good_next[src] & good_next[dst]
            good_next = reachable_mask(n, dst[inside], src[inside],
                                       automaton.marked & good_next)
        if np.array_equal(good_next, good):
            return good
        good = good_next


def supcon(
    plant: Automaton | Sequence[Automaton] | SynthesisProblem,
    spec: Automaton | Sequence[Automaton] = (),
    max_states: int | None = None,
    exclusions: Sequence[Exclusion] = (),
) -> Automaton:
    """The supremal controllable sublanguage of Lm(plant) ∩ Lm(spec), as a trim automaton.

    This is TCT's ``supcon`` and libFAUDES's ``SupCon``. ``plant`` and ``spec`` may each be a
    list of components: the product of all of them is built once, on the fly, and a state is
    bad as soon as an uncontrollable event enabled by the plant components is disabled by a
    spec component; bad states are not explored. Plant events that a spec component does not
    have are self-looped in it (it does not constrain them).

    Parameters
    ----------
    plant, spec : Automaton or list of Automaton
        Or ``plant`` a :class:`~supervisor.problem.SynthesisProblem` (then nothing else
        but ``max_states``): the arguments are made one (and checked) first.
    max_states : int, optional
        Raise :class:`StateLimitError` once the composition reaches more states.
    exclusions : sequence of (k, l, forbidden)
        State-pair specifications over plant components ``k`` and ``l`` (indices into the
        plant list): ``forbidden[s, t]`` true forbids plant ``k`` in state ``s`` together with
        plant ``l`` in state ``t`` — TCT's ``mutex``. The same as a spec component equal to
        the product of the two plants without those pairs (every state marked), but the
        composition encodes only the plants. ``spec`` may be an empty list (no spec
        automaton: with no exclusions either, the result is ``supcon(plant, plant)``).

    Returns
    -------
    Automaton
        The supervisor; empty (``n_states == 0``) when no nonblocking controllable behaviour
        exists. Its ``product_states`` give the plant and spec component states.

    Raises
    ------
    ModelError
        If a spec event is not in the plant alphabet, components disagree on an event's
        controllability, or an exclusion is malformed
        (:class:`~supervisor.problem.SynthesisProblem`).

    Examples
    --------
    >>> m1 = Automaton.from_transitions([(0, 1, 1), (1, 2, 0)], 0, [0], controllable=[1])
    >>> m2 = Automaton.from_transitions([(0, 3, 1), (1, 4, 0)], 0, [0], controllable=[3])
    >>> buffer = Automaton.from_transitions([(0, 2, 1), (1, 3, 0)], 0, [0], controllable=[3])
    >>> sup = supcon([m1, m2], buffer)
    >>> sup.n_states, sup.n_transitions
    (6, 8)
    """
    problem = SynthesisProblem.of(plant, spec, exclusions)
    plants, specs = list(problem.plants), list(problem.specs)
    composition = compose(plants + specs, [PLANT] * len(plants) + [SPEC] * len(specs),
                          max_states=max_states, expand_bad=False, operation="supcon",
                          exclusions=problem.exclusions)
    automaton = composition.automaton
    if automaton.n_states == 0:
        return automaton
    good = controllable_nonblocking_states(automaton, composition.bad)
    restricted = automaton.restrict(good)
    if restricted.n_states == 0:
        return restricted
    return restricted.restrict(accessible_mask(restricted))


def is_controllable(plant: Automaton | Sequence[Automaton], supervisor: Automaton,
                    max_states: int | None = None) -> bool:
    """Whether the closed language of ``supervisor`` is controllable w.r.t. the plant.

    For every string s of L(supervisor) ∩ L(plant) and uncontrollable event u with su in
    L(plant), su must be in L(supervisor). Plant events outside the supervisor's alphabet are
    not constrained by it. ``max_states`` bounds the product explored.

    Examples
    --------
    >>> plant = Automaton.from_transitions([(0, "a", 1), (1, "u", 0)], 0, [0], ["a"])
    >>> blocks_u = Automaton.from_transitions([(0, "a", 1)], 0, [0, 1], ["a"],
    ...                                       uncontrollable=["u"])
    >>> is_controllable(plant, blocks_u)
    False
    """
    problem = SynthesisProblem.of(plant, [supervisor])
    plants, specs = list(problem.plants), list(problem.specs)
    composition = compose(plants + specs, [PLANT] * len(plants) + [SPEC],
                          expand_bad=False, max_states=max_states,
                          operation="is_controllable")
    return not composition.bad.any()


def is_nonblocking(automaton: Automaton) -> bool:
    """Whether every reachable state can reach a marked state.

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2)], 0, [1], ["a", "b"])
    >>> is_nonblocking(a)
    False
    """
    if automaton.n_states == 0:
        return True
    reach = accessible_mask(automaton)
    return bool(np.all(coaccessible_mask(automaton)[reach]))
