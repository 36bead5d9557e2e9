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
        accepted: list[bool] = []
        leaf_of: list[int] = []
        # target[q, a]: the tree node that transition's sift has reached; the
        # rows grow by doubling, so the hypothesis is one fancy index away.
        target = np.zeros((1, k), dtype=np.int64)
        # The transitions that point at each leaf, and those still sifting.
        arrived: dict[int, list[tuple[int, int]]] = {}
        sifting: list[tuple[int, int]] = []

        def new_state(word: IWord, parent: int, side: int) -> int:
            nonlocal target
            leaf = len(suffix)
            suffix.append(None)
            child.append([-1, -1])
            state_at.append(len(access))
            child[parent][side] = leaf
            arrived[leaf] = []
            sifting.extend((len(access), a) for a in range(k))
            leaf_of.append(leaf)
            if len(access) == target.shape[0]:
                target = np.concatenate([target, np.zeros_like(target)])
            target[len(access)] = 0
            access.append(word)
            accepted.append(bool(label[word]))
            return leaf

        yield ((),)
        new_state((), 0, int(label[()]))
        counterexample: IWord | None = None
        while True:
            while sifting:
                open_ = sorted(sifting)
                sifting.clear()
                words = [(*access[q], a) for q, a in open_]
                rows, columns = zip(*open_, strict=True)
                nodes: list[int] = target[rows, columns].tolist()
                yield tuple(
                    w + suffix[node]  # type: ignore[operator]
                    for w, node in zip(words, nodes, strict=True)
                )
                for w, (q, a), node in zip(words, open_, nodes, strict=True):
                    side = int(label[w + suffix[node]])  # type: ignore[operator]
                    nxt = child[node][side]
                    if nxt < 0:
                        nxt = new_state(w, node, side)
                    target[q, a] = nxt
                    if state_at[nxt] < 0:
                        sifting.append((q, a))
                    else:
                        arrived[nxt].append((q, a))
            delta = np.array(state_at, dtype=np.int64)[target[: len(access)]]
            accepting = np.array(accepted, dtype=bool)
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
