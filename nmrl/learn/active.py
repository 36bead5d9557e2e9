"""Driven active learners: the learner hands out queries, the caller answers them.

A learner never calls its teacher. It says what it needs next
(:meth:`ActiveLearner.next_query`, or all outstanding queries at once with
:meth:`ActiveLearner.pending`) and takes answers whenever, and in whatever
order, they come (:meth:`ActiveLearner.answer`). The same learner therefore
runs against a perfect DFA teacher in a test and inside a reinforcement
learning loop, where a membership query is answered once the agent has managed
to act the word out in its environment.

The learning algorithms are written as generators that yield the batch of
words whose labels they need next, or a conjecture; the driver here resumes a
generator only once every word of its batch is known, so the result does not
depend on the order in which answers arrive.
"""

from __future__ import annotations

from collections.abc import Generator, Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np
import numpy.typing as npt

from nmrl.automata import DFA, Alphabet, Symbol, Word
from nmrl.errors import LearningError
from nmrl.learn.trace_store import TraceStore

__all__ = [
    "ActiveLearner",
    "EquivalenceQuery",
    "LearnerStats",
    "MembershipQuery",
    "Query",
]

#: A word as symbol indices, the learners' internal form.
IWord = tuple[int, ...]


class MembershipQuery(NamedTuple):
    """Is ``word`` in the target language? Answer with a bool.

    Examples
    --------
    >>> MembershipQuery(("a", "b")).word
    ('a', 'b')
    """

    word: Word


class EquivalenceQuery(NamedTuple):
    """Is ``hypothesis`` the target? Answer with a counterexample word, or None.

    A counterexample is a word on which the hypothesis and the target differ.
    """

    hypothesis: DFA


Query = MembershipQuery | EquivalenceQuery


@dataclass
class LearnerStats:
    """What a learner has asked so far.

    Attributes
    ----------
    membership_queries : int
        Membership queries answered by the caller.
    symbols : int
        The total length of those queries' words.
    equivalence_queries : int
        Equivalence queries answered.
    words_used : int
        Distinct words whose label the algorithm used (the textbook count of
        membership queries): those asked, those found in the trace store and
        the counterexamples.
    from_store : int
        Of ``words_used``, how many the trace store answered.
    """

    membership_queries: int = 0
    symbols: int = 0
    equivalence_queries: int = 0
    words_used: int = 0
    from_store: int = 0

    def to_dict(self) -> dict[str, int]:
        """The statistics as a plain dict."""
        return asdict(self)


class _Conjecture:
    __slots__ = ("dfa", "query")

    def __init__(self, dfa: DFA) -> None:
        self.dfa = dfa
        self.query = EquivalenceQuery(dfa)


#: What an algorithm generator yields: words it needs, or a conjecture.
Step = tuple[IWord, ...] | _Conjecture
Algorithm = Generator[Step, IWord | None, None]


