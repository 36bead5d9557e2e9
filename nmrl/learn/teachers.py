"""Teachers that answer a learner's queries from a known target DFA."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from nmrl.automata import DFA, Symbol, Word
from nmrl.errors import LearningError
from nmrl.learn.active import ActiveLearner, EquivalenceQuery, MembershipQuery, Query
from nmrl.learn.trace_store import TraceStore

__all__ = ["DFATeacher", "learn"]


class DFATeacher:
    """A perfect teacher for a target DFA.

    Membership queries are answered by running the target; equivalence queries
    by the shortest counterexample, first in alphabet order among the shortest
    (:meth:`nmrl.automata.DFA.counterexample`), or None.

    Parameters
    ----------
    target : DFA
        The target language.
    store : TraceStore, optional
        If given, every membership query's word is also added to the store with
        the labels of all its prefixes, as an episode acting the word out would
        label them; a learner that consults the same store then needs no query
        for those prefixes.
    reward : str
        The reward type under which the labels are stored.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> ab = Alphabet.events("ab")
    >>> teacher = DFATeacher(DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1]))
    >>> teacher.membership(("b", "a")), teacher.equivalence(DFA.empty(ab))
    (True, ('a',))
    """

    def __init__(
        self, target: DFA, *, store: TraceStore | None = None, reward: str = "target"
    ) -> None:
        if store is not None and store.alphabet != target.alphabet:
            raise LearningError("the trace store's alphabet is not the target's")
        self.target = target
        self.store = store
        self.reward = reward
        self._delta = target.delta.tolist()
        self._accepting = target.accepting.tolist()
        # Keyed by symbol; anything else (a set of propositions given as a list) misses.
        self._symbol_index: dict[Any, int] = {s: i for i, s in enumerate(target.alphabet.symbols)}

    def membership(self, word: Iterable[Symbol | Iterable[str]]) -> bool:
        """Whether the target accepts ``word``."""
        if self.store is None:
            state, delta = self.target.initial, self._delta
            try:
                for i in map(self._symbol_index.__getitem__, word):
                    state = delta[state][i]
            except (KeyError, TypeError):
                return self.target.accepts(word)  # not plain symbols: let the DFA check them
            return bool(self._accepting[state])
        word = tuple(word)
        try:
            indices = list(map(self._symbol_index.__getitem__, word))
        except (KeyError, TypeError):
            indices = self.target.alphabet.encode(word).tolist()
        state, delta, accepting = self.target.initial, self._delta, self._accepting
        reward = self.reward
        paid: list[str | None] = []
        for i in indices:
            state = delta[state][i]
            paid.append(reward if accepting[state] else None)
        self.store.add_indices(indices, paid)
        return bool(accepting[state])

    def equivalence(self, hypothesis: DFA) -> Word | None:
        """A shortest word the hypothesis gets wrong, or None if it is the target."""
        return hypothesis.counterexample(self.target)

    def answer(self, query: Query) -> bool | Word | None:
        """The answer to either kind of query."""
        if isinstance(query, MembershipQuery):
            return self.membership(query.word)
        if isinstance(query, EquivalenceQuery):
            return self.equivalence(query.hypothesis)
        raise LearningError(f"not a query: {query!r}")


def learn(learner: ActiveLearner, teacher: DFATeacher) -> DFA:
    """Answer the learner's queries from the teacher until it is done.

    Examples
    --------
    >>> from nmrl.automata import Alphabet, random_dfa
    >>> from nmrl.learn import LStar
    >>> target = random_dfa(Alphabet.events("ab"), 12, seed=4)
    >>> learn(LStar(target.alphabet), DFATeacher(target)) == target.minimize()
    True
    """
    while (query := learner.next_query()) is not None:
        learner.answer(query, teacher.answer(query))
    return learner.hypothesis()
