"""The trace store and weighted samples."""

import numpy as np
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


def test_bad_entries_are_refused_and_leave_the_store_as_it_was():
    store = TraceStore(AB)
    store.add_indices([0, 1], [None, "r"])
    with pytest.raises(LearningError, match=r"symbol index 2 is not in 0\.\.1"):
        store.add_indices([0, 0, 2], [None, None, None])
    with pytest.raises(LearningError, match="non-empty string"):
        store.add("a", [""])
    assert store.n_nodes == 3 and store.n_traces == 1
    assert store.counts("a", "r") == (0, 1) and store.counts("aa", "r") == (0, 0)


def test_reward_types_are_kept_in_order_of_first_payment():
    store = TraceStore(AB)
    store.add_indices([0, 1, 0], [None, ("z", "b"), "a"])
    store.add_indices([1], [frozenset()])
    assert store.rewards == ("b", "z", "a")
    assert store.shortest_positive_prefix == 2 and store.n_positive_traces == 1
    assert store.counts("ab", "z") == (1, 0) and store.counts("b", "a") == (0, 1)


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


def test_fifo_cap_on_positive_traces():
    store = TraceStore(AB, max_positives=1)
    store.add("aa", [None, "r"])
    store.add("b", [None])  # negative: no bound on these
    store.add("ab", ["r", "q"])  # pushes out "aa" and what it was paid
    assert store.n_traces == 2 and store.n_positive_traces == 1
    assert store.counts("aa", "r") == (0, 0) and store.counts("a", "r") == (1, 0)
    assert store.counts("ab", "q") == (1, 0)
    assert store.sample("r").find("aa") == -1
    assert store.shortest_positive_prefix == 1  # of every trace stored, removed ones too
    unbounded = TraceStore(AB)
    unbounded.add("aa", [None, "r"])
    with pytest.raises(LearningError, match="1 positive traces it cannot take out"):
        unbounded.max_positives = 5
    with pytest.raises(LearningError, match="max_positives must be >= 0"):
        TraceStore(AB, max_positives=-1)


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


class _Reference:
    """The trace store's meaning, written plainly: a dict of prefixes to counts."""

    def __init__(self, max_negatives=None, max_positives=None):
        self.visits, self.paid, self.negatives, self.max_negatives = {}, {}, [], max_negatives
        self.positives, self.max_positives = [], max_positives

    def add(self, word, paid):
        prefixes = [tuple(word[: t + 1]) for t in range(len(word))]
        for p, r in zip(prefixes, paid, strict=True):
            self.visits[p] = self.visits.get(p, 0) + 1
            if r:
                self.paid[p] = self.paid.get(p, 0) + 1
        if not any(paid):
            self.negatives.append(prefixes)
            if self.max_negatives is not None and len(self.negatives) > self.max_negatives:
                for p in self.negatives.pop(0):
                    self.visits[p] -= 1
        else:
            self.positives.append((prefixes, paid))
            if self.max_positives is not None and len(self.positives) > self.max_positives:
                old, old_paid = self.positives.pop(0)
                for p, r in zip(old, old_paid, strict=True):
                    self.visits[p] -= 1
                    if r:
                        self.paid[p] -= 1

    def unseen_deviation(self, word, k):
        for t in range(len(word)):
            for b in range(k):
                if b != word[t] and (*word[:t], b) not in self.visits:
                    return (*word[:t], b)
            if tuple(word[: t + 1]) not in self.visits:
                return None
        return None


@given(
    k=st.sampled_from([2, 3, 200]),
    data=st.data(),
    max_negatives=st.none() | st.integers(0, 3),
    max_positives=st.none() | st.integers(0, 3),
)
def test_compact_store_matches_a_plain_model(k, data, max_negatives, max_positives):
    symbols = st.integers(0, k - 1) if k < 10 else st.sampled_from([0, 1, 7, 150, 199])
    episodes = data.draw(
        st.lists(st.lists(st.tuples(symbols, st.booleans()), min_size=0, max_size=7), max_size=12)
    )
    alphabet = Alphabet.events([f"s{i}" for i in range(k)])
    store, plain = (
        TraceStore(alphabet, ["r"], max_negatives=max_negatives, max_positives=max_positives),
        _Reference(max_negatives, max_positives),
    )
    for episode in episodes:
        word, paid = [a for a, _ in episode], ["r" if p else None for _, p in episode]
        store.add_indices(word, paid)
        plain.add(word, [bool(p) for p in paid])
    assert store.n_nodes == len(plain.visits) + 1
    for prefix, visits in plain.visits.items():
        assert store.counts_indices(prefix, "r") == (
            plain.paid.get(prefix, 0),
            visits - plain.paid.get(prefix, 0),
        )
    probe = data.draw(st.lists(symbols, max_size=6))
    assert store.unseen_deviation(probe) == plain.unseen_deviation(probe, k)
    # The sample holds exactly the prefixes some kept trace passes through.
    sample = store.sample("r")
    kept = {p for p, v in plain.visits.items() if v > 0}
    assert sample.n_nodes == len(kept) + 1
    for prefix in kept:
        node = sample.find(alphabet.decode(prefix))
        assert node > 0
        assert (int(sample.positive[node]), int(sample.negative[node])) == (
            plain.paid.get(prefix, 0),
            plain.visits[prefix] - plain.paid.get(prefix, 0),
        )


