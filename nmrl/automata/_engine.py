"""Array-level automata algorithms: the engines behind :mod:`nmrl.automata`.

Everything here works on plain numpy tables (``delta[q, c]`` is the successor of
state ``q`` on symbol class ``c``) so that the public objects stay thin. Large
alphabets are handled by *symbol classes*: symbols whose columns are equal in
every table involved behave identically, so algorithms run on one
representative column per class.

Each algorithm has two paths: the compiled kernels of
:mod:`nmrl.automata._kernels` for large tables, numpy and plain Python for
the others (see ``_compiled`` for where the line is), so that compiling a
small spec never loads numba. The subset constructions cannot know their
output's size in advance: they start in Python and hand over to the kernel
once the output passes the same line.

The constructions that can grow past their inputs' sizes (products, subset
constructions) stop at the state limit of :mod:`nmrl._limits`.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence
from functools import cache
from types import ModuleType
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from nmrl._limits import max_states
from nmrl.errors import StateLimitError

__all__ = [
    "BoolArray",
    "IntArray",
    "bfs_order",
    "canonical_tables",
    "explore",
    "explore_product",
    "explore_with_bit",
    "hopcroft",
    "hopcroft_blocks",
    "image_subsets",
    "joint_classes",
    "load_kernels",
    "minimal_compressed",
    "minimal_tables",
    "moore_rounds",
    "preimage_subsets",
    "shortest_path",
    "symbol_classes",
]

IntArray = npt.NDArray[np.int64]
Int32Array = npt.NDArray[np.int32]
BoolArray = npt.NDArray[np.bool_]
_Built = TypeVar("_Built", bound=tuple[Any, ...])

# Tables up to this many cells are handled in plain Python (numpy's per-call
# overhead dominates below it).
_SMALL_CELLS = 1 << 9
# Moore rounds compare signatures exactly (no hashing) up to this many cells.
# Above plain Python's range, hashed rounds are the faster ones at every size
# (a 200-state table over 8 symbols: 0.17 ms against 0.44 ms for numpy's exact
# row comparison and 0.26 ms for plain Python).
_EXACT_MOORE_CELLS = _SMALL_CELLS
# Dense lookup tables for explored state codes are used up to this many codes.
_DENSE_CODES = 1 << 25
# When to use the compiled kernels of :mod:`nmrl.automata._kernels`. Loading
# them costs about a second in a fresh process (numba's import, its first
# dispatch, the kernels' cache), and compiling them on a machine that has no
# cache yet about a minute, once. So tables go to the kernels from
# _KERNEL_CELLS cells on, where they pay that back, and all of them once the
# kernels are loaded (by an earlier large table or by :func:`load_kernels`):
# one kernel call costs a few microseconds, less than numpy's or Python's
# overhead on even the smallest table. Numba loaded for other reasons (the
# agents) does not count, so that a small spec never waits for the kernels'
# first compilation. Both paths give identical results.
_KERNEL_CELLS = 1 << 18
_LOADED_KERNEL_CELLS = 0


@cache
def _kernels() -> ModuleType:
    from nmrl.automata import _kernels

    return _kernels


def _compiled(cells: int) -> bool:
    if cells >= _KERNEL_CELLS:
        return True
    return cells >= _LOADED_KERNEL_CELLS and "nmrl.automata._kernels" in sys.modules


def load_kernels() -> None:
    """Load numba and the compiled automata kernels now rather than on first need.

    After this, every table is handled by the compiled kernels (before,
    only tables large enough to pay for loading numba are). Compiling many
    specs in one process, or timing compilation, is faster this way; results
    are the same either way.

    Examples
    --------
    >>> from nmrl.automata import load_kernels
    >>> load_kernels()
    """
    kernels = _kernels()
    table = np.zeros((2, 2), dtype=np.int32)
    table[0] = 1
    accepting = np.array([False, True])
    kernels.canonical(table, accepting, 0)
    blocks, count, _ = kernels.moore(table, accepting, 2)
    kernels.quotient(table, accepting, blocks, count)
    kernels.column_classes(table)
    kernels.refine(np.zeros(2, dtype=np.int64), np.arange(2, dtype=np.int64))
    kernels.representatives(np.zeros(2, dtype=np.int64))
    kernels.minimal(table, accepting, 0, 2, _hash_coefficients(2))
    kernels.product(table, table, 0, 0, 4)
    classes = np.zeros(2, dtype=np.int64)
    kernels.product_minimal(
        table, classes, accepting, 0, table, classes, accepting, 0, 0, 2, _hash_coefficients(2), 4
    )
    kernels.kinds_minimal(classes, table, accepting, 2, _hash_coefficients(2))
    kernels.product_with_bit(
        table, table, 0, 0, accepting, accepting, np.zeros((3, 2, 2, 2), dtype=bool), 12
    )
    start = np.zeros(1, dtype=np.int64)
    kernels.image_subsets(table, accepting, 0, start, accepting, 4)
    kernels.image_subsets_small(table, accepting, 0, start, accepting, 4)
    kernels.preimage_subsets(table, start, accepting, 4)
    partition = np.zeros(2, dtype=np.int64)
    found, n_found = kernels.hopcroft(table, partition, _hash_coefficients(2))
    kernels.is_refinement_congruence(table, partition, found, n_found)


def _int32(table: npt.NDArray[np.integer]) -> Int32Array:
    return np.ascontiguousarray(table, dtype=np.int32)


def _flags(mask: npt.ArrayLike) -> BoolArray:
    return np.ascontiguousarray(mask, dtype=np.bool_)


def symbol_classes(*deltas: npt.NDArray[np.integer]) -> tuple[IntArray, IntArray]:
    """Group symbols whose columns agree in every table.

    Returns ``(class_of, representatives)``: ``class_of[a]`` is the class of
    symbol ``a`` and ``representatives[c]`` the smallest symbol of class ``c``.
    Classes are numbered in the order of their smallest symbol, so a scan of
    classes in order meets symbols in alphabet order.
    """
    k = deltas[0].shape[1]
    if k == 1:
        return np.zeros(1, dtype=np.int64), np.zeros(1, dtype=np.int64)
    if _compiled(sum(d.size for d in deltas)):
        stacked32 = _int32(np.concatenate(deltas, axis=0) if len(deltas) > 1 else deltas[0])
        compiled_classes: tuple[IntArray, IntArray] = _kernels().column_classes(stacked32)
        return compiled_classes
    stacked = np.concatenate([np.asarray(d, dtype=np.int64) for d in deltas], axis=0)
    if stacked.size <= _SMALL_CELLS:
        # Tiny tables: a dictionary of column tuples beats numpy's call overhead.
        first_of: dict[tuple[int, ...], int] = {}
        small_classes: list[int] = []
        small_representatives: list[int] = []
        for a, column in enumerate(zip(*stacked.tolist(), strict=True)):
            c = first_of.get(column)
            if c is None:
                c = first_of[column] = len(small_representatives)
                small_representatives.append(a)
            small_classes.append(c)
        return (
            np.array(small_classes, dtype=np.int64),
            np.array(small_representatives, dtype=np.int64),
        )
    # Columns are grouped by a 64-bit hash; the grouping is then checked
    # column by column, and recomputed exactly in the (unlikely) case of a
    # collision.
    hashes = _row_hashes(np.ascontiguousarray(stacked.T))
    _, first, inverse = np.unique(hashes, return_index=True, return_inverse=True)
    class_of, representatives = _ranked(first, inverse.reshape(-1))
    if not np.array_equal(stacked[:, representatives[class_of]], stacked):
        _, first, inverse = np.unique(stacked, axis=1, return_index=True, return_inverse=True)
        class_of, representatives = _ranked(first, inverse.reshape(-1))
    return class_of, representatives


def joint_classes(class_ofs: Sequence[npt.NDArray[np.integer]]) -> tuple[IntArray, IntArray]:
    """The common refinement of several symbol partitions: ``(class_of, representatives)``.

    Each ``class_ofs[i][a]`` is the class of symbol ``a`` in one partition,
    classes numbered in the order of their smallest symbol; symbols share a
    joint class iff they share a class in every partition. Joint classes are
    numbered the same way, and represented by their smallest symbol.
    """
    class_of = np.asarray(class_ofs[0], dtype=np.int64)
    if _compiled(class_of.size * len(class_ofs)):
        kernels = _kernels()
        reps: IntArray | None = None
        for other in class_ofs[1:]:
            if other is not class_of and not np.array_equal(other, class_of):
                class_of, reps = kernels.refine(class_of, np.asarray(other, dtype=np.int64))
        if reps is None:
            reps = kernels.representatives(class_of)
        return class_of, reps
    for other in class_ofs[1:]:
        other = np.asarray(other, dtype=np.int64)
        if other is class_of or np.array_equal(other, class_of):
            continue
        key = class_of * (int(other.max()) + 1) + other
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        class_of, _ = _ranked(first, inverse.reshape(-1))
    # Classes are numbered in order of first symbol: a symbol is the first of
    # its class iff its class is above every class before it.
    firsts = np.ones(class_of.size, dtype=bool)
    firsts[1:] = class_of[1:] > np.maximum.accumulate(class_of)[:-1]
    return class_of, np.flatnonzero(firsts).astype(np.int64)


def label_classes(labels: npt.ArrayLike) -> tuple[IntArray, IntArray]:
    """Symbols grouped by equal labels: ``(class_of, representatives)``.

    Classes are numbered in the order of their smallest symbol.
    """
    values = np.asarray(labels, dtype=np.int64)
    if _compiled(values.size):
        compiled: tuple[IntArray, IntArray] = _kernels().refine(
            np.zeros(values.size, dtype=np.int64), values
        )
        return compiled
    _, first, inverse = np.unique(values, return_index=True, return_inverse=True)
    return _ranked(first, inverse.reshape(-1))


def _ranked(first: IntArray, inverse: IntArray) -> tuple[IntArray, IntArray]:
    """Renumber groups by their first member: ``(group of each item, first member of each)``."""
    order = np.argsort(first, kind="stable")
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return rank[inverse].astype(np.int64), first[order].astype(np.int64)


def bfs_order(delta: npt.NDArray[np.integer], initial: int) -> tuple[IntArray, int]:
    """Breadth-first numbering from ``initial``, successors in column order.

    Returns ``(number, count)``: ``number[q]`` is the new number of state ``q``
    (``-1`` if unreachable) and ``count`` the number of reachable states.
    """
    n = delta.shape[0]
    if delta.size <= _SMALL_CELLS:
        rows = np.asarray(delta).tolist()
        order = {initial: 0}
        queue = [initial]
        for q in queue:
            for t in rows[q]:
                if t not in order:
                    order[t] = len(queue)
                    queue.append(t)
        small_number = np.full(n, -1, dtype=np.int64)
        small_number[queue] = np.arange(len(queue))
        return small_number, len(queue)
    number = np.full(n, -1, dtype=np.int64)
    number[initial] = 0
    count = 1
    frontier = np.array([initial], dtype=np.int64)
    while frontier.size:
        successors = np.asarray(delta[frontier], dtype=np.int64).ravel()
        fresh = successors[number[successors] < 0]
        if not fresh.size:
            break
        unique, first = np.unique(fresh, return_index=True)
        frontier = unique[np.argsort(first, kind="stable")]
        number[frontier] = np.arange(count, count + frontier.size)
        count += frontier.size
    return number, count


def canonical_tables(
    delta: npt.NDArray[np.integer], accepting: BoolArray, initial: int
) -> tuple[Int32Array, BoolArray]:
    """Keep the reachable part and renumber it breadth-first (initial state 0)."""
    if _compiled(delta.size):
        compiled: tuple[Int32Array, BoolArray] = _kernels().canonical(
            _int32(delta), _flags(accepting), int(initial)
        )
        return compiled
    number, _ = bfs_order(delta, initial)
    keep = np.flatnonzero(number >= 0)
    order = keep[np.argsort(number[keep])]
    new_delta = number[np.asarray(delta[order], dtype=np.int64)].astype(np.int32)
    return new_delta, np.asarray(accepting[order], dtype=bool)


def hopcroft(
    delta: npt.NDArray[np.integer], partition: npt.NDArray[np.integer]
) -> tuple[IntArray, int]:
    """Hopcroft's partition refinement: the coarsest stable refinement of ``partition``.

    ``partition[q]`` is the initial block of state ``q`` (for minimisation:
    accepting or not). Runs in O(m n log n) for n states and m symbol
    classes: each splitter is processed through the inverse transitions of
    its block, and of the two halves of a split only the smaller is added to
    the worklist.

    Returns ``(block_of, n_blocks)``.
    """
    n, m = delta.shape
    delta64 = np.asarray(delta, dtype=np.int64)
    # Inverse transitions per class, as CSR lists: preds of q under c are
    # inv_list[c][inv_start[c][q]:inv_start[c][q + 1]].
    inv_start: list[list[int]] = []
    inv_list: list[list[int]] = []
    for c in range(m):
        column = delta64[:, c]
        order = np.argsort(column, kind="stable")
        counts = np.bincount(column, minlength=n)
        start = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(counts, out=start[1:])
        inv_start.append(start.tolist())
        inv_list.append(order.tolist())

    initial_blocks = np.asarray(partition, dtype=np.int64)
    by_block = np.argsort(initial_blocks, kind="stable")
    sizes = np.bincount(initial_blocks)
    groups = [g.tolist() for g in np.split(by_block, np.cumsum(sizes)[:-1]) if g.size]
    elems: list[int] = [q for g in groups for q in g]
    loc = [0] * n
    for i, q in enumerate(elems):
        loc[q] = i
    block_of = [0] * n
    b_first: list[int] = []
    b_end: list[int] = []
    pos = 0
    for b, g in enumerate(groups):
        b_first.append(pos)
        pos += len(g)
        b_end.append(pos)
        for q in g:
            block_of[q] = b
    b_mid = list(b_first)
    # Every block but the largest starts in the worklist: stability with
    # respect to all the others (and to the whole state set) implies it.
    largest = max(range(len(groups)), key=lambda b: len(groups[b]))
    worklist: list[tuple[int, int]] = [
        (b, c) for b in range(len(groups)) if b != largest for c in range(m)
    ]

    while worklist:
        b, c = worklist.pop()
        pred_start = inv_start[c]
        preds = inv_list[c]
        touched: list[int] = []
        for s in elems[b_first[b] : b_end[b]]:
            for j in range(pred_start[s], pred_start[s + 1]):
                p = preds[j]
                pb = block_of[p]
                i = loc[p]
                mid = b_mid[pb]
                if i >= mid:
                    if mid == b_first[pb]:
                        touched.append(pb)
                    other = elems[mid]
                    elems[mid] = p
                    elems[i] = other
                    loc[p] = mid
                    loc[other] = i
                    b_mid[pb] = mid + 1
        for pb in touched:
            first, mid, end = b_first[pb], b_mid[pb], b_end[pb]
            if mid == end:
                b_mid[pb] = first
                continue
            nb = len(b_first)
            if mid - first <= end - mid:
                b_first.append(first)
                b_end.append(mid)
                b_first[pb] = mid
            else:
                b_first.append(mid)
                b_end.append(end)
                b_end[pb] = mid
            b_mid[pb] = b_first[pb]
            b_mid.append(b_first[nb])
            for i in range(b_first[nb], b_end[nb]):
                block_of[elems[i]] = nb
            # The new block is the smaller half: it joins the worklist for every
            # class (if (pb, a) was pending, pb now names the larger half).
            worklist.extend((nb, a) for a in range(m))
    return np.asarray(block_of, dtype=np.int64), len(b_first)


def hopcroft_blocks(
    delta: npt.NDArray[np.integer], partition: npt.NDArray[np.integer]
) -> tuple[IntArray, int]:
    """Hopcroft's refinement with whole blocks as splitters, vectorised over classes.

    A splitter block B refines every block by the *set* of classes on which
    its states enter B (the common refinement of Hopcroft's per-class
    splits); of the pieces of a split block all but the largest join the
    worklist, which keeps the O(m n log n) bound. Class sets are compared
    through 64-bit hashes; the result is checked to be a congruence, and on
    a hash collision the exact :func:`hopcroft` takes over.

    Returns ``(block_of, n_blocks)``.
    """
    n, m = delta.shape
    delta64 = np.asarray(delta, dtype=np.int64)
    flat = delta64.ravel()
    by_target = np.argsort(flat, kind="stable")
    start = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(flat, minlength=n), out=start[1:])
    weights = _hash_coefficients(m)

    _, block_of = np.unique(np.asarray(partition, dtype=np.int64), return_inverse=True)
    block_of = block_of.reshape(-1).astype(np.int64)
    elems = np.argsort(block_of, kind="stable")
    sizes = np.bincount(block_of)
    b_end = np.cumsum(sizes).tolist()
    b_start = [e - s for e, s in zip(b_end, sizes.tolist(), strict=True)]
    n_blocks = len(b_start)
    largest = int(np.argmax(sizes))
    worklist = [b for b in range(n_blocks) if b != largest]

    while worklist:
        splitter = worklist.pop()
        states = elems[b_start[splitter] : b_end[splitter]]
        lengths = start[states + 1] - start[states]
        total = int(lengths.sum())
        if total == 0:
            continue
        offsets = np.repeat(start[states] - np.cumsum(lengths) + lengths, lengths)
        edges = by_target[offsets + np.arange(total)]
        sources, classes = edges // m, edges % m
        order = np.argsort(sources, kind="stable")
        sources, classes = sources[order], classes[order]
        heads = np.flatnonzero(np.r_[True, sources[1:] != sources[:-1]])
        entering = sources[heads]
        with np.errstate(over="ignore"):
            signature = np.add.reduceat(weights[classes], heads)
        touched = block_of[entering]
        # Pieces of each touched block: one per signature, plus the states
        # that do not enter the splitter at all.
        group_order = np.lexsort((signature, touched))
        entering, signature, touched = (
            entering[group_order],
            signature[group_order],
            touched[group_order],
        )
        new_group = np.r_[True, (touched[1:] != touched[:-1]) | (signature[1:] != signature[:-1])]
        new_block = np.r_[True, touched[1:] != touched[:-1]]
        group_id = np.cumsum(new_group) - 1
        block_heads = np.flatnonzero(new_block)
        groups_per_block = np.diff(np.r_[group_id[block_heads], group_id[-1] + 1])
        entering_per_block = np.diff(np.r_[block_heads, entering.size])
        candidates = touched[block_heads]
        block_sizes = np.array([b_end[b] - b_start[b] for b in candidates.tolist()])
        remainder = block_sizes - entering_per_block
        pieces = groups_per_block + (remainder > 0)
        for k in np.flatnonzero(pieces > 1).tolist():
            block = int(candidates[k])
            lo = int(block_heads[k])
            hi = lo + int(entering_per_block[k])
            members = entering[lo:hi]
            member_groups = group_id[lo:hi]
            parts = np.split(members, np.flatnonzero(np.diff(member_groups)) + 1)
            if remainder[k] > 0:
                segment = elems[b_start[block] : b_end[block]]
                inside = np.zeros(n, dtype=bool)
                inside[members] = True
                parts.append(segment[~inside[segment]])
            keep = max(range(len(parts)), key=lambda i: parts[i].size)
            ordered = [parts[keep], *(p for i, p in enumerate(parts) if i != keep)]
            position = b_start[block]
            elems[position : position + sum(p.size for p in ordered)] = np.concatenate(ordered)
            b_end[block] = position + ordered[0].size
            position = b_end[block]
            for part in ordered[1:]:
                b_start.append(position)
                position += part.size
                b_end.append(position)
                block_of[part] = n_blocks
                worklist.append(n_blocks)
                n_blocks += 1
    if not _is_congruence(delta64, np.zeros(n, dtype=bool), block_of) or not np.array_equal(
        np.unique(np.c_[block_of, partition], axis=0).shape[0], n_blocks
    ):
        return hopcroft(delta, partition)
    return block_of, n_blocks


@cache
def _hash_coefficients(width: int) -> npt.NDArray[np.uint64]:
    rng = np.random.default_rng(0x5EED)
    return rng.integers(1, 2**63, size=width, dtype=np.uint64) * np.uint64(2) + np.uint64(1)


def _row_hashes(rows: IntArray) -> npt.NDArray[np.uint64]:
    """64-bit hashes of integer rows (multiply, fold and xor with fixed odd coefficients)."""
    with np.errstate(over="ignore"):
        mixed = rows.astype(np.uint64) * _hash_coefficients(rows.shape[1])
        return np.asarray(
            np.bitwise_xor.reduce(mixed ^ (mixed >> np.uint64(29)), axis=1), dtype=np.uint64
        )


def _is_congruence(delta: IntArray, accepting: BoolArray, blocks: IntArray) -> bool:
    """Whether states in one block agree on acceptance and on every successor's block."""
    representative = np.zeros(int(blocks.max()) + 1, dtype=np.int64)
    representative[blocks] = np.arange(blocks.size)
    rep = representative[blocks]
    return bool(
        np.array_equal(accepting, accepting[rep])
        and np.array_equal(blocks[delta], blocks[delta[rep]])
    )


