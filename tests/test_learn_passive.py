"""EDSM, RPNI and the Abbadingo format."""

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet, random_dfa
from nmrl.errors import FormatError, LearningError
from nmrl.learn import (
    Sample,
    TraceStore,
    abbadingo_problem,
    abbadingo_sample,
    edsm,
    read_abbadingo,
    rpni,
    write_abbadingo,
)
from nmrl.testing import alphabets, dfas, words

AB = Alphabet.events("ab")
LEARNERS = [edsm, rpni]


def all_words(alphabet, max_len):
    for n in range(max_len + 1):
        yield from itertools.product(alphabet.symbols, repeat=n)


@st.composite
def samples(draw):
    alphabet = draw(alphabets(kinds=("events",), max_size=3))
    target = draw(dfas(alphabet, max_states=6))
    labelled = draw(st.lists(words(alphabet, max_size=8), max_size=30))
    return target, Sample.from_words(alphabet, [(w, target.accepts(w)) for w in labelled])


@pytest.mark.parametrize("learner", LEARNERS)
@pytest.mark.parametrize("unseen", ["sink", "self-loop"])
@given(drawn=samples())
def test_output_is_consistent_with_the_sample(learner, unseen, drawn):
    target, sample = drawn
    dfa = learner(sample, unseen=unseen)
    assert sample.inconsistency(dfa) is None
    for word, label in sample.labelled():
        assert dfa.accepts(word) == label
    assert learner(sample, unseen=unseen) == dfa  # deterministic


@pytest.mark.parametrize("learner", LEARNERS)
@given(target=dfas(alphabets(kinds=("events",), max_size=2), max_states=6, minimal=True))
def test_all_words_up_to_twice_the_size_give_the_target(learner, target):
    n = target.n_states
    sample = Sample.from_words(
        target.alphabet, ((w, target.accepts(w)) for w in all_words(target.alphabet, 2 * n))
    )
    assert learner(sample) == target


def test_the_same_words_in_another_order_give_the_same_dfa():
    target = random_dfa(AB, 10, seed=3)
    pairs = [(w, target.accepts(w)) for w in all_words(AB, 6)][::3]
    assert edsm(Sample.from_words(AB, pairs)) == edsm(Sample.from_words(AB, pairs[::-1]))


def test_unseen_transitions():
    sample = Sample.from_words(AB, [(("a",), True), ((), False)])
    sink = edsm(sample, unseen="sink")
    loop = edsm(sample, unseen="self-loop")
    assert not sink.accepts(("a", "a")) and not sink.accepts(("b",))
    assert loop.accepts(("a", "a")) and not loop.accepts(("b",))
    with pytest.raises(LearningError, match="unseen"):
        edsm(sample, unseen="loop")


def test_max_states_and_the_retry_policy():
    target = random_dfa(AB, 12, seed=7, minimal=True)
    rows = [(w, target.accepts(w)) for w in all_words(AB, 9)]
    sample = Sample.from_words(AB, rows)
    assert edsm(sample, max_hypothesis_states=target.n_states) == target
    with pytest.raises(LearningError, match="max_hypothesis_states=3"):
        edsm(sample, max_hypothesis_states=3)
    with pytest.raises(LearningError, match="after 2 retries"):
        edsm(sample, max_hypothesis_states=3, retries=2)
    # With few enough negatives left, the positives alone fit in two states.
    loose = edsm(sample, max_hypothesis_states=2, retries=20)
    assert all(loose.accepts(w) for w, label in rows if label)


def test_weighted_evidence_uses_the_store_counts():
    # Two episodes agree far more often on one merge than on the other.
    store = TraceStore(AB)
    for _ in range(50):
        store.add("aab", [None, "r", None])
    store.add("bab", [None, None, "r"])
    dfa = edsm(store.sample("r"))
    assert store.sample("r").inconsistency(dfa) is None


def test_contradictory_samples_are_refused():
    sample = Sample.from_words(AB, [(("a",), True), (("a",), False)])
    with pytest.raises(LearningError, match="both ways"):
        edsm(sample)


