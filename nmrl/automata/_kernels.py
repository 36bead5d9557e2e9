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

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit

IntArray = npt.NDArray[np.int64]
Int32Array = npt.NDArray[np.int32]
BoolArray = npt.NDArray[np.bool_]
HashArray = npt.NDArray[np.uint64]

_SEED = np.uint64(0x243F6A8885A308D3)
_MUL = np.uint64(0x9E3779B97F4A7C15)
_SHIFT = np.uint64(31)
#: Pair codes below this many are looked up in a dense array, above it in a hash table.
_DENSE_PAIRS = 1 << 22


@jit
def _mix(h: np.uint64, value: int) -> np.uint64:
    x = (h ^ np.uint64(value)) * _MUL
    return x ^ (x >> _SHIFT)


@jit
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


@jit
def _grow_rows(rows: Int32Array, needed: int) -> Int32Array:
    if needed <= rows.shape[0]:
        return rows
    bigger = np.empty((max(needed, 2 * rows.shape[0]), rows.shape[1]), dtype=rows.dtype)
    bigger[: rows.shape[0]] = rows
    return bigger


@jit
def _grow(values: IntArray, needed: int) -> IntArray:
    if needed <= values.size:
        return values
    bigger = np.empty(max(needed, 2 * values.size), dtype=values.dtype)
    bigger[: values.size] = values
    return bigger


@jit
def _grow_flags(values: BoolArray, needed: int) -> BoolArray:
    if needed <= values.size:
        return values
    bigger = np.empty(max(needed, 2 * values.size), dtype=values.dtype)
    bigger[: values.size] = values
    return bigger


@jit
def _grow_hashes(values: HashArray, needed: int) -> HashArray:
    if needed <= values.size:
        return values
    bigger = np.empty(max(needed, 2 * values.size), dtype=values.dtype)
    bigger[: values.size] = values
    return bigger


@jit
def _rehash(slots: IntArray, hashes: HashArray, count: int) -> IntArray:
    """A table twice the size holding entries ``0..count-1`` by their hashes."""
    size = 2 * slots.size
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
def product(
    a: npt.NDArray[np.integer], b: npt.NDArray[np.integer], start_a: int, start_b: int
) -> tuple[IntArray, Int32Array, IntArray, IntArray]:
    """Breadth-first exploration of the product of two tables over the same classes.

    Returns ``(codes, delta, parent, parent_class)`` as :func:`_engine.explore`
    does, with pair codes ``qa * len(b) + qb``.
    """
    na, m = a.shape
    nb = b.shape[0]
    space = na * nb
    dense = space <= _DENSE_PAIRS
    lookup = np.full(space if dense else 1, -1, dtype=np.int32)
    slots = np.full(16 if dense else _table_size(na + nb), -1, dtype=np.int64)
    cap = max(16, na + nb)
    codes = np.empty(cap, dtype=np.int64)
    hashes = np.empty(cap, dtype=np.uint64)
    parent = np.empty(cap, dtype=np.int64)
    parent_class = np.empty(cap, dtype=np.int64)
    delta = np.empty((cap, m), dtype=np.int32)
    start = np.int64(start_a) * nb + start_b
    h = _SEED
    j = 0
    codes[0] = start
    parent[0] = -1
    parent_class[0] = -1
    if dense:
        lookup[start] = 0
    else:
        h = _mix(_SEED, start)
        hashes[0] = h
        slots[_slot(h, slots.size - 1)] = 0
    count = 1
    i = 0
    while i < count:
        qa = codes[i] // nb
        qb = codes[i] % nb
        for c in range(m):
            code = np.int64(a[qa, c]) * nb + b[qb, c]
            found = -1
            if dense:
                found = lookup[code]
            else:
                h = _mix(_SEED, code)
                mask = slots.size - 1
                j = _slot(h, mask)
                while slots[j] >= 0 and codes[slots[j]] != code:
                    j = (j + 1) & mask
                found = slots[j]
            if found < 0:
                found = count
                codes = _grow(codes, count + 1)
                hashes = _grow_hashes(hashes, count + 1)
                parent = _grow(parent, count + 1)
                parent_class = _grow(parent_class, count + 1)
                delta = _grow_rows(delta, count + 1)
                codes[count] = code
                parent[count] = i
                parent_class[count] = c
                if dense:
                    lookup[code] = count
                else:
                    hashes[count] = h
                    slots[j] = count
                count += 1
                if not dense and 2 * count > slots.size:
                    slots = _rehash(slots, hashes, count)
            delta[i, c] = found
        i += 1
    return (
        codes[:count].copy(),
        delta[:count].copy(),
        parent[:count].copy(),
        parent_class[:count].copy(),
    )