class ActiveLearner:
    """The driven interface shared by :class:`~nmrl.learn.LStar` and :class:`~nmrl.learn.KV`.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols of the target language.
    store : TraceStore, optional
        Answers found here are used without asking; the learner looks a word
        up each time before it hands it out, so traces added to the store while
        a query is outstanding answer it too.
    reward : str, optional
        The reward type whose language is learned; needed with ``store``.
    """

    def __init__(
        self,
        alphabet: Alphabet,
        *,
        store: TraceStore | None = None,
        reward: str | None = None,
    ) -> None:
        if store is not None:
            if reward is None:
                raise LearningError("a learner given a trace store needs the reward type too")
            if store.alphabet != alphabet:
                raise LearningError("the trace store's alphabet is not the learner's")
        self._alphabet = alphabet
        self._k = len(alphabet)
        self._store = store
        self._reward = reward
        self._cache: dict[IWord, bool] = {}
        self.stats = LearnerStats()
        self._algorithm: Algorithm = self._run()
        self._step: Step | None = None
        self._missing: list[IWord] = []
        self._cursor = 0
        self._handed: tuple[MembershipQuery | None, IWord] = (None, ())
        self._reply: IWord | None = None
        self._done = False
        self._hypothesis = DFA.empty(alphabet)
        self._identity = np.arange(self._k)

    # -- what subclasses write -----------------------------------------------

    def _run(self) -> Algorithm:
        raise NotImplementedError

    def _membership(self, word: IWord) -> bool:
        """The label of a word the algorithm has had answered (its cache)."""
        return self._cache[word]

    def _minimal(self, delta: npt.NDArray[np.int64], accepting: npt.NDArray[np.bool_]) -> DFA:
        """The minimal canonical DFA of a hypothesis table (initial state 0).

        Symbol classes are skipped: a learner's table rarely has two symbols
        with equal columns, and minimising over all columns gives the same DFA.
        """
        return DFA._from_classes(self._alphabet, delta, accepting, self._identity)

    def _conjecture(self, dfa: DFA) -> _Conjecture:
        self._hypothesis = dfa
        return _Conjecture(dfa)

    def _rivest_schapire(
        self, word: IWord, access_after: Sequence[IWord]
    ) -> Generator[Step, IWord | None, int]:
        """Binary search for where a counterexample goes wrong (Rivest & Schapire 1993).

        ``access_after[i]`` is the access word of the hypothesis state reached
        after ``word[:i]``. With alpha(i) the label of
        ``access_after[i] + word[i:]``, alpha(0) is the word's label and
        alpha(len(word)) the hypothesis's, so they differ; the search returns
        an ``i`` with alpha(i - 1) != alpha(i) in about log2(len(word))
        queries. Then ``access_after[i - 1] + word[i - 1]`` and
        ``access_after[i]`` reach one hypothesis state but differ on the
        suffix ``word[i:]``.
        """
        label = self._cache[word]
        lo, hi = 0, len(word)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            query = access_after[mid] + word[mid:]
            yield (query,)
            if self._cache[query] == label:
                lo = mid
            else:
                hi = mid
        return hi

    def _is_counterexample(self, word: IWord, hypothesis: DFA) -> bool:
        return hypothesis.accepts_indices(word) != self._cache[word]

    def _learn_counterexample(self, word: IWord, hypothesis: DFA) -> None:
        label = not hypothesis.accepts_indices(word)
        known = self._cache.get(word)
        if known is not None and known != label:
            raise LearningError(
                f"{self._alphabet.decode(word)!r} is no counterexample: the hypothesis "
                f"already labels it as it was answered before"
            )
        if known is None:
            self._cache[word] = label
            self.stats.words_used += 1

    # -- the driver ----------------------------------------------------------

    def _known(self, word: IWord) -> bool:
        if word in self._cache:
            return True
        if self._store is not None:
            assert self._reward is not None
            label = self._store.membership_indices(word, self._reward)
            if label is not None:
                self._cache[word] = label
                self.stats.words_used += 1
                self.stats.from_store += 1
                return True
        return False

    def _advance(self) -> None:
        while not self._done:
            if self._step is None:
                try:
                    self._step = self._algorithm.send(self._reply)
                except StopIteration:
                    self._done = True
                    return
                self._reply = None
                if isinstance(self._step, _Conjecture):
                    return
                # Longest first: one answer that labels its prefixes too (an
                # episode, a prefix-answering teacher) then settles the rest.
                cache = self._cache
                needed = {w for w in self._step if w not in cache}
                self._missing = sorted(needed, key=lambda w: (-len(w), w))
                self._cursor = 0
            if isinstance(self._step, _Conjecture):
                return
            missing = self._missing
            while self._cursor < len(missing) and self._known(missing[self._cursor]):
                self._cursor += 1
            if self._cursor < len(missing):
                return
            self._step = None

    @property
    def alphabet(self) -> Alphabet:
        """The symbols of the target language."""
        return self._alphabet

    @property
    def done(self) -> bool:
        """Whether the last conjecture was confirmed: :meth:`hypothesis` is final."""
        self._advance()
        return self._done

    def next_query(self) -> Query | None:
        """The next query to answer, or None once learning is finished.

        Asking again without answering returns the same query.
        """
        # The common case first: the current batch still has a word open.
        if self._store is None and self._step is not None:
            missing, cursor, cache = self._missing, self._cursor, self._cache
            while cursor < len(missing) and missing[cursor] in cache:
                cursor += 1
            self._cursor = cursor
            if cursor < len(missing):
                word = missing[cursor]
                handed = self._handed
                if handed[1] is word and handed[0] is not None:
                    return handed[0]
                query = MembershipQuery(self._alphabet.decode(word))
                self._handed = (query, word)
                return query
        self._advance()
        if self._done:
            return None
        if isinstance(self._step, _Conjecture):
            return self._step.query
        word = self._missing[self._cursor]
        handed = self._handed
        if handed[1] is word and handed[0] is not None:
            return handed[0]
        query = MembershipQuery(self._alphabet.decode(word))
        self._handed = (query, word)
        return query

    def pending(self) -> tuple[Query, ...]:
        """Every query the learner waits for now; they may be answered in any order."""
        self._advance()
        if self._done:
            return ()
        if isinstance(self._step, _Conjecture):
            return (self._step.query,)
        return tuple(
            MembershipQuery(self._alphabet.decode(w))
            for w in self._missing[self._cursor :]
            if not self._known(w)
        )

    def answer(self, query: Query, value: bool | Sequence[Symbol | Iterable[str]] | None) -> None:
        """Take the answer to a query.

        Parameters
        ----------
        query : MembershipQuery or EquivalenceQuery
            The query answered. Membership answers are taken for any word,
            asked or not; an equivalence answer only for the current conjecture.
        value : bool, or a word, or None
            For a membership query, whether the word is in the language. For
            an equivalence query, a counterexample word, or None if the
            hypothesis is correct.

        Raises
        ------
        LearningError
            If the answer contradicts an earlier one, answers an equivalence
            query that is not outstanding, or is of the wrong type.
        """
        if isinstance(query, MembershipQuery):
            if value is not True and value is not False and not isinstance(value, np.bool_):
                raise LearningError(f"a membership answer is a bool, not {value!r}")
            handed, word = self._handed
            if query is not handed:
                word = tuple(self._alphabet.encode(query.word).tolist())
            known = self._cache.get(word)
            if known is not None:
                if known != bool(value):
                    raise LearningError(
                        f"{query.word!r} was answered {known} before and {bool(value)} now"
                    )
                return
            self._cache[word] = bool(value)
            self.stats.membership_queries += 1
            self.stats.symbols += len(word)
            self.stats.words_used += 1
            return
        if isinstance(query, EquivalenceQuery):
            self._advance()
            step = self._step
            if not isinstance(step, _Conjecture) or query.hypothesis is not step.dfa:
                raise LearningError("this equivalence query is not the one outstanding")
            self.stats.equivalence_queries += 1
            if value is None:
                self._reply = None
            else:
                if isinstance(value, (bool, np.bool_)):
                    raise LearningError("an equivalence answer is a counterexample word or None")
                word = tuple(self._alphabet.encode(value).tolist())
                self._learn_counterexample(word, step.dfa)
                self._reply = word
            self._step = None
            if value is None:
                # Resuming with None ends the algorithm.
                self._advance()
            return
        raise LearningError(f"not a query: {query!r}")

    def hypothesis(self) -> DFA:
        """The latest conjecture (minimal, canonical); before the first, the empty language."""
        return self._hypothesis

    def __repr__(self) -> str:
        return f"<{type(self).__name__} over {self._alphabet!r}: {self.stats}>"
