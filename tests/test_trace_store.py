"""The trace store and weighted samples."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet
from nmrl.errors import LearningError
from nmrl.learn import Sample, TraceStore
from nmrl.testing import dfas, words

AB = Alphabet.events("ab")


def paid_labels(dfa, trace, reward="r"):
    return [reward if dfa.accepts(trace[: i + 1]) else None for i in range(len(trace))]


@given(
    target=dfas(AB, max_states=5),
    traces=st.lists(words(AB, max_size=8), max_size=15),
    probe=words(AB, max_size=8),
)
def test_store_knows_exactly_the_stored_prefixes(target, traces, probe):
    store = TraceStore(AB)
    for trace in traces:
        store.add(trace, paid_labels(target, trace))
    stored = {t[:i] for t in traces for i in range(1, len(t) + 1)}
    expected = target.accepts(probe) if probe in stored else None
    assert store.membership(probe, "r") == expected
    visits = sum(1 for t in traces if len(t) >= len(probe) and t[: len(probe)] == probe)
    if probe:
        pos, neg = store.counts(probe, "r")
        assert pos + neg == visits
        assert pos == (visits if target.accepts(probe) else 0)
    sample = store.sample("r")
    assert sample.inconsistency(target) is None
    assert sorted(sample.labelled()) == sorted((w, target.accepts(w)) for w in stored)


def test_reward_types_seen_late_count_earlier_traces_as_negative():
    store = TraceStore(AB)
    store.add("ab", [None, None])
    store.add("ab", [None, {"x", "y"}])
    assert store.rewards == ("x", "y")
    assert store.counts("ab", "x") == (1, 1)
    assert store.counts("a", "y") == (0, 2)
    assert store.n_positive_traces == 1 and store.shortest_positive == 2


def test_contradictory_labels_are_an_error():
    store = TraceStore(AB)
    store.add("ab", [None, "r"])
    store.add("ab", [None, None])
    with pytest.raises(LearningError, match="both ways"):
        store.membership("ab", "r")
    with pytest.raises(LearningError, match="both ways"):
        list(store.sample("r").labelled())
    assert store.sample("r").conflicts() == ("a", "b")


def test_fifo_cap_on_negative_traces():
    store = TraceStore(AB, max_negatives=2)
    store.add("aa", [None, "r"])  # positive: always kept
    store.add("b", [None])
    store.add("bb", [None, None])
    store.add("ba", [None, None])  # pushes out "b"
    assert store.n_traces == 3
    assert store.counts("b", "r") == (0, 2)
    store.add("ab", [None, None])  # pushes out "bb"
    assert store.membership(("b", "b"), "r") is None
    assert store.membership(("a", "a"), "r") is True
    assert store.sample("r").find(("b", "b")) == -1


def test_max_length_and_dropping_steps_without_effect():
    store = TraceStore(AB, max_length=2, drop_no_effect=True)
    store.add("abab", [None, None, "r", None], effective=[True, False, True, True])
    # "b" at step 2 is dropped; the rest is cut to two steps: a a
    assert store.membership("aa", "r") is True
    assert store.membership("ab", "r") is None
    store.drop_no_effect = False
    store.add("abab", [None, None, "r", None], effective=[True, False, True, True])
    assert store.membership("ab", "r") is False
    with pytest.raises(LearningError, match="3 effect flags"):
        store.add("ab", [None, None], effective=[True, True, True])
    with pytest.raises(LearningError, match="2 steps but 1 entries of what was paid"):
        store.add("ab", [None])


def test_sample_numbering_does_not_depend_on_insertion_order():
    pairs = [(("b", "a"), True), (("a",), False), (("a", "b", "b"), True), ((), False)]
    one = Sample.from_words(AB, pairs)
    two = Sample.from_words(AB, reversed(pairs))
    for name in ("parent", "symbol", "depth", "positive", "negative"):
        assert getattr(one, name).tolist() == getattr(two, name).tolist()
    assert [one.word(v) for v in range(one.n_nodes)] == [
        (),
        ("a",),
        ("b",),
        ("a", "b"),
        ("b", "a"),
        ("a", "b", "b"),
    ]


def test_restricting_negatives_prunes_unlabelled_branches():
    sample = Sample.from_words(AB, [(("a",), True), (("b", "b", "b"), False), (("b",), False)])
    short = sample.restricted(max_negative_length=1)
    assert short.membership(("b", "b", "b")) is None and short.find(("b", "b")) == -1
    assert short.membership(("b",)) is False and len(short) == 2


def test_inconsistency_names_the_first_wrong_word():
    sample = Sample.from_words(AB, [(("a", "a"), True), (("b",), True)])
    ends_in_a = DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1])
    assert sample.inconsistency(ends_in_a) == ("b",)


@given(
    target=dfas(AB, max_states=4),
    hypothesis=dfas(AB, max_states=4),
    traces=st.lists(words(AB, max_size=8), max_size=12),
    cut=st.none() | st.integers(0, 8),
)
def test_store_inconsistency_is_a_shortest_wrong_word(target, hypothesis, traces, cut):
    store = TraceStore(AB)
    for trace in traces:
        store.add(trace, paid_labels(target, trace))
    wrong = store.inconsistency(hypothesis, "r", max_length=cut)
    sample = store.sample("r", max_length=cut)
    expected = sample.inconsistency(hypothesis)  # length-lexicographically first
    if expected is None:
        assert wrong is None
    else:
        word = AB.decode(wrong)
        assert len(word) == len(expected)
        assert hypothesis.accepts(word) != store.membership(word, "r")
    assert store.inconsistency(target, "r") is None
