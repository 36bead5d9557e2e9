"""The trace store: every labelled prefix of every episode, per reward type."""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Iterable, Sequence

import numpy as np

from nmrl.automata import Alphabet, Symbol
from nmrl.errors import LearningError
from nmrl.learn.sample import Sample

__all__ = ["Labels", "TraceStore"]

#: What was paid at one step: no reward (None), one reward type, or several.
Labels = str | Collection[str] | None


class TraceStore:
    """All labelled prefixes of all stored episodes, as one counted prefix tree.

    Each node of the tree is a word (a prefix of some stored trace) and counts
    how many stored traces passed through it and, per reward type, how many of
    those were paid at that step. A reward type's negatives at a node are the
    visits it was not paid. Looking up a word's label costs O(len(word)).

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
        paid), dropping the oldest first. Positive traces are always kept.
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
    >>> store.label(("a1", "a1"), "twice"), store.label(("a1",), "twice")
    (True, False)
    >>> store.label(("a2",), "twice") is None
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
        max_length: int | None = None,
        drop_no_effect: bool = False,
    ) -> None:
        if max_negatives is not None and max_negatives < 0:
            raise LearningError(f"max_negatives must be >= 0, not {max_negatives}")
        self._alphabet = alphabet
        self._k = len(alphabet)
        self.max_negatives = max_negatives
        self.max_length = max_length
        self.drop_no_effect = drop_no_effect
        self._child: dict[int, int] = {}
        self._parent: list[int] = [-1]
        self._depth: list[int] = [0]
        self._symbol: list[int] = [0]
        self._visits: list[int] = [0]
        self._paid: dict[str, list[int]] = {}
        self._negative_traces: deque[list[int]] = deque()
        self._n_traces = 0
        self._n_positive_traces = 0
        self._shortest_positive: int | None = None
        self._first_paid: int | None = None
        for reward in rewards:
            self._reward_counts(reward)

    # -- adding --------------------------------------------------------------

    def _reward_counts(self, reward: str) -> list[int]:
        counts = self._paid.get(reward)
        if counts is None:
            if not isinstance(reward, str) or not reward:
                raise LearningError(f"a reward type is a non-empty string, not {reward!r}")
            counts = self._paid[reward] = [0] * len(self._parent)
        return counts

    def add(
        self,
        trace: Sequence[Symbol | Iterable[str]],
        labels: Sequence[Labels],
        *,
        effective: Sequence[bool] | None = None,
    ) -> None:
        """Store one episode's trace and what was paid at each of its steps.

        Parameters
        ----------
        trace : sequence of symbols
            The labels emitted at steps 1..n.
        labels : sequence
            ``labels[t]`` is what was paid after ``trace[: t + 1]``: None, a
            reward type, or a collection of reward types.
        effective : sequence of bool, optional
            Whether each step had an effect; with ``drop_no_effect`` the
            steps without one are not stored.

        Raises
        ------
        LearningError
            If the lengths differ.
        """
        if len(labels) != len(trace):
            raise LearningError(f"{len(trace)} steps but {len(labels)} labels")
        indices = self._alphabet.encode(trace).tolist()
        paid = [_as_set(x) for x in labels]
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

    def add_indices(self, indices: Sequence[int], labels: Sequence[Labels]) -> None:
        """Like :meth:`add`, for a trace given as symbol indices (no effect flags)."""
        if len(labels) != len(indices):
            raise LearningError(f"{len(indices)} steps but {len(labels)} labels")
        cut = len(indices) if self.max_length is None else self.max_length
        self._store([int(a) for a in indices[:cut]], [_as_set(x) for x in labels[:cut]])

    def _store(self, indices: list[int], paid: list[frozenset[str]]) -> None:
        k = self._k
        child, parent, symbol, visits = self._child, self._parent, self._symbol, self._visits
        depth = self._depth
        path = []
        node = 0
        for a in indices:
            if not 0 <= a < k:
                raise LearningError(f"symbol index {a} is not in 0..{k - 1}")
            key = node * k + a
            nxt = child.get(key)
            if nxt is None:
                nxt = child[key] = len(parent)
                parent.append(node)
                symbol.append(a)
                depth.append(depth[node] + 1)
                visits.append(0)
                for counts in self._paid.values():
                    counts.append(0)
            node = nxt
            visits[node] += 1
            path.append(node)
        positive = False
        for step, (node, rewards) in enumerate(zip(path, paid, strict=True), start=1):
            for reward in sorted(rewards):
                self._reward_counts(reward)[node] += 1
                positive = True
            if rewards and (self._first_paid is None or step < self._first_paid):
                self._first_paid = step
        self._n_traces += 1
        if positive:
            self._n_positive_traces += 1
            if self._shortest_positive is None or len(path) < self._shortest_positive:
                self._shortest_positive = len(path)
        else:
            self._negative_traces.append(path)
            if self.max_negatives is not None:
                while len(self._negative_traces) > self.max_negatives:
                    for old in self._negative_traces.popleft():
                        visits[old] -= 1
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
        """The number of traces stored (after FIFO removal of negatives)."""
        return self._n_traces

    @property
    def n_positive_traces(self) -> int:
        """The number of stored traces in which some reward was paid."""
        return self._n_positive_traces

    @property
    def shortest_positive(self) -> int | None:
        """The length of the shortest stored trace in which a reward was paid."""
        return self._shortest_positive

    @property
    def shortest_positive_prefix(self) -> int | None:
        """The earliest step at which any stored trace was paid a reward."""
        return self._first_paid

    @property
    def n_nodes(self) -> int:
        """The number of distinct prefixes ever stored (the tree's size)."""
        return len(self._parent)

    def _find(self, indices: Iterable[int]) -> int:
        node = 0
        k, child = self._k, self._child
        for a in indices:
            nxt = child.get(node * k + int(a))
            if nxt is None:
                return -1
            node = nxt
        return node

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
        k, child = self._k, self._child
        limit = len(indices) if self.max_length is None else min(len(indices), self.max_length)
        node = 0
        for t in range(limit):
            for b in range(k):
                if b != indices[t] and (allowed is None or b in allowed):
                    if child.get(node * k + b) is None:
                        return (*(int(a) for a in indices[:t]), b)
            nxt = child.get(node * k + int(indices[t]))
            if nxt is None:
                return None  # the word itself leaves the store here
            node = nxt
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
        pos = paid[node] if paid is not None else 0
        return pos, self._visits[node] - pos

    def label(self, word: Iterable[Symbol | Iterable[str]], reward: str) -> bool | None:
        """Whether ``reward`` is paid after ``word``: True, False, or None if unknown.

        Raises
        ------
        LearningError
            If the stored traces label the word both ways.
        """
        return self.label_indices(self._alphabet.encode(word).tolist(), reward)

    def label_indices(self, indices: Sequence[int], reward: str) -> bool | None:
        """Like :meth:`label`, for a word given as symbol indices."""
        pos, neg = self.counts_indices(indices, reward)
        if pos and neg:
            raise LearningError(
                f"the stored traces label {self._alphabet.decode(indices)!r} both ways for "
                f"reward {reward!r} ({pos} paid, {neg} not): the reward is not a function "
                f"of the label sequence"
            )
        return True if pos else False if neg else None

    def sample(self, reward: str, *, max_negative_length: int | None = None) -> Sample:
        """The weighted sample of every stored prefix, labelled for ``reward``.

        Parameters
        ----------
        reward : str
            The reward type.
        max_negative_length : int, optional
            Leave out negative labels of prefixes longer than this.
        """
        visits = np.asarray(self._visits, dtype=np.int64)
        paid = self._paid.get(reward)
        positive = np.asarray(paid, dtype=np.int64) if paid is not None else np.zeros_like(visits)
        negative = visits - positive
        sample = Sample(self._alphabet, self._parent, self._symbol, positive, negative, self._depth)
        if max_negative_length is not None:
            sample = sample.restricted(max_negative_length=max_negative_length)
        return sample

    def __repr__(self) -> str:
        return (
            f"<TraceStore over {self._alphabet!r}: {self._n_traces} traces, "
            f"{self.n_nodes} prefixes, rewards {list(self._paid)}>"
        )


def _as_set(labels: Labels) -> frozenset[str]:
    if labels is None:
        return frozenset()
    if isinstance(labels, str):
        return frozenset((labels,))
    return frozenset(labels)
