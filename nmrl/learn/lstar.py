"""Angluin's L* with Rivest–Schapire counterexample processing."""

from __future__ import annotations

import numpy as np

from nmrl.learn.active import ActiveLearner, Algorithm, IWord

__all__ = ["LStar"]


class LStar(ActiveLearner):
    """Angluin's L*, driven from outside, with Rivest–Schapire counterexamples.

    The observation table has rows for the access words S and their one-symbol
    extensions S·Σ, and one column per distinguishing suffix in E (the empty
    word first). A counterexample is processed by binary search
    (Rivest & Schapire) into a single new suffix, so the rows of S stay pairwise
    distinct and the table never needs a consistency check. A counterexample
    that the new hypothesis still gets wrong is processed again at once,
    without an equivalence query.

    With a target of n states, at most n equivalence queries are asked and at
    most (|Σ| + 1)·n² + n·⌈log2 m⌉ distinct words are labelled, for m the
    longest counterexample. Every hypothesis is the minimal DFA of the table,
    canonically numbered.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols of the target language.
    store : TraceStore, optional
        A trace store consulted before each membership query is handed out.
    reward : str, optional
        The reward type learned from ``store``.

    References
    ----------
    D. Angluin, "Learning regular sets from queries and counterexamples",
    Information and Computation 75(2), 1987. R. L. Rivest and R. E. Schapire,
    "Inference of finite automata using homing sequences", Information and
    Computation 103(2), 1993. Gaon & Brafman (2020), section 4, Algorithm 2.

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> from nmrl.learn import DFATeacher
    >>> ab = Alphabet.events("ab")
    >>> target = DFA(alphabet=ab, delta=[[1, 0], [2, 0], [2, 2]], accepting=[2])  # has "aa"
    >>> learner, teacher = LStar(ab), DFATeacher(target)
    >>> while (query := learner.next_query()) is not None:
    ...     learner.answer(query, teacher.answer(query))
    >>> learner.hypothesis() == target.minimize()
    True
    >>> learner.stats.equivalence_queries
    2
    """

    def _run(self) -> Algorithm:
        k = self._k
        label = self._cache
        access: list[IWord] = [()]
        suffixes: list[IWord] = [()]
        row_words: list[IWord] = [(), *((a,) for a in range(k))]
        yield tuple(row_words)
        rows: dict[IWord, tuple[bool, ...]] = {w: (label[w],) for w in row_words}
        state_of_row: dict[tuple[bool, ...], int] = {rows[()]: 0}
        in_access: set[IWord] = {()}
        counterexample: IWord | None = None
        while True:
            while (word := self._unclosed(row_words, in_access, rows, state_of_row)) is not None:
                state_of_row[rows[word]] = len(access)
                access.append(word)
                in_access.add(word)
                new = [(*word, a) for a in range(k)]
                yield tuple(w + e for w in new for e in suffixes)
                for w in new:
                    rows[w] = tuple(label[w + e] for e in suffixes)
                    row_words.append(w)
            delta = np.array(
                [[state_of_row[rows[(*u, a)]] for a in range(k)] for u in access], dtype=np.int64
            )
            accepting = np.array([rows[u][0] for u in access], dtype=bool)
            hypothesis = self._minimal(delta, accepting)
            if counterexample is None or not self._is_counterexample(counterexample, hypothesis):
                counterexample = yield self._conjecture(hypothesis)
                if counterexample is None:
                    return
            states = [0]
            for a in counterexample:
                states.append(int(delta[states[-1], a]))
            split = yield from self._rivest_schapire(counterexample, [access[q] for q in states])
            suffix = counterexample[split:]
            suffixes.append(suffix)
            yield tuple(w + suffix for w in row_words)
            for w in row_words:
                rows[w] = (*rows[w], label[w + suffix])
            state_of_row = {rows[u]: q for q, u in enumerate(access)}

    @staticmethod
    def _unclosed(
        row_words: list[IWord],
        in_access: set[IWord],
        rows: dict[IWord, tuple[bool, ...]],
        state_of_row: dict[tuple[bool, ...], int],
    ) -> IWord | None:
        for word in row_words:
            if word not in in_access and rows[word] not in state_of_row:
                return word
        return None
