"""Conformance tests from a trace store: separating words and tested transitions."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import Alphabet
from nmrl.learn import TraceStore
from nmrl.learn.coverage import TransitionTests, separating_words
from nmrl.testing import dfas, words

AB = Alphabet.events("ab")


def run(dfa, word, state=None):
    q = dfa.initial if state is None else state
    for a in word:
        q = int(dfa.delta[q, a])
    return q


def candidates_along(dfa, g, sep, keep):
    """The test words from the first prefix of ``g`` reaching each state, for
    the triples ``keep(q, b, q2)`` accepts."""
    firsts = {}
    for t in range(len(g) + 1):
        firsts.setdefault(run(dfa, g[:t]), t)
    return {
        (*g[: firsts[q]], b, *sep[(int(dfa.delta[q, b]), q2)])
        for q in firsts
        for b in range(2)
        for q2 in range(dfa.n_states)
        if (int(dfa.delta[q, b]), q2) in sep and keep(q, b, q2)
    }


@given(dfa=dfas(AB, max_states=6))
def test_separating_words_are_shortest_and_separate(dfa):
    found = separating_words(dfa.delta, dfa.accepting)
    n = dfa.n_states
    for p, q in itertools.product(range(n), repeat=2):
        # Brute force: the shortest separating word, up to n - 1 symbols.
        shortest = None
        for size in range(n):
            for w in itertools.product(range(2), repeat=size):
                if dfa.accepting[run(dfa, w, p)] != dfa.accepting[run(dfa, w, q)]:
                    shortest = w
                    break
            if shortest is not None:
                break
        if shortest is None:
            assert (p, q) not in found
        else:
            w = found[(p, q)]
            assert len(w) == len(shortest)
            assert dfa.accepting[run(dfa, w, p)] != dfa.accepting[run(dfa, w, q)]


@settings(max_examples=60)
@given(
    dfa=dfas(AB, max_states=5),
    batches=st.lists(st.lists(words(AB, max_size=7), max_size=6), min_size=1, max_size=3),
    greedy=words(AB, max_size=6),
    cut=st.none() | st.integers(1, 8),
)
def test_tested_triples_are_those_some_stored_prefix_shows(dfa, batches, greedy, cut):
    store = TraceStore(AB)
    tests = TransitionTests(store, dfa.delta, dfa.accepting, dfa.initial)
    stored = {()}
    for batch in batches:  # stored between updates: the incremental path
        for trace in batch:
            store.add(trace, [None] * len(trace))
            codes = tuple(AB.encode(trace).tolist())
            stored |= {codes[:i] for i in range(len(codes) + 1)}
        tests.update()
    sep = separating_words(dfa.delta, dfa.accepting)
    n = dfa.n_states
    expected = set()
    for u in stored:
        q = run(dfa, u)
        for b in range(2):
            r = int(dfa.delta[q, b])
            for q2 in range(n):
                w = sep.get((r, q2))
                if w is not None and (*u, b, *w) in stored:
                    expected.add((q, b, q2))
    assert {tuple(int(x) for x in t) for t in zip(*tests.tested.nonzero(), strict=True)} == expected
    # The offered word tests an untested triple from the first prefix of the
    # greedy word that reaches its state, and no such test is shorter.
    g = tuple(AB.encode(greedy).tolist())
    tests_words = candidates_along(dfa, g, sep, lambda q, b, q2: (q, b, q2) not in expected)
    tests_words = {w for w in tests_words if cut is None or len(w) <= cut}
    offer = tests.untested(g, allowed=(0, 1), max_length=cut)
    if not tests_words:
        assert offer is None
    else:
        assert offer in tests_words
        assert len(offer) == min(len(w) for w in tests_words)
    # Chained: the same first test, then untested triples from where the word
    # has got to, none twice, within the fill.
    fill = len(g) + 4
    chained = tests.untested(g, allowed=(0, 1), max_length=cut, fill=fill)
    if offer is None:
        assert chained is None
        return
    assert chained[: len(offer)] == offer
    assert len(chained) <= max(len(offer), min(fill, cut or fill))

    def parses(at, used):
        """Can chained[at:] be read as tests of untested triples, none twice?"""
        if at == len(chained):
            return True
        q, b = run(dfa, chained[:at]), chained[at]
        r = int(dfa.delta[q, b])
        for q2 in range(n):
            w = sep.get((r, q2))
            if w is None or tuple(chained[at + 1 : at + 1 + len(w)]) != w:
                continue
            if (q, b, q2) not in expected | used and parses(at + 1 + len(w), used | {(q, b, q2)}):
                return True
        return False

    assert parses(len(offer), set())


@given(dfa=dfas(AB, min_states=2, max_states=5), greedy=words(AB, max_size=6), pick=st.data())
def test_preferred_tests_come_first(dfa, greedy, pick):
    store = TraceStore(AB)
    tests = TransitionTests(store, dfa.delta, dfa.accepting, dfa.initial)
    n = dfa.n_states
    marks = pick.draw(st.lists(st.booleans(), min_size=2 * n, max_size=2 * n))
    mask = np.array(marks, dtype=bool).reshape(2, n)
    g = tuple(AB.encode(greedy).tolist())
    offer = tests.untested(g, allowed=(0, 1), prefer=np.broadcast_to(mask, (n, 2, n)).copy())
    if offer is None:
        return
    sep = separating_words(dfa.delta, dfa.accepting)
    preferred = candidates_along(dfa, g, sep, lambda q, b, q2: mask[b, q2])
    if preferred:
        assert offer in preferred and len(offer) == min(len(w) for w in preferred)