def test_counts_widen_to_int64_before_they_could_overflow(monkeypatch):
    import nmrl.learn.trace_store as module

    monkeypatch.setattr(module, "_COUNT_LIMIT", 3)
    store = TraceStore(AB, ["r"])
    for _ in range(5):
        store.add("ab", [None, "r"])
    assert store._visits.dtype == np.int64 and store._paid["r"].dtype == np.int64
    assert store.counts("ab", "r") == (5, 0) and store.counts("a", "r") == (0, 5)


def test_a_store_takes_about_twenty_bytes_a_node():
    alphabet = Alphabet.events([f"s{i}" for i in range(8)])
    store = TraceStore(alphabet, ["r", "q"])
    rng = np.random.default_rng(0)
    for _ in range(2000):
        store.add_indices(rng.integers(0, 8, 30).tolist(), [None] * 30)
    # int32 parent, first child, next sibling, visits; int8 symbols; two int32 counts
    assert store.nbytes == (4 * 4 + 1 + 2 * 4) * store._parent.size
    assert store.n_nodes > 0.9 * 2000 * 30 - 8**4  # nearly every step a new prefix


def test_a_bound_on_negatives_needs_them_recorded_from_the_start():
    store = TraceStore(AB)
    store.add("ab", [None, None])
    with pytest.raises(LearningError, match="made without max_negatives"):
        store.max_negatives = 5
    store.add("ab", [None, "r"])
    bounded = TraceStore(AB, max_negatives=1)
    bounded.add("a", [None])
    bounded.max_negatives = 3  # recorded: it may change
    bounded.add("b", [None])
    assert bounded.n_traces == 2


@given(
    k=st.sampled_from([2, 3, 200]),
    data=st.data(),
    max_negatives=st.none() | st.integers(0, 3),
    bound=st.none() | st.integers(1, 4),
    noise=st.booleans(),
)
def test_merging_on_the_stores_tree_is_merging_on_its_sample(k, data, max_negatives, bound, noise):
    """EDSM and RPNI read a store's own tree (its insertion numbering, its
    forgotten prefixes left out) and learn what they learn from the store's
    sample (numbered length-lexicographically, compacted), retries and
    conflicts included; so does the agents' retry policy."""
    from nmrl.agents.sources.edsm import edsm_retrying
    from nmrl.learn import edsm, rpni

    symbols = st.integers(0, k - 1) if k < 10 else st.sampled_from([0, 1, 7, 150, 199])
    target = data.draw(dfas(alphabet=Alphabet.events([f"s{i}" for i in range(k)]), max_states=4))
    episodes = data.draw(st.lists(st.lists(symbols, max_size=9), max_size=25))
    store = TraceStore(target.alphabet, ["r"], max_negatives=max_negatives)
    for episode in episodes:
        word = target.alphabet.decode(episode)
        paid = paid_labels(target, word)
        if noise and len(word) > 4:  # a label flipped deep in some traces: conflicts
            paid[-1] = None if paid[-1] else "r"
        store.add(word, paid)
    sample, tree = store.sample("r"), store.prefix_tree("r")

    def outcome(learner, source, **options):
        try:
            return learner(source, **options)
        except LearningError as error:
            return str(error)

    for learner, options in [
        (edsm, {}),
        (edsm, {"weighted": False, "unseen": "self-loop"}),
        (rpni, {}),
        (edsm, {"max_hypothesis_states": bound, "retries": 2}),
    ]:
        assert outcome(learner, tree, **options) == outcome(learner, sample, **options)
    if bound is not None:
        learned = edsm_retrying(store, "r", bound, 3)
        if learned is not None:  # the bound on negatives it settled on gives that DFA
            dfa, negative_length = learned
            if negative_length is None:
                assert dfa == edsm(sample, max_hypothesis_states=bound)
            else:
                restricted = sample.restricted(max_negative_length=negative_length)
                assert dfa == edsm(restricted, max_hypothesis_states=bound)


def test_a_trees_counts_leave_out_what_the_sample_leaves_out():
    store = TraceStore(AB, ["r"], max_negatives=1)
    store.add("aab", [None, None, None])  # forgotten once the next negative comes
    store.add("ab", [None, "r"])
    store.add("b", [None])
    count, absent, conflict, longest = store.prefix_tree("r").counts()
    words = {store._find(AB.encode(w).tolist()): w for w in ["", "a", "aa", "aab", "ab", "b"]}
    assert {w: int(count[v]) for v, w in words.items()} == {
        "": 0, "a": -1, "aa": absent, "aab": absent, "ab": 1, "b": -1,
    }  # fmt: skip
    assert (conflict, longest) == (-1, 1)
    count = store.prefix_tree("r").counts(max_negative_length=0)[0]
    assert [int(count[v]) for v, w in words.items() if w in ("a", "b")] == [0, absent]


def test_state_merging_learns_from_a_store_of_more_than_127_symbols():
    from nmrl.learn import edsm
    from nmrl.learn.edsm import warm_up

    warm_up(300)  # compiles the int16-symbol kernels
    alphabet = Alphabet.events([f"s{i}" for i in range(300)])
    store = TraceStore(alphabet, ["r"])
    assert store._symbol.dtype == np.int16
    for word in (["s299", "s0"], ["s0", "s299"], ["s0"], ["s299"]):
        store.add(word, [None, "r"][: len(word)] if word[0] == "s299" else [None] * len(word))
    dfa = edsm(store.prefix_tree("r"))
    assert dfa == edsm(store.sample("r"))
    assert dfa.accepts(["s299", "s0"]) and not dfa.accepts(["s0", "s299"])