def _moore_rounds_small(
    delta: IntArray, accepting: BoolArray, max_rounds: int
) -> tuple[IntArray, int, bool]:
    """Moore's refinement in plain Python, for tables too small for numpy to pay."""
    rows = delta.tolist()
    blocks = [int(a) for a in accepting.tolist()]
    if len(set(blocks)) == 1:
        blocks = [0] * len(blocks)
    count = len(set(blocks))
    for _ in range(max_rounds):
        numbering: dict[tuple[int, ...], int] = {}
        get = blocks.__getitem__
        refined = [
            numbering.setdefault((b, *map(get, row)), len(numbering))
            for b, row in zip(blocks, rows, strict=True)
        ]
        if len(numbering) == count:
            return np.array(blocks, dtype=np.int64), count, True
        blocks, count = refined, len(numbering)
    return np.array(blocks, dtype=np.int64), count, False


def moore_rounds(
    delta: npt.NDArray[np.integer], accepting: BoolArray, max_rounds: int
) -> tuple[IntArray, int, bool]:
    """Moore's refinement, vectorised: at most ``max_rounds`` rounds.

    Each round splits blocks by the blocks of the successors, in one numpy
    pass over the table; signatures are compared through 64-bit hashes. A
    hash collision can only merge blocks, so the final partition is checked to
    be a congruence: if it is, it is the coarsest one (no congruence is coarser
    than Moore's exact partition, which this one is at least as coarse as);
    if not, the rounds are redone comparing signatures exactly.
    Returns ``(block_of, n_blocks, stable)``.
    """
    if _compiled(delta.size):
        compiled: tuple[IntArray, int, bool] = _kernels().moore(
            _int32(delta), _flags(accepting), int(max_rounds)
        )
        return compiled
    delta64 = np.asarray(delta, dtype=np.int64)
    acc = np.asarray(accepting, dtype=bool)
    if delta64.size <= _SMALL_CELLS:
        return _moore_rounds_small(delta64, acc, max_rounds)
    # Small tables are compared exactly: hashing only pays for wide rows.
    for exact in (False, True) if delta64.size > _EXACT_MOORE_CELLS else (True,):
        blocks = acc.astype(np.int64)
        _, blocks = np.unique(blocks, return_inverse=True)
        blocks = blocks.reshape(-1)
        count = int(blocks.max()) + 1
        stable = False
        for _ in range(max_rounds):
            signature = np.concatenate([blocks[:, None], blocks[delta64]], axis=1)
            if exact:
                _, refined = np.unique(signature, axis=0, return_inverse=True)
            else:
                _, refined = np.unique(_row_hashes(signature), return_inverse=True)
            refined = refined.reshape(-1)
            new_count = int(refined.max()) + 1
            if new_count == count:
                stable = True
                break
            blocks, count = refined, new_count
        if exact or not stable or _is_congruence(delta64, acc, blocks):
            return blocks, count, stable
    raise AssertionError("unreachable")  # pragma: no cover


