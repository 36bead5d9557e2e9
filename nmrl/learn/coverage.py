"""Which transitions of a hypothesis the stored traces have put to the test.

A hypothesis automaton claims that from state ``q`` the symbol ``b`` leads to
``r = δ(q, b)``. If in truth it led to some other state ``q2``, a word ``u b w``
shows it whenever the hypothesis reaches ``q`` on ``u`` and ``w`` is a word
that *separates* ``r`` from ``q2`` (their outputs differ after it): the
W-method of conformance testing (Chow 1978; Vasilevskii 1973). The stored
traces have *tested* the triple ``(q, b, q2)`` if some stored prefix ``u`` that
the hypothesis takes to ``q`` continues with ``b`` and then the shortest word
separating ``r`` from ``q2``. A triple nothing has tested is a place where the
hypothesis is a guess, and :meth:`TransitionTests.untested` offers the
shortest word that would test one.

Examples
--------
>>> from nmrl.automata import Alphabet, DFA
>>> from nmrl.learn import TraceStore
>>> ab = Alphabet.events("ab")
>>> h = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])  # "ends with a"
>>> store = TraceStore(ab, ["r"])
>>> store.add("ab", ["r", None])
>>> tests = TransitionTests(store, h.delta, h.accepting, h.initial)
>>> tests.untested((0, 1), allowed=(0, 1))  # "b" from the start: untried
(1,)
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit
from nmrl.learn.trace_store import TraceStore, _child

__all__ = ["TransitionTests", "separating_words"]

IntArray = npt.NDArray[np.int64]


@jit
def _separating(delta: IntArray, output: IntArray) -> tuple[IntArray, IntArray]:  # pragma: no cover
    """Shortest separating words of all pairs of states, as a length table (-1:
    none) and the first symbol of each word: the rest separates the pair's
    successors on it."""
    n, k = delta.shape
    length = np.full((n, n), -1, dtype=np.int64)
    first = np.full((n, n), -1, dtype=np.int64)
    for p in range(n):
        for q in range(n):
            if output[p] != output[q]:
                length[p, q] = 0
    level = 0
    while True:
        found = False
        for p in range(n):
            for q in range(n):
                if length[p, q] >= 0 or p == q:
                    continue
                for a in range(k):
                    if length[delta[p, a], delta[q, a]] == level:
                        length[p, q] = level + 1
                        first[p, q] = a
                        found = True
                        break
        if not found:
            return length, first
        level += 1


def separating_words(
    delta: npt.ArrayLike, output: npt.ArrayLike
) -> dict[tuple[int, int], tuple[int, ...]]:
    """The shortest word separating each pair of distinguishable states.

    ``output[q]`` is what state ``q`` shows (for a DFA, whether it accepts; for
    the joint automaton of several rewards, which of them it pays). A word
    separates ``p`` from ``q`` if the outputs after it differ.

    Examples
    --------
    >>> words = separating_words([[1, 0], [2, 0], [2, 0]], [0, 0, 1])  # "ends with aa"
    >>> words[(0, 1)], words[(0, 2)], (1, 1) in words
    ((0,), (), False)
    """
    d = np.asarray(delta, dtype=np.int64)
    length, first = _separating(d, np.asarray(output, dtype=np.int64))
    words = {}
    for p, q in zip(*np.nonzero(length >= 0), strict=True):
        words[(int(p), int(q))] = _word(d, first, int(p), int(q), int(length[p, q]))
    return words


def _word(delta: IntArray, first: IntArray, p: int, q: int, n: int) -> tuple[int, ...]:
    word = []
    for _ in range(n):
        a = int(first[p, q])
        word.append(a)
        p, q = int(delta[p, a]), int(delta[q, a])
    return tuple(word)


def _by_length(length: IntArray) -> tuple[IntArray, IntArray]:
    """For each state ``r``, the states ``q2`` ordered by the length of their
    separating word from ``r`` (``order[r]``), and where each length starts in
    that order (``starts[r, size]`` to ``starts[r, size + 1]``); pairs with no
    separating word come last."""
    n = length.shape[0]
    key = np.where(length < 0, n, length)
    order = np.argsort(key, axis=1, kind="stable").astype(np.int64)
    starts = np.empty((n, n + 2), dtype=np.int64)
    for r in range(n):
        starts[r] = np.searchsorted(key[r, order[r]], np.arange(n + 2))
    return order, starts


@jit
def _cover(
    parent: npt.NDArray[np.int32],
    symbol: npt.NDArray[Any],
    first_child: npt.NDArray[np.int32],
    after: npt.NDArray[np.int32],
    start: int,
    n: int,
    states: npt.NDArray[np.signedinteger[Any]],
    delta: IntArray,
    first: IntArray,
    order: IntArray,
    starts: IntArray,
    longest: int,
    tested: npt.NDArray[np.bool_],
) -> None:  # pragma: no cover - compiled
    """Mark the triples that stored nodes ``start``..``n - 1`` complete.

    ``states`` holds the hypothesis state of every node below ``start`` and
    gets those of the new ones (parents are stored before their children). A
    node ends a test ``u b w`` if it is ``|w|`` steps below the node of ``u b``:
    every test is found at the node where it ends, so the nodes added since the
    last call are all that can complete new ones. ``order`` and ``starts``
    (:func:`_by_length`) give, for the node ``|w|`` steps up, just the
    alternatives whose separating word is that long."""
    for v in range(max(start, 1), n):
        states[v] = delta[states[parent[v]], symbol[v]]
    for v in range(max(start, 1), n):
        c = v  # the node of ``u b``, ``steps`` above v
        steps = 0
        while c > 0 and steps <= longest:
            u = parent[c]
            q, b, r = states[u], symbol[c], states[c]
            for i in range(starts[r, steps], starts[r, steps + 1]):
                q2 = order[r, i]
                if tested[q, b, q2]:
                    continue
                # Does the separating word of (r, q2) lead from c to v?
                x, y, node = r, q2, c
                for _ in range(steps):
                    a = first[x, y]
                    node = _child(first_child, after, symbol, node, a)
                    if node < 0:
                        break
                    x, y = delta[x, a], delta[y, a]
                if node == v:
                    tested[q, b, q2] = True
            c = u
            steps += 1


class TransitionTests:
    """The triples ``(q, b, q2)`` of one hypothesis that a store's traces have tested.

    Built once per hypothesis (one pass over the stored tree); :meth:`update`
    then looks only at what was stored since. Traces the store dropped (its
    FIFO of negatives) still count as having tested what they tested.

    Parameters
    ----------
    store : TraceStore
        The traces.
    delta : array_like of int, shape (n, k)
        The hypothesis' transitions.
    output : array_like, shape (n,)
        What each state shows (accepting, or which rewards it pays).
    initial : int
        The hypothesis' initial state.
    """

    def __init__(
        self, store: TraceStore, delta: npt.ArrayLike, output: npt.ArrayLike, initial: int
    ) -> None:
        self.store = store
        self.delta = np.ascontiguousarray(delta, dtype=np.int64)
        self.initial = int(initial)
        self.length, self.first = _separating(self.delta, np.asarray(output, dtype=np.int64))
        self._order, self._starts = _by_length(self.length)
        self._longest = int(self.length.max(initial=0))
        n, k = self.delta.shape
        self.tested = np.zeros((n, k, n), dtype=np.bool_)
        # The hypothesis state of every stored node, in the smallest type
        # that holds them (one byte a node up to 127 states).
        self._dtype: type[np.signedinteger[Any]] = next(
            t for t in (np.int8, np.int16, np.int32) if n - 1 <= np.iinfo(t).max
        )
        self._states: npt.NDArray[np.signedinteger[Any]] = np.zeros(64, dtype=self._dtype)
        self._states[0] = self.initial
        self._done = 1
        self.update()

    def update(self) -> None:
        """Take in the traces stored since the last call."""
        s = self.store
        n = s.n_nodes
        if n > self._states.size:
            grown = np.zeros(max(n, 2 * self._states.size), dtype=self._dtype)
            grown[: self._done] = self._states[: self._done]
            self._states = grown
        parent, symbol, first_child, after = s.tree()
        _cover(
            parent, symbol, first_child, after, self._done, n, self._states, self.delta,
            self.first, self._order, self._starts, self._longest, self.tested,
        )  # fmt: skip
        self._done = n

    def untested(
        self,
        word: Sequence[int],
        allowed: Collection[int],
        max_length: int | None = None,
        prefer: npt.NDArray[np.bool_] | None = None,
        fill: int | None = None,
    ) -> tuple[int, ...] | None:
        """The shortest word ``word[:t] b w`` that tests an untested triple.

        ``word[:t]`` is the first prefix of ``word`` on which the hypothesis
        reaches each of its states (so tests start where ``word`` goes), ``b``
        is one of ``allowed`` and ``w`` the shortest word separating
        ``δ(q, b)`` from the alternative. Ties go to the earlier state, then the
        smaller symbol and alternative. None if every such triple was tested
        (or needs a word longer than ``max_length``).

        ``prefer``, if given, marks the triples ``(q, b, q2)`` to offer
        first (a boolean array shaped like :attr:`tested`): the shortest
        preferred test comes before any other.

        With ``fill``, further tests are chained on while the word stays at
        most ``fill`` (and ``max_length``) long: each the best untested
        triple from the state the word so far ends in, none twice.
        """
        self.update()
        n, k = self.delta.shape
        mask = np.zeros(k, dtype=np.bool_)
        mask[[int(b) for b in allowed]] = True
        marks = np.ones((n, k, n), dtype=np.bool_) if prefer is None else prefer
        path = np.asarray(word, dtype=np.int64)
        out = np.empty(len(path) + n + 2 + (fill or 0), dtype=np.int64)
        size = _pick(
            self.delta, self.initial, self.length, self.first, self.tested, path, mask,
            -1 if max_length is None else max_length, -1 if fill is None else fill, marks, out,
        )  # fmt: skip
        return None if size < 0 else tuple(out[:size].tolist())


@jit
def _best_from(
    q: int,
    t: int,
    delta: IntArray,
    length: IntArray,
    tested: npt.NDArray[np.bool_],
    chosen: npt.NDArray[np.bool_],
    allowed: npt.NDArray[np.bool_],
    limit: int,
    prefer: npt.NDArray[np.bool_],
    best: IntArray,
) -> None:  # pragma: no cover - compiled
    """Improve ``best`` (rank, length, t, symbol, alternative; rank 2: none)
    with the untested triples from state ``q`` after ``t`` symbols."""
    n, k = delta.shape
    for b in range(k):
        if not allowed[b]:
            continue
        r = delta[q, b]
        for q2 in range(n):
            size = length[r, q2]
            if size < 0 or tested[q, b, q2] or chosen[q, b, q2]:
                continue
            total = t + 1 + size
            if limit >= 0 and total > limit:
                continue
            rank = 0 if prefer[q, b, q2] else 1
            if rank < best[0] or (rank == best[0] and total < best[1]):
                best[0], best[1], best[2], best[3], best[4] = rank, total, t, b, q2


@jit
def _pick(
    delta: IntArray,
    initial: int,
    length: IntArray,
    first: IntArray,
    tested: npt.NDArray[np.bool_],
    word: IntArray,
    allowed: npt.NDArray[np.bool_],
    max_length: int,
    fill: int,
    prefer: npt.NDArray[np.bool_],
    out: IntArray,
) -> int:  # pragma: no cover - compiled
    """The test word of :meth:`TransitionTests.untested` into ``out``; its length, or -1."""
    n, k = delta.shape
    chosen = np.zeros((n, k, n), dtype=np.bool_)
    seen = np.zeros(n, dtype=np.bool_)
    best = np.array([2, 0, 0, 0, 0], dtype=np.int64)
    q = initial
    for t in range(word.shape[0] + 1):
        if not seen[q]:
            seen[q] = True
            _best_from(q, t, delta, length, tested, chosen, allowed, max_length, prefer, best)
        if t < word.shape[0]:
            q = delta[q, word[t]]
    if best[0] == 2:
        return -1
    size = best[2]
    q = initial
    for i in range(size):
        out[i] = word[i]
        q = delta[q, word[i]]
    limit = max_length
    if fill >= 0 and (limit < 0 or fill < limit):
        limit = fill
    while True:
        b, q2 = best[3], best[4]
        chosen[q, b, q2] = True
        r = delta[q, b]
        out[size] = b
        size += 1
        x, y = r, q2
        for _ in range(length[r, q2]):
            a = first[x, y]
            out[size] = a
            size += 1
            x, y = delta[x, a], delta[y, a]
        q = x  # the hypothesis' state after the word so far
        if fill < 0:
            return int(size)
        best[0] = 2
        _best_from(q, size, delta, length, tested, chosen, allowed, limit, prefer, best)
        if best[0] == 2:
            return int(size)
