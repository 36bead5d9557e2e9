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
(0, 0)
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit
from nmrl.learn.trace_store import TraceStore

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


@jit
def _cover(
    parent: IntArray,
    symbol: IntArray,
    children: IntArray,
    start: int,
    n: int,
    states: IntArray,
    delta: IntArray,
    length: IntArray,
    first: IntArray,
    tested: npt.NDArray[np.bool_],
) -> None:  # pragma: no cover - compiled
    """Mark the triples that stored nodes ``start``..``n - 1`` complete.

    ``states`` holds the hypothesis state of every node below ``start`` and
    gets those of the new ones (parents are stored before their children). A
    node ends a test ``u b w`` if it is ``|w|`` steps below the node of ``u b``:
    every test is found at the node where it ends, so the nodes added since the
    last call are all that can complete new ones."""
    n_states = delta.shape[0]
    longest = 0
    for p in range(n_states):
        for q in range(n_states):
            longest = max(longest, length[p, q])
    for v in range(max(start, 1), n):
        states[v] = delta[states[parent[v]], symbol[v]]
    for v in range(max(start, 1), n):
        c = v  # the node of ``u b``, ``steps`` above v
        steps = 0
        while c > 0 and steps <= longest:
            u = parent[c]
            q, b, r = states[u], symbol[c], states[c]
            for q2 in range(n_states):
                if length[r, q2] != steps or tested[q, b, q2]:
                    continue
                # Does the separating word of (r, q2) lead from c to v?
                x, y, node = r, q2, c
                for _ in range(steps):
                    a = first[x, y]
                    node = children[node, a]
                    if node < 0:
                        break
                    x, y = delta[x, a], delta[y, a]
                ok = node == v
                if ok:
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
        n, k = self.delta.shape
        self.tested = np.zeros((n, k, n), dtype=np.bool_)
        self._states = np.zeros(64, dtype=np.int64)
        self._states[0] = self.initial
        self._done = 1
        self.update()

    def update(self) -> None:
        """Take in the traces stored since the last call."""
        s = self.store
        n = s.n_nodes
        if n > self._states.size:
            grown = np.zeros(max(n, 2 * self._states.size), dtype=np.int64)
            grown[: self._done] = self._states[: self._done]
            self._states = grown
        _cover(
            s._parent, s._symbol, s._children, self._done, n, self._states, self.delta,
            self.length, self.first, self.tested,
        )  # fmt: skip
        self._done = n

    def untested(
        self,
        word: Sequence[int],
        allowed: Collection[int],
        max_length: int | None = None,
        prefer: Callable[[int, int], npt.NDArray[np.bool_]] | None = None,
        fill: int | None = None,
    ) -> tuple[int, ...] | None:
        """The shortest word ``word[:t] b w`` that tests an untested triple.

        ``word[:t]`` is the first prefix of ``word`` on which the hypothesis
        reaches each of its states (so tests start where ``word`` goes), ``b``
        is one of ``allowed`` and ``w`` the shortest word separating
        ``δ(q, b)`` from the alternative. Ties go to the earlier state, then the
        smaller symbol and alternative. None if every such triple was tested
        (or needs a word longer than ``max_length``).

        ``prefer(q, t)``, if given, marks the tests to offer first from state
        ``q`` (first reached after ``t`` symbols of ``word``): a boolean array
        indexed by symbol and alternative state. The shortest preferred test
        comes before any other.

        With ``fill``, further tests are chained on while the word stays at
        most ``fill`` (and ``max_length``) long: each the best untested
        triple from the state the word so far ends in, none twice.
        """
        self.update()
        order = sorted(int(b) for b in allowed)
        chosen: set[tuple[int, int, int]] = set()
        best: tuple[int, int, int, int, int] | None = None  # rank, length, t, b, q2
        q, seen = self.initial, set()
        for t in range(len(word) + 1):
            if q not in seen:
                seen.add(q)
                found = self._best_from(q, t, order, max_length, prefer, chosen)
                if found is not None and (best is None or found[:2] < best[:2]):
                    best = found
            if t < len(word):
                q = int(self.delta[q, int(word[t])])
        if best is None:
            return None
        test = [int(a) for a in word[: best[2]]]
        limit = fill if max_length is None else min(fill or max_length, max_length)
        while best is not None:
            _, _, t, b, q2 = best
            q = self._state_after(test)
            chosen.add((q, b, q2))
            r = int(self.delta[q, b])
            test += [b, *_word(self.delta, self.first, r, q2, int(self.length[r, q2]))]
            if fill is None:
                break
            best = self._best_from(self._state_after(test), len(test), order, limit, prefer, chosen)
        return tuple(test)

    def _best_from(
        self,
        q: int,
        t: int,
        order: list[int],
        max_length: int | None,
        prefer: Callable[[int, int], npt.NDArray[np.bool_]] | None,
        chosen: set[tuple[int, int, int]],
    ) -> tuple[int, int, int, int, int] | None:
        """The best untested triple from state ``q`` after ``t`` symbols: rank
        (0 if preferred), word length, t, symbol, alternative."""
        d, length, tested = self.delta, self.length, self.tested
        first = None if prefer is None else prefer(q, t)
        best = None
        for b in order:
            r = int(d[q, b])
            for q2 in range(d.shape[0]):
                size = int(length[r, q2])
                if size < 0 or tested[q, b, q2] or (q, b, q2) in chosen:
                    continue
                total = t + 1 + size
                if max_length is not None and total > max_length:
                    continue
                rank = 0 if first is None or first[b, q2] else 1
                if best is None or (rank, total) < best[:2]:
                    best = (rank, total, t, b, q2)
        return best

    def _state_after(self, word: Sequence[int]) -> int:
        q = self.initial
        for a in word:
            q = int(self.delta[q, int(a)])
        return q