#: From this many classes on, numpy's minimisation uses Hopcroft with block splitters.
_BLOCKWISE_CLASSES = 32


def minimal_tables(
    delta: npt.NDArray[np.integer], accepting: BoolArray, initial: int, *, hashed: bool = True
) -> tuple[Int32Array, BoolArray]:
    """The minimal DFA's tables, canonically numbered (class-compressed input allowed).

    Equivalent states are merged by vectorised Moore rounds, which finish in a
    few passes when states are told apart by short words (the common case,
    and the only one for wide alphabets); if the partition is still refining
    after a few dozen rounds, Hopcroft's algorithm finishes from there, which
    bounds the worst case by O(m n log n). ``hashed=False`` uses the exact
    per-class Hopcroft there, for when the hashed one is known to collide.
    """
    delta, accepting = canonical_tables(delta, accepting, initial)
    n = delta.shape[0]
    if n > 1:
        max_rounds = 8 + 2 * int(np.log2(n))
        block_of, n_blocks, stable = moore_rounds(delta, accepting, max_rounds)
        if not stable:
            # The per-class Hopcroft is exact and, over few classes, the faster
            # one here (150-state chain: 1 ms against 50 ms); over many classes
            # the block splitters win (the 10-bit counter: 10 s against 18 s).
            blockwise = hashed and delta.shape[1] > _BLOCKWISE_CLASSES
            refine = hopcroft_blocks if blockwise else hopcroft
            block_of, n_blocks = refine(delta, block_of)
        if n_blocks < n:
            representative = np.zeros(n_blocks, dtype=np.int64)
            representative[block_of[::-1]] = np.arange(n)[::-1]
            quotient = block_of[np.asarray(delta[representative], dtype=np.int64)]
            delta, accepting = canonical_tables(
                quotient, accepting[representative], int(block_of[0])
            )
    return delta, accepting


