"""Labelled samples of words, stored as weighted prefix trees."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit
from nmrl.automata import DFA, Alphabet, Symbol, Word
from nmrl.errors import LearningError

__all__ = ["PrefixTree", "Sample"]

IntArray = npt.NDArray[np.int64]
#: A sample's node arrays: int32 (its counts int64 only if they must be).
NodeArray = npt.NDArray[np.int32]
#: Above this, counts are int64.
_INT32_MAX = int(np.iinfo(np.int32).max)


def symbol_dtype(k: int) -> type[np.signedinteger[Any]]:
    """The smallest signed integer type that holds the symbol indices 0..k-1
    (samples and trace stores keep their symbols in it, so the merging
    kernels are compiled for few array types)."""
    for dtype in (np.int8, np.int16):
        if k - 1 <= np.iinfo(dtype).max:
            return dtype
    return np.int32


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    array.setflags(write=False)
    return array


class Sample:
    """A weighted, labelled sample: a prefix tree with positive and negative counts.

    The constructor takes the tree as arrays (``parent`` before child; node 0
    the root with parent -1). The sample keeps them as int32 arrays, its
    symbols in the smallest integer type that holds the alphabet (int8 up to
    127 symbols): 17 bytes a node (counts above 2**31 - 1 make its counts
    int64). State merging reads it through :meth:`prefix_tree`.

    Node 0 is the empty word; nodes are numbered in length-lexicographic order
    of the words they stand for (shorter first, then by symbol index), so the
    numbering depends only on the set of words, never on insertion order. A
    node's counts say how often its word was seen paid (positive) and unpaid
    (negative); a node with neither is an unlabelled prefix. Only nodes with a
    labelled word at or below them are kept.

    Build one with :meth:`from_words`, from a trace store with
    :meth:`nmrl.learn.TraceStore.sample`, or from an Abbadingo file with
    :func:`nmrl.learn.read_abbadingo`.

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> sample = Sample.from_words(ab, [(("a",), True), (("a", "b"), False), (("a",), True)])
    >>> sample.n_nodes, sample.membership(("a",)), sample.membership(("a", "b"))
    (3, True, False)
    >>> sample.membership(()) is None
    True
    >>> sample.positive.tolist(), sample.negative.tolist()
    ([0, 2, 0], [0, 0, 1])
    """

    __slots__ = (
        "_alphabet",
        "_depth",
        "_first",
        "_negative",
        "_parent",
        "_positive",
        "_symbol",
    )

    def __init__(
        self,
        alphabet: Alphabet,
        parent: npt.ArrayLike,
        symbol: npt.ArrayLike,
        positive: npt.ArrayLike,
        negative: npt.ArrayLike,
    ) -> None:
        par, sym, pos, neg = (
            _integers(values, name)
            for values, name in (
                (parent, "parent"),
                (symbol, "symbol"),
                (positive, "positive"),
                (negative, "negative"),
            )
        )
        if not (par.shape == sym.shape == pos.shape == neg.shape) or par.ndim != 1 or not par.size:
            raise LearningError("a sample's node arrays must be one-dimensional, of one length")
        if par.size > _INT32_MAX:
            raise LearningError(f"a sample holds at most {_INT32_MAX:,} nodes, not {par.size:,}")
        if not _parents_first(par):
            raise LearningError("node 0 must be the root and every parent must precede its child")
        keep = (pos > 0) | (neg > 0)
        self._set(alphabet, _compact(par, sym, keep, lambda old: (pos[old], neg[old])))

    def _set(self, alphabet: Alphabet, arrays: tuple[npt.NDArray[Any], ...]) -> None:
        self._alphabet = alphabet
        self._parent, self._symbol, self._depth, self._positive, self._negative = arrays
        self._first: NodeArray | None = None  # the first child of each node (and one past)

    @classmethod
    def _of_counts(
        cls,
        alphabet: Alphabet,
        parent: npt.NDArray[Any],
        symbol: npt.NDArray[Any],
        visits: npt.NDArray[Any],
        paid: npt.NDArray[Any] | None,
        keep: npt.NDArray[np.bool_],
    ) -> Sample:
        """The sample of a trace store's tree (trusted: parents first), its
        ``keep`` nodes counted ``paid`` positive and the rest of their
        ``visits`` negative; no array of the tree's size is copied but
        ``keep``, which this takes over."""
        sample = cls.__new__(cls)

        def counts(old: NodeArray) -> tuple[npt.NDArray[Any], npt.NDArray[Any]]:
            seen = visits[old]
            positive = paid[old] if paid is not None else np.zeros_like(seen)
            return positive, seen - positive

        sample._set(alphabet, _compact(parent, symbol, keep, counts))
        return sample

    @classmethod
    def from_words(
        cls, alphabet: Alphabet, labelled: Iterable[tuple[Iterable[Symbol | Iterable[str]], bool]]
    ) -> Sample:
        """The sample of the given ``(word, label)`` pairs, each counted once.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> Sample.from_words(ab, [((), False), (("b", "b"), True)]).n_nodes
        3
        """
        return cls.from_indices(
            alphabet, ((alphabet.encode(word).tolist(), bool(label)) for word, label in labelled)
        )

    @classmethod
    def from_indices(
        cls, alphabet: Alphabet, labelled: Iterable[tuple[Sequence[int] | IntArray, bool]]
    ) -> Sample:
        """Like :meth:`from_words`, for words given as symbol indices."""
        k = len(alphabet)
        child: dict[int, int] = {}
        parent, symbol, positive, negative = [-1], [0], [0], [0]
        for word, label in labelled:
            node = 0
            for a in word:
                a = int(a)
                if not 0 <= a < k:
                    raise LearningError(f"symbol index {a} is not in 0..{k - 1}")
                key = node * k + a
                nxt = child.get(key)
                if nxt is None:
                    nxt = child[key] = len(parent)
                    parent.append(node)
                    symbol.append(a)
                    positive.append(0)
                    negative.append(0)
                node = nxt
            if label:
                positive[node] += 1
            else:
                negative[node] += 1
        return cls(alphabet, parent, symbol, positive, negative)

    # -- the tree ------------------------------------------------------------

    @property
    def alphabet(self) -> Alphabet:
        """The alphabet of the words."""
        return self._alphabet

    @property
    def n_nodes(self) -> int:
        """The number of prefix-tree nodes (distinct prefixes kept)."""
        return int(self._parent.size)

    @property
    def parent(self) -> NodeArray:
        """``parent[v]``: the node of the word without its last symbol (-1 for the root)."""
        return self._parent

    @property
    def symbol(self) -> NodeArray:
        """``symbol[v]``: the index of the last symbol of node ``v``'s word."""
        return self._symbol

    @property
    def depth(self) -> NodeArray:
        """``depth[v]``: the length of node ``v``'s word."""
        return self._depth

    @property
    def positive(self) -> npt.NDArray[np.signedinteger[Any]]:
        """How often each node's word was labelled positive (paid)."""
        return self._positive

    @property
    def negative(self) -> npt.NDArray[np.signedinteger[Any]]:
        """How often each node's word was labelled negative (not paid)."""
        return self._negative

    def child(self, node: int, symbol: int) -> int:
        """The child of ``node`` by the symbol of index ``symbol``, or -1.

        A node's children are consecutive nodes in symbol order (the
        numbering is length-lexicographic), so this is two binary searches;
        nothing of size nodes × symbols is built.
        """
        if self._first is None:
            first = np.searchsorted(self._parent[1:], np.arange(self.n_nodes + 1)) + 1
            self._first = _readonly(first.astype(np.int32))
        lo, hi = int(self._first[node]), int(self._first[node + 1])
        at = lo + int(np.searchsorted(self._symbol[lo:hi], symbol))
        return at if at < hi and int(self._symbol[at]) == symbol else -1

    def __len__(self) -> int:
        """The number of labelled words (distinct)."""
        return int(np.count_nonzero((self._positive > 0) | (self._negative > 0)))

    def find(self, word: Iterable[Symbol | Iterable[str]]) -> int:
        """The node of ``word``, or -1 if the sample has no such prefix."""
        node = 0
        for a in self._alphabet.encode(word).tolist():
            node = self.child(node, a)
            if node < 0:
                return -1
        return node

    def word(self, node: int) -> Word:
        """The word of a node."""
        return _word(self._alphabet, self._parent, self._symbol, node)

    def membership(self, word: Iterable[Symbol | Iterable[str]]) -> bool | None:
        """Whether ``word`` is in the language: True, False, or None when the sample does not say.

        Raises
        ------
        LearningError
            If the word is labelled both ways.
        """
        node = self.find(word)
        if node < 0:
            return None
        return _node_label(int(self._positive[node]), int(self._negative[node]), self, node)

    def labelled(self) -> Iterator[tuple[Word, bool]]:
        """Every labelled word with its label, in length-lexicographic order.

        Raises
        ------
        LearningError
            If a word is labelled both ways.
        """
        for index in np.flatnonzero((self._positive > 0) | (self._negative > 0)):
            node = int(index)
            label = _node_label(int(self._positive[node]), int(self._negative[node]), self, node)
            yield self.word(node), bool(label)

    def conflicts(self) -> Word | None:
        """The first word labelled both positive and negative, or None."""
        both = np.flatnonzero((self._positive > 0) & (self._negative > 0))
        return self.word(int(both[0])) if both.size else None

    # -- derived samples and checks ------------------------------------------

    def restricted(self, *, max_negative_length: int) -> Sample:
        """The sample without its negative labels on words longer than the bound.

        Examples
        --------
        >>> ab = Alphabet.events("a")
        >>> sample = Sample.from_words(ab, [(("a",), True), (("a",) * 4, False)])
        >>> sample.restricted(max_negative_length=2).n_nodes
        2
        """
        negative = np.where(self._depth > max_negative_length, 0, self._negative)
        return Sample(self._alphabet, self._parent, self._symbol, self._positive, negative)

    def states_of(self, dfa: DFA) -> IntArray:
        """The state ``dfa`` reaches on each node's word."""
        if dfa.alphabet != self._alphabet:
            raise LearningError("the DFA and the sample have different alphabets")
        states = np.empty(self.n_nodes, dtype=np.int64)
        states[0] = dfa.initial
        delta = dfa.delta
        starts = np.searchsorted(self._depth, np.arange(int(self._depth[-1]) + 2))
        for d in range(1, int(self._depth[-1]) + 1):
            level = slice(starts[d], starts[d + 1])
            states[level] = delta[states[self._parent[level]], self._symbol[level]]
        return states

    def inconsistency(self, dfa: DFA) -> Word | None:
        """The first labelled word that ``dfa`` labels otherwise, or None.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> sample = Sample.from_words(ab, [(("a",), True), (("b",), False)])
        >>> sample.inconsistency(DFA.universal(ab))
        ('b',)
        """
        accepts = dfa.accepting[self.states_of(dfa)]
        wrong = np.flatnonzero(((self._positive > 0) & ~accepts) | ((self._negative > 0) & accepts))
        return self.word(int(wrong[0])) if wrong.size else None

    def prefix_tree(self) -> PrefixTree:
        """The sample as the merging kernels read it, made on each call: its
        tree renumbered depth first (a tree is then a range of nodes, so a
        fold walks it about in the order it lies in memory), with links; 21
        bytes a node over up to 127 symbols."""
        parent, symbol, first, after, order = _depth_first(self._parent, self._symbol)
        return PrefixTree(
            self._alphabet, parent, symbol, first, after,
            self._positive[order], self._negative[order],
        )  # fmt: skip

    def __repr__(self) -> str:
        return f"<Sample over {self._alphabet!r}: {len(self)} labelled words, {self.n_nodes} nodes>"


