"""A discrimination-tree learner: Kearns–Vazirani with Rivest–Schapire splits."""

from __future__ import annotations

import numpy as np

from nmrl.errors import LearningError
from nmrl.learn.active import ActiveLearner, Algorithm, IWord

__all__ = ["KV"]


class KV(ActiveLearner):
    """Kearns–Vazirani's discrimination-tree learner, driven from outside.

    States are the leaves of a binary tree whose inner nodes hold
    distinguishing suffixes (the root holds the empty word, so it splits
    accepting from rejecting states). A transition's target is found by
    *sifting* its word down the tree, one membership query per level. A
    counterexample is analysed by Rivest–Schapire binary search into one new
    state and one new suffix; only the leaf it splits changes, so only the
    transitions that pointed there sift one level further. This asks far fewer
    membership queries than an observation table, whose every row is queried on
    every suffix.

    The interface, the trace-store option and the guarantees on equivalence
    queries are those of :class:`~nmrl.learn.LStar`; the sifts of all open
    transitions are handed out together, so answers may come in any order.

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
    M. J. Kearns and U. V. Vazirani, *An Introduction to Computational Learning
    Theory*, MIT Press, 1994, chapter 8. F. Howar, *Active learning of interface
    programs*, PhD thesis, TU Dortmund, 2012 (counterexample analysis).

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> from nmrl.learn import DFATeacher
    >>> ab = Alphabet.events("ab")
    >>> target = DFA(alphabet=ab, delta=[[1, 0], [2, 0], [2, 2]], accepting=[2])
    >>> learner, teacher = KV(ab), DFATeacher(target)
    >>> while (query := learner.next_query()) is not None:
    ...     learner.answer(query, teacher.answer(query))
    >>> learner.hypothesis() == target.minimize()
    True
    """

    def _run(self) -> Algorithm:
        k = self._k
        label = self._cache
        # The tree: suffix[v] is None at a leaf; child[v] = [if rejected, if accepted].
        suffix: list[IWord | None] = [()]
        child: list[list[int]] = [[-1, -1]]
        state_at: list[int] = [-1]
        access: list[IWord] = []
        leaf_of: list[int] = []
        target: list[list[int]] = []
        # The transitions that point at each leaf, and those still sifting.
        arrived: dict[int, list[tuple[int, int]]] = {}
        sifting: list[tuple[int, int]] = []

        def new_state(word: IWord, parent: int, side: int) -> int:
            leaf = len(suffix)
            suffix.append(None)
            child.append([-1, -1])
            state_at.append(len(access))
            child[parent][side] = leaf
            arrived[leaf] = []
            sifting.extend((len(access), a) for a in range(k))
            leaf_of.append(leaf)
            access.append(word)
            target.append([0] * k)
            return leaf

        yield ((),)
        new_state((), 0, int(label[()]))
        counterexample: IWord | None = None
        while True:
            while sifting:
                open_ = sorted(sifting)
                sifting.clear()
                words = [(*access[q], a) for q, a in open_]
                yield tuple(
                    w + suffix[target[q][a]]  # type: ignore[operator]
                    for w, (q, a) in zip(words, open_, strict=True)
                )
                for w, (q, a) in zip(words, open_, strict=True):
                    node = target[q][a]
                    side = int(label[w + suffix[node]])  # type: ignore[operator]
                    nxt = child[node][side]
                    if nxt < 0:
                        nxt = new_state(w, node, side)
                    target[q][a] = nxt
                    if state_at[nxt] < 0:
                        sifting.append((q, a))
                    else:
                        arrived[nxt].append((q, a))
            delta = np.array(
                [[state_at[target[q][a]] for a in range(k)] for q in range(len(access))],
                dtype=np.int64,
            )
            accepting = np.array([label[u] for u in access], dtype=bool)
            hypothesis = self._minimal(delta, accepting)
            if counterexample is None or not self._is_counterexample(counterexample, hypothesis):
                counterexample = yield self._conjecture(hypothesis)
                if counterexample is None:
                    return
            states = [0]
            for a in counterexample:
                states.append(int(delta[states[-1], a]))
            split = yield from self._rivest_schapire(counterexample, [access[q] for q in states])
            word = (*access[states[split - 1]], counterexample[split - 1])
            old, distinguisher = states[split], counterexample[split:]
            leaf = leaf_of[old]
            # The old leaf becomes an inner node; transitions that pointed at
            # it sift one level further, the split one to the new state.
            suffix[leaf] = distinguisher
            state_at[leaf] = -1
            child[leaf] = [-1, -1]
            sifting.extend(arrived.pop(leaf))
            old_leaf = len(suffix)
            suffix.append(None)
            child.append([-1, -1])
            state_at.append(old)
            arrived[old_leaf] = []
            leaf_of[old] = old_leaf
            old_side = int(label[access[old] + distinguisher])
            new_side = int(label[word + distinguisher])
            if old_side == new_side:
                raise LearningError(
                    "the answers are inconsistent with any DFA: the counterexample "
                    f"{self._alphabet.decode(counterexample)!r} splits no state"
                )
            child[leaf][old_side] = old_leaf
            new_state(word, leaf, new_side)
