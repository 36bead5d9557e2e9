"""Compiled kernels of red/blue state merging (EDSM and RPNI)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit

IntArray = npt.NDArray[np.int64]
#: A child table: ``trans[v, a]`` is a node, or -1.
TransArray = npt.NDArray[np.int32]
LogKinds = npt.NDArray[np.int8]

# What the undo log records: which array an entry changed.
_TRANS, _POS, _NEG = 0, 1, 2

#: Merge orders.
EDSM, RPNI = 0, 1


@jit
def _undo(
    trans: TransArray,
    pos: IntArray,
    neg: IntArray,
    log_kind: LogKinds,
    log_index: IntArray,
    log_old: IntArray,
    n_log: int,
    keep: int,
) -> int:
    k = trans.shape[1]
    for i in range(n_log - 1, keep - 1, -1):
        kind, index, old = log_kind[i], log_index[i], log_old[i]
        if kind == _TRANS:
            trans[index // k, index % k] = old
        elif kind == _POS:
            pos[index] = old
        else:
            neg[index] = old
    return keep


@jit
def _fold(
    trans: TransArray,
    pos: IntArray,
    neg: IntArray,
    red: int,
    blue: int,
    stack: npt.NDArray[np.int32],
    log_kind: LogKinds,
    log_index: IntArray,
    log_old: IntArray,
    n_log: int,
    weighted: bool,
) -> tuple[int, int]:
    """Fold the tree hanging at ``blue`` into the automaton from ``red``.

    Returns the evidence score (-1 on a conflict) and the new log length; the
    caller undoes the log to try another merge. ``blue``'s part of the
    automaton is a tree (the blue-fringe invariant), so each of its nodes is
    folded at most once and no other merge is forced.
    """
    k = trans.shape[1]
    score = 0
    stack[0, 0] = red
    stack[0, 1] = blue
    top = 1
    while top > 0:
        top -= 1
        q = stack[top, 0]
        p = stack[top, 1]
        pq, nq, pp, np_ = pos[q], neg[q], pos[p], neg[p]
        if (pq + pp) > 0 and (nq + np_) > 0:
            return -1, n_log
        if pq > 0 and pp > 0:
            score += min(pq, pp) if weighted else 1
        if nq > 0 and np_ > 0:
            score += min(nq, np_) if weighted else 1
        if pp > 0:
            log_kind[n_log], log_index[n_log], log_old[n_log] = _POS, q, pq
            n_log += 1
            pos[q] = pq + pp
        if np_ > 0:
            log_kind[n_log], log_index[n_log], log_old[n_log] = _NEG, q, nq
            n_log += 1
            neg[q] = nq + np_
        for a in range(k):
            c = trans[p, a]
            if c < 0:
                continue
            d = trans[q, a]
            if d < 0:
                log_kind[n_log], log_index[n_log], log_old[n_log] = _TRANS, q * k + a, -1
                n_log += 1
                trans[q, a] = c
            else:
                stack[top, 0] = d
                stack[top, 1] = c
                top += 1
    return score, n_log


@jit
def blue_fringe(
    trans: TransArray,
    pos: IntArray,
    neg: IntArray,
    order: int,
    weighted: bool,
    max_red: int,
    plan: LogKinds,
) -> IntArray:
    """Red/blue state merging on a prefix tree, in place.

    ``trans`` (the child table), ``pos`` and ``neg`` are modified. With order
    EDSM every blue node is scored against every red one; if some blue node
    merges with none it is promoted (the first such, in node order), otherwise
    the best-scoring merge is made (ties: first blue, then first red). With
    order RPNI the first blue node merges with the first red it is compatible
    with, or is promoted. Returns the red nodes in promotion order, or an
    empty array if more than ``max_red`` were needed.

    ``plan[d]`` (for the merge decisions d < len(plan), counted from 0) can
    send a decision another way: 1 takes the second-best merge, 2 promotes
    the best merge's blue node instead; 0 is the greedy choice. These are the
    moves of the search in :func:`nmrl.learn.edsm`.
    """
    n, k = trans.shape
    is_red = np.zeros(n, dtype=np.bool_)
    # Sized by what can be needed, not by n * k: red gets at most max_red + 1
    # states (the one past the bound fails) and at least its root; the blue
    # nodes are distinct children of red ones; a fold logs at most three
    # entries per node it folds (its two counts and the transition that
    # hangs it on), and folds each node at most once.
    red = np.empty(min(n, max_red + 2), dtype=np.int64)
    red[0] = 0
    is_red[0] = True
    n_red = 1
    stack = np.empty((n + 1, 2), dtype=np.int32)
    size = 3 * n + 2
    log_kind = np.empty(size, dtype=np.int8)
    log_index = np.empty(size, dtype=np.int64)
    log_old = np.empty(size, dtype=np.int64)
    most_blue = min(n, (max_red + 1) * k) + 1
    blue = np.empty(most_blue, dtype=np.int64)
    blue_parent = np.empty(most_blue, dtype=np.int64)
    blue_symbol = np.empty(most_blue, dtype=np.int64)
    decision = 0
    while True:
        n_blue = 0
        for i in range(n_red):
            r = red[i]
            for a in range(k):
                c = trans[r, a]
                if c >= 0 and not is_red[c]:
                    blue[n_blue] = c
                    blue_parent[n_blue] = r
                    blue_symbol[n_blue] = a
                    n_blue += 1
        if n_blue == 0:
            break
        by_node = np.argsort(blue[:n_blue], kind="mergesort")
        best_score, best_blue, best_red = -1, -1, -1
        second_score, second_blue, second_red = -1, -1, -1
        promote = -1
        for j in range(n_blue):
            bi = by_node[j]
            b, p, a = blue[bi], blue_parent[bi], blue_symbol[bi]
            mergeable = False
            for i in range(n_red):
                r = red[i]
                trans[p, a] = r
                score, n_log = _fold(
                    trans, pos, neg, r, b, stack, log_kind, log_index, log_old, 0, weighted
                )
                _undo(trans, pos, neg, log_kind, log_index, log_old, n_log, 0)
                trans[p, a] = b
                if score >= 0:
                    mergeable = True
                    if score > best_score:
                        second_score, second_blue, second_red = best_score, best_blue, best_red
                        best_score, best_blue, best_red = score, bi, r
                    elif score > second_score:
                        second_score, second_blue, second_red = score, bi, r
                    if order == RPNI:
                        break
            if not mergeable:
                promote = b
                break
            if order == RPNI:
                break
        if promote < 0:
            move = plan[decision] if decision < plan.size else 0
            if move == 1 and second_blue >= 0:
                best_blue, best_red = second_blue, second_red
            elif move == 2:
                promote = blue[best_blue]
            decision += 1
        if promote >= 0:
            is_red[promote] = True
            red[n_red] = promote
            n_red += 1
            if n_red > max_red:
                return red[:0]
        else:
            b, p, a = blue[best_blue], blue_parent[best_blue], blue_symbol[best_blue]
            trans[p, a] = best_red
            _fold(trans, pos, neg, best_red, b, stack, log_kind, log_index, log_old, 0, weighted)
    return red[:n_red].copy()


def warm_up() -> None:
    """Compile the kernels (or load them from numba's cache) on a tiny input."""
    trans = np.array([[1, -1], [-1, -1]], dtype=np.int32)
    blue_fringe(trans, np.array([0, 1]), np.array([1, 0]), EDSM, True, 10, GREEDY)


#: The plan of a purely greedy run.
GREEDY = np.zeros(0, dtype=np.int8)