def _word(alphabet: Alphabet, parent: NodeArray, symbol: npt.NDArray[Any], node: int) -> Word:
    """The word of ``node`` in a tree given by its parents and symbols."""
    indices = []
    while node > 0:
        indices.append(int(symbol[node]))
        node = int(parent[node])
    return alphabet.decode(reversed(indices))


def _node_label(pos: int, neg: int, sample: Sample, node: int) -> bool | None:
    if pos and neg:
        raise LearningError(
            f"the sample labels the word {sample.word(node)!r} both ways "
            f"({pos} positive, {neg} negative)"
        )
    if pos:
        return True
    if neg:
        return False
    return None


def _integers(values: npt.ArrayLike, name: str) -> npt.NDArray[np.signedinteger[Any]]:
    """``values`` as int32, or as int64 if they do not fit."""
    array = np.asarray(values)
    if array.size and array.dtype.kind not in "iub":
        raise LearningError(f"a sample's {name} array holds integers, not {array.dtype}")
    if array.dtype.kind in "iu" and array.dtype.itemsize <= 4 and array.dtype != np.uint32:
        return array  # fits: kept as it is (a trace store's int8 symbols, int32 links)
    if array.size and (int(array.max()) > _INT32_MAX or int(array.min()) < -_INT32_MAX):
        return array.astype(np.int64)
    return array.astype(np.int32)


