"""The trace store: every labelled prefix of every episode, per reward type."""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit
from nmrl.automata import DFA, Alphabet, Symbol
from nmrl.errors import LearningError
from nmrl.learn.sample import PrefixTree, Sample, symbol_dtype

__all__ = ["Paid", "TraceStore"]

#: What was paid at one step: no reward (None), one reward type, or several.
#: What was paid at a step: nothing (None), a reward type, or several.
Paid = str | Collection[str] | None

IntArray = npt.NDArray[np.int64]
#: The store's node and count arrays: int32 (counts become int64 if they must).
Int32Array = npt.NDArray[np.int32]

#: The most nodes a store holds (its node numbers are int32).
MAX_NODES = 2**31 - 1
# Counts are int32 until this many traces were added (a trace adds at most one
# to each node's counts); then they become int64.
_COUNT_LIMIT = 2**31 - 1


@jit
def _child(  # pragma: no cover - compiled
    first: Int32Array, after: Int32Array, symbol: npt.NDArray[Any], node: int, a: int
) -> int:
    """The child of ``node`` by symbol ``a``, or -1 (0 ends a sibling list: the
    root is nobody's child)."""
    c = first[node]
    while c != 0:
        if symbol[c] == a:
            return int(c)
        c = after[c]
    return -1


@jit
def _walk(  # pragma: no cover - compiled
    first: Int32Array, after: Int32Array, symbol: npt.NDArray[Any], word: IntArray
) -> int:
    """The node of the prefix ``word``, or -1 if it was never stored (or has a bad symbol)."""
    node = 0
    for a in word:
        node = _child(first, after, symbol, node, a)
        if node < 0:
            return -1
    return node


@jit
def _insert(
    parent: Int32Array,
    symbol: npt.NDArray[Any],
    first: Int32Array,
    after: Int32Array,
    visits: npt.NDArray[Any],
    n_nodes: int,
    word: IntArray,
    k: int,
    path: Int32Array,
) -> int:  # pragma: no cover - compiled
    """Walk ``word`` down the tree, adding nodes as needed (there is room for
    ``len(word)`` more), counting a visit at each; ``path`` gets the nodes.
    A new node goes first in its parent's list of children. Returns the new
    number of nodes, or ``-1 - t`` (and changes nothing) if ``word[t]`` is
    the first symbol outside ``0..k - 1``."""
    for t in range(word.shape[0]):
        if word[t] < 0 or word[t] >= k:
            return -1 - t
    node = 0
    for t in range(word.shape[0]):
        a = word[t]
        nxt = _child(first, after, symbol, node, a)
        if nxt < 0:
            nxt = n_nodes
            n_nodes += 1
            parent[nxt] = node
            symbol[nxt] = a
            after[nxt] = first[node]
            first[node] = nxt
        node = nxt
        visits[node] += 1
        path[t] = node
    return n_nodes


@jit
def _depths(parent: Int32Array, n: int) -> Int32Array:  # pragma: no cover - compiled
    """Each node's depth, in one pass (parents are stored before their children)."""
    depth = np.zeros(n, dtype=np.int32)
    for v in range(1, n):
        depth[v] = depth[parent[v]] + 1
    return depth


