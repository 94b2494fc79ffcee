"""State minimization by partition refinement (Hopcroft's splitter rule, batched)."""

from __future__ import annotations

import numpy as np

from supervisor.automaton import Automaton
from supervisor.encoding import mix_rows
from supervisor.reachability import accessible_mask, concatenated_ranges, group_by_key

__all__ = ["minimize", "equivalence_classes"]

_EDGE_CHUNK = 1 << 16  # reverse edges handled at once in a refinement round (bounds temporaries)


def _initial_blocks(automaton: Automaton) -> np.ndarray:
    """Block of each state: states agree on marking and on the set of enabled events."""
    rows = np.zeros((automaton.n_states, len(automaton.events) + 1), dtype=bool)
    rows[:, 0] = automaton.marked
    rows[automaton.src, automaton.event.astype(np.int64) + 1] = True
    packed = np.packbits(rows, axis=1)
    del rows
    _, blocks = np.unique(packed, axis=0, return_inverse=True)
    return blocks.reshape(-1).astype(np.int64)


def _is_congruence(automaton: Automaton, block_of: np.ndarray) -> bool:
    """Exact check: equivalent states have equivalent successors on every event.

    States of one block enable the same events (the initial partition says so and refinement
    only splits), so the k-th transition of a state and the k-th transition of its block's
    representative carry the same event; comparing their destinations' blocks is the check.
    """
    representative = np.full(int(block_of.max()) + 1, automaton.n_states, dtype=np.int64)
    np.minimum.at(representative, block_of, np.arange(automaton.n_states))
    offsets = automaton.offsets
    for first in range(0, automaton.n_transitions, _EDGE_CHUNK):
        edge = np.arange(first, min(first + _EDGE_CHUNK, automaton.n_transitions))
        source = automaton.src[edge]
        twin = offsets[representative[block_of[source]]] + (edge - offsets[source])
        if np.any(block_of[automaton.dst[edge]] != block_of[automaton.dst[twin]]):
            return False
    return True


def refine(automaton: Automaton, block_of: np.ndarray) -> np.ndarray:
    """The coarsest refinement of the partition ``block_of`` (block numbers per state) in
    which equivalent states have equivalent successors on every event: exact rounds of whole
    signatures (minimization uses it only if the hashed refinement is not exact; supervisor
    reduction starts from states with equal control data)."""
    table = automaton.table()
    while True:
        successor_blocks = np.where(table >= 0, block_of[np.maximum(table, 0)], -1)
        rows = np.concatenate([block_of[:, None], successor_blocks], axis=1)
        _, refined = np.unique(rows, axis=0, return_inverse=True)
        refined = refined.reshape(-1).astype(np.int64)
        if refined.max() == block_of.max():
            return refined
        block_of = refined