@jit
def _parents_first(parent: npt.NDArray[Any]) -> bool:  # pragma: no cover - compiled
    """Whether node 0 is the root and every other node's parent comes before it."""
    if parent[0] != -1:
        return False
    for v in range(1, parent.size):
        if parent[v] < 0 or parent[v] >= v:
            return False
    return True


def _compact(
    parent: npt.NDArray[Any],
    symbol: npt.NDArray[Any],
    keep: npt.NDArray[np.bool_],
    counts: Callable[[NodeArray], tuple[npt.NDArray[Any], npt.NDArray[Any]]],
) -> tuple[npt.NDArray[Any], ...]:
    """Keep the nodes with a ``keep`` (labelled) node at or below them;
    renumber length-lex.

    The input needs only parents before children; the output is numbered level
    by level, siblings by symbol, so equal sets of words give equal arrays.
    ``counts(old)`` gives the positive and negative counts of the kept nodes
    (by their old numbers). Returns parent, symbol, depth (int32), positive
    and negative (int32 if they fit).
    """
    old, new_parent, depth = _breadth_first(parent, symbol, keep)
    sym = symbol[old].astype(symbol_dtype(int(symbol.max(initial=0)) + 1))
    sym[0] = 0
    positive, negative = counts(old)
    arrays = (new_parent, sym, depth, _integers(positive, ""), _integers(negative, ""))
    return tuple(_readonly(np.ascontiguousarray(a)) for a in arrays)


