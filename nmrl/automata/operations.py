"""Operations on regular languages given by DFAs.

Every function returns the minimal DFA of its result in canonical numbering,
so results can be compared with ``==``.

Examples
--------
>>> from nmrl.automata import Alphabet, DFA
>>> ab = Alphabet.events("ab")
>>> a = DFA.symbols(ab, [True, False])
>>> b = DFA.symbols(ab, [False, True])
>>> ab_star = star(concatenate(a, b))
>>> ab_star.accepts(()), ab_star.accepts("abab"), ab_star.accepts("aba")
(True, True, False)
>>> reverse(concatenate(a, b)).accepts("ba")
True
"""

from __future__ import annotations

from functools import reduce

import numpy as np

from nmrl._limits import max_states
from nmrl.automata import _engine
from nmrl.automata.dfa import DFA, Word
from nmrl.errors import StateLimitError

__all__ = [
    "complement",
    "concatenate",
    "counterexample",
    "difference",
    "equivalent",
    "intersection",
    "is_empty",
    "minimize",
    "plus",
    "power",
    "reverse",
    "star",
    "symmetric_difference",
    "union",
    "without_empty_word",
]


def minimize(dfa: DFA) -> DFA:
    """The minimal canonical DFA of ``dfa``'s language (see :meth:`DFA.minimize`)."""
    return dfa.minimize()


def complement(dfa: DFA) -> DFA:
    """The complement with respect to all words."""
    return ~dfa


def intersection(first: DFA, *others: DFA) -> DFA:
    """The intersection of one or more languages."""
    return reduce(lambda x, y: x & y, others, first.minimize())


def union(first: DFA, *others: DFA) -> DFA:
    """The union of one or more languages."""
    return reduce(lambda x, y: x | y, others, first.minimize())


def difference(first: DFA, second: DFA) -> DFA:
    """The words of ``first`` that ``second`` rejects."""
    return first - second


def symmetric_difference(first: DFA, second: DFA) -> DFA:
    """The words accepted by exactly one of the two."""
    return first ^ second


def is_empty(dfa: DFA) -> bool:
    """Whether the language is empty."""
    return dfa.is_empty()


def equivalent(first: DFA, second: DFA) -> bool:
    """Whether the two DFAs accept the same language."""
    return first.counterexample(second) is None


def counterexample(first: DFA, second: DFA) -> Word | None:
    """A shortest word in the symmetric difference, or None (see :meth:`DFA.counterexample`)."""
    return first.counterexample(second)


def _union_tables(*dfas: DFA) -> tuple[np.ndarray, list[int], np.ndarray, np.ndarray]:
    """Block-diagonal union of the DFAs' class-compressed tables, with offsets."""
    class_of, reps = dfas[0]._classes(*dfas[1:])
    offsets = np.cumsum([0] + [d.n_states for d in dfas[:-1]]).tolist()
    table = np.concatenate(
        [
            np.asarray(d._columns(reps), dtype=np.int64) + off
            for d, off in zip(dfas, offsets, strict=True)
        ]
    )
    return table, offsets, class_of, reps


def concatenate(first: DFA, second: DFA) -> DFA:
    """The concatenation ``L(first) · L(second)``, by subset construction.

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> ab = Alphabet.events("ab")
    >>> anything = DFA.universal(ab)
    >>> ends_ab = concatenate(anything, concatenate(DFA.symbols(ab, [1, 0]),
    ...                                              DFA.symbols(ab, [0, 1])))
    >>> ends_ab.accepts("bbab"), ends_ab.accepts("aba"), ends_ab.n_states
    (True, False, 3)
    """
    table, (_, off_b), class_of, _ = _union_tables(first, second)
    width = table.shape[0]
    final_first = np.zeros(width, dtype=bool)
    final_first[: first.n_states] = first.accepting
    final_second = np.zeros(width, dtype=bool)
    final_second[off_b:] = second.accepting
    start_second = off_b + second.initial
    initial = [first.initial]
    if first.accepting[first.initial]:
        initial.append(start_second)
    delta, accepting = _engine.image_subsets(
        table, (final_first, start_second), np.array(sorted(initial), dtype=np.int64), final_second
    )
    return DFA._from_classes(first.alphabet, delta, accepting, class_of)


