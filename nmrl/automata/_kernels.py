"""Compiled kernels behind :mod:`nmrl.automata._engine`, for large tables.

Each kernel does in one compiled pass what the engine's numpy code does in
many vectorised calls: breadth-first numbering, Moore's refinement, products,
and the two subset constructions (images for concatenation and star,
preimages for reversal). The engine calls them only for tables of at least
``_engine._KERNEL_CELLS`` cells, so that small automata never pay for loading
numba. Both paths give identical tables; the tests run every algebra property
on both.

Sets of states and table rows are told apart by 64-bit hashes and then
compared exactly, so a hash collision costs time, never correctness.
"""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit

IntArray = npt.NDArray[np.int64]
Int32Array = npt.NDArray[np.int32]
BoolArray = npt.NDArray[np.bool_]
HashArray = npt.NDArray[np.uint64]
#: A one-dimensional array of any dtype (numba compiles one version per dtype).
Grown = TypeVar("Grown", bound=npt.NDArray[Any])

_SEED = np.uint64(0x243F6A8885A308D3)
_MUL = np.uint64(0x9E3779B97F4A7C15)
_SHIFT = np.uint64(31)
#: Pair codes below this many are looked up in a dense array, above it in a hash table.
_DENSE_PAIRS = 1 << 22


@inline_jit
def _mix(h: np.uint64, value: int | np.uint64) -> np.uint64:
    x = (h ^ np.uint64(value)) * _MUL
    return x ^ (x >> _SHIFT)


@inline_jit
def _slot(h: np.uint64, mask: int) -> int:
    """The home slot of hash ``h`` in a table of ``mask + 1`` slots (a power of two)."""
    return int(np.int64(h & np.uint64(mask)))


@jit
def _table_size(n: int) -> int:
    size = 16
    while size < 2 * n:
        size *= 2
    return size


