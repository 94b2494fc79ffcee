"""Mixed-radix codes for product states, and a vectorized hash index over them.

A state of a composition is a tuple ``(s_1, ..., s_K)`` of component states. It is stored as
one or more int64 *words*: the components are split into consecutive groups whose radix
product fits in 62 bits, and each group is one mixed-radix number. Most compositions need a
single word; the multi-word case keeps very large alphabets of components exact.

:class:`CodeIndex` maps codes to dense ids with open addressing, a whole batch of codes at a
time, so that breadth-first composition never touches one state in Python.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["ProductStates", "StateCoder", "CodeIndex", "DenseIndex", "code_index"]

#: code spaces up to this size are indexed by a direct-address array instead of hashing
DENSE_LIMIT = 1 << 27

_WORD_LIMIT = 1 << 62


class StateCoder:
    """Encode and decode product states of components with the given sizes."""

    def __init__(self, sizes: tuple[int, ...]):
        self.sizes = tuple(int(s) for s in sizes)
        if any(s <= 0 for s in self.sizes):
            raise ValueError("every component needs at least one state")
        word_of, multiplier, word_products = [], [], []
        product = 1
        for size in self.sizes:
            if product * size >= _WORD_LIMIT:
                word_products.append(product)
                product = 1
            word_of.append(len(word_products))
            multiplier.append(product)
            product *= size
        word_products.append(product)
        self.word_of = np.array(word_of, dtype=np.int64)
        self.multiplier = np.array(multiplier, dtype=np.int64)
        self.n_words = len(word_products)
        self.space = 1
        for size in self.sizes:
            self.space *= size  # Python int: exact, however many components

    def encode(self, states: np.ndarray) -> np.ndarray:
        """``(n, K)`` component states → ``(n, W)`` int64 codes."""
        states = np.asarray(states, dtype=np.int64).reshape(-1, len(self.sizes))
        codes = np.zeros((states.shape[0], self.n_words), dtype=np.int64)
        for k in range(len(self.sizes)):
            codes[:, self.word_of[k]] += states[:, k] * self.multiplier[k]
        return codes

    def component(self, codes: np.ndarray, k: int) -> np.ndarray:
        """The state of component ``k`` in each code of an ``(n, W)`` code array."""
        return (codes[:, self.word_of[k]] // self.multiplier[k]) % self.sizes[k]

    def decode(self, codes: np.ndarray) -> np.ndarray:
        """``(n, W)`` codes → ``(n, K)`` component states (smallest sufficient dtype)."""
        dtype = np.min_scalar_type(max(self.sizes) - 1)
        out = np.empty((codes.shape[0], len(self.sizes)), dtype=dtype)
        for k in range(len(self.sizes)):
            out[:, k] = self.component(codes, k)
        return out


@dataclass(frozen=True)
class ProductStates:
    """Which component states each state of a composed automaton stands for.

    Attributes
    ----------
    coder : StateCoder
        The encoding, with the component sizes.
    codes : numpy.ndarray
        ``(n_states, n_words)`` int64 codes, one row per state of the automaton.
    """

    coder: StateCoder
    codes: np.ndarray

    def take(self, indices: np.ndarray) -> ProductStates:
        return ProductStates(self.coder, self.codes[indices])

    def tuples(self) -> np.ndarray:
        """``(n_states, K)`` array of component states."""
        return self.coder.decode(self.codes)


def mix_rows(codes: np.ndarray) -> np.ndarray:
    """A 64-bit mix of each row of an ``(n, W)`` int64 array (splitmix64 finalizer)."""
    with np.errstate(over="ignore"):
        h = np.zeros(codes.shape[0], dtype=np.uint64)
        for w in range(codes.shape[1]):
            x = codes[:, w].view(np.uint64) + h * np.uint64(0x9E3779B97F4A7C15)
            x ^= x >> np.uint64(30)
            x *= np.uint64(0xBF58476D1CE4E5B9)
            x ^= x >> np.uint64(27)
            x *= np.uint64(0x94D049BB133111EB)
            x ^= x >> np.uint64(31)
            h = x
    return h


def _unique_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of a multiword code array and the inverse map.

    Sorting by a 64-bit hash of each row (one key) is several times faster than numpy's
    row-wise unique; equal rows are then adjacent unless two different rows share a hash,
    which is checked exactly (and falls back to the row-wise unique).
    """
    hashes = mix_rows(rows)
    order = np.argsort(hashes, kind="stable")
    ordered, ordered_hash = rows[order], hashes[order]
    first = np.ones(rows.shape[0], dtype=bool)
    first[1:] = np.any(ordered[1:] != ordered[:-1], axis=1)
    if np.any(first[1:] & (ordered_hash[1:] == ordered_hash[:-1])):  # a hash collision
        unique, inverse = np.unique(rows, axis=0, return_inverse=True)
        return unique, inverse.reshape(-1)
    inverse = np.empty(rows.shape[0], dtype=np.int64)
    inverse[order] = np.cumsum(first) - 1
    return ordered[first], inverse