@jit
def _breadth_first(
    parent: npt.NDArray[Any], symbol: npt.NDArray[Any], keep: npt.NDArray[np.bool_]
) -> tuple[NodeArray, NodeArray, NodeArray]:
    """The kept nodes (those with a ``keep`` node at or below them, and the
    root) in breadth-first order, siblings by symbol: each one's old number,
    new parent and depth (int32: a sample has fewer than 2**31 nodes)."""
    n = parent.size
    keep[0] = True
    for v in range(n - 1, 0, -1):  # children after parents: a kept node keeps its parent
        if keep[v]:
            keep[parent[v]] = True
    start = np.zeros(n + 1, dtype=np.int32)
    for v in range(1, n):
        if keep[v]:
            start[parent[v] + 1] += 1
    for v in range(n):
        start[v + 1] += start[v]
    child = np.empty(start[n], dtype=np.int32)
    fill = start[:n].copy()
    for v in range(1, n):
        if keep[v]:
            child[fill[parent[v]]] = v
            fill[parent[v]] += 1
    for v in range(n):
        lo, hi = start[v], start[v + 1]
        if hi - lo > 16:
            child[lo:hi] = child[lo:hi][np.argsort(symbol[child[lo:hi]], kind="mergesort")]
            continue
        for i in range(lo + 1, hi):  # a few children: insertion sort
            c = child[i]
            j = i
            while j > lo and symbol[child[j - 1]] > symbol[c]:
                child[j] = child[j - 1]
                j -= 1
            child[j] = c
    m = start[n] + 1
    old = np.empty(m, dtype=np.int32)
    new_parent = np.empty(m, dtype=np.int32)
    depth = np.empty(m, dtype=np.int32)
    old[0], new_parent[0], depth[0] = 0, -1, 0
    tail = 1
    for head in range(m):
        v = old[head]
        for i in range(start[v], start[v + 1]):
            old[tail] = child[i]
            new_parent[tail] = head
            depth[tail] = depth[head] + 1
            tail += 1
    return old, new_parent, depth