@jit
def canonical(
    delta: npt.NDArray[np.integer], accepting: BoolArray, initial: int
) -> tuple[Int32Array, BoolArray]:
    """The reachable part, numbered breadth-first (successors in column order)."""
    n, m = delta.shape
    number = np.full(n, -1, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    number[initial] = 0
    queue[0] = initial
    head, tail = 0, 1
    while head < tail:
        q = queue[head]
        head += 1
        for c in range(m):
            t = delta[q, c]
            if number[t] < 0:
                number[t] = tail
                queue[tail] = t
                tail += 1
    out = np.empty((tail, m), dtype=np.int32)
    acc = np.empty(tail, dtype=np.bool_)
    for i in range(tail):
        q = queue[i]
        acc[i] = accepting[q]
        for c in range(m):
            out[i, c] = number[delta[q, c]]
    return out, acc


@jit
def moore(
    delta: npt.NDArray[np.integer], accepting: BoolArray, max_rounds: int
) -> tuple[IntArray, int, bool]:
    """Moore's refinement, at most ``max_rounds`` rounds: ``(block_of, n_blocks, stable)``.

    Blocks are numbered in the order of their first state, so state 0 is in
    block 0. Each round hashes every state's signature (its block and its
    successors' blocks) and compares equal hashes exactly.
    """
    n, m = delta.shape
    block = np.zeros(n, dtype=np.int64)
    first_accepting = accepting[0]
    count = 1
    for q in range(n):
        if accepting[q] != first_accepting:
            block[q] = 1
            count = 2
    size = _table_size(n)
    mask = size - 1
    slots = np.empty(size, dtype=np.int64)
    hashes = np.empty(n, dtype=np.uint64)
    refined = np.empty(n, dtype=np.int64)
    for _ in range(max_rounds):
        slots[:] = -1
        new_count = 0
        for q in range(n):
            h = _mix(_SEED, block[q])
            for c in range(m):
                h = _mix(h, block[delta[q, c]])
            hashes[q] = h
            i = _slot(h, mask)
            while True:
                r = slots[i]
                if r < 0:
                    slots[i] = q
                    refined[q] = new_count
                    new_count += 1
                    break
                if hashes[r] == h and block[r] == block[q]:
                    same = True
                    for c in range(m):
                        if block[delta[r, c]] != block[delta[q, c]]:
                            same = False
                            break
                    if same:
                        refined[q] = refined[r]
                        break
                i = (i + 1) & mask
        if new_count == count:
            return block, count, True
        block[:] = refined
        count = new_count
    return block, count, False


@jit
def quotient(
    delta: npt.NDArray[np.integer], accepting: BoolArray, block_of: IntArray, n_blocks: int
) -> tuple[Int32Array, BoolArray]:
    """The table over blocks (each block's successors read from its first state)."""
    n, m = delta.shape
    seen = np.zeros(n_blocks, dtype=np.bool_)
    out = np.empty((n_blocks, m), dtype=np.int32)
    acc = np.empty(n_blocks, dtype=np.bool_)
    for q in range(n):
        b = block_of[q]
        if not seen[b]:
            seen[b] = True
            acc[b] = accepting[q]
            for c in range(m):
                out[b, c] = block_of[delta[q, c]]
    return out, acc


@jit
def column_classes(table: npt.NDArray[np.integer]) -> tuple[IntArray, IntArray]:
    """Group equal columns: ``(class_of, representatives)``, classes in order of first column."""
    n, k = table.shape
    h = np.full(k, _SEED, dtype=np.uint64)
    for q in range(n):
        for c in range(k):
            h[c] = _mix(h[c], table[q, c])
    size = _table_size(k)
    mask = size - 1
    slots = np.full(size, -1, dtype=np.int64)
    class_of = np.empty(k, dtype=np.int64)
    reps = np.empty(k, dtype=np.int64)
    count = 0
    for c in range(k):
        i = _slot(h[c], mask)
        while True:
            r = slots[i]
            if r < 0:
                slots[i] = c
                class_of[c] = count
                reps[count] = c
                count += 1
                break
            if h[r] == h[c]:
                same = True
                for q in range(n):
                    if table[q, r] != table[q, c]:
                        same = False
                        break
                if same:
                    class_of[c] = class_of[r]
                    break
            i = (i + 1) & mask
    return class_of, reps[:count].copy()


# -- growable arrays -------------------------------------------------------------
#
# Kernels that discover states as they go reserve room before each row, so
# that the loops over a row's classes never reallocate (numba compiles
# loops over arrays that are never rebound into much tighter code).


@jit
def _grow_rows(rows: Int32Array, needed: int) -> Int32Array:
    if needed <= rows.shape[0]:
        return rows
    bigger = np.empty((max(needed, 2 * rows.shape[0]), rows.shape[1]), dtype=rows.dtype)
    bigger[: rows.shape[0]] = rows
    return bigger


@jit
def _grow(values: Grown, needed: int) -> Grown:
    """``values``, or a copy with room for at least ``needed`` entries (doubling)."""
    if needed <= values.size:
        return values
    bigger: Grown = np.empty(max(needed, 2 * values.size), dtype=values.dtype)  # type: ignore[assignment]
    bigger[: values.size] = values
    return bigger


@jit
def _rehash(slots: IntArray, hashes: HashArray, count: int, needed: int) -> IntArray:
    """A table of at least twice ``needed`` slots holding entries ``0..count-1``."""
    size = slots.size
    if 2 * needed <= size:
        return slots
    while size < 2 * needed:
        size *= 2
    mask = size - 1
    out = np.full(size, -1, dtype=np.int64)
    for e in range(count):
        i = _slot(hashes[e], mask)
        while out[i] >= 0:
            i = (i + 1) & mask
        out[i] = e
    return out


# -- products ----------------------------------------------------------------------


@jit
def _product_row(
    row_a: npt.NDArray[np.integer],
    row_b: npt.NDArray[np.integer],
    nb: int,
    row: Int32Array,
    i: int,
    count: int,
    dense: bool,
    lookup: Int32Array,
    slots: IntArray,
    codes: IntArray,
    hashes: HashArray,
    parent: IntArray,
    parent_class: IntArray,
) -> int:
    """Fill one row of a product table; returns the new number of states."""
    mask = slots.size - 1
    for c in range(row.size):
        code = np.int64(row_a[c]) * nb + row_b[c]
        if dense:
            found = int(lookup[code])
            if found < 0:
                found = count
                lookup[code] = count
        else:
            h = _mix(_SEED, code)
            j = _slot(h, mask)
            while slots[j] >= 0 and codes[slots[j]] != code:
                j = (j + 1) & mask
            found = int(slots[j])
            if found < 0:
                found = count
                slots[j] = count
                hashes[count] = h
        if found == count:
            codes[count] = code
            parent[count] = i
            parent_class[count] = c
            count += 1
        row[c] = found
    return count


@jit
def product(
    a: npt.NDArray[np.integer],
    b: npt.NDArray[np.integer],
    start_a: int,
    start_b: int,
    limit: int,
) -> tuple[IntArray, Int32Array, IntArray, IntArray]:
    """Breadth-first exploration of the product of two tables over the same classes.

    Returns ``(codes, delta, parent, parent_class)`` as :func:`_engine.explore`
    does, with pair codes ``qa * len(b) + qb``; no states at all once more
    than ``limit`` are found.
    """
    na, m = a.shape
    nb = b.shape[0]
    space = na * nb
    dense = space <= _DENSE_PAIRS
    lookup = np.full(space if dense else 1, -1, dtype=np.int32)
    slots = np.full(16, -1, dtype=np.int64)
    cap = max(16, na + nb)
    codes = np.empty(cap, dtype=np.int64)
    hashes = np.empty(cap, dtype=np.uint64)
    parent = np.empty(cap, dtype=np.int64)
    parent_class = np.empty(cap, dtype=np.int64)
    delta = np.empty((cap, m), dtype=np.int32)
    start = np.int64(start_a) * nb + start_b
    codes[0] = start
    parent[0] = -1
    parent_class[0] = -1
    if dense:
        lookup[start] = 0
    else:
        hashes[0] = _mix(_SEED, start)
        slots[_slot(hashes[0], slots.size - 1)] = 0
    count = 1
    i = 0
    while i < count:
        if count > limit:
            return codes[:0].copy(), delta[:0].copy(), parent[:0].copy(), parent_class[:0].copy()
        # A row adds at most m states (and never more than the pairs left).
        needed = count + min(m, space - count)
        codes = _grow(codes, needed)
        hashes = _grow(hashes, needed)
        parent = _grow(parent, needed)
        parent_class = _grow(parent_class, needed)
        delta = _grow_rows(delta, i + 1)
        if not dense:
            slots = _rehash(slots, hashes, count, needed)
        code = codes[i]
        count = _product_row(
            a[code // nb], b[code % nb], nb, delta[i], i, count, dense,
            lookup, slots, codes, hashes, parent, parent_class,
        )  # fmt: skip
        i += 1
    return (
        codes[:count].copy(),
        delta[:count].copy(),
        parent[:count].copy(),
        parent_class[:count].copy(),
    )


# -- subset constructions ------------------------------------------------------------
#
# The subset kernels hold set s as pool[starts[s]:starts[s + 1]] (sorted) and
# whether it meets the final states as accepting[s]. The open-addressing table
# ``slots`` has one row per slot: the set's hash (as int64 bits), its number
# (-1: empty slot), its start in the pool and its size, so that a probe reads
# one row and, on a hash match, the members.


@inline_jit
def _sort_segment(values: IntArray, lo: int, hi: int) -> None:
    if hi - lo <= 24:
        for i in range(lo + 1, hi):
            v = values[i]
            j = i - 1
            while j >= lo and values[j] > v:
                values[j + 1] = values[j]
                j -= 1
            values[j + 1] = v
    else:
        values[lo:hi] = np.sort(values[lo:hi])


@inline_jit
def _intern(
    buf: IntArray,
    lo: int,
    hi: int,
    final: BoolArray,
    pool: IntArray,
    starts: IntArray,
    accepting: BoolArray,
    slots: IntArray,
    count: int,
) -> int:
    """The number of the set ``buf[lo:hi]`` (sorted), added as set ``count`` if new.

    The caller has reserved room for one more set and its members.
    """
    h = _mix(_SEED, hi - lo)
    for t in range(lo, hi):
        h = _mix(h, buf[t])
    key = np.int64(h)
    mask = slots.shape[0] - 1
    j = _slot(h, mask)
    length = hi - lo
    while slots[j, 1] >= 0:
        if slots[j, 0] == key and slots[j, 3] == length:
            base = slots[j, 2]
            same = True
            for t in range(length):
                if pool[base + t] != buf[lo + t]:
                    same = False
                    break
            if same:
                return int(slots[j, 1])
        j = (j + 1) & mask
    base = starts[count]
    hit = False
    for t in range(length):
        pool[base + t] = buf[lo + t]
        hit = hit or final[buf[lo + t]]
    starts[count + 1] = base + length
    accepting[count] = hit
    slots[j, 0] = key
    slots[j, 1] = count
    slots[j, 2] = base
    slots[j, 3] = length
    return count


@jit
def _rehash_sets(slots: IntArray, needed: int) -> IntArray:
    """A set table of at least twice ``needed`` slots with the same entries."""
    size = slots.shape[0]
    if 2 * needed <= size:
        return slots
    while size < 2 * needed:
        size *= 2
    mask = size - 1
    out = np.full((size, 4), -1, dtype=np.int64)
    for e in range(slots.shape[0]):
        if slots[e, 1] >= 0:
            i = _slot(np.uint64(slots[e, 0]), mask)
            while out[i, 1] >= 0:
                i = (i + 1) & mask
            out[i] = slots[e]
    return out


# What the image construction does with a state: leave it out (no final
# state is reachable from it), keep it, or let it stand for the whole set (a
# final state that loops on every class: a set holding it accepts every word).
_DROP, _KEEP, _UNIVERSAL = 0, 1, 2


@jit
def _image_roles(
    table: npt.NDArray[np.integer], rule_mask: BoolArray, rule_target: int, final: BoolArray
) -> IntArray:
    """The role of each state in :func:`image_subsets` (``_DROP``, ``_KEEP``, ``_UNIVERSAL``).

    The array has one more entry: the first universal state, or -1.
    """
    w, m = table.shape
    # Reversed edges s -> t (and s -> rule_target when t meets the rule), as CSR.
    start = np.zeros(w + 1, dtype=np.int64)
    for s in range(w):
        for c in range(m):
            t = table[s, c]
            start[t + 1] += 1
            if rule_target >= 0 and rule_mask[t]:
                start[rule_target + 1] += 1
    for q in range(w):
        start[q + 1] += start[q]
    fill = start[:-1].copy()
    source = np.empty(start[w], dtype=np.int64)
    for s in range(w):
        for c in range(m):
            t = table[s, c]
            source[fill[t]] = s
            fill[t] += 1
            if rule_target >= 0 and rule_mask[t]:
                source[fill[rule_target]] = s
                fill[rule_target] += 1
    # One more entry at the end: the first universal state (-1 if none).
    role = np.zeros(w + 1, dtype=np.int64)
    first_universal = -1
    queue = np.empty(w, dtype=np.int64)
    tail = 0
    for q in range(w):
        if final[q]:
            role[q] = _KEEP
            queue[tail] = q
            tail += 1
    head = 0
    while head < tail:
        q = queue[head]
        head += 1
        for x in range(start[q], start[q + 1]):
            p = source[x]
            if role[p] == _DROP:
                role[p] = _KEEP
                queue[tail] = p
                tail += 1
    for q in range(w):
        if final[q]:
            loops = True
            for c in range(m):
                if table[q, c] != q:
                    loops = False
                    break
            if loops:
                role[q] = _UNIVERSAL
                if first_universal < 0:
                    first_universal = q
    role[w] = first_universal
    return role


@inline_jit
def _reduce(buf: IntArray, k: int, universal: bool, role: IntArray) -> int:
    """Sort the set ``buf[:k]``, or make it the universal state; returns its size.

    ``role[-1]`` holds the first universal state (see :func:`_image_roles`).
    """
    if universal:
        buf[0] = role[-1]
        return 1
    _sort_segment(buf, 0, k)
    return k


@jit
def _image_row(
    table: npt.NDArray[np.integer],
    rule_mask: BoolArray,
    rule_target: int,
    role: IntArray,
    final: BoolArray,
    i: int,
    row: Int32Array,
    count: int,
    generation: int,
    stamp: IntArray,
    buf: IntArray,
    pool: IntArray,
    starts: IntArray,
    accepting: BoolArray,
    slots: IntArray,
    c0: int,
) -> tuple[int, int, int]:
    """Fill ``row`` from class ``c0`` on: ``(count, generation, next class)``.

    Stops early, at the class it could not finish, when the pool has no room
    for a new set; the caller grows the pool and calls again from there.
    """
    lo, hi = starts[i], starts[i + 1]
    for c in range(c0, row.size):
        generation += 1
        k = 0
        meets = False
        universal = False
        for e in range(lo, hi):
            t = table[pool[e], c]
            if stamp[t] != generation:
                stamp[t] = generation
                meets = meets or rule_mask[t]
                if role[t] == _KEEP:
                    buf[k] = t
                    k += 1
                elif role[t] == _UNIVERSAL:
                    universal = True
        if meets and rule_target >= 0 and stamp[rule_target] != generation:
            stamp[rule_target] = generation
            if role[rule_target] == _KEEP:
                buf[k] = rule_target
                k += 1
            elif role[rule_target] == _UNIVERSAL:
                universal = True
        k = _reduce(buf, k, universal, role)
        if starts[count] + k > pool.size:
            return count, generation, c
        found = _intern(buf, 0, k, final, pool, starts, accepting, slots, count)
        if found == count:
            count += 1
        row[c] = found
    return count, generation, row.size


@jit
def _new_sets(
    first: IntArray, final: BoolArray, m: int
) -> tuple[IntArray, IntArray, BoolArray, IntArray, Int32Array]:
    """The set store holding only ``first``, and an empty table of ``m`` columns."""
    pool = np.empty(max(256, 4 * first.size), dtype=np.int64)
    starts = np.zeros(65, dtype=np.int64)
    accepting = np.empty(64, dtype=np.bool_)
    slots = np.full((128, 4), -1, dtype=np.int64)
    delta = np.empty((64, m), dtype=np.int32)
    _intern(first, 0, first.size, final, pool, starts, accepting, slots, 0)
    return pool, starts, accepting, slots, delta


@jit
def image_subsets(
    table: npt.NDArray[np.integer],
    rule_mask: BoolArray,
    rule_target: int,
    first: IntArray,
    final: BoolArray,
    limit: int,
) -> tuple[Int32Array, BoolArray]:
    """Subset construction over a deterministic table, closed under one rule.

    The successor of set S on class c is ``{table[s, c] : s in S}``, plus
    ``rule_target`` if that set meets ``rule_mask`` (no rule if
    ``rule_target < 0``). ``first`` is the initial set, sorted. Sets are
    numbered in breadth-first order. Returns the table over sets and, for
    each set, whether it meets ``final`` (a set accepts iff it does); no
    sets at all once more than ``limit`` are found.

    Two reductions keep the sets few without changing any set's language:
    states from which no final state can be reached are left out, and a set
    holding a final state that loops on every class is replaced by that
    state alone (both accept every word).
    """
    w, m = table.shape
    role = _image_roles(table, rule_mask, rule_target, final)
    buf = np.empty(w + 1, dtype=np.int64)
    k = 0
    universal = False
    for t in range(first.size):
        if role[first[t]] == _KEEP:
            buf[k] = first[t]
            k += 1
        elif role[first[t]] == _UNIVERSAL:
            universal = True
    k = _reduce(buf, k, universal, role)
    pool, starts, accepting, slots, delta = _new_sets(buf[:k].copy(), final, m)
    stamp = np.zeros(w, dtype=np.int64)
    count = 1
    generation = 0
    i = 0
    while i < count:
        if count > limit:
            return delta[:0].copy(), accepting[:0].copy()
        needed = count + m
        starts = _grow(starts, needed + 1)
        accepting = _grow(accepting, needed)
        delta = _grow_rows(delta, i + 1)
        slots = _rehash_sets(slots, needed)
        c = 0
        while c < m:
            # An image has at most one member more than its set.
            pool = _grow(pool, starts[count] + starts[i + 1] - starts[i] + 1)
            count, generation, c = _image_row(
                table, rule_mask, rule_target, role, final, i, delta[i], count, generation,
                stamp, buf, pool, starts, accepting, slots, c,
            )  # fmt: skip
        i += 1
    return delta[:count].copy(), accepting[:count].copy()


#: :func:`image_subsets_small` holds a set of up to this many states in one word.
BIT_STATES = 64


@jit
def image_subsets_small(
    table: npt.NDArray[np.integer],
    rule_mask: BoolArray,
    rule_target: int,
    first: IntArray,
    final: BoolArray,
    limit: int,
) -> tuple[Int32Array, BoolArray]:
    """:func:`image_subsets` for tables of at most :data:`BIT_STATES` states.

    The same sets in the same order, each held as the bits of one word: the
    image of a set on a class is eight look-ups, one per byte of the set, in
    a table of the images of every byte's states; the sets are found by a
    hash of the word. A construction heading for the limit gets there many
    times faster, in a small fraction of the memory.
    """
    w, m = table.shape
    role = _image_roles(table, rule_mask, rule_target, final)
    keep = np.uint64(0)
    universal_bits = np.uint64(0)
    rule_bits = np.uint64(0)
    final_bits = np.uint64(0)
    one = np.uint64(1)
    for s in range(w):
        bit = one << np.uint64(s)
        if role[s] == _KEEP:
            keep |= bit
        elif role[s] == _UNIVERSAL:
            universal_bits |= bit
        if rule_mask[s]:
            rule_bits |= bit
        if final[s]:
            final_bits |= bit
    target_bit = one << np.uint64(rule_target) if rule_target >= 0 else np.uint64(0)
    alone = one << np.uint64(role[w]) if role[w] >= 0 else np.uint64(0)
    # images[c, j, v]: the successors on class c of the states whose bits are
    # v in byte j of a set.
    images = np.zeros((m, 8, 256), dtype=np.uint64)
    for c in range(m):
        for s in range(w):
            bit = one << np.uint64(table[s, c])
            j, b = s // 8, s % 8
            for v in range(256):
                if (v >> b) & 1:
                    images[c, j, v] |= bit
    start = np.uint64(0)
    for t in range(first.size):
        start |= one << np.uint64(first[t])
    sets = np.empty(64, dtype=np.uint64)
    sets[0] = _bit_reduce(start, keep, universal_bits, alone)
    delta = np.empty((64, m), dtype=np.int32)
    slots = np.full(128, -1, dtype=np.int64)
    _bit_find(sets, slots, sets[0], 0)
    count = 1
    i = 0
    byte = np.uint64(255)
    while i < count:
        if count > limit:
            return delta[:0].copy(), np.zeros(0, dtype=np.bool_)
        sets = _grow(sets, count + m)
        delta = _grow_rows(delta, i + 1)
        if 2 * (count + m) > slots.size:
            slots = _bit_rehash(sets, count, 4 * (count + m))
        current = sets[i]
        for c in range(m):
            image = np.uint64(0)
            for j in range(8):
                v = (current >> np.uint64(8 * j)) & byte
                if v:
                    image |= images[c, j, v]
            if rule_target >= 0 and image & rule_bits:
                image |= target_bit
            image = _bit_reduce(image, keep, universal_bits, alone)
            found = _bit_find(sets, slots, image, count)
            if found == count:
                count += 1
            delta[i, c] = found
        i += 1
    accepting = np.empty(count, dtype=np.bool_)
    for q in range(count):
        accepting[q] = (sets[q] & final_bits) != 0
    return delta[:count].copy(), accepting


@inline_jit
def _bit_reduce(
    image: np.uint64, keep: np.uint64, universal_bits: np.uint64, alone: np.uint64
) -> np.uint64:
    """The set ``image`` without its dead states, or the universal state alone."""
    if image & universal_bits:
        return alone
    return image & keep


@inline_jit
def _bit_find(sets: Any, slots: IntArray, value: np.uint64, count: int) -> int:
    """The number of the set ``value``; added as set ``count`` if new (room is reserved)."""
    mask = slots.size - 1
    j = _slot(_mix(_SEED, value), mask)
    while slots[j] >= 0:
        if sets[slots[j]] == value:
            return int(slots[j])
        j = (j + 1) & mask
    sets[count] = value
    slots[j] = count
    return count


@jit
def _bit_rehash(sets: Any, count: int, needed: int) -> IntArray:
    size = 128
    while size < needed:
        size *= 2
    slots = np.full(size, -1, dtype=np.int64)
    mask = size - 1
    for q in range(count):
        j = _slot(_mix(_SEED, sets[q]), mask)
        while slots[j] >= 0:
            j = (j + 1) & mask
        slots[j] = q
    return slots


@jit
def _preimage_row(
    final: BoolArray,
    row: Int32Array,
    count: int,
    per_class: IntArray,
    buf: IntArray,
    pool: IntArray,
    starts: IntArray,
    accepting: BoolArray,
    slots: IntArray,
) -> int:
    for c in range(row.size):
        lo, hi = per_class[c], per_class[c + 1]
        _sort_segment(buf, lo, hi)
        found = _intern(buf, lo, hi, final, pool, starts, accepting, slots, count)
        if found == count:
            count += 1
        row[c] = found
    return count


@jit
def _edges_by_target(delta: npt.NDArray[np.integer]) -> tuple[IntArray, IntArray]:
    """The transitions grouped by target, as CSR: ``(enter_start, edges)``.

    The edges entering state q are ``edges[enter_start[q]:enter_start[q + 1]]``;
    edge ``p * m + c`` is the transition of state p on class c.
    """
    n, m = delta.shape
    enter_start = np.zeros(n + 1, dtype=np.int64)
    for p in range(n):
        for c in range(m):
            enter_start[delta[p, c] + 1] += 1
    for q in range(n):
        enter_start[q + 1] += enter_start[q]
    fill = enter_start[:-1].copy()
    edges = np.empty(n * m, dtype=np.int64)
    for p in range(n):
        for c in range(m):
            t = delta[p, c]
            edges[fill[t]] = p * m + c
            fill[t] += 1
    return enter_start, edges


@jit
def preimage_subsets(
    delta: npt.NDArray[np.integer], first: IntArray, final: BoolArray, limit: int
) -> tuple[Int32Array, BoolArray]:
    """Subset construction of the reversed automaton of a deterministic table.

    The successor of set S on class c is ``{p : delta[p, c] in S}``;
    ``first`` (sorted) is the initial set. Returns the table over sets, in
    breadth-first order, and for each set whether it meets ``final``; no
    sets at all once more than ``limit`` are found.
    """
    m = delta.shape[1]
    enter_start, edges = _edges_by_target(delta)

    pool, starts, accepting, slots, out = _new_sets(first, final, m)
    per_class = np.zeros(m + 1, dtype=np.int64)
    place = np.empty(m, dtype=np.int64)
    buf = np.empty(256, dtype=np.int64)
    count = 1
    i = 0
    while i < count:
        if count > limit:
            return out[:0].copy(), accepting[:0].copy()
        lo, hi = starts[i], starts[i + 1]
        # The predecessors of the set, bucketed by class.
        per_class[:] = 0
        for e in range(lo, hi):
            s = pool[e]
            for x in range(enter_start[s], enter_start[s + 1]):
                per_class[edges[x] % m + 1] += 1
        for c in range(m):
            per_class[c + 1] += per_class[c]
            place[c] = per_class[c]
        total = int(per_class[m])
        buf = _grow(buf, total)
        for e in range(lo, hi):
            s = pool[e]
            for x in range(enter_start[s], enter_start[s + 1]):
                c = edges[x] % m
                buf[place[c]] = edges[x] // m
                place[c] += 1
        needed = count + m
        starts = _grow(starts, needed + 1)
        accepting = _grow(accepting, needed)
        out = _grow_rows(out, i + 1)
        slots = _rehash_sets(slots, needed)
        pool = _grow(pool, starts[count] + total)
        count = _preimage_row(final, out[i], count, per_class, buf, pool, starts, accepting, slots)
        i += 1
    return out[:count].copy(), accepting[:count].copy()


# -- Hopcroft's refinement -------------------------------------------------------------


@jit
def hopcroft(
    delta: npt.NDArray[np.integer], partition: IntArray, weights: HashArray
) -> tuple[IntArray, int]:
    """Hopcroft's refinement with whole blocks as splitters: ``(block_of, n_blocks)``.

    The compiled twin of :func:`_engine.hopcroft_blocks`: a splitter block B
    splits every block by the set of classes on which its states enter B,
    each set summarised by the sum of its classes' ``weights``. Of the parts
    of a split block all but the largest join the worklist (the largest keeps
    the block's number, so if the block was pending, all parts are), which
    keeps the O(m n log n) bound; parts are moved into place by swaps, so a
    split costs time in proportion to the states that enter B. The caller
    checks the result, since equal sums of weights may hide different sets.
    """
    n, m = delta.shape
    enter_start, edges = _edges_by_target(delta)

    # Blocks as segments of elems; the initial blocks are renumbered 0, 1, ...
    # in the order of their first state.
    number = np.full(int(partition.max()) + 1, -1, dtype=np.int64)
    block_of = np.empty(n, dtype=np.int64)
    n_blocks = 0
    for q in range(n):
        b = partition[q]
        if number[b] < 0:
            number[b] = n_blocks
            n_blocks += 1
        block_of[q] = number[b]
    b_start = np.zeros(n + 1, dtype=np.int64)
    b_end = np.zeros(n + 1, dtype=np.int64)
    for q in range(n):
        b_end[block_of[q]] += 1
    position = 0
    for b in range(n_blocks):
        size = b_end[b]
        b_start[b] = position
        position += size
        b_end[b] = b_start[b]
    elems = np.empty(n, dtype=np.int64)
    loc = np.empty(n, dtype=np.int64)
    for q in range(n):
        b = block_of[q]
        elems[b_end[b]] = q
        loc[q] = b_end[b]
        b_end[b] += 1
    largest = 0
    for b in range(n_blocks):
        if b_end[b] - b_start[b] > b_end[largest] - b_start[largest]:
            largest = b
    worklist = np.empty(n + 1, dtype=np.int64)
    pending = 0
    for b in range(n_blocks):
        if b != largest:
            worklist[pending] = b
            pending += 1

    signature = np.zeros(n, dtype=np.uint64)
    entered = np.zeros(n, dtype=np.bool_)
    touched = np.empty(n, dtype=np.int64)
    keys = np.empty(n, dtype=np.int64)
    part_start = np.empty(n + 1, dtype=np.int64)
    while pending > 0:
        pending -= 1
        splitter = worklist[pending]
        count = 0
        for at in range(b_start[splitter], b_end[splitter]):
            s = elems[at]
            for x in range(enter_start[s], enter_start[s + 1]):
                p = edges[x] // m
                if not entered[p]:
                    entered[p] = True
                    touched[count] = p
                    count += 1
                signature[p] += weights[edges[x] % m]
        if count == 0:
            continue
        # Touched states by (block, signature).
        group = touched[:count].copy()
        sig = np.empty(count, dtype=np.uint64)
        for i in range(count):
            sig[i] = signature[group[i]]
        order = np.argsort(sig, kind="mergesort")
        group = group[order]
        for i in range(count):
            keys[i] = block_of[group[i]]
        order = np.argsort(keys[:count], kind="mergesort")
        group = group[order]
        lo = 0
        while lo < count:
            block = block_of[group[lo]]
            hi = lo
            while hi < count and block_of[group[hi]] == block:
                hi += 1
            first, end = b_start[block], b_end[block]
            size = end - first
            hit = hi - lo
            single = signature[group[lo]] == signature[group[hi - 1]]
            if not (single and hit == size):
                # Move the touched states to the back of the block, in group
                # order: the block becomes [rest][part 1][part 2]...
                at = end - hit
                for i in range(lo, hi):
                    p = group[i]
                    other = elems[at]
                    elems[loc[p]] = other
                    loc[other] = loc[p]
                    elems[at] = p
                    loc[p] = at
                    at += 1
                parts = 0
                if hit < size:
                    part_start[0] = first
                    parts = 1
                for i in range(lo, hi):
                    if i == lo or signature[group[i]] != signature[group[i - 1]]:
                        part_start[parts] = end - hit + (i - lo)
                        parts += 1
                part_start[parts] = end
                keep = 0
                for k in range(1, parts):
                    if part_start[k + 1] - part_start[k] > part_start[keep + 1] - part_start[keep]:
                        keep = k
                for k in range(parts):
                    if k == keep:
                        b_start[block] = part_start[k]
                        b_end[block] = part_start[k + 1]
                        continue
                    b_start[n_blocks] = part_start[k]
                    b_end[n_blocks] = part_start[k + 1]
                    for at in range(part_start[k], part_start[k + 1]):
                        block_of[elems[at]] = n_blocks
                    worklist[pending] = n_blocks
                    pending += 1
                    n_blocks += 1
            lo = hi
        for i in range(count):
            p = touched[i]
            entered[p] = False
            signature[p] = np.uint64(0)
    return block_of, n_blocks


@jit
def is_refinement_congruence(
    delta: npt.NDArray[np.integer], partition: IntArray, block_of: IntArray, n_blocks: int
) -> bool:
    """Whether ``block_of`` refines ``partition`` and is a congruence of ``delta``."""
    n, m = delta.shape
    first = np.full(n_blocks, -1, dtype=np.int64)
    for q in range(n):
        b = block_of[q]
        r = first[b]
        if r < 0:
            first[b] = q
            continue
        if partition[r] != partition[q]:
            return False
        for c in range(m):
            if block_of[delta[r, c]] != block_of[delta[q, c]]:
                return False
    return True


# -- minimisation in one call ------------------------------------------------------------


@jit
def minimal(
    delta: npt.NDArray[np.integer],
    accepting: BoolArray,
    initial: int,
    max_rounds: int,
    weights: HashArray,
) -> tuple[Int32Array, BoolArray, IntArray, bool]:
    """The minimal DFA in canonical numbering, its equal columns merged.

    Canonical numbering, Moore rounds, Hopcroft if Moore has not settled
    after ``max_rounds``, the quotient, canonical numbering again, and the
    merging of equal columns, in one call. Returns ``(table, accepting,
    column_of, ok)``: ``column_of[c]`` is the column of ``table`` that
    class ``c`` of the input became. ``ok`` is False if Hopcroft's hashed
    splitting could not be confirmed; the caller then minimises exactly.
    """
    table, acc = canonical(delta, accepting, initial)
    n = table.shape[0]
    if n > 1:
        block_of, n_blocks, stable = moore(table, acc, max_rounds)
        if not stable:
            partition = block_of
            block_of, n_blocks = hopcroft(table, partition, weights)
            if not is_refinement_congruence(table, partition, block_of, n_blocks):
                return table, acc, np.arange(table.shape[1]), False
        if n_blocks < n:
            merged, merged_acc = quotient(table, acc, block_of, n_blocks)
            table, acc = canonical(merged, merged_acc, block_of[0])
    column_of, kept = column_classes(table)
    if kept.size < table.shape[1]:
        narrow = np.empty((table.shape[0], kept.size), dtype=np.int32)
        for q in range(table.shape[0]):
            for c in range(kept.size):
                narrow[q, c] = table[q, kept[c]]
        table = narrow
    return table, acc, column_of, True


@jit
def refine(first: IntArray, second: IntArray) -> tuple[IntArray, IntArray]:
    """The common refinement of two partitions: ``(class_of, representatives)``.

    Classes are numbered by their first member, which represents them.
    """
    k = first.size
    width = second.max() + 1
    number = np.full((first.max() + 1) * width, -1, dtype=np.int64)
    out = np.empty(k, dtype=np.int64)
    reps = np.empty(k, dtype=np.int64)
    count = 0
    for a in range(k):
        key = first[a] * width + second[a]
        if number[key] < 0:
            number[key] = count
            reps[count] = a
            count += 1
        out[a] = number[key]
    return out, reps[:count].copy()


@jit
def representatives(class_of: IntArray) -> IntArray:
    """The first member of each class of a partition numbered by first member."""
    reps = np.empty(class_of.size, dtype=np.int64)
    count = 0
    for a in range(class_of.size):
        if class_of[a] == count:
            reps[count] = a
            count += 1
    return reps[:count].copy()


@jit
def _minimal_over(
    delta: Int32Array,
    accepting: BoolArray,
    class_of: IntArray,
    max_rounds: int,
    weights: HashArray,
) -> tuple[Int32Array, BoolArray, IntArray, bool]:
    """:func:`minimal` from state 0 of a table over classes, every symbol mapped to its column.

    ``class_of[a]`` is the column of symbol ``a`` in ``delta``; the result's
    ``class_of`` gives its column in the minimal table.
    """
    table, acc, column_of, ok = minimal(delta, accepting, 0, max_rounds, weights)
    out = np.empty(class_of.size, dtype=np.int64)
    for x in range(class_of.size):
        out[x] = column_of[class_of[x]]
    return table, acc, out, ok


@jit
def joint_tables(
    table_a: Int32Array, class_a: IntArray, table_b: Int32Array, class_b: IntArray
) -> tuple[IntArray, Int32Array, Int32Array]:
    """Two class-compressed tables read over their common classes: ``(class_of, a, b)``.

    ``class_of`` numbers the common classes by their smallest symbol; a
    table with one column constrains nothing.
    """
    if table_a.shape[1] == 1:
        class_of = class_b.copy()
    elif table_b.shape[1] == 1:
        class_of = class_a.copy()
    else:
        class_of, _ = refine(class_a, class_b)
    reps = representatives(class_of)
    m = reps.size
    a = np.empty((table_a.shape[0], m), dtype=np.int32)
    for q in range(table_a.shape[0]):
        for c in range(m):
            a[q, c] = table_a[q, class_a[reps[c]]]
    b = np.empty((table_b.shape[0], m), dtype=np.int32)
    for q in range(table_b.shape[0]):
        for c in range(m):
            b[q, c] = table_b[q, class_b[reps[c]]]
    return class_of, a, b


@jit
def product_minimal(
    table_a: Int32Array,
    class_a: IntArray,
    accepting_a: BoolArray,
    start_a: int,
    table_b: Int32Array,
    class_b: IntArray,
    accepting_b: BoolArray,
    start_b: int,
    op: int,
    max_rounds: int,
    weights: HashArray,
    limit: int,
) -> tuple[Int32Array, BoolArray, IntArray, bool]:
    """The minimal product of two class-compressed DFAs, in one call.

    A pair accepts by ``op``: 0 and, 1 or, 2 xor, 3 the first but not the
    second. Returns ``(table, accepting, class_of, ok)`` as :func:`minimal`
    does, with ``class_of`` mapping every symbol to its column; a table of
    no states if the product has more than ``limit``.
    """
    class_of, a, b = joint_tables(table_a, class_a, table_b, class_b)
    codes, delta, _, _ = product(a, b, start_a, start_b, limit)
    if codes.size == 0:
        return delta, np.zeros(0, dtype=np.bool_), class_of, True
    nb = b.shape[0]
    acc = np.empty(codes.size, dtype=np.bool_)
    for i in range(codes.size):
        fa = accepting_a[codes[i] // nb]
        fb = accepting_b[codes[i] % nb]
        if op == 0:
            acc[i] = fa and fb
        elif op == 1:
            acc[i] = fa or fb
        elif op == 2:
            acc[i] = fa != fb
        else:
            acc[i] = fa and not fb
    return _minimal_over(delta, acc, class_of, max_rounds, weights)


@jit
def kinds_minimal(
    kind_of: IntArray,
    columns: Int32Array,
    accepting: BoolArray,
    max_rounds: int,
    weights: HashArray,
) -> tuple[Int32Array, BoolArray, IntArray, bool]:
    """The minimal DFA moving state q to ``columns[k, q]`` on the symbols of kind k.

    The initial state is 0. Returns ``(table, accepting, class_of, ok)`` as
    :func:`product_minimal` does.
    """
    class_of, reps = refine(np.zeros(kind_of.size, dtype=np.int64), kind_of)
    n = columns.shape[1]
    table = np.empty((n, reps.size), dtype=np.int32)
    for q in range(n):
        for c in range(reps.size):
            table[q, c] = columns[kind_of[reps[c]], q]
    return _minimal_over(table, accepting, class_of, max_rounds, weights)


@jit
def product_with_bit(
    a: npt.NDArray[np.integer],
    b: npt.NDArray[np.integer],
    start_a: int,
    start_b: int,
    accepting_a: BoolArray,
    accepting_b: BoolArray,
    rule: BoolArray,
    limit: int,
) -> tuple[IntArray, Int32Array]:
    """Breadth-first exploration of two tables run in parallel with one truth bit.

    States are codes ``(qa * len(b) + qb) * 3 + t`` with ``t`` the bit
    (2 before the first step). After a step on class c the bit is
    ``rule[t, accepting_a[qa], accepting_a[qa'], accepting_b[qb']]``, where
    ``qa'`` and ``qb'`` are the new states. Returns ``(codes, delta)``; no
    states at all once more than ``limit`` are found.
    """
    na, m = a.shape
    nb = b.shape[0]
    space = na * nb * 3
    lookup = np.full(space, -1, dtype=np.int64)
    codes = np.empty(min(space, 64), dtype=np.int64)
    delta = np.empty((min(space, 64), m), dtype=np.int32)
    start = (np.int64(start_a) * nb + start_b) * 3 + 2
    codes[0] = start
    lookup[start] = 0
    count = 1
    i = 0
    while i < count:
        if count > limit:
            return codes[:0].copy(), delta[:0].copy()
        codes = _grow(codes, count + min(m, space - count))
        delta = _grow_rows(delta, i + 1)
        count = _bit_row(a, b, nb, accepting_a, accepting_b, rule, codes[i], delta[i], count,
                         lookup, codes)  # fmt: skip
        i += 1
    return codes[:count].copy(), delta[:count].copy()


@jit
def _bit_row(
    a: npt.NDArray[np.integer],
    b: npt.NDArray[np.integer],
    nb: int,
    accepting_a: BoolArray,
    accepting_b: BoolArray,
    rule: BoolArray,
    code: int,
    row: Int32Array,
    count: int,
    lookup: IntArray,
    codes: IntArray,
) -> int:
    t = code % 3
    pair = code // 3
    qa = pair // nb
    qb = pair % nb
    was = 1 if accepting_a[qa] else 0
    for c in range(row.size):
        na_ = a[qa, c]
        nb_ = b[qb, c]
        now = 1 if accepting_a[na_] else 0
        now2 = 1 if accepting_b[nb_] else 0
        bit = rule[t, was, now, now2]
        successor = (np.int64(na_) * nb + nb_) * 3 + (1 if bit else 0)
        found = lookup[successor]
        if found < 0:
            found = count
            lookup[successor] = count
            codes[count] = successor
            count += 1
        row[c] = found
    return count