def equivalence_classes(automaton: Automaton) -> np.ndarray:
    """Block of each state under language equivalence (same future marked and closed language).

    Missing transitions lead to an implicit dead state, so states that enable different events
    are never merged. The refinement follows Hopcroft: a round takes every pending splitter
    block at once, splits each block by which splitter its successors lie in (for every event),
    and then queues all pieces of a split block except the largest.
    """
    n = automaton.n_states
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    block_of = _initial_blocks(automaton)
    n_blocks = int(block_of.max()) + 1
    elements = np.argsort(block_of, kind="stable")
    size = np.bincount(block_of, minlength=n_blocks).astype(np.int64)
    start = np.concatenate([[0], np.cumsum(size)[:-1]]).astype(np.int64)
    capacity = max(2 * n_blocks, 16)
    start = np.resize(start, capacity)
    size = np.resize(size, capacity)
    pending = np.delete(np.arange(n_blocks), np.argmax(size[:n_blocks]))

    # reverse CSR: int32 sources, events as small as the alphabet allows
    event_type = np.int8 if len(automaton.events) <= 127 else np.int32
    r_offsets, (r_src, r_event) = group_by_key(n, automaton.dst, automaton.src,
                                               automaton.event.astype(event_type))
    n_events = max(len(automaton.events), 1)
    accumulated = np.zeros(n, dtype=np.uint64)        # signature sums, reset after each round
    hit = np.zeros(n, dtype=bool)

    while pending.size:
        splitter_states = elements[concatenated_ranges(start[pending], size[pending])]
        degree = r_offsets[splitter_states + 1] - r_offsets[splitter_states]
        if not degree.any():
            break
        # the signature of a state is a sum over its edges into the splitters: accumulate it a
        # slice of splitter states at a time, so that temporaries stay bounded by _EDGE_CHUNK
        cut = np.searchsorted(np.cumsum(degree), np.arange(_EDGE_CHUNK, int(degree.sum()),
                                                           _EDGE_CHUNK), side="right")
        for part in np.split(np.arange(splitter_states.size), cut):
            states, part_degree = splitter_states[part], degree[part]
            edges = concatenated_ranges(r_offsets[states], part_degree)
            predecessor = r_src[edges]
            key = np.repeat(block_of[states], part_degree)
            key *= n_events
            key += r_event[edges]
            del edges
            np.add.at(accumulated, predecessor, mix_rows(key[:, None]))
            del key
            hit[predecessor] = True
            del predecessor
        touched = np.flatnonzero(hit)
        hit[touched] = False
        signature = accumulated[touched]
        accumulated[touched] = 0

        touched_block = block_of[touched]
        order = np.lexsort((signature, touched_block))
        touched, touched_block, signature = touched[order], touched_block[order], signature[order]
        new_group = np.concatenate([[True], (touched_block[1:] != touched_block[:-1])
                                    | (signature[1:] != signature[:-1])])
        group = np.cumsum(new_group) - 1
        group_block = touched_block[new_group]
        blocks, first_group, groups_per_block = np.unique(
            group_block, return_index=True, return_counts=True)
        touched_per_block = np.bincount(np.searchsorted(blocks, touched_block),
                                        minlength=blocks.size)
        untouched = size[blocks] - touched_per_block
        splits = (groups_per_block > 1) | (untouched > 0)
        if not splits.any():
            break
        split_blocks = blocks[splits]
        # pieces: the untouched states (if any) keep the old id, else the first group keeps it
        keeps_old = np.where(untouched[splits] > 0, -1, first_group[splits])
        in_split = np.isin(touched_block, split_blocks)
        moved_group = group[in_split]
        is_keeper = np.isin(moved_group, keeps_old[keeps_old >= 0])
        fresh_groups = np.unique(moved_group[~is_keeper])
        new_ids = np.arange(n_blocks, n_blocks + fresh_groups.size, dtype=np.int64)
        n_blocks += fresh_groups.size
        if n_blocks > start.size:
            start = np.resize(start, 2 * n_blocks)
            size = np.resize(size, 2 * n_blocks)
        moved_states = touched[in_split][~is_keeper]
        block_of[moved_states] = new_ids[np.searchsorted(fresh_groups, moved_group[~is_keeper])]

        # rewrite the element ranges of the split blocks so that every block is contiguous
        positions = concatenated_ranges(start[split_blocks], size[split_blocks])
        members = elements[positions]
        range_rank = np.repeat(np.arange(split_blocks.size), size[split_blocks])
        order = np.lexsort((block_of[members], range_rank))
        members = members[order]
        elements[positions] = members
        piece = block_of[members]
        boundary = np.flatnonzero(np.concatenate([[True], piece[1:] != piece[:-1]]))
        piece_ids = piece[boundary]
        piece_sizes = np.diff(np.concatenate([boundary, [members.size]]))
        start[piece_ids] = positions[boundary]
        size[piece_ids] = piece_sizes
        # queue every piece of a split block but its largest
        piece_parent = range_rank[order][boundary]
        order = np.lexsort((-piece_sizes, piece_parent))
        first_of_parent = np.concatenate([[True], piece_parent[order][1:]
                                          != piece_parent[order][:-1]])
        largest_piece = np.zeros(piece_ids.size, dtype=bool)
        largest_piece[order[first_of_parent]] = True
        pending = piece_ids[~largest_piece]

    if not _is_congruence(automaton, block_of):  # a 64-bit signature collision: be exact
        block_of = refine(automaton, block_of)
    _, block_of = np.unique(block_of, return_inverse=True)
    return block_of.reshape(-1).astype(np.int64)


def minimize(automaton: Automaton) -> Automaton:
    """The canonical minimal automaton with the same marked and closed languages.

    The automaton is first restricted to its accessible part; states with the same future
    (marked and closed) are merged. States are numbered in order of their first original state,
    so the result depends only on the languages and the original numbering. When nothing
    merges, the states keep their labels; merged states have none (a block has no one name).

    Examples
    --------
    >>> a = Automaton.from_transitions([(0, "a", 1), (0, "b", 2), (1, "c", 3), (2, "c", 3)],
    ...                                init=0, marked=[3], controllable=["a", "b", "c"])
    >>> minimize(a).n_states
    3
    """
    reachable = automaton.restrict(accessible_mask(automaton))
    if reachable.n_states == 0:
        return reachable
    block_of = equivalence_classes(reachable)
    n_blocks = int(block_of.max()) + 1
    if n_blocks == reachable.n_states:  # already minimal: its states (and labels) stay
        return Automaton(reachable.n_states, reachable.events, reachable.controllable,
                         reachable.src, reachable.event, reachable.dst, reachable.marked,
                         reachable.init, state_labels=reachable.state_labels,
                         name=reachable.name, presorted=True, check=False,
                         **reachable.event_flags())
    representative = np.full(n_blocks, reachable.n_states, dtype=np.int64)
    np.minimum.at(representative, block_of, np.arange(reachable.n_states))
    # renumber blocks by their representative so that the result is canonical
    rank = np.empty(n_blocks, dtype=np.int64)
    rank[np.argsort(representative)] = np.arange(n_blocks)
    block_of = rank[block_of]
    representative = np.sort(representative)
    is_rep = np.zeros(reachable.n_states, dtype=bool)
    is_rep[representative] = True
    keep = is_rep[reachable.src]
    return Automaton(
        n_blocks, reachable.events, reachable.controllable, block_of[reachable.src[keep]],
        reachable.event[keep], block_of[reachable.dst[keep]], reachable.marked[representative],
        block_of[reachable.init], name=reachable.name, **reachable.event_flags())