class PrefixTree:
    """A labelled prefix tree as the merging kernels read it: by links, over
    arrays it does not copy (a :class:`Sample`'s, or a trace store's own).

    Nodes are numbered parents first, node 0 the root; ``first[v]`` is the
    first child of ``v`` and ``after[v]`` its next sibling, 0 ending a list.
    A node's positive count is ``positive[v]`` (none if ``positive`` is
    None), its negative count ``other[v]``, or ``other[v] - positive[v]``
    when ``other`` counts every visit (a store's). Nodes with neither are
    part of the sample only if a labelled node lies below them.

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> tree = Sample.from_words(ab, [(("a",), True), (("a", "b"), False)]).prefix_tree()
    >>> tree.n_nodes, tree.word(2)
    (3, ('a', 'b'))
    """

    __slots__ = ("_other_is_total", "after", "alphabet", "first", "other", "parent", "positive",
                 "symbol")  # fmt: skip

    def __init__(
        self,
        alphabet: Alphabet,
        parent: NodeArray,
        symbol: npt.NDArray[np.signedinteger[Any]],
        first: NodeArray,
        after: NodeArray,
        positive: npt.NDArray[np.signedinteger[Any]] | None,
        other: npt.NDArray[np.signedinteger[Any]],
        *,
        other_is_total: bool = False,
    ) -> None:
        self.alphabet = alphabet
        self.parent, self.symbol, self.first, self.after = parent, symbol, first, after
        self.positive, self.other = positive, other
        self._other_is_total = other_is_total

    @property
    def n_nodes(self) -> int:
        """The number of nodes, those not in the sample included."""
        return int(self.parent.size)

    def word(self, node: int) -> Word:
        """The word of a node."""
        return _word(self.alphabet, self.parent, self.symbol, node)

    def counts(
        self, max_negative_length: int | None = None
    ) -> tuple[npt.NDArray[np.signedinteger[Any]], int, int, int]:
        """What a merging run starts from (it adds counts up as it merges).

        Returns ``count`` (positive count, or minus the negative one, or
        ``absent`` for a node not in the sample: no labelled node at or
        below it, negatives on words longer than ``max_negative_length``
        left out), ``absent``, the first node labelled both ways (-1 if
        none) and the length of the longest negative word (all of them
        counted). Counts are int32, int64 if their sum might not fit.
        """
        positive = self.positive if self.positive is not None else self.other
        total = int(self.other.sum(dtype=np.int64))
        if not self._other_is_total and self.positive is not None:
            total += int(self.positive.sum(dtype=np.int64))
        dtype: type[np.signedinteger[Any]] = np.int32 if total <= _INT32_MAX else np.int64
        count: npt.NDArray[np.signedinteger[Any]] = np.empty(self.n_nodes, dtype=dtype)
        absent = int(np.iinfo(dtype).min)
        bound = -1 if max_negative_length is None else max_negative_length
        conflict, longest = _signed_counts(
            self.parent, positive, self.positive is not None, self.other, self._other_is_total,
            count, absent, bound,
        )  # fmt: skip
        return count, absent, int(conflict), int(longest)

    def first_wrong(self, dfa: DFA, max_length: int | None = None) -> int:
        """The shallowest labelled node (then the first numbered) whose label
        ``dfa`` gets wrong, at most ``max_length`` deep; -1 if there is none.
        One pass over the nodes in their order (parents first).

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> tree = Sample.from_words(ab, [(("a",), True), (("a", "b"), False)]).prefix_tree()
        >>> tree.word(tree.first_wrong(DFA.universal(ab)))
        ('a', 'b')
        >>> tree.first_wrong(DFA.universal(ab), max_length=1)
        -1
        """
        if dfa.alphabet != self.alphabet:
            raise LearningError("the DFA and the prefix tree have different alphabets")
        positive = self.positive if self.positive is not None else self.other
        depth = np.iinfo(np.int64).max if max_length is None else max_length
        return int(
            _first_wrong(
                self.parent, self.symbol, positive, self.positive is not None, self.other,
                self._other_is_total, dfa.delta, dfa.initial, dfa.accepting, depth,
            )
        )  # fmt: skip