def plus(dfa: DFA) -> DFA:
    """The concatenations of one or more words of the language (``L+``)."""
    table, _, class_of, _ = _union_tables(dfa)
    final = np.asarray(dfa.accepting, dtype=bool)
    delta, accepting = _engine.image_subsets(
        table, (final, dfa.initial), np.array([dfa.initial], dtype=np.int64), final
    )
    return DFA._from_classes(dfa.alphabet, delta, accepting, class_of)


def star(dfa: DFA) -> DFA:
    """The Kleene star ``L*``: the empty word and all of ``L+``."""
    return plus(dfa) | DFA.epsilon(dfa.alphabet)


def power(dfa: DFA, low: int, high: int | None) -> DFA:
    """The concatenations of ``low`` to ``high`` words of the language (``high=None``: unbounded).

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> ab = Alphabet.events("ab")
    >>> two_or_three = power(DFA.symbols(ab, [True, True]), 2, 3)
    >>> [two_or_three.accepts("a" * n) for n in range(5)]
    [False, False, True, True, False]
    """
    if low < 0 or (high is not None and high < low):
        raise ValueError(f"invalid repetition bounds {{{low},{high}}}")
    base = dfa.minimize()
    shortest = base.shortest_word()
    # Every word of L^low is at least low·|shortest| long, and the states
    # along the shortest one are distinct (each is one step nearer to
    # acceptance): the result has more states than that length. Check before
    # building towards an automaton the limit refuses.
    if shortest is not None and low * len(shortest) + 1 > max_states():
        raise StateLimitError(max_states())
    head = _times(base, low)
    if high is None:
        tail: DFA | None = star(base)
    elif high == low:
        tail = None
    else:
        tail = _times(base | DFA.epsilon(dfa.alphabet), high - low)
    if head is None or tail is None:
        found = head if head is not None else tail
        return found if found is not None else DFA.epsilon(dfa.alphabet)
    return concatenate(head, tail)


def _times(base: DFA, exponent: int) -> DFA | None:
    """``base`` concatenated ``exponent`` times, or None (the empty word) for 0.

    Square-and-multiply keeps the number of concatenations logarithmic.
    """
    result: DFA | None = None
    square = base
    while exponent:
        if exponent & 1:
            result = square if result is None else concatenate(result, square)
        exponent >>= 1
        if exponent:
            square = concatenate(square, square)
    return result


def reverse(dfa: DFA) -> DFA:
    """The DFA of the reversed language, by determinising the reversed automaton.

    The reachable part of the input is reversed and determinised; by
    Brzozowski's theorem the result is already minimal, and it is returned in
    canonical numbering. Sets of states are explored sparsely, so the cost
    grows with the sizes of the sets met, not with the number of states.
    """
    columns, class_of = dfa._compressed()
    delta, accepting = _engine.canonical_tables(columns, dfa.accepting, dfa.initial)
    initial_state = np.zeros(delta.shape[0], dtype=bool)
    initial_state[0] = True
    table, final = _engine.preimage_subsets(
        delta, np.flatnonzero(accepting).astype(np.int64), initial_state
    )
    canon, canon_final = _engine.canonical_tables(table, final, 0)
    # Brzozowski: determinising the reversal of an accessible DFA is minimal.
    return DFA._from_classes(
        dfa.alphabet, canon, canon_final, class_of, minimize=False, minimal=True
    )


def without_empty_word(dfa: DFA) -> DFA:
    """The same language without the empty word.

    A fresh, rejecting copy of the initial state takes its place (the old one
    stays for the words that come back to it).
    """
    if not dfa.accepting[dfa.initial]:
        return dfa.minimize()
    columns, class_of = dfa._compressed()
    table = np.concatenate([columns, columns[dfa.initial][None, :]])
    accepting = np.concatenate([dfa.accepting, [False]])
    return DFA._from_classes(dfa.alphabet, table, accepting, class_of, initial=dfa.n_states)