def test_abbadingo_round_trip(tmp_path):
    rows = [(("1", "0", "1"), 1), ((), 0), (("0",), -1)]
    alphabet, back = read_abbadingo("x", text=write_abbadingo(Alphabet.events("01"), rows))
    assert back == rows and alphabet == Alphabet.events("01")
    path = tmp_path / "train.abbadingo"
    path.write_text("2 2\n1 2 0 1\n\n0 1 1\n")
    assert read_abbadingo(path)[1] == [(("0", "1"), 1), (("1",), 0)]
    assert len(abbadingo_sample(alphabet, back)) == 2


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty file"),
        ("2\n", "header"),
        ("x 2\n", "expected integers"),
        ("1 2\n1 2 0\n", "length says 2 but 1"),
        ("1 2\n2 1 0\n", "label must be 1, 0 or -1"),
        ("1 2\n1 1 5\n", "symbol 5 is not in 0..1"),
        ("3 2\n1 1 0\n", "announces 3 words but the file has 1"),
    ],
)
def test_malformed_abbadingo_files_name_the_line(text, message):
    with pytest.raises(FormatError, match=message) as info:
        read_abbadingo("train.txt", text=text)
    assert "train.txt" in str(info.value)


def test_missing_abbadingo_file(tmp_path):
    with pytest.raises(FormatError, match="cannot read"):
        read_abbadingo(tmp_path / "nope")


def test_abbadingo_problems_follow_the_protocol():
    problem = abbadingo_problem(32, 600, n_test=300, seed=11)
    assert problem == abbadingo_problem(32, 600, n_test=300, seed=11)
    train = {w for w, _ in problem.train}
    test = {w for w, _ in problem.test}
    assert len(train) == 600 and len(test) == 300 and not train & test
    assert max(len(w) for w in train | test) <= 2 * 5 + 3
    assert all(problem.target.accepts(w) == bool(label) for w, label in problem.train)
    dist = {problem.target.initial: 0}
    frontier = [problem.target.initial]
    while frontier:
        q = frontier.pop(0)
        for t in problem.target.delta[q].tolist():
            if t not in dist:
                dist[t] = dist[q] + 1
                frontier.append(t)
    assert max(dist.values()) == 2 * 5 - 2


def test_edsm_solves_a_dense_abbadingo_problem():
    problem = abbadingo_problem(16, 1500, n_test=500, seed=0)
    dfa = edsm(problem.sample)
    assert problem.accuracy(dfa) >= 0.99
    assert problem.sample.inconsistency(dfa) is None
    assert isinstance(dfa, DFA)


@given(drawn=samples())
def test_search_is_consistent_and_never_larger_than_greedy(drawn):
    _, sample = drawn
    greedy = edsm(sample)
    searched = edsm(sample, search=4)
    assert sample.inconsistency(searched) is None
    assert searched.n_states <= greedy.n_states
    assert edsm(sample, search=4) == searched


def test_search_solves_what_greedy_edsm_does_not():
    problem = abbadingo_problem(16, 150, n_test=500, seed=0)
    greedy, searched = edsm(problem.sample), edsm(problem.sample, search=10)
    assert searched.n_states < greedy.n_states
    assert problem.accuracy(greedy) < 0.9 and problem.accuracy(searched) >= 0.99
    with pytest.raises(LearningError, match="search"):
        edsm(problem.sample, search=-1)


@pytest.mark.parametrize("learner", LEARNERS)
@given(
    target=dfas(AB, max_states=6),
    traces=st.lists(words(AB, min_size=1, max_size=10), min_size=1, max_size=20),
)
def test_output_agrees_with_every_stored_prefix(learner, target, traces):
    store = TraceStore(AB, max_negatives=10)
    for trace in traces:
        store.add(
            trace, ["r" if target.accepts(trace[: i + 1]) else None for i in range(len(trace))]
        )
    dfa = learner(store.sample("r"))
    for trace in traces:
        for i in range(1, len(trace) + 1):
            label = store.membership(trace[:i], "r")
            assert label is None or dfa.accepts(trace[:i]) == label