@jit
def _depth_first(
    parent: NodeArray, symbol: npt.NDArray[Any]
) -> tuple[NodeArray, npt.NDArray[Any], NodeArray, NodeArray, NodeArray]:  # pragma: no cover
    """A tree numbered level by level, siblings in order, renumbered depth
    first (siblings in order): parent, symbol, first child and next sibling
    (0 ends a list), and each new node's old number."""
    n = parent.size
    size = np.ones(n, dtype=np.int32)
    for v in range(n - 1, 0, -1):
        size[parent[v]] += size[v]
    pre = np.empty(n, dtype=np.int32)
    slot = np.empty(n, dtype=np.int32)  # where a node's next child goes
    pre[0], slot[0] = 0, 1
    for v in range(1, n):  # parents first, siblings in order
        pre[v] = slot[parent[v]]
        slot[parent[v]] += size[v]
        slot[v] = pre[v] + 1
    new_parent = np.empty(n, dtype=np.int32)
    new_symbol = np.empty(n, dtype=symbol.dtype)
    first = np.zeros(n, dtype=np.int32)
    after = np.zeros(n, dtype=np.int32)
    order = slot  # (done with it)
    new_parent[0], new_symbol[0], order[0] = -1, 0, 0
    for v in range(1, n):
        u, p = pre[v], pre[parent[v]]
        new_parent[u], new_symbol[u], order[u] = p, symbol[v], v
        if u == p + 1:
            first[p] = u
        if u + size[v] < p + size[parent[v]]:  # a sibling follows it in the range
            after[u] = u + size[v]
    return new_parent, new_symbol, first, after, order


@jit
def _first_wrong(
    parent: NodeArray,
    symbol: npt.NDArray[Any],
    positive: npt.NDArray[Any],
    has_positive: bool,
    other: npt.NDArray[Any],
    other_is_total: bool,
    delta: npt.NDArray[np.int32],
    initial: int,
    accepting: npt.NDArray[np.bool_],
    max_depth: int,
) -> int:  # pragma: no cover - compiled
    """See :meth:`PrefixTree.first_wrong`: parents come before their
    children, so one pass in node order runs the automaton over every word."""
    n = parent.size
    states = np.empty(n, dtype=np.int32)
    depth = np.zeros(n, dtype=np.int32)
    best, best_depth = -1, 1 << 31
    for v in range(n):
        if v == 0:
            q = initial
        else:
            q = delta[states[parent[v]], symbol[v]]
            depth[v] = depth[parent[v]] + 1
        states[v] = q
        pos = positive[v] if has_positive else 0
        neg = other[v] - pos if other_is_total else other[v]
        if (
            depth[v] < best_depth
            and depth[v] <= max_depth
            and ((pos > 0 and not accepting[q]) or (neg > 0 and accepting[q]))
        ):
            best, best_depth = v, depth[v]
    return best


@jit
def _signed_counts(
    parent: NodeArray,
    positive: npt.NDArray[Any],
    has_positive: bool,
    other: npt.NDArray[Any],
    other_is_total: bool,
    count: npt.NDArray[Any],
    absent: int,
    max_negative_length: int,
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Fill ``count`` (see :meth:`PrefixTree.counts`; ``max_negative_length``
    < 0: no bound); the first node labelled both ways, and the longest
    negative word's length."""
    n = parent.size
    depth = np.zeros(n, dtype=np.int32)
    conflict, longest = -1, 0
    for v in range(n):  # parents first
        d = depth[parent[v]] + 1 if v > 0 else 0
        depth[v] = d
        pos = positive[v] if has_positive else 0
        neg = other[v] - pos if other_is_total else other[v]
        if pos > 0 and neg > 0 and conflict < 0:
            conflict = v
        if neg > 0:
            longest = max(longest, d)
            if 0 <= max_negative_length < d:
                neg = 0
        count[v] = pos if pos > 0 else (-neg if neg > 0 else absent)
    for v in range(n - 1, 0, -1):  # a node with a labelled one below is in the sample
        if count[v] != absent and count[parent[v]] == absent:
            count[parent[v]] = 0
    if count[0] == absent:
        count[0] = 0
    return conflict, longest