class TraceStore:
    """All labelled prefixes of all stored episodes, as one counted prefix tree.

    Each node of the tree is a word (a prefix of some stored trace) and counts
    how many stored traces passed through it and, per reward type, how many of
    those were paid at that step. A reward type's negatives at a node are the
    visits it was not paid. Looking up a word's label costs O(len(word))
    steps down lists of children.

    The tree is stored compactly, 17 bytes per node (up to 127 symbols) plus
    4 per reward type: int32 arrays of each node's parent, first child and next sibling,
    its symbol in the smallest integer type that holds the alphabet, and
    int32 counts (int64 once more than 2**31 - 1 traces were added). Nodes
    are numbered in the order they were first stored.

    The empty word has no step, so the store never knows its label (in nmrl a
    reward is never paid before the first step: answer it as negative).

    Parameters
    ----------
    alphabet : Alphabet
        The symbols of the traces.
    rewards : iterable of str, optional
        Reward types known from the start. Types first seen in :meth:`add`
        are added then (their earlier traces count as negatives).
    max_negatives : int, optional
        Keep at most this many negative traces (traces in which no reward was
        paid), dropping the oldest first.
    max_positives : int, optional
        Keep at most this many positive traces (traces in which some reward
        was paid), dropping the oldest first (None: keep them all). With both
        bounds the learners read a sample of bounded size however long the
        agent runs; the tree's arrays still hold every prefix ever stored
        (a dropped trace's prefixes are counted zero and left out of samples).
    max_length : int, optional
        Store only the first ``max_length`` steps of each trace. May be changed
        later; it applies to traces added from then on.
    drop_no_effect : bool
        If true, steps that :meth:`add` is told had no effect are removed
        from the trace (and their labels with them) before it is stored.

    Examples
    --------
    >>> ab = Alphabet.events(["a1", "a2"])
    >>> store = TraceStore(ab)
    >>> store.add(("a1", "a1", "a2"), [None, "twice", None])
    >>> store.membership(("a1", "a1"), "twice"), store.membership(("a1",), "twice")
    (True, False)
    >>> store.membership(("a2",), "twice") is None
    True
    >>> store.sample("twice")
    <Sample over Alphabet.events(['a1', 'a2']): 3 labelled words, 4 nodes>
    """

    def __init__(
        self,
        alphabet: Alphabet,
        rewards: Iterable[str] = (),
        *,
        max_negatives: int | None = None,
        max_positives: int | None = None,
        max_length: int | None = None,
        drop_no_effect: bool = False,
    ) -> None:
        _check_bound("max_negatives", max_negatives, 0, "negative")
        _check_bound("max_positives", max_positives, 0, "positive")
        self._alphabet = alphabet
        self._k = len(alphabet)
        self._max_negatives = max_negatives
        self._max_positives = max_positives
        self.max_length = max_length
        self.drop_no_effect = drop_no_effect
        # The tree as arrays with room to grow: node 0 is the empty word. Node
        # 0 is nobody's child, so 0 in ``_first`` and ``_after`` means none.
        self._n = 1
        capacity = 64
        self._parent = np.zeros(capacity, dtype=np.int32)
        self._parent[0] = -1
        self._symbol = np.zeros(capacity, dtype=symbol_dtype(self._k))
        self._first = np.zeros(capacity, dtype=np.int32)
        self._after = np.zeros(capacity, dtype=np.int32)
        self._count_dtype: type[np.signedinteger[Any]] = np.int32
        self._visits: npt.NDArray[Any] = np.zeros(capacity, dtype=np.int32)
        self._paid: dict[str, npt.NDArray[Any]] = {}
        # The paths of the negative traces, oldest first: kept only with a
        # bound on them, to take the oldest out again.
        self._negative_traces: deque[Int32Array] = deque()
        # With a bound on them, the positive traces' paths and, per reward
        # type paid, the nodes it was paid at.
        self._positive_traces: deque[tuple[Int32Array, dict[str, Int32Array]]] = deque()
        self._n_traces = 0
        self._added = 0
        self._n_positive_traces = 0
        self._shortest_positive: int | None = None
        self._first_paid: int | None = None
        for reward in rewards:
            self._reward_counts(reward)

    # -- adding --------------------------------------------------------------

    @property
    def max_negatives(self) -> int | None:
        """The bound on stored negative traces (None: no bound)."""
        return self._max_negatives

    @max_negatives.setter
    def max_negatives(self, value: int | None) -> None:
        unrecorded = self._n_traces - self._n_positive_traces - len(self._negative_traces)
        _check_bound("max_negatives", value, unrecorded, "negative")
        self._max_negatives = value

    @property
    def max_positives(self) -> int | None:
        """The bound on stored positive traces (None: no bound)."""
        return self._max_positives

    @max_positives.setter
    def max_positives(self, value: int | None) -> None:
        unrecorded = self._n_positive_traces - len(self._positive_traces)
        _check_bound("max_positives", value, unrecorded, "positive")
        self._max_positives = value

    def _reward_counts(self, reward: str) -> npt.NDArray[Any]:
        counts = self._paid.get(reward)
        if counts is None:
            _check_reward(reward)
            counts = self._paid[reward] = np.zeros(self._parent.shape[0], dtype=self._count_dtype)
        return counts

    def _reserve(self, extra: int) -> None:
        """Room for ``extra`` more nodes.

        The arrays grow one at a time, each freed before the next is copied,
        so growing needs the memory of one more array, not of the whole tree.
        """
        capacity = self._parent.shape[0]
        if self._n + extra <= capacity:
            return
        if self._n + extra > MAX_NODES:
            raise LearningError(
                f"the trace store holds at most {MAX_NODES:,} prefixes; "
                f"bound it (max_negatives, max_length)"
            )
        new = min(max(2 * capacity, self._n + extra), MAX_NODES)
        n = self._n

        def grown(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
            out = np.zeros(new, dtype=array.dtype)  # untouched pages take no memory
            out[:n] = array[:n]
            return out

        self._parent = grown(self._parent)
        self._symbol = grown(self._symbol)
        self._first = grown(self._first)
        self._after = grown(self._after)
        self._visits = grown(self._visits)
        for reward in self._paid:
            self._paid[reward] = grown(self._paid[reward])

    def _widen_counts(self) -> None:
        """Make the counts int64, before they could pass int32's range."""
        self._count_dtype = np.int64
        self._visits = self._visits.astype(np.int64)
        for reward in self._paid:
            self._paid[reward] = self._paid[reward].astype(np.int64)

    def add(
        self,
        trace: Sequence[Symbol | Iterable[str]],
        paid: Sequence[Paid],
        *,
        effective: Sequence[bool] | None = None,
    ) -> None:
        """Store one episode's trace and what was paid at each of its steps.

        Parameters
        ----------
        trace : sequence of symbols
            The labels emitted at steps 1..n.
        paid : sequence
            ``paid[t]`` is what was paid after ``trace[: t + 1]``: None, a
            reward type, or a collection of reward types.
        effective : sequence of bool, optional
            Whether each step had an effect; with ``drop_no_effect`` the
            steps without one are not stored.

        Raises
        ------
        LearningError
            If the lengths differ.
        """
        if len(paid) != len(trace):
            raise LearningError(f"{len(trace)} steps but {len(paid)} entries of what was paid")
        indices = self._alphabet.encode(trace).tolist()
        paid = list(paid)
        if effective is not None:
            if len(effective) != len(trace):
                raise LearningError(f"{len(trace)} steps but {len(effective)} effect flags")
            if self.drop_no_effect:
                kept = [t for t, e in enumerate(effective) if e]
                indices = [indices[t] for t in kept]
                paid = [paid[t] for t in kept]
        if self.max_length is not None:
            indices = indices[: self.max_length]
            paid = paid[: self.max_length]
        self._store(indices, paid)

    def add_indices(self, indices: Sequence[int], paid: Sequence[Paid]) -> None:
        """Like :meth:`add`, for a trace given as symbol indices (no effect flags)."""
        if len(paid) != len(indices):
            raise LearningError(f"{len(indices)} steps but {len(paid)} entries of what was paid")
        cut = len(indices) if self.max_length is None else self.max_length
        self._store(indices[:cut], paid[:cut])

    def _store(self, indices: Sequence[int], paid: Sequence[Paid]) -> None:
        word = np.asarray(indices, dtype=np.int64)
        if word.ndim != 1:
            raise LearningError("a trace's symbol indices are a flat sequence of integers")
        # The steps paid, by reward type in order of first payment (ties sorted).
        steps_paid: dict[str, list[int]] = {}
        for step, entry in enumerate(paid):
            if entry is None:
                continue
            if isinstance(entry, str):
                steps_paid.setdefault(entry, []).append(step)
            else:
                for reward in sorted(_as_set(entry)):
                    steps_paid.setdefault(reward, []).append(step)
        for reward in steps_paid:
            if reward not in self._paid:
                _check_reward(reward)
        self._reserve(word.shape[0])
        if self._added >= _COUNT_LIMIT and self._count_dtype is not np.int64:
            self._widen_counts()
        path = np.empty(word.shape[0], dtype=np.int32)
        n = _insert(
            self._parent, self._symbol, self._first, self._after, self._visits, self._n,
            word, self._k, path,
        )  # fmt: skip
        if n < 0:
            raise LearningError(f"symbol index {word[-1 - n]} is not in 0..{self._k - 1}")
        self._n = n
        self._added += 1
        nodes = path.tolist()
        for reward, steps in steps_paid.items():
            counts = self._reward_counts(reward)
            for step in steps:  # a few steps: scalar adds beat a fancy index here
                counts[nodes[step]] += 1
        positive = bool(steps_paid)
        if positive:
            first = 1 + min(steps[0] for steps in steps_paid.values())
            if self._first_paid is None or first < self._first_paid:
                self._first_paid = first
        self._n_traces += 1
        if positive:
            self._n_positive_traces += 1
            if self._shortest_positive is None or len(path) < self._shortest_positive:
                self._shortest_positive = len(path)
            if self._max_positives is not None:
                paid_at = {r: path[steps] for r, steps in steps_paid.items()}
                self._positive_traces.append((path, paid_at))
                while len(self._positive_traces) > self._max_positives:
                    old, old_paid = self._positive_traces.popleft()
                    np.subtract.at(self._visits, old, 1)
                    for reward, at in old_paid.items():
                        np.subtract.at(self._paid[reward], at, 1)
                    self._n_traces -= 1
                    self._n_positive_traces -= 1
        elif self._max_negatives is not None:
            self._negative_traces.append(path)
            while len(self._negative_traces) > self._max_negatives:
                np.subtract.at(self._visits, self._negative_traces.popleft(), 1)
                self._n_traces -= 1

    # -- reading -------------------------------------------------------------

    @property
    def alphabet(self) -> Alphabet:
        """The symbols of the traces."""
        return self._alphabet

    @property
    def rewards(self) -> tuple[str, ...]:
        """The reward types seen or declared, in order of first appearance (ties sorted)."""
        return tuple(self._paid)

    @property
    def n_traces(self) -> int:
        """The number of traces stored (after FIFO removal)."""
        return self._n_traces

    @property
    def n_positive_traces(self) -> int:
        """The number of stored traces in which some reward was paid (after FIFO removal)."""
        return self._n_positive_traces

    @property
    def shortest_positive(self) -> int | None:
        """The length of the shortest trace stored in which a reward was paid
        (removed ones included)."""
        return self._shortest_positive

    @property
    def shortest_positive_prefix(self) -> int | None:
        """The earliest step at which any stored trace was paid a reward (removed
        ones included)."""
        return self._first_paid

    @property
    def n_nodes(self) -> int:
        """The number of distinct prefixes ever stored (the tree's size)."""
        return self._n

    @property
    def nbytes(self) -> int:
        """The memory the store's arrays take (what is reserved, resident or not)."""
        arrays = (self._parent, self._symbol, self._first, self._after, self._visits)
        paths = sum(path.nbytes for path in self._negative_traces) + sum(
            path.nbytes + sum(at.nbytes for at in nodes.values())
            for path, nodes in self._positive_traces
        )
        return sum(a.nbytes for a in arrays) + sum(c.nbytes for c in self._paid.values()) + paths

    def _find(self, indices: Iterable[int]) -> int:
        word = np.fromiter(indices, dtype=np.int64)
        return int(_walk(self._first, self._after, self._symbol, word)) if word.size else 0

    def _children_of(self, node: int) -> set[int]:
        """The symbols of ``node``'s children."""
        out, c = set(), int(self._first[node])
        while c:
            out.add(int(self._symbol[c]))
            c = int(self._after[c])
        return out

    def tree(self) -> tuple[Int32Array, npt.NDArray[Any], Int32Array, Int32Array]:
        """The tree's arrays, for compiled readers: ``parent``, ``symbol``,
        ``first`` (child) and ``after`` (next sibling), each with room beyond
        :attr:`n_nodes`. They are the store's own: read them, never write."""
        return self._parent, self._symbol, self._first, self._after

    def unseen_deviation(
        self, indices: Sequence[int], allowed: Collection[int] | None = None
    ) -> tuple[int, ...] | None:
        """The shortest word ``indices[:t] + (b,)``, with ``b != indices[t]``, that
        no stored trace starts with (None if there is none).

        Symbols are tried in index order; ``allowed`` restricts ``b``. Words
        longer than ``max_length`` are never stored, so they are not offered.

        Examples
        --------
        >>> store = TraceStore(Alphabet.events("ab"))
        >>> store.add("aa", [None, None]); store.add("b", [None])
        >>> store.unseen_deviation([0, 0])  # "a", "b" and "aa" seen: "ab" is not
        (0, 1)
        """
        k = self._k
        limit = len(indices) if self.max_length is None else min(len(indices), self.max_length)
        node = 0
        for t in range(limit):
            seen = self._children_of(node)
            for b in range(k):
                if b != indices[t] and b not in seen and (allowed is None or b in allowed):
                    return (*(int(a) for a in indices[:t]), b)
            node = int(_child(self._first, self._after, self._symbol, node, int(indices[t])))
            if node < 0:
                return None  # the word itself leaves the store here
        return None

    def counts(self, word: Iterable[Symbol | Iterable[str]], reward: str) -> tuple[int, int]:
        """How often ``word`` was stored paid and unpaid for ``reward``.

        Examples
        --------
        >>> store = TraceStore(Alphabet.events("ab"))
        >>> store.add("ab", [None, "r"]); store.add("ab", [None, None])
        >>> store.counts("ab", "r"), store.counts("b", "r")
        ((1, 1), (0, 0))
        """
        return self.counts_indices(self._alphabet.encode(word).tolist(), reward)

    def counts_indices(self, indices: Sequence[int], reward: str) -> tuple[int, int]:
        """Like :meth:`counts`, for a word given as symbol indices."""
        node = self._find(indices)
        if node <= 0:
            return 0, 0
        paid = self._paid.get(reward)
        pos = int(paid[node]) if paid is not None else 0
        return pos, int(self._visits[node]) - pos

    def membership(self, word: Iterable[Symbol | Iterable[str]], reward: str) -> bool | None:
        """Whether ``reward`` is paid after ``word``: True, False, or None if unknown.

        Raises
        ------
        LearningError
            If the stored traces label the word both ways.
        """
        return self.membership_indices(self._alphabet.encode(word).tolist(), reward)

    def membership_indices(self, indices: Sequence[int], reward: str) -> bool | None:
        """Like :meth:`label`, for a word given as symbol indices."""
        pos, neg = self.counts_indices(indices, reward)
        if pos and neg:
            raise LearningError(
                f"the stored traces label {self._alphabet.decode(indices)!r} both ways for "
                f"reward {reward!r} ({pos} paid, {neg} not): the reward is not a function "
                f"of the label sequence"
            )
        return True if pos else False if neg else None

    def inconsistency(
        self, dfa: DFA, reward: str, *, max_length: int | None = None
    ) -> tuple[int, ...] | None:
        """A shortest stored word that ``dfa`` labels otherwise than the traces
        do for ``reward`` (as symbol indices), or None if it fits them all.

        One pass over the stored prefixes, without building a :class:`Sample`;
        with ``max_length``, over those at most that long.

        Examples
        --------
        >>> store = TraceStore(Alphabet.events("ab"))
        >>> store.add("ab", [None, "r"]); store.add("bb", [None, None])
        >>> store.inconsistency(DFA.universal(store.alphabet), "r")  # "a" was not paid
        (0,)
        >>> delta = [[1, 2], [2, 3], [2, 2], [2, 2]]
        >>> just_ab = DFA(alphabet=store.alphabet, delta=delta, accepting=[3])
        >>> store.inconsistency(just_ab, "r") is None
        True
        """
        if dfa.alphabet != self._alphabet:
            raise LearningError("the DFA and the trace store have different alphabets")
        node = self.prefix_tree(reward).first_wrong(dfa, max_length)
        if node < 0:
            return None
        word = []
        while node > 0:
            word.append(int(self._symbol[node]))
            node = int(self._parent[node])
        return tuple(reversed(word))

    def sample(
        self,
        reward: str,
        *,
        max_negative_length: int | None = None,
        max_length: int | None = None,
    ) -> Sample:
        """The weighted sample of every stored prefix, labelled for ``reward``.

        Parameters
        ----------
        reward : str
            The reward type.
        max_negative_length : int, optional
            Leave out negative labels of prefixes longer than this.
        max_length : int, optional
            Leave out every prefix longer than this.
        """
        n = self._n
        visits = self._visits[:n]
        paid = self._paid.get(reward)
        keep = visits > 0
        if max_length is not None:
            keep &= _depths(self._parent, n) <= max_length
        parent, symbol = self._parent[:n], self._symbol[:n]
        counts = paid[:n] if paid is not None else None
        sample = Sample._of_counts(self._alphabet, parent, symbol, visits, counts, keep)
        if max_negative_length is not None:
            sample = sample.restricted(max_negative_length=max_negative_length)
        return sample

    def prefix_tree(self, reward: str) -> PrefixTree:
        """The store's tree labelled for ``reward``, as the merging kernels
        read it: the store's own arrays, not copied (a :meth:`sample` holds
        about 20 bytes a prefix more). Valid until the next :meth:`add`.

        Examples
        --------
        >>> store = TraceStore(Alphabet.events("ab"))
        >>> store.add(("a", "b"), [None, "r"])
        >>> store.prefix_tree("r").counts()[0].tolist()  # 0: the root, unlabelled
        [0, -1, 1]
        """
        n = self._n
        paid = self._paid.get(reward)
        return PrefixTree(
            self._alphabet, self._parent[:n], self._symbol[:n], self._first[:n], self._after[:n],
            paid[:n] if paid is not None else None, self._visits[:n], other_is_total=True,
        )  # fmt: skip

    def __repr__(self) -> str:
        return (
            f"<TraceStore over {self._alphabet!r}: {self._n_traces} traces, "
            f"{self.n_nodes} prefixes, rewards {list(self._paid)}>"
        )


def _check_bound(name: str, value: int | None, unrecorded: int, kind: str) -> None:
    """Refuse a bad bound on stored traces, or one that could not be kept: the
    store holds ``unrecorded`` traces of that kind whose paths it did not keep."""
    if value is None:
        return
    if value < 0:
        raise LearningError(f"{name} must be >= 0, not {value}")
    if unrecorded:
        raise LearningError(
            f"this store was made without {name} and holds {unrecorded} {kind} "
            f"traces it cannot take out again: give {name} when making it"
        )


def _check_reward(reward: object) -> None:
    if not isinstance(reward, str) or not reward:
        raise LearningError(f"a reward type is a non-empty string, not {reward!r}")


def _as_set(paid: Paid) -> frozenset[str]:
    if isinstance(paid, frozenset):
        return paid
    if paid is None:
        return frozenset()
    if isinstance(paid, str):
        return frozenset((paid,))
    return frozenset(paid)