def minimal_compressed(
    delta: npt.NDArray[np.integer], accepting: BoolArray, initial: int
) -> tuple[Int32Array, BoolArray, IntArray]:
    """:func:`minimal_tables`, then equal columns merged: ``(table, accepting, column_of)``.

    ``column_of[c]`` is the column of the result that column ``c`` of the
    input became.
    """
    if _compiled(delta.size):
        table, acc, column_of, ok = _kernels().minimal(
            _int32(delta), _flags(accepting), int(initial), 8, _hash_coefficients(delta.shape[1])
        )
        if ok:
            return table, acc, column_of
        # The compiled Hopcroft's sums of class weights collided; numpy's
        # hopcroft_blocks uses the same weights, so go to the exact one.
        table, acc = minimal_tables(delta, accepting, initial, hashed=False)
    else:
        table, acc = minimal_tables(delta, accepting, initial)
    column_of, kept = symbol_classes(table)
    if kept.size < table.shape[1]:
        table = table[:, kept]
    return table, acc, column_of


def explore(
    initial: int,
    successors: Callable[[IntArray], IntArray],
    n_classes: int,
    code_space: int,
    limit: int | None = None,
) -> tuple[IntArray, Int32Array, IntArray, IntArray]:
    """Breadth-first exploration of a deterministic automaton given by codes.

    States are non-negative integer codes below ``code_space``;
    ``successors(codes)`` returns the ``(len(codes), n_classes)`` array of
    successor codes. States are numbered in discovery order (initial state 0,
    successors in class order), which is the canonical order.

    Returns ``(codes, delta, parent, parent_class)``: the code of each state,
    the transition table over state numbers, and for each state the state and
    class it was first reached from (``-1`` for the initial state). Raises
    :class:`StateLimitError` once more than ``limit`` states are found.
    """
    if code_space * n_classes <= 4 * _SMALL_CELLS:
        found = _explore_small(initial, successors, n_classes, code_space)
        if limit is not None and found[0].size > limit:
            raise StateLimitError(limit)
        return found
    dense = code_space <= _DENSE_CODES
    lookup_dense = np.full(code_space if dense else 1, -1, dtype=np.int64)
    lookup_dict: dict[int, int] = {}
    if dense:
        lookup_dense[initial] = 0
    else:
        lookup_dict[initial] = 0
    codes_parts = [np.array([initial], dtype=np.int64)]
    parent_parts = [np.array([-1], dtype=np.int64)]
    pclass_parts = [np.array([-1], dtype=np.int64)]
    rows: list[IntArray] = []
    frontier = codes_parts[0]
    frontier_start = 0
    count = 1
    while frontier.size:
        if limit is not None and count > limit:
            raise StateLimitError(limit)
        succ = np.asarray(successors(frontier), dtype=np.int64).reshape(frontier.size, n_classes)
        flat = succ.ravel()
        if dense:
            ids = lookup_dense[flat]
        else:
            uniq_all, inv_all = np.unique(flat, return_inverse=True)
            ids = np.array([lookup_dict.get(int(u), -1) for u in uniq_all], dtype=np.int64)[
                inv_all.reshape(-1)
            ]
        positions = np.flatnonzero(ids < 0)
        new_codes = np.empty(0, dtype=np.int64)
        if positions.size:
            unique, first = np.unique(flat[positions], return_index=True)
            order = np.argsort(first, kind="stable")
            new_codes = unique[order]
            first_pos = positions[first[order]]
            new_ids = np.arange(count, count + new_codes.size, dtype=np.int64)
            if dense:
                lookup_dense[new_codes] = new_ids
                ids = lookup_dense[flat]
            else:
                for code, i in zip(new_codes.tolist(), new_ids.tolist(), strict=True):
                    lookup_dict[code] = i
                ids = ids.copy()
                missing = ids < 0
                ids[missing] = np.array(
                    [lookup_dict[int(c)] for c in flat[missing]], dtype=np.int64
                )
            codes_parts.append(new_codes)
            parent_parts.append(frontier_start + first_pos // n_classes)
            pclass_parts.append(first_pos % n_classes)
            count += new_codes.size
        rows.append(ids.reshape(frontier.size, n_classes))
        frontier_start += frontier.size
        frontier = new_codes
    delta = np.concatenate(rows, axis=0).astype(np.int32)
    return (
        np.concatenate(codes_parts),
        delta,
        np.concatenate(parent_parts),
        np.concatenate(pclass_parts),
    )


def _explore_small(
    initial: int,
    successors: Callable[[IntArray], IntArray],
    n_classes: int,
    code_space: int,
) -> tuple[IntArray, Int32Array, IntArray, IntArray]:
    """:func:`explore` for tiny code spaces: one successor call, then plain Python."""
    table = (
        np.asarray(successors(np.arange(code_space, dtype=np.int64)), dtype=np.int64)
        .reshape(code_space, n_classes)
        .tolist()
    )
    number = {initial: 0}
    codes = [initial]
    parent = [-1]
    parent_class = [-1]
    rows = []
    for i, code in enumerate(codes):
        row = []
        for c, target in enumerate(table[code]):
            found = number.get(target)
            if found is None:
                found = number[target] = len(codes)
                codes.append(target)
                parent.append(i)
                parent_class.append(c)
            row.append(found)
        rows.append(row)
    return (
        np.array(codes, dtype=np.int64),
        np.array(rows, dtype=np.int32).reshape(len(codes), n_classes),
        np.array(parent, dtype=np.int64),
        np.array(parent_class, dtype=np.int64),
    )


def shortest_path(parent: IntArray, parent_class: IntArray, state: int) -> list[int]:
    """The classes read along the breadth-first tree from the initial state to ``state``."""
    path: list[int] = []
    while parent[state] >= 0:
        path.append(int(parent_class[state]))
        state = int(parent[state])
    path.reverse()
    return path


def product_successors(
    tables: Sequence[npt.NDArray[np.integer]],
) -> tuple[Callable[[IntArray], IntArray], int]:
    """Successor function and code space of the product of several tables.

    Codes are mixed-radix: the first table's state is the most significant digit.
    """
    sizes = [int(t.shape[0]) for t in tables]
    radices = []
    r = 1
    for size in reversed(sizes):
        radices.append(r)
        r *= size
    radices.reverse()
    code_space = r
    tables64 = [np.asarray(t, dtype=np.int64) for t in tables]

    def successors(codes: IntArray) -> IntArray:
        out = np.zeros((codes.size, tables64[0].shape[1]), dtype=np.int64)
        for table, size, radix in zip(tables64, sizes, radices, strict=True):
            out += table[(codes // radix) % size] * radix
        return out

    return successors, code_space


def explore_product(
    first: npt.NDArray[np.integer],
    second: npt.NDArray[np.integer],
    start_first: int,
    start_second: int,
) -> tuple[IntArray, Int32Array, IntArray, IntArray]:
    """:func:`explore` of the product of two tables over the same classes.

    Pair codes are ``q1 * len(second) + q2``.

    Raises
    ------
    StateLimitError
        If the product has more states than :func:`~nmrl.automata.max_states`.
    """
    limit = max_states()
    if _compiled((first.shape[0] + second.shape[0]) * first.shape[1]):
        compiled: tuple[IntArray, Int32Array, IntArray, IntArray] = _kernels().product(
            _int32(first), _int32(second), int(start_first), int(start_second), limit
        )
        return _within(compiled, limit)
    successors, space = product_successors([first, second])
    start = start_first * second.shape[0] + start_second
    return explore(start, successors, first.shape[1], space, limit)


def _within(result: _Built, limit: int) -> _Built:
    """A kernel's result: no states at all (an automaton has one) means it stopped past ``limit``.

    The interpreted paths raise :class:`StateLimitError` themselves.
    """
    if len(result[0]) == 0:
        raise StateLimitError(limit)
    return result


#: The acceptance rules of :func:`product_minimal`.
PRODUCT_OPS = {"and": 0, "or": 1, "xor": 2, "sub": 3}


def product_minimal(
    first: tuple[Int32Array, IntArray, BoolArray, int],
    second: tuple[Int32Array, IntArray, BoolArray, int],
    op: str,
) -> tuple[Int32Array, BoolArray, IntArray] | None:
    """The minimal product of two DFAs given as ``(table, class_of, accepting, initial)``.

    One kernel call: common classes, product, acceptance by ``op`` (a key of
    :data:`PRODUCT_OPS`), minimisation. Returns ``(table, accepting,
    class_of)``, or None when the tables are left to the interpreted path (or
    the kernel's hashed Hopcroft could not be confirmed), for the caller to
    take the step-by-step route.
    """
    table_a, class_a, acc_a, start_a = first
    table_b, class_b, acc_b, start_b = second
    width = min(class_a.size, table_a.shape[1] * table_b.shape[1])
    if not _compiled((table_a.shape[0] + table_b.shape[0]) * width):
        return None
    limit = max_states()
    table, acc, class_of, ok = _within(
        _kernels().product_minimal(
            _int32(table_a), class_a, _flags(acc_a), int(start_a),
            _int32(table_b), class_b, _flags(acc_b), int(start_b),
            PRODUCT_OPS[op], 8, _hash_coefficients(width), limit,
        ),
        limit,
    )  # fmt: skip
    return (table, acc, class_of) if ok else None


def kinds_minimal(
    kind_of: IntArray, columns: list[list[int]], accepting: list[bool]
) -> tuple[Int32Array, BoolArray, IntArray] | None:
    """The minimal DFA moving state q to ``columns[k][q]`` on the symbols of kind k.

    One kernel call; returns ``(table, accepting, class_of)``, or None as
    :func:`product_minimal` does.
    """
    if not _compiled(kind_of.size):
        return None
    table, acc, class_of, ok = _kernels().kinds_minimal(
        kind_of, np.array(columns, dtype=np.int32), np.array(accepting, dtype=np.bool_), 8,
        _hash_coefficients(len(columns)),
    )  # fmt: skip
    return (table, acc, class_of) if ok else None


def explore_with_bit(
    first: npt.NDArray[np.integer],
    second: npt.NDArray[np.integer],
    start_first: int,
    start_second: int,
    accepting_first: BoolArray,
    accepting_second: BoolArray,
    rule: BoolArray,
) -> tuple[IntArray, Int32Array]:
    """Two tables run in parallel with one truth bit: ``(codes, delta)``.

    States are codes ``(q1 * len(second) + q2) * 3 + t``, where ``t`` is the
    bit (2 before the first step). After a step the bit is ``rule[t, was,
    now, now2]``: ``was`` and ``now`` tell whether the first table's state
    accepted before and after the step, ``now2`` whether the second's
    accepts after it. States are numbered breadth-first.
    """
    n2 = second.shape[0]
    m = first.shape[1]
    rule = np.asarray(rule, dtype=bool)
    limit = max_states()
    if _compiled((first.shape[0] + n2) * m * 3):
        compiled: tuple[IntArray, Int32Array] = _kernels().product_with_bit(
            _int32(first), _int32(second), int(start_first), int(start_second),
            _flags(accepting_first), _flags(accepting_second), rule, limit,
        )  # fmt: skip
        return _within(compiled, limit)
    table1 = np.asarray(first, dtype=np.int64)
    table2 = np.asarray(second, dtype=np.int64)
    # As integers: boolean arrays would index as masks.
    final1 = np.asarray(accepting_first, dtype=np.int64)
    final2 = np.asarray(accepting_second, dtype=np.int64)

    def successors(codes: IntArray) -> IntArray:
        t = codes % 3
        q1, q2 = (codes // 3) // n2, (codes // 3) % n2
        new1, new2 = table1[q1], table2[q2]
        bit = rule[t[:, None], final1[q1][:, None], final1[new1], final2[new2]]
        return np.asarray((new1 * n2 + new2) * 3 + bit, dtype=np.int64)

    start = (start_first * n2 + start_second) * 3 + 2
    codes, delta, _, _ = explore(start, successors, m, first.shape[0] * n2 * 3, limit)
    return codes, delta


def image_subsets(
    table: npt.NDArray[np.integer],
    rule: tuple[BoolArray, int] | None,
    first: IntArray,
    final: BoolArray,
) -> tuple[Int32Array, BoolArray]:
    """Subset construction over a deterministic table, closed under one rule.

    The successor of a set S on class c is ``{table[s, c] : s in S}``, plus
    the rule's target if that set meets the rule's mask. ``first`` is the
    initial set, sorted. Returns the table over the sets (breadth-first
    numbering) and which sets meet ``final``. Raises :class:`StateLimitError`
    past :func:`~nmrl.automata.max_states` sets.
    """
    limit = max_states()
    width, m = table.shape
    mask, target = rule if rule is not None else (np.zeros(width, dtype=bool), -1)
    if not _compiled(table.size):
        rows = np.asarray(table).tolist()
        triggers = np.asarray(mask, dtype=bool).tolist()

        def image(members: tuple[int, ...], c: int) -> set[int]:
            out = {rows[s][c] for s in members}
            if target >= 0 and any(triggers[t] for t in out):
                out.add(target)
            return out

        small = _small_subsets(first, image, m, final, limit)
        if small is not None:
            return small
    kernels = _kernels()
    # Up to 64 states, each set is one word (the same sets, much faster).
    construct = (
        kernels.image_subsets_small
        if width <= kernels.BIT_STATES and m <= 256
        else kernels.image_subsets
    )
    compiled: tuple[Int32Array, BoolArray] = construct(
        _int32(table), _flags(mask), int(target), np.asarray(first, dtype=np.int64),
        _flags(final), limit,
    )  # fmt: skip
    return _within(compiled, limit)


def preimage_subsets(
    delta: npt.NDArray[np.integer], first: IntArray, final: BoolArray
) -> tuple[Int32Array, BoolArray]:
    """Subset construction of the reversal of a deterministic table.

    The successor of a set S on class c is ``{p : delta[p, c] in S}``;
    ``first`` is the initial set, sorted. Returns the table over the sets
    (breadth-first numbering) and which sets meet ``final``. Raises
    :class:`StateLimitError` past :func:`~nmrl.automata.max_states` sets.
    """
    limit = max_states()
    n, m = delta.shape
    if not _compiled(delta.size):
        preds: list[list[list[int]]] = [[[] for _ in range(n)] for _ in range(m)]
        for p, row in enumerate(np.asarray(delta).tolist()):
            for c, t in enumerate(row):
                preds[c][t].append(p)

        def preimage(members: tuple[int, ...], c: int) -> set[int]:
            column = preds[c]
            return {p for s in members for p in column[s]}

        small = _small_subsets(first, preimage, m, final, limit)
        if small is not None:
            return small
    compiled: tuple[Int32Array, BoolArray] = _kernels().preimage_subsets(
        _int32(delta), np.asarray(first, dtype=np.int64), _flags(final), limit
    )
    return _within(compiled, limit)


def _small_subsets(
    first: IntArray,
    successor: Callable[[tuple[int, ...], int], set[int]],
    m: int,
    final: BoolArray,
    limit: int,
) -> tuple[Int32Array, BoolArray] | None:
    """A subset construction in plain Python, or None once its table is one for the kernels.

    Small constructions are done before numba's kernels could be loaded;
    larger ones are left to them. Past ``limit`` sets, raises
    :class:`StateLimitError`, as the kernels stop.
    """
    start = tuple(sorted(np.asarray(first).tolist()))
    number = {start: 0}
    sets = [start]
    rows: list[list[int]] = []
    for members in sets:
        if len(sets) > limit:
            raise StateLimitError(limit)
        if _compiled(len(sets) * m):
            return None
        row = []
        for c in range(m):
            key = tuple(sorted(successor(members, c)))
            found = number.get(key)
            if found is None:
                found = number[key] = len(sets)
                sets.append(key)
            row.append(found)
        rows.append(row)
    is_final = np.asarray(final, dtype=bool).tolist()
    accepting = [any(is_final[q] for q in members) for members in sets]
    return np.array(rows, dtype=np.int32).reshape(len(sets), m), np.array(accepting, dtype=bool)
