"""Compiled kernels of red/blue state merging (EDSM and RPNI), on a linked prefix tree.

The kernels read a tree by links: ``parent[v]``, ``first[v]`` (its first
child) and ``after[v]`` (its next sibling), 0 ending a list (the root is
nobody's child), in any numbering with parents before children. That is a
trace store's own tree, so an agent's store is learned from without a copy;
a :class:`~nmrl.learn.Sample` gives links over its own arrays. Of the tree,
the kernels write only ``count``: a node's positive count, or minus its
negative count (a node has one kind at most), or ``absent`` for a node that
is not part of the sample (a store's forgotten or restricted prefixes).
Ties are broken by length-lexicographic order of the nodes' words, which
does not depend on the numbering, so every numbering of a tree gives the
same result.

Nothing is of size nodes × symbols: a red state keeps a dense row of its
transitions (there are at most ``max_red + 1`` of them), and a transition
that a merge hangs on a node that is not red goes on that node's list of
extra children. A merge only ever adds transitions to nodes that are not
red (the tree's own never change), so a node's children are its tree
children and its extras.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit

IntArray = npt.NDArray[np.int64]
Int32Array = npt.NDArray[np.int32]
#: Signed counts (int32, or int64 when they might not fit).
Counts = npt.NDArray[np.signedinteger]
LogKinds = npt.NDArray[np.int8]

# What the undo log records, 8 bytes an entry (x, y): counts added to node
# x from node y (both >= 0), a transition hung on symbol y of red state i
# (x = -1 - i), or an extra child hung on node x (y = -1).
_COUNTS, _RED, _EXTRA = 0, 1, 2


@inline_jit
def _entry(log: Int32Array, e: int) -> tuple[int, int, int]:
    """The kind of log entry ``e`` and its two numbers (see above)."""
    x, y = log[e, 0], log[e, 1]
    if x < 0:
        return _RED, -1 - x, y
    return (_EXTRA if y < 0 else _COUNTS), x, y


@inline_jit
def _red_of(q: int, head: Int32Array) -> int:
    """The red index of node ``q``, or -1: a red node keeps it in ``head``
    as -2 - index (extras hang only on nodes that are not red)."""
    h = head[q]
    return -2 - h if h <= -2 else -1


#: Merge orders.
EDSM, RPNI = 0, 1


@inline_jit
def _tree_child(
    q: int,
    a: int,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
) -> int:
    """The child by symbol ``a`` of ``q``, a node that is not red, or -1."""
    e = head[q]
    while e >= 0:
        if extra[e, 0] == a:
            return int(extra[e, 1])
        e = extra[e, 2]
    c = first[q]
    while c != 0:
        if symbol[c] == a and count[c] != absent:
            return int(c)
        c = after[c]
    return -1


@inline_jit
def _child_of(
    q: int,
    i: int,
    a: int,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
) -> int:
    """The child by symbol ``a`` of ``q`` on the red side of a fold: from
    the row of red state ``i``, or (``i`` < 0) among its children; -1 if none."""
    if i >= 0:
        return int(rows[i, a])
    return _tree_child(q, a, head, extra, first, after, symbol, count, absent)


@inline_jit
def _put(gather: Int32Array, n: int, a: int, c: int) -> int:
    """Insert the child (symbol ``a``, node ``c``) into the ``n`` sorted by
    symbol in ``gather`` (insertion sort: a sample's tree children come in
    order, a store's few of them); their new number."""
    j = n
    while j > 0 and gather[j - 1, 0] > a:
        gather[j, 0], gather[j, 1] = gather[j - 1, 0], gather[j - 1, 1]
        j -= 1
    gather[j, 0], gather[j, 1] = a, c
    return n + 1


@inline_jit
def _children(
    p: int,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
    gather: Int32Array,
) -> int:
    """Put ``p``'s children (symbol, node), tree and extra, in symbol order
    into ``gather``; their number."""
    n = 0
    c = first[p]
    while c != 0:
        if count[c] != absent:
            n = _put(gather, n, symbol[c], c)
        c = after[c]
    e = head[p]
    while e >= 0:
        n = _put(gather, n, extra[e, 0], extra[e, 1])
        e = extra[e, 2]
    return n


@inline_jit
def _sensitive(mine: int, theirs: int, mine_other: int, theirs_other: int, weighted: bool) -> bool:
    """Whether more of one kind of count at a red-side node (``mine``, against
    the blue side's ``theirs``) could change a fold there: add a score term,
    make a conflict with the blue side's other kind, or (weighted) raise
    ``min(mine, theirs)``. A node with the other kind never gets this one (a
    merge makes no conflict)."""
    if mine == 0:
        return mine_other == 0 and (theirs > 0 or theirs_other > 0)
    return weighted and mine < theirs


@inline_jit
def _key(q: int, a: int, k: int) -> int:
    """A dependency's key: node ``q`` (``a`` < 0), or symbol ``a`` of red state ``q``."""
    return -1 - (q * k + a) if a >= 0 else q


@inline_jit
def _record(deps: Int32Array, n_deps: int, key: int) -> int:
    """Add a dependency to a fold's, if there is room (a fold that has more
    than ``deps`` holds is not kept); their number."""
    if n_deps < deps.size:
        deps[n_deps] = key
    return n_deps + 1


@jit
def _unfold_counts(
    count: Counts,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    absent: int,
    red: int,
    blue: int,
    n_pairs: int,
    stack: Int32Array,
    gather: Int32Array,
) -> None:
    """Take back the counts a fold added at its first ``n_pairs`` pairs by
    walking them again, before its hung transitions are taken back: a pair
    walks on to the child it found, and not into one it hung itself (the
    only way a child of the red side can be the blue side's own). The walk
    is the fold's, so the stack has room for it."""
    stack[0, 0] = red
    stack[0, 1] = blue
    top = 1
    done = 0
    while top > 0:
        top -= 1
        q = stack[top, 0]
        p = stack[top, 1]
        count[q] -= count[p]  # (the blue side's counts never change)
        done += 1
        if done == n_pairs:
            return
        i = _red_of(q, head)
        for j in range(_children(p, head, extra, first, after, symbol, count, absent, gather)):
            a, c = gather[j, 0], gather[j, 1]
            d = _child_of(q, i, a, rows, head, extra, first, after, symbol, count, absent)
            if d >= 0 and d != c:
                stack[top, 0] = d
                stack[top, 1] = c
                top += 1


@jit
def _take_back(
    count: Counts,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    n_extra: int,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    absent: int,
    red: int,
    blue: int,
    stack: Int32Array,
    log: Int32Array,
    gather: Int32Array,
    n_log: int,
    n_pairs: int,
    counts_logged: bool,
) -> int:
    """Take a fold back: its counts from the log, or (not ``counts_logged``)
    by walking it again; then the transitions it hung, newest first. The
    number of extras left."""
    if not counts_logged and n_pairs > 0:
        _unfold_counts(
            count, rows, head, extra, first, after, symbol, absent, red, blue, n_pairs,
            stack, gather,
        )  # fmt: skip
    for i in range(n_log - 1, -1, -1):
        kind, x, y = _entry(log, i)
        if kind == _COUNTS:
            count[x] -= count[y]
        elif kind == _RED:
            rows[x, y] = -1
        else:  # the newest extra is x's first
            head[x] = extra[head[x], 2]
            n_extra -= 1
    return n_extra


@inline_jit
def _drop_counts(log: Int32Array, n_log: int) -> int:
    """Keep only the log's hung transitions (in order); their number."""
    kept = 0
    for e in range(n_log):
        if _entry(log, e)[0] != _COUNTS:
            log[kept, 0], log[kept, 1] = log[e, 0], log[e, 1]
            kept += 1
    return kept


@jit
def _fold(
    count: Counts,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    n_extra: int,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    absent: int,
    red: int,
    blue: int,
    stack: Int32Array,
    log: Int32Array,
    gather: Int32Array,
    weighted: bool,
    weight: IntArray,
    slot_at: Int32Array,
    version: Int32Array,
    merge: bool,
    deps: Int32Array,
    node_deps: Int32Array,
    dep: Int32Array,
    log_cap: int,
) -> tuple[int, int, int, int, int, bool]:
    """Fold the tree hanging at ``blue`` into the automaton from ``red``.

    Returns the evidence score (-1 on a conflict, :data:`NO_ROOM` when the
    log, the stack or the extras are full: take the fold back, grow them,
    fold again), the log's length, the number of extras, the number of
    dependencies, the number of pairs whose counts were added, and whether
    the log holds those counts; :func:`_take_back` takes the fold back. A
    fold logs the counts it adds until its log would pass ``log_cap``
    entries, and a merge not at all (it is taken back only to be done again):
    then taking it back walks it again, instead of the log growing with the
    tree folded (8 bytes a node). ``blue``'s part is a
    tree (the blue-fringe invariant) that nothing else reaches once it is
    detached, so each of its nodes is folded at most once, its counts never
    change, and no other merge is forced. With ``merge`` (a fold that stays),
    the blue nodes whose trees it changes, and those it makes, lose their
    cached ``weight`` (kept by place: ``weight[i * k + a]`` for the blue node
    at symbol ``a`` of red state ``i``), and the version of the scores kept
    for the blue nodes it changes (``version[slot_at[i * k + a]]``) moves on. Without it, ``deps``
    gets the keys (:func:`_key`) of what a later merge could change that
    would change this fold's result: a node whose counts matter, a
    transition that is missing, a blue node the fold walked into; with it,
    the scores that depended on a node's counts are outdated as they change
    (``node_deps``, ``dep``: see :func:`blue_fringe`).
    """
    k = rows.shape[1]
    score = 0
    n_log = 0
    n_deps = 0
    n_pairs = 0
    counts_logged = not merge
    stack[0, 0] = red
    stack[0, 1] = blue
    top = 1
    while top > 0:
        top -= 1
        q = stack[top, 0]
        p = stack[top, 1]
        cq, cp = count[q], count[p]
        pq, nq, pp, np_ = max(cq, 0), max(-cq, 0), max(cp, 0), max(-cp, 0)
        if (pq + pp) > 0 and (nq + np_) > 0:
            return -1, n_log, n_extra, n_deps, n_pairs, counts_logged
        if not merge and (
            _sensitive(pq, pp, nq, np_, weighted) or _sensitive(nq, np_, pq, pp, weighted)
        ):  # more counts at q would change the score here, or make a conflict
            n_deps = _record(deps, n_deps, _key(q, -1, k))
        if pq > 0 and pp > 0:
            score += min(pq, pp) if weighted else 1
        if nq > 0 and np_ > 0:
            score += min(nq, np_) if weighted else 1
        if cp != 0 and counts_logged and n_log == log.shape[0]:
            if log.shape[0] < log_cap:
                return NO_ROOM, n_log, n_extra, n_deps, n_pairs, counts_logged
            n_log = _drop_counts(log, n_log)  # a large fold: walked again to take back
            counts_logged = False
        if cp != 0:
            count[q] = cq + cp  # of one sign: there is no conflict
            if counts_logged:
                log[n_log, 0], log[n_log, 1] = q, p
                n_log += 1
            elif merge:
                node_deps[q] = _outdate(node_deps[q], dep, version)
        n_pairs += 1
        i = _red_of(q, head)
        for j in range(_children(p, head, extra, first, after, symbol, count, absent, gather)):
            a, c = gather[j, 0], gather[j, 1]
            d = _child_of(q, i, a, rows, head, extra, first, after, symbol, count, absent)
            if merge and i >= 0 and (d < 0 or _red_of(d, head) < 0):
                weight[i * k + a] = -1  # a blue tree that changes, or a new one
                if slot_at[i * k + a] >= 0:
                    version[slot_at[i * k + a]] += 1
            if not merge and (d < 0 or _red_of(d, head) < 0):
                # a missing transition (of a red state, or any of a node's), or a
                # node that is not red: it is blue, or may be once its parent is,
                # and a merge may then fold it away from this transition
                key = _key(i, a, k) if d < 0 and i >= 0 else _key(q if d < 0 else d, -1, k)
                n_deps = _record(deps, n_deps, key)
            if d >= 0:
                if top == stack.shape[0]:
                    return NO_ROOM, n_log, n_extra, n_deps, n_pairs, counts_logged
                stack[top, 0] = d
                stack[top, 1] = c
                top += 1
                continue
            if n_log == log.shape[0] or (i < 0 and n_extra == extra.shape[0]):
                return NO_ROOM, n_log, n_extra, n_deps, n_pairs, counts_logged
            if i >= 0:
                rows[i, a] = c
                log[n_log, 0], log[n_log, 1] = -1 - i, a
            else:
                extra[n_extra, 0], extra[n_extra, 1], extra[n_extra, 2] = a, c, head[q]
                head[q] = n_extra
                n_extra += 1
                log[n_log, 0], log[n_log, 1] = q, -1
            n_log += 1
    return score, n_log, n_extra, n_deps, n_pairs, counts_logged


@jit
def _weight(
    blue: int,
    count: Counts,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    absent: int,
    stack: Int32Array,
    weighted: bool,
) -> int:
    """The most evidence a merge of ``blue`` can score: over its tree, the
    sum of the counts (weighted), or the number of labels; -1 if ``stack``
    has no room for the walk."""
    total = 0
    stack[0, 0] = blue
    top = 1
    while top > 0:  # the tree's nodes, and the trees hung on them
        top -= 1
        v = stack[top, 0]
        if weighted:
            total += abs(count[v])
        else:
            total += count[v] != 0
        c = first[v]
        while c != 0:
            if count[c] != absent:
                if top == stack.shape[0]:
                    return -1  # no room: grow the stack and ask again
                stack[top, 0] = c
                top += 1
            c = after[c]
        e = head[v]
        while e >= 0:
            if top == stack.shape[0]:
                return -1
            stack[top, 0] = extra[e, 1]
            top += 1
            e = extra[e, 2]
    return total


#: A score not folded yet (a conflict is -1).
_UNKNOWN = -2
#: What a fold returns when its log or stack is full.
NO_ROOM = -3
#: The first room of the undo log (in entries) and of the fold stack: they
#: double as a fold needs, instead of being sized for folding every node.
FIRST_ROOM = 1 << 12
#: The most dependencies a kept fold has: one that reads more (a blue tree of
#: tens of thousands of nodes) is folded again each round, as tracking it
#: would cost about as much, and its buffer would be of size nodes.
MOST_DEPS = 1 << 16


@inline_jit
def _outdate(e: int, dep: Int32Array, version: Int32Array) -> int:
    """Move on the version of the slots on the dependency list from ``e``
    whose scores still depend on it; the list's new head (empty)."""
    while e >= 0:
        if version[dep[e, 0]] == dep[e, 1]:
            version[dep[e, 0]] += 1
        e = dep[e, 2]
    return -1


@inline_jit
def _doubled(array: Int32Array) -> Int32Array:
    """A table of twice the rows of ``array``, unset: a fold that found no
    room is taken back and done again from its start, so nothing is copied."""
    return np.empty((2 * array.shape[0], array.shape[1]), dtype=np.int32)


@inline_jit
def _depth(v: int, parent: Int32Array) -> int:
    """The depth of node ``v`` (the root's parent is -1)."""
    depth = 0
    while v > 0:
        v = parent[v]
        depth += 1
    return depth


@inline_jit
def _before(
    u: int, du: int, v: int, dv: int, parent: Int32Array, symbol: npt.NDArray[np.integer]
) -> bool:
    """Whether the word of node ``u`` (of depth ``du``) comes before that of
    ``v`` (``dv``) in length-lexicographic order: the shorter first, else
    by the symbols where their paths from the root part."""
    if du != dv:
        return du < dv
    while parent[u] != parent[v]:
        u, v = parent[u], parent[v]
    return bool(symbol[u] < symbol[v])


@inline_jit
def _add_blue(
    blue: IntArray,
    blue_parent: IntArray,
    blue_symbol: IntArray,
    blue_depth: IntArray,
    n_blue: int,
    c: int,
    i: int,
    a: int,
    parent: Int32Array,
    symbol: npt.NDArray[np.integer],
) -> int:
    """Put node ``c``, at symbol ``a`` of red state ``i``, into the fringe,
    kept in length-lexicographic order of the nodes' tree words (an extra
    child's word is that of its own tree place); the fringe's new size."""
    d = _depth(c, parent)
    lo, hi = 0, n_blue
    while lo < hi:
        mid = (lo + hi) // 2
        if _before(blue[mid], blue_depth[mid], c, d, parent, symbol):
            lo = mid + 1
        else:
            hi = mid
    for j in range(n_blue, lo, -1):
        blue[j], blue_parent[j] = blue[j - 1], blue_parent[j - 1]
        blue_symbol[j], blue_depth[j] = blue_symbol[j - 1], blue_depth[j - 1]
    blue[lo], blue_parent[lo], blue_symbol[lo], blue_depth[lo] = c, i, a, d
    return n_blue + 1


#: What :func:`_rounds` returns: the run is over; more than ``max_red`` red
#: states were needed; the folds went past ``max_work``; or a table must grow
#: before it goes on (a fold's log, stack or extras; the stack of a weight's
#: walk; the kept scores' slots; the dependency entries).
_DONE, _TOO_MANY, _TOO_MUCH_WORK, _GROW_FOLD, _GROW_STACK, _GROW_SLOTS, _GROW_DEP = range(7)
#: Where :func:`_rounds` goes on: a new round, the scan where it stopped, or
#: the merge it could not make.
_NEW_ROUND, _IN_SCAN, _IN_MERGE = range(3)
# The run's state between calls of :func:`_rounds` (an int64 array).
(_N_RED, _N_BLUE, _N_SLOTS, _N_DEP, _DECISION, _WORK, _N_EXTRA, _RESUME, _BI, _I,
 _BEST_SCORE, _BEST_BLUE, _BEST_RED, _SECOND_SCORE, _SECOND_BLUE, _SECOND_RED,
 _MERGEABLE, _BOUNDED, _B, _I_PARENT, _A, _EXTRAS_FULL) = range(22)  # fmt: skip


@inline_jit
def _make_red(
    v: int,
    n_red: int,
    n_blue: int,
    red: IntArray,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
    gather: Int32Array,
    blue: IntArray,
    blue_parent: IntArray,
    blue_symbol: IntArray,
    blue_depth: IntArray,
    parent: Int32Array,
) -> int:
    """Promote node ``v`` to red state ``n_red``: a dense row of its
    transitions, whose targets join the fringe; the fringe's new size."""
    red[n_red] = v
    for j in range(_children(v, head, extra, first, after, symbol, count, absent, gather)):
        a, c = gather[j, 0], gather[j, 1]
        rows[n_red, a] = c
        n_blue = _add_blue(
            blue, blue_parent, blue_symbol, blue_depth, n_blue, c, n_red, a, parent, symbol
        )
    head[v] = -2 - n_red  # (its extras are in its row now)
    return n_blue


@jit
def _rounds(
    parent: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
    order: int,
    weighted: bool,
    max_red: int,
    plan: LogKinds,
    check: bool,
    max_work: int,
    red: IntArray,
    rows: Int32Array,
    head: Int32Array,
    extra: Int32Array,
    stack: Int32Array,
    log: Int32Array,
    log_cap: int,
    gather: Int32Array,
    weight: IntArray,
    blue: IntArray,
    blue_parent: IntArray,
    blue_symbol: IntArray,
    blue_depth: IntArray,
    slot_at: Int32Array,
    cache: IntArray,
    version: Int32Array,
    cached_version: Int32Array,
    deps: Int32Array,
    node_deps: Int32Array,
    symbol_deps: Int32Array,
    dep: Int32Array,
    state: IntArray,
) -> int:
    """The merge rounds of :func:`blue_fringe`, from where ``state`` says,
    until the run ends or a table is full: then the status says which, and
    ``state`` where to go on once it has grown (a fold that found no room is
    taken back first). Apart from :func:`blue_fringe`, so that no array it
    reads is reassigned in its loop: with the tables grown inside the loop,
    the same merges took three times as long (3.8 s against 1.2 s on a
    331,011-node tree over 6,301 symbols; benchmarks/RESULTS.md)."""
    k = rows.shape[1]
    n_red, n_blue, n_slots = state[_N_RED], state[_N_BLUE], state[_N_SLOTS]
    n_dep, decision, work = state[_N_DEP], state[_DECISION], state[_WORK]
    n_extra = state[_N_EXTRA]
    resume = state[_RESUME]
    status = _DONE
    while True:
        if resume != _IN_MERGE:
            if n_blue == 0:
                break
            if resume == _IN_SCAN:
                first_bi, first_i = state[_BI], state[_I]
                best_score, best_blue = state[_BEST_SCORE], state[_BEST_BLUE]
                best_red, second_score = state[_BEST_RED], state[_SECOND_SCORE]
                second_blue, second_red = state[_SECOND_BLUE], state[_SECOND_RED]
            else:
                first_bi, first_i = 0, 0
                best_score, best_blue, best_red = -1, -1, -1
                second_score, second_blue, second_red = -1, -1, -1
            promote = -1
            gone = -1
            for bi in range(first_bi, n_blue):
                b, i_parent, a = blue[bi], blue_parent[bi], blue_symbol[bi]
                resumed = resume == _IN_SCAN and bi == first_bi
                mergeable = resumed and state[_MERGEABLE] == 1
                start_i = first_i if bi == first_bi else 0
                resume = _NEW_ROUND
                # (A plan may take the second-best merge: then every score counts.)
                bounded = order == EDSM and best_score >= 0 and decision >= plan.size
                if resumed and state[_BOUNDED] >= 0:  # (best_score may be this node's now)
                    bounded = state[_BOUNDED] == 1
                place = i_parent * k + a
                if bounded and not (resumed and state[_BOUNDED] >= 0):
                    if weight[place] < 0:
                        w = _weight(b, count, head, extra, first, after, absent, stack, weighted)
                        if w < 0:
                            status = _GROW_STACK
                        else:
                            weight[place] = w
                    bounded = status == _DONE and weight[place] <= best_score
                slot = slot_at[place]
                if status != _DONE:
                    pass
                elif slot < 0:
                    if n_slots == cache.shape[0]:
                        status = _GROW_SLOTS
                    else:
                        slot = slot_at[place] = n_slots
                        n_slots += 1
                elif cached_version[slot] != version[slot]:
                    for i in range(n_red):
                        if cache[slot, i] >= 0:
                            cache[slot, i] = _UNKNOWN
                    cached_version[slot] = version[slot]
                if status != _DONE:  # before any fold of this node
                    start_i = n_red
                for i in range(start_i, n_red):
                    r = red[i]
                    score = cache[slot, i]
                    if score == _UNKNOWN or check:
                        if n_dep + deps.size > dep.shape[0]:
                            status, start_i = _GROW_DEP, i
                            break
                        rows[i_parent, a] = r  # try the merge, then take it back
                        fresh, n_log, n_extra, n_deps, n_pairs, logged = _fold(
                            count, rows, head, extra, n_extra, first, after, symbol, absent,
                            r, b, stack, log, gather, weighted, weight, slot_at, version, False,
                            deps, node_deps, dep, log_cap,
                        )  # fmt: skip
                        if fresh == NO_ROOM:  # (whether the extras filled, before they go)
                            state[_EXTRAS_FULL] = n_extra == extra.shape[0]
                        n_extra = _take_back(
                            count, rows, head, extra, n_extra, first, after, symbol, absent, r, b,
                            stack, log, gather, n_log, n_pairs, logged,
                        )  # fmt: skip
                        rows[i_parent, a] = b
                        if fresh == NO_ROOM:
                            status, start_i = _GROW_FOLD, i
                            break
                        work += n_pairs
                        if 0 <= max_work < work:
                            status = _TOO_MUCH_WORK
                            break
                        if score != _UNKNOWN:  # checking
                            if fresh != score:
                                raise AssertionError("a kept score is not what the fold gives now")
                            n_deps = 0
                        score = fresh
                        if n_deps <= deps.size or score < 0:  # kept (a conflict always is)
                            cache[slot, i] = score
                        if 0 < n_deps <= deps.size and score >= 0:
                            for e in range(n_deps):
                                key = deps[e]
                                dep[n_dep, 0], dep[n_dep, 1] = slot, version[slot]
                                if key >= 0:
                                    dep[n_dep, 2] = node_deps[key]
                                    node_deps[key] = n_dep
                                else:
                                    dep[n_dep, 2] = symbol_deps[-1 - key]
                                    symbol_deps[-1 - key] = n_dep
                                n_dep += 1
                    if score >= 0:
                        mergeable = True
                        if score > best_score:
                            second_score, second_blue, second_red = best_score, best_blue, best_red
                            best_score, best_blue, best_red = score, bi, r
                        elif score > second_score:
                            second_score, second_blue, second_red = score, bi, r
                        if order == RPNI or bounded:
                            break
                if status != _DONE:
                    if status != _TOO_MUCH_WORK:  # go on here once the table has grown
                        if status == _GROW_STACK or status == _GROW_SLOTS:
                            start_i = 0
                        state[_BOUNDED] = -1 if status == _GROW_STACK else (1 if bounded else 0)
                        state[_RESUME], state[_BI], state[_I] = _IN_SCAN, bi, start_i
                        state[_BEST_SCORE], state[_BEST_BLUE] = best_score, best_blue
                        state[_BEST_RED], state[_SECOND_SCORE] = best_red, second_score
                        state[_SECOND_BLUE], state[_SECOND_RED] = second_blue, second_red
                        state[_MERGEABLE] = 1 if mergeable else 0
                    break
                if not mergeable:
                    promote = b
                    gone = bi
                    break
                if order == RPNI:
                    break
            if status != _DONE:
                break
            if promote < 0:
                move = plan[decision] if decision < plan.size else 0
                if move == 1 and second_blue >= 0:
                    best_blue, best_red = second_blue, second_red
                elif move == 2:
                    promote = blue[best_blue]
                decision += 1
                gone = best_blue
            b, i_parent, a = blue[gone], blue_parent[gone], blue_symbol[gone]
            n_blue -= 1  # the blue state promoted or merged leaves the fringe
            for j in range(gone, n_blue):
                blue[j], blue_parent[j] = blue[j + 1], blue_parent[j + 1]
                blue_symbol[j], blue_depth[j] = blue_symbol[j + 1], blue_depth[j + 1]
            if promote >= 0:
                n_blue = _make_red(
                    promote, n_red, n_blue, red, rows, head, extra, first, after, symbol, count,
                    absent, gather, blue, blue_parent, blue_symbol, blue_depth, parent,
                )  # fmt: skip
                n_red += 1
                if n_red > max_red:
                    status = _TOO_MANY
                    break
                continue
        else:
            b, i_parent, a, best_red = state[_B], state[_I_PARENT], state[_A], state[_BEST_RED]
        resume = _NEW_ROUND
        rows[i_parent, a] = best_red
        score, n_log, n_extra, _, n_pairs, logged = _fold(
            count, rows, head, extra, n_extra, first, after, symbol, absent,
            best_red, b, stack, log, gather, weighted, weight, slot_at, version, True, deps,
            node_deps, dep, log_cap,
        )  # fmt: skip
        if score == NO_ROOM:  # (it has dropped some weights and moved on some versions:
            # that only makes scores be folded again)
            state[_EXTRAS_FULL] = n_extra == extra.shape[0]
            n_extra = _take_back(
                count, rows, head, extra, n_extra, first, after, symbol, absent, best_red, b,
                stack, log, gather, n_log, n_pairs, logged,
            )  # fmt: skip
            state[_RESUME], state[_B], state[_I_PARENT], state[_A] = _IN_MERGE, b, i_parent, a
            state[_BEST_RED] = best_red
            status = _GROW_FOLD
            break
        work += n_pairs
        node_deps[b] = _outdate(node_deps[b], dep, version)  # b is folded away
        for e in range(n_log):  # what the merge changed
            kind, x, y = _entry(log, e)
            if kind == _RED:  # a transition hung on a red state: a new blue node
                n_blue = _add_blue(
                    blue, blue_parent, blue_symbol, blue_depth, n_blue, rows[x, y], x, y,
                    parent, symbol,
                )  # fmt: skip
                symbol_deps[x * k + y] = _outdate(symbol_deps[x * k + y], dep, version)
                x = red[x]  # (its dependencies from before it was red)
            node_deps[x] = _outdate(node_deps[x], dep, version)
    if status == _DONE or status == _TOO_MANY or status == _TOO_MUCH_WORK:
        state[_RESUME] = _NEW_ROUND
    state[_N_RED], state[_N_BLUE], state[_N_SLOTS] = n_red, n_blue, n_slots
    state[_N_DEP], state[_DECISION], state[_WORK] = n_dep, decision, work
    state[_N_EXTRA] = n_extra
    return status


@jit
def blue_fringe(
    parent: Int32Array,
    first: Int32Array,
    after: Int32Array,
    symbol: npt.NDArray[np.integer],
    count: Counts,
    absent: int,
    k: int,
    order: int,
    weighted: bool,
    max_red: int,
    plan: LogKinds,
    check: bool = False,
    most_deps: int = MOST_DEPS,
    room: int = FIRST_ROOM,
    max_work: int = -1,
) -> tuple[IntArray, IntArray, IntArray, int]:
    """Red/blue state merging on a prefix tree; ``count`` is modified.

    The tree is given by its links and symbols (see the module's
    docstring), over ``k`` symbols, the root node 0; ``count[v]`` is node
    ``v``'s positive count, or minus its negative count (a sample without
    conflicts has no node with both), or ``absent``. With order EDSM every blue
    node is scored against every red one; if some blue node merges with none
    it is promoted (the first such, in length-lexicographic order),
    otherwise the best-scoring merge is made (ties: first blue, then first
    red). A blue node whose tree holds
    no more evidence than the best merge so far cannot be that merge: it is
    only checked for some merge. With order RPNI the first blue node merges
    with the first red it is compatible with, or is promoted. Returns the
    red nodes in promotion order, their transitions (``delta[i, a]``: a red
    index, or -1) and their positive counts, or empty arrays if more than
    ``max_red`` red states were needed or the folds went past ``max_work``
    pairs of nodes (-1: no bound); and the pairs of nodes folded, the run's
    work.

    ``plan[d]`` (for the merge decisions d < len(plan), counted from 0) can
    send a decision another way: 1 takes the second-best merge, 2 promotes
    the best merge's blue node instead; 0 is the greedy choice. These are the
    moves of the search in :func:`nmrl.learn.edsm`. With ``check`` (for
    tests) every score kept from an earlier round is folded again, and a
    difference raises AssertionError; a fold that reads more than
    ``most_deps`` things a merge could change is not kept. The undo log, the
    fold stack and the extras start with ``room`` entries and double as
    needed.
    """
    n = count.size  # (a store's whole tree, absent nodes included)
    # Red gets at most max_red + 1 states (the one past the bound fails) and
    # at least its root; the blue nodes are distinct children of red ones.
    # Two arrays are of size nodes (8 bytes a node: ``head``, which also
    # holds the red nodes' indices, and ``node_deps``); the log (8 bytes an
    # entry, one a node a fold touches at most), the stack and the extras
    # start at ``room`` and double when a fold fills them.
    n_rows = min(n, max_red + 2)
    red = np.empty(n_rows, dtype=np.int64)
    rows = np.full((n_rows, k), -1, dtype=np.int32)
    head = np.full(n, -1, dtype=np.int32)
    extra = np.empty((min(n + 1, room), 3), dtype=np.int32)
    stack = np.empty((min(n + 1, room), 2), dtype=np.int32)
    log = np.empty((min(2 * n + 2, room), 2), dtype=np.int32)
    log_cap = max(room, n >> 3)  # (past it, a fold's counts are not logged: 1 byte a node)
    gather = np.empty((k, 2), dtype=np.int32)
    # The weight of the blue tree at each place (symbol a of red state i:
    # i * k + a), while it stays as it is; -1 if not known.
    weight = np.full(n_rows * k, -1, dtype=np.int64)
    # The blue nodes in length-lexicographic order of their words, with
    # their places (symbol of red state) and depths.
    most_blue = min(n, n_rows * k) + 1
    blue = np.empty(most_blue, dtype=np.int64)
    blue_parent = np.empty(most_blue, dtype=np.int64)
    blue_symbol = np.empty(most_blue, dtype=np.int64)
    blue_depth = np.empty(most_blue, dtype=np.int64)
    # The scores of blue nodes against red ones are kept from round to round
    # (``cache[slot, i]``; _UNKNOWN until folded): a merge only adds counts
    # and transitions, so a conflict stays one, and a score changes only if
    # the merge changes something the fold depended on. A blue node's slot is
    # that of its place, symbol a of red state i (``slot_at[i * k + a]``):
    # a place holds one blue node ever, as a merge or a promotion leaves a red
    # state there. Each fold's dependencies go on lists by key (:func:`_key`);
    # a merge that changes a key moves on the version of the slots on its
    # list, and a slot's scores are folded again when its version has moved
    # since they were kept (its conflicts stay).
    slot_at = np.full(n_rows * k, -1, dtype=np.int32)
    cache = np.full((64, n_rows), _UNKNOWN, dtype=np.int64)
    version = np.zeros(64, dtype=np.int32)
    cached_version = np.zeros(64, dtype=np.int32)
    deps = np.empty(min(2 * n + 2, most_deps), dtype=np.int32)  # a fold's: two a node at most
    node_deps = np.full(n, -1, dtype=np.int32)  # list heads by key
    symbol_deps = np.full(n_rows * k, -1, dtype=np.int32)
    dep = np.empty((1024, 3), dtype=np.int32)  # slot, its version, next
    state = np.zeros(22, dtype=np.int64)
    state[_N_BLUE] = _make_red(
        0, 0, 0, red, rows, head, extra, first, after, symbol, count, absent, gather,
        blue, blue_parent, blue_symbol, blue_depth, parent,
    )  # fmt: skip
    state[_N_RED] = 1
    empty = np.empty(0, dtype=np.int64)
    if max_red < 1:
        return empty, np.empty((0, k), dtype=np.int64), empty, 0
    while True:
        status = _rounds(
            parent, first, after, symbol, count, absent, order, weighted, max_red, plan, check,
            max_work, red, rows, head, extra, stack, log, log_cap, gather, weight, blue,
            blue_parent, blue_symbol, blue_depth, slot_at, cache, version, cached_version, deps,
            node_deps, symbol_deps, dep, state,
        )  # fmt: skip
        if status == _DONE:
            break
        if status == _TOO_MANY or status == _TOO_MUCH_WORK:
            return empty, np.empty((0, k), dtype=np.int64), empty, state[_WORK]
        # A table to grow before going on.
        if status == _GROW_FOLD:
            stack, log = _doubled(stack), _doubled(log)
            if state[_EXTRAS_FULL]:  # the extras stay: copied, unlike the log and the stack
                grown = _doubled(extra)
                grown[: state[_N_EXTRA]] = extra[: state[_N_EXTRA]]
                extra = grown
        elif status == _GROW_STACK:
            stack = _doubled(stack)
        elif status == _GROW_SLOTS:
            n_slots = state[_N_SLOTS]
            grown_cache = np.full((2 * n_slots, n_rows), _UNKNOWN, dtype=np.int64)
            grown_cache[:n_slots] = cache
            cache = grown_cache
            version = np.concatenate((version, np.zeros_like(version)))
            cached_version = np.concatenate((cached_version, np.zeros_like(cached_version)))
        else:  # _GROW_DEP: room for one more fold's dependencies
            n_dep = state[_N_DEP]
            grown_dep = np.empty((2 * (n_dep + deps.size), 3), dtype=np.int32)
            grown_dep[:n_dep] = dep[:n_dep]
            dep = grown_dep
    n_red = state[_N_RED]
    delta = np.full((n_red, k), -1, dtype=np.int64)
    for i in range(n_red):
        for a in range(k):
            c = rows[i, a]
            if c >= 0:
                delta[i, a] = _red_of(c, head)
    red = red[:n_red].copy()
    return red, delta, np.maximum(count[red], 0).astype(np.int64), state[_WORK]


#: The plan of a purely greedy run.
GREEDY = np.zeros(0, dtype=np.int8)