# -- subset constructions ------------------------------------------------------------


@jit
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


# The subset kernels hold set s as pool[starts[s]:starts[s + 1]] (sorted), its
# hash as hashes[s], and an open-addressing table of set numbers as slots.


@jit
def _find_set(
    slots: IntArray,
    hashes: HashArray,
    starts: IntArray,
    pool: IntArray,
    buf: IntArray,
    lo: int,
    hi: int,
    h: np.uint64,
) -> tuple[int, int]:
    """``(set number or -1, slot)`` of the sorted members ``buf[lo:hi]``."""
    mask = slots.size - 1
    j = _slot(h, mask)
    length = hi - lo
    while True:
        s = slots[j]
        if s < 0:
            return -1, j
        if hashes[s] == h and starts[s + 1] - starts[s] == length:
            base = starts[s]
            same = True
            for t in range(length):
                if pool[base + t] != buf[lo + t]:
                    same = False
                    break
            if same:
                return s, j
        j = (j + 1) & mask


@jit
def _segment_hash(buf: IntArray, lo: int, hi: int) -> np.uint64:
    h = _mix(_SEED, hi - lo)
    for t in range(lo, hi):
        h = _mix(h, buf[t])
    return h


@jit
def image_subsets(
    table: npt.NDArray[np.integer],
    rule_mask: BoolArray,
    rule_target: int,
    first: IntArray,
    final: BoolArray,
) -> tuple[Int32Array, BoolArray]:
    """Subset construction over a deterministic table, closed under one rule.

    The successor of set S on class c is ``{table[s, c] : s in S}``, plus
    ``rule_target`` if that set meets ``rule_mask`` (no rule if
    ``rule_target < 0``). ``first`` is the initial set, sorted. Sets are
    numbered in breadth-first order. Returns the table over sets and, for
    each set, whether it meets ``final``.
    """
    w, m = table.shape
    cap = 64
    starts = np.zeros(cap + 1, dtype=np.int64)
    hashes = np.empty(cap, dtype=np.uint64)
    accepting = np.empty(cap, dtype=np.bool_)
    delta = np.empty((cap, m), dtype=np.int32)
    pool = np.empty(max(256, 4 * first.size), dtype=np.int64)
    slots = np.full(64, -1, dtype=np.int64)
    stamp = np.zeros(w, dtype=np.int64)
    buf = np.empty(w + 1, dtype=np.int64)
    for t in range(first.size):
        buf[t] = first[t]
    h = _segment_hash(buf, 0, first.size)
    _, j = _find_set(slots, hashes, starts, pool, buf, 0, first.size, h)
    pool[: first.size] = first
    starts[1] = first.size
    hashes[0] = h
    hit = False
    for t in range(first.size):
        hit = hit or final[first[t]]
    accepting[0] = hit
    slots[j] = 0
    count = 1
    generation = 0
    i = 0
    while i < count:
        lo, hi = starts[i], starts[i + 1]
        for c in range(m):
            generation += 1
            k = 0
            meets = False
            for e in range(lo, hi):
                t = table[pool[e], c]
                if stamp[t] != generation:
                    stamp[t] = generation
                    buf[k] = t
                    k += 1
                    if rule_mask[t]:
                        meets = True
            if meets and rule_target >= 0 and stamp[rule_target] != generation:
                stamp[rule_target] = generation
                buf[k] = rule_target
                k += 1
            _sort_segment(buf, 0, k)
            h = _segment_hash(buf, 0, k)
            found, j = _find_set(slots, hashes, starts, pool, buf, 0, k, h)
            if found < 0:
                found = count
                starts = _grow(starts, count + 2)
                hashes = _grow_hashes(hashes, count + 1)
                accepting = _grow_flags(accepting, count + 1)
                delta = _grow_rows(delta, count + 1)
                base = starts[count]
                pool = _grow(pool, base + k)
                hit = False
                for t in range(k):
                    pool[base + t] = buf[t]
                    hit = hit or final[buf[t]]
                starts[count + 1] = base + k
                hashes[count] = h
                accepting[count] = hit
                slots[j] = count
                count += 1
                if 2 * count > slots.size:
                    slots = _rehash(slots, hashes, count)
            delta[i, c] = found
        i += 1
    return delta[:count].copy(), accepting[:count].copy()