class _GrowingIndex:
    """What both indices share: the codes in id order, and numbering a batch's new codes.

    Subclasses say how a code is found (``_find``: id or -1 per code) and how new ids are
    recorded (``_register``).
    """

    def __init__(self, n_words: int, capacity: int):
        self.n_words = n_words
        self._size = 0
        self._store = np.empty((max(capacity, 16), n_words), dtype=np.int64)

    def __len__(self) -> int:
        return self._size

    @property
    def codes(self) -> np.ndarray:
        """The stored codes in id order, ``(len(self), n_words)``."""
        return self._store[: self._size]

    def lookup_or_insert(self, codes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ids of ``codes`` (``(m, n_words)``); second result: the ids that are new, sorted.

        Known codes are found first; only the unknown ones are sorted (to number each
        distinct new code once), so the cost of a batch is dominated by its new states.
        """
        if codes.shape[0] == 0:
            return np.empty(0, np.int64), np.empty(0, np.int64)
        found = self._find(codes)
        absent = np.flatnonzero(found < 0)
        if absent.size == 0:
            return found, np.empty(0, np.int64)
        if self.n_words == 1:
            unique, inverse = np.unique(codes[absent, 0], return_inverse=True)
            unique = unique[:, None]
        else:
            unique, inverse = _unique_rows(codes[absent])
        needed = self._size + unique.shape[0]
        if needed > self._store.shape[0]:
            store = np.empty((max(needed, 2 * self._store.shape[0]), self.n_words), np.int64)
            store[: self._size] = self._store[: self._size]
            self._store = store
        new_ids = np.arange(self._size, needed, dtype=np.int64)
        self._store[new_ids] = unique
        self._size = needed
        self._register(new_ids, unique)
        found[absent] = new_ids[inverse.reshape(-1)]
        return found, new_ids

    def _find(self, codes: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _register(self, new_ids: np.ndarray, codes: np.ndarray) -> None:
        raise NotImplementedError


class CodeIndex(_GrowingIndex):
    """A growing set of distinct codes, each with the dense id of its insertion order.

    ``lookup_or_insert`` takes a batch of codes (duplicates allowed) and returns the id of each,
    inserting the unseen ones; everything runs on whole arrays (linear probing, load ≤ 1/2).
    For one-word codes the table holds the codes themselves beside their ids, so a probe is
    one memory access; wider codes are compared against the store of codes.
    """

    def __init__(self, n_words: int, capacity: int = 1 << 12):
        super().__init__(n_words, capacity)
        self._new_table(max(4, int(np.ceil(np.log2(max(capacity, 16) * 2)))))

    def _new_table(self, bits: int) -> None:
        self._table_bits = bits
        self._keys = np.full(1 << bits, -1, dtype=np.int64)  # one-word codes
        self._ids = np.full(1 << bits, -1, dtype=np.int64)

    def _slots(self, codes: np.ndarray) -> np.ndarray:
        shift = np.uint64(64 - self._table_bits)
        if self.n_words == 1:  # Fibonacci hashing of the code
            with np.errstate(over="ignore"):
                mixed = codes[:, 0].view(np.uint64) * np.uint64(0x9E3779B97F4A7C15)
        else:
            mixed = mix_rows(codes)
        return (mixed >> shift).astype(np.int64)

    def _register(self, new_ids: np.ndarray, codes: np.ndarray) -> None:
        if 2 * self._size > self._ids.size:  # keep the load at most 1/2: rehash everything
            self._new_table(int(np.ceil(np.log2(4 * self._size))))
            self._place(np.arange(self._size, dtype=np.int64), self.codes)
        else:
            self._place(new_ids, codes)

    def _place(self, ids: np.ndarray, codes: np.ndarray) -> None:
        """Put ids of distinct, absent codes into free slots (first free slot on the probe)."""
        mask = self._ids.size - 1
        slots = self._slots(codes)
        keys = codes[:, 0] if self.n_words == 1 else None
        while ids.size:
            free = self._ids[slots] < 0
            claim_ids, claim_slots = ids[free], slots[free]
            self._ids[claim_slots] = claim_ids  # among equal slots, one write wins
            won = np.zeros(ids.size, dtype=bool)
            won[free] = self._ids[claim_slots] == claim_ids
            if keys is not None:
                self._keys[slots[won]] = keys[won]
                keys = keys[~won]
            ids, slots = ids[~won], (slots[~won] + 1) & mask

    def _find(self, codes: np.ndarray) -> np.ndarray:
        """Id of each code, -1 where absent."""
        mask = self._ids.size - 1
        result = np.full(codes.shape[0], -1, dtype=np.int64)
        pending = np.arange(codes.shape[0])
        slots = self._slots(codes)
        one_word = codes[:, 0] if self.n_words == 1 else None
        while pending.size:
            occupant = self._ids[slots]
            busy = occupant >= 0
            if one_word is not None:
                match = busy & (self._keys[slots] == one_word)
            else:
                match = np.zeros(pending.size, dtype=bool)
                match[busy] = np.all(self._store[occupant[busy]] == codes[pending[busy]], axis=1)
            result[pending[match]] = occupant[match]
            go_on = busy & ~match
            pending, slots = pending[go_on], (slots[go_on] + 1) & mask
            if one_word is not None:
                one_word = one_word[go_on]
        return result


class DenseIndex(_GrowingIndex):
    """The interface of :class:`CodeIndex` for a small one-word code space: a direct-address
    array from code to id + 1 (zero-filled, so the pages of codes never reached cost nothing)."""

    def __init__(self, space: int, capacity: int = 1 << 10):
        super().__init__(1, capacity)
        self._id_plus_one = np.zeros(space, dtype=np.int32 if space < 2**31 else np.int64)

    def _find(self, codes: np.ndarray) -> np.ndarray:
        return self._id_plus_one[codes[:, 0]].astype(np.int64) - 1

    def _register(self, new_ids: np.ndarray, codes: np.ndarray) -> None:
        self._id_plus_one[codes[:, 0]] = new_ids + 1


def code_index(coder: StateCoder) -> CodeIndex | DenseIndex:
    """The index for a composition: direct addressing when the code space is small."""
    if coder.n_words == 1 and coder.space <= DENSE_LIMIT:
        return DenseIndex(coder.space)
    return CodeIndex(coder.n_words)
