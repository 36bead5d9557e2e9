"""L*, Kearns–Vazirani and L#: exact learning, query bounds, the driven interface."""

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet, random_dfa
from nmrl.errors import LearningError
from nmrl.learn import (
    KV,
    DFATeacher,
    EquivalenceQuery,
    LSharp,
    LStar,
    MembershipQuery,
    TraceStore,
    learn,
)
from nmrl.spec import parse_spec
from nmrl.testing import alphabets, dfas, spec_texts

LEARNERS = [LStar, KV, LSharp]
AB = Alphabet.events("ab")


class RecordingTeacher(DFATeacher):
    """A DFA teacher that remembers the counterexamples it gave."""

    def __init__(self, target, **kwargs):
        super().__init__(target, **kwargs)
        self.counterexamples = []

    def equivalence(self, hypothesis):
        word = super().equivalence(hypothesis)
        if word is not None:
            self.counterexamples.append(word)
        return word


@pytest.mark.parametrize("learner_class", LEARNERS)
@given(target=dfas(alphabets(max_size=3), max_states=10))
def test_learns_the_minimal_target_exactly(learner_class, target):
    minimal = target.minimize()
    teacher = RecordingTeacher(target)
    learner = learner_class(target.alphabet)
    assert learn(learner, teacher) == minimal
    assert learner.done and learner.next_query() is None
    n, k = minimal.n_states, len(target.alphabet)
    assert learner.stats.equivalence_queries <= n
    assert len(teacher.counterexamples) == learner.stats.equivalence_queries - 1
    if learner_class is LStar:
        m = max((len(w) for w in teacher.counterexamples), default=1)
        assert learner.stats.words_used <= (k + 1) * n * n + n * math.ceil(math.log2(max(m, 2)))


@pytest.mark.parametrize("learner_class", LEARNERS)
@given(text=spec_texts(Alphabet.events(["a1", "a2", "a3"]), max_rewards=1, max_leaves=5))
def test_learns_compiled_spec_rewards(learner_class, text):
    reward = next(iter(parse_spec(text).rewards.values()))
    assert learn(learner_class(reward.dfa.alphabet), DFATeacher(reward.dfa)) == reward.dfa


@pytest.mark.parametrize("learner_class", LEARNERS)
@given(target=dfas(alphabets(max_size=2), max_states=8), order=st.randoms(use_true_random=False))
def test_answer_order_does_not_matter(learner_class, target, order):
    teacher = DFATeacher(target)
    in_order = learner_class(target.alphabet)
    learn(in_order, teacher)
    shuffled = learner_class(target.alphabet)
    while pending := list(shuffled.pending()):
        order.shuffle(pending)
        for query in pending:
            shuffled.answer(query, teacher.answer(query))
    assert shuffled.hypothesis() == in_order.hypothesis() == target.minimize()
    assert shuffled.stats == in_order.stats


@pytest.mark.parametrize("learner_class", LEARNERS)
def test_answers_may_come_much_later(learner_class):
    target = random_dfa(AB, 15, seed=2)
    teacher = DFATeacher(target)
    learner = learner_class(AB)
    query = learner.next_query()
    assert isinstance(query, MembershipQuery)
    assert learner.next_query() == query  # asking again without an answer: the same query
    answered = 0
    while (query := learner.next_query()) is not None:
        learner.answer(query, teacher.answer(query))
        answered += 1
    assert learner.hypothesis() == target.minimize()
    assert answered == learner.stats.membership_queries + learner.stats.equivalence_queries


@pytest.mark.parametrize("learner_class", LEARNERS)
def test_prefix_answers_through_the_store_save_queries(learner_class):
    target = random_dfa(Alphabet.events("abc"), 30, seed=5)
    alone = learner_class(target.alphabet)
    learn(alone, DFATeacher(target))
    store = TraceStore(target.alphabet)
    shared = learner_class(target.alphabet, store=store, reward="r")
    assert learn(shared, DFATeacher(target, store=store, reward="r")) == target.minimize()
    assert shared.stats.from_store > 0
    stats = shared.stats
    new_counterexamples = stats.words_used - stats.membership_queries - stats.from_store
    assert 0 <= new_counterexamples <= stats.equivalence_queries - 1
    assert shared.stats.membership_queries < alone.stats.membership_queries


def test_lsharp_asks_fewer_queries_than_lstar_and_kv_when_prefixes_are_labelled():
    """With each answer labelling its prefixes (the RL loop, AALpy's cache),
    L# identifies the frontier with words chosen for all their prefixes'
    labels: fewer membership queries than both other learners, and fewer
    equivalence queries than KV, on every target here (counts are exact)."""
    for seed in range(4):
        target = random_dfa(Alphabet.events("abcd"), 40, seed=seed, minimal=True)
        stats = {}
        for learner_class in LEARNERS:
            store = TraceStore(target.alphabet)
            learner = learner_class(target.alphabet, store=store, reward="r")
            assert learn(learner, DFATeacher(target, store=store, reward="r")) == target
            stats[learner_class] = learner.stats
        lsharp = stats[LSharp]
        assert lsharp.membership_queries < min(
            s.membership_queries for s in stats.values() if s is not lsharp
        )
        assert lsharp.equivalence_queries < stats[KV].equivalence_queries


def test_store_answers_before_asking():
    target = DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1])  # ends in a
    store = TraceStore(AB)
    for word in [("a", "b", "a"), ("b", "b", "a"), ("b", "a", "b")]:
        store.add(word, ["r" if target.accepts(word[: i + 1]) else None for i in range(3)])
    learner = LStar(AB, store=store, reward="r")
    learn(learner, DFATeacher(target))
    assert learner.hypothesis() == target.minimize()
    # The table needs e, a, b, aa, ab; the store knows a, b and ab.
    assert (learner.stats.from_store, learner.stats.membership_queries) == (3, 2)


def test_misuse_is_reported():
    learner = LStar(AB)
    query = learner.next_query()
    with pytest.raises(LearningError, match="bool"):
        learner.answer(query, "yes")
    learner.answer(query, True)
    with pytest.raises(LearningError, match="answered True before"):
        learner.answer(query, False)
    with pytest.raises(LearningError, match="not the one outstanding"):
        learner.answer(EquivalenceQuery(DFA.empty(AB)), None)
    with pytest.raises(LearningError, match="reward type"):
        LStar(AB, store=TraceStore(AB))
    with pytest.raises(LearningError, match="alphabet"):
        LStar(AB, store=TraceStore(Alphabet.events("xy")), reward="r")


def test_a_word_the_hypothesis_gets_right_is_no_counterexample():
    learner = LStar(AB)
    teacher = DFATeacher(DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1]))
    while not isinstance(query := learner.next_query(), EquivalenceQuery):
        learner.answer(query, teacher.answer(query))
    assert learner.hypothesis() is query.hypothesis
    with pytest.raises(LearningError, match="no counterexample"):
        learner.answer(query, ())


def test_hypothesis_before_the_first_conjecture_is_empty():
    assert LStar(AB).hypothesis() == DFA.empty(AB)