@jit
def preimage_subsets(
    delta: npt.NDArray[np.integer], first: IntArray, final: BoolArray
) -> tuple[Int32Array, BoolArray]:
    """Subset construction of the reversed automaton of a deterministic table.

    The successor of set S on class c is ``{p : delta[p, c] in S}``;
    ``first`` (sorted) is the initial set. Returns the table over sets, in
    breadth-first order, and for each set whether it meets ``final``.
    """
    n, m = delta.shape
    # Edges grouped by target: edge e = p * m + c enters delta[p, c].
    enter_start = np.zeros(n + 1, dtype=np.int64)
    for p in range(n):
        for c in range(m):
            enter_start[delta[p, c] + 1] += 1
    for q in range(n):
        enter_start[q + 1] += enter_start[q]
    fill = enter_start[:-1].copy()
    edge_source = np.empty(n * m, dtype=np.int64)
    edge_class = np.empty(n * m, dtype=np.int64)
    for p in range(n):
        for c in range(m):
            t = delta[p, c]
            edge_source[fill[t]] = p
            edge_class[fill[t]] = c
            fill[t] += 1

    cap = 64
    starts = np.zeros(cap + 1, dtype=np.int64)
    hashes = np.empty(cap, dtype=np.uint64)
    accepting = np.empty(cap, dtype=np.bool_)
    out = np.empty((cap, m), dtype=np.int32)
    pool = np.empty(max(256, 4 * first.size), dtype=np.int64)
    slots = np.full(64, -1, dtype=np.int64)
    per_class = np.zeros(m + 1, dtype=np.int64)
    place = np.empty(m, dtype=np.int64)
    buf = np.empty(max(256, first.size), dtype=np.int64)
    for t in range(first.size):
        buf[t] = first[t]
    h = _segment_hash(buf, 0, first.size)
    _, j = _find_set(slots, hashes, starts, pool, buf, 0, first.size, h)
    pool[: first.size] = first
    starts[1] = first.size
    hashes[0] = h
    hit = False
    for t in range(first.size):
        hit = hit or final[first[t]]
    accepting[0] = hit
    slots[j] = 0
    count = 1
    i = 0
    while i < count:
        lo, hi = starts[i], starts[i + 1]
        per_class[:] = 0
        for e in range(lo, hi):
            s = pool[e]
            for x in range(enter_start[s], enter_start[s + 1]):
                per_class[edge_class[x] + 1] += 1
        for c in range(m):
            per_class[c + 1] += per_class[c]
            place[c] = per_class[c]
        buf = _grow(buf, int(per_class[m]))
        for e in range(lo, hi):
            s = pool[e]
            for x in range(enter_start[s], enter_start[s + 1]):
                c = edge_class[x]
                buf[place[c]] = edge_source[x]
                place[c] += 1
        for c in range(m):
            a, b = per_class[c], per_class[c + 1]
            _sort_segment(buf, a, b)
            h = _segment_hash(buf, a, b)
            found, j = _find_set(slots, hashes, starts, pool, buf, a, b, h)
            if found < 0:
                found = count
                starts = _grow(starts, count + 2)
                hashes = _grow_hashes(hashes, count + 1)
                accepting = _grow_flags(accepting, count + 1)
                out = _grow_rows(out, count + 1)
                base = starts[count]
                pool = _grow(pool, base + b - a)
                hit = False
                for t in range(b - a):
                    pool[base + t] = buf[a + t]
                    hit = hit or final[buf[a + t]]
                starts[count + 1] = base + b - a
                hashes[count] = h
                accepting[count] = hit
                slots[j] = count
                count += 1
                if 2 * count > slots.size:
                    slots = _rehash(slots, hashes, count)
            out[i, c] = found
        i += 1
    return out[:count].copy(), accepting[:count].copy()
