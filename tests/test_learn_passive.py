"""EDSM, RPNI and the Abbadingo format."""

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet, random_dfa
from nmrl.errors import FormatError, LearningError
from nmrl.learn import (
    Sample,
    TraceStore,
    _merging,
    abbadingo_problem,
    abbadingo_sample,
    edsm,
    read_abbadingo,
    rpni,
    write_abbadingo,
)
from nmrl.learn.edsm import attempt_merging, merge_retrying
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


# A sample whose negatives need more than 2 states: the retries leave them all
# out and learn the one-state universal DFA, which the sample refutes.
REFUTING = [
    ((), True), (("a", "b"), False), (("a", "a", "b", "b"), True),
    (("b", "a", "b", "a", "b", "a"), True), (("b",), True), (("b", "a"), True),
    (("b", "b", "b"), True), (("a", "b", "b"), False), (("b", "b", "a", "a", "a", "a", "a", "a"), True),
]  # fmt: skip


def test_a_retry_the_sample_refutes_gives_way_to_a_larger_dfa_that_fits():
    sample = Sample.from_words(AB, REFUTING)
    paper = edsm(sample, max_hypothesis_states=2, retries=3)
    assert sample.inconsistency(paper) == ("a", "b")
    fits = edsm(sample, max_hypothesis_states=2, retries=3, consistent_states=6)
    assert sample.inconsistency(fits) is None
    assert fits.n_states > paper.n_states
    # Not within the bound: the refuted DFA stays.
    assert edsm(sample, max_hypothesis_states=2, retries=3, consistent_states=2) == paper
    with pytest.raises(LearningError, match="consistent_states must be at least 1"):
        edsm(sample, consistent_states=0)


@given(drawn=samples(), bound=st.integers(1, 3), wide=st.integers(0, 6))
def test_a_refuted_dfa_is_kept_only_when_none_that_fits_is_found(drawn, bound, wide):
    _, sample = drawn
    tree = sample.prefix_tree()
    args = (tree, _merging.EDSM, bound, 3, "sink", True, 0)
    paper = merge_retrying(*args)
    got = merge_retrying(*args, consistent_states=bound + wide)
    if paper is None or paper[1] is None or tree.first_wrong(paper[0]) < 0:
        assert got == paper  # nothing left out, or nothing refuted: the paper's policy
        return
    # The paper's attempts, and what they cost: the budget of the one that
    # learns from every word.
    spent, length = 0, None
    while True:
        attempt = attempt_merging(tree, _merging.EDSM, bound, "sink", True, 0, length)
        spent += attempt.work
        if attempt.dfa is not None:
            break
        length = (attempt.longest if length is None else length) // 2
    assert (attempt.dfa, length) == paper
    fits = attempt_merging(tree, _merging.EDSM, bound + wide, "sink", True, 0, max_work=spent).dfa
    if fits is None:
        assert got == paper
    else:
        assert got == (fits, None)
        assert sample.inconsistency(fits) is None
        assert fits == attempt_merging(tree, _merging.EDSM, bound + wide, "sink", True, 0).dfa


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


def reference_merging(sample, order, weighted, max_red, plan=()):
    """Red/blue merging written plainly, over a dense child table: the
    compiled kernel (sparse, preorder layout, evidence bound) must agree with
    it decision for decision. The red states' transitions (red indices, -1
    where none) and positive counts, in promotion order, or None."""
    k, n = len(sample.alphabet), sample.n_nodes
    trans = [[-1] * k for _ in range(n)]
    for v in range(1, n):
        trans[int(sample.parent[v])][int(sample.symbol[v])] = v
    pos, neg = sample.positive.tolist(), sample.negative.tolist()

    def fold(red, blue, keep):
        undo, score, stack = [], 0, [(red, blue)]
        while stack:
            q, p = stack.pop()
            if pos[q] + pos[p] > 0 and neg[q] + neg[p] > 0:
                score = -1
                break
            for mine, theirs in ((pos[q], pos[p]), (neg[q], neg[p])):
                if mine and theirs:
                    score += min(mine, theirs) if weighted else 1
            undo.append((q, pos[q], neg[q]))
            pos[q], neg[q] = pos[q] + pos[p], neg[q] + neg[p]
            for a in range(k):
                if trans[p][a] >= 0:
                    if trans[q][a] < 0:
                        undo.append((q, a))
                        trans[q][a] = trans[p][a]
                    else:
                        stack.append((trans[q][a], trans[p][a]))
        if not keep:
            for entry in reversed(undo):
                if len(entry) == 3:
                    pos[entry[0]], neg[entry[0]] = entry[1], entry[2]
                else:
                    trans[entry[0]][entry[1]] = -1
        return score

    red, decision = [0], 0
    while True:
        blue = sorted(
            (trans[r][a], r, a)
            for r in red
            for a in range(k)
            if trans[r][a] >= 0 and trans[r][a] not in red
        )
        if not blue:
            break
        best = second = (-1, None, None)
        promote = None
        for b, parent, a in blue:
            mergeable = False
            for r in red:
                trans[parent][a] = r
                score = fold(r, b, keep=False)
                trans[parent][a] = b
                if score >= 0:
                    mergeable = True
                    if score > best[0]:
                        best, second = (score, (b, parent, a), r), best
                    elif score > second[0]:
                        second = (score, (b, parent, a), r)
                    if order == "rpni":
                        break
            if not mergeable:
                promote = b
                break
            if order == "rpni":
                break
        if promote is None:
            move = plan[decision] if decision < len(plan) else 0
            if move == 1 and second[1] is not None:
                best = second
            elif move == 2:
                promote = best[1][0]
            decision += 1
        if promote is not None:
            red.append(promote)
            if len(red) > max_red:
                return None
        else:
            (b, parent, a), r = best[1], best[2]
            trans[parent][a] = r
            fold(r, b, keep=True)
    index = {v: i for i, v in enumerate(red)}
    delta = [[index[trans[v][a]] if trans[v][a] >= 0 else -1 for a in range(k)] for v in red]
    return delta, [pos[v] for v in red]


@st.composite
def weighted_samples(draw):
    """Samples with repeated words (weights) and a few labelling errors."""
    target, _ = draw(samples())
    labelled = draw(
        st.lists(st.tuples(words(target.alphabet, max_size=8), st.booleans()), max_size=40)
    )
    pairs = []
    for word, flip in labelled:
        pairs.extend(
            [(word, target.accepts(word) != (flip and len(word) > 6))] * (1 + len(word) % 3)
        )
    sample = Sample.from_words(target.alphabet, pairs)
    return sample if sample.conflicts() is None else Sample.from_words(target.alphabet, [])


@settings(max_examples=400)
@given(
    sample=weighted_samples(),
    mode=st.sampled_from([("edsm", True), ("edsm", False), ("rpni", False)]),
    max_red=st.integers(1, 8),
    plan=st.lists(st.integers(0, 2), max_size=3),
    room=st.sampled_from([1, 2, 1 << 12]),
    most_deps=st.sampled_from([1, 1 << 16]),
)
def test_the_merging_kernel_makes_the_reference_merges(
    sample, mode, max_red, plan, room, most_deps
):
    import numpy as np

    from nmrl.learn import _merging
    from nmrl.learn.edsm import _run

    order, weighted = mode
    expected = reference_merging(sample, order, weighted, max_red, plan)
    code = _merging.EDSM if order == "edsm" else _merging.RPNI
    moves = np.array(plan, dtype=np.int8)
    delta, positive, _ = _run(
        sample, code, weighted, max_red, moves, check=True, room=room
    )  # every score the kernel keeps from round to round is folded again and compared;
    # a small room makes folds fill the undo log and the stack, and fold again
    if expected is None:
        assert positive.size == 0
    else:
        assert delta.tolist() == expected[0]
        assert positive.tolist() == expected[1]
    # Nor does the room change what is folded (the work that max_work bounds),
    # when scores are not kept (most_deps) either.
    small, large = (
        _run(sample, code, weighted, max_red, moves, most_deps=most_deps, room=r)
        for r in (room, 1 << 20)
    )
    assert small[2] == large[2]
    assert small[0].tolist() == large[0].tolist()


@settings(max_examples=150, deadline=None)
@given(
    target=dfas(max_states=6),
    seed=st.integers(0, 2**32 - 1),
    n_words=st.integers(20, 300),
    traces=st.booleans(),
    weighted=st.booleans(),
    noise=st.sampled_from([0.0, 0.05]),
    most_deps=st.sampled_from([4, 1 << 16]),
)
def test_the_scores_the_merging_kernel_keeps_are_those_a_fold_gives(
    target, seed, n_words, traces, weighted, noise, most_deps
):
    """Larger samples than the reference can check: words alone (their
    prefixes unlabelled), or an agent's traces (every prefix labelled, long),
    with some labelling errors, and folds with more than a few dependencies
    kept or not. Every score kept from an earlier round is folded again and
    compared, and the merges are those of folding every score afresh."""
    import numpy as np

    from nmrl.learn import _merging
    from nmrl.learn.edsm import _run

    rng = np.random.default_rng(seed)
    symbols = target.alphabet.symbols
    pairs = []
    for _ in range(n_words // 5 if traces else n_words):
        length = rng.integers(0, 40 if traces else 12)
        word = tuple(symbols[i] for i in rng.integers(len(symbols), size=length))
        for end in range(len(word) + 1) if traces else [len(word)]:
            pairs.append((word[:end], target.accepts(word[:end]) != (rng.random() < noise)))
    sample = Sample.from_words(target.alphabet, pairs)
    if sample.conflicts() is None:
        kept = _run(sample, _merging.EDSM, weighted, 12, _merging.GREEDY, True, most_deps)
        afresh = _run(sample, _merging.EDSM, weighted, 12, _merging.GREEDY, True, 0)
        assert [x.tolist() for x in kept[:2]] == [x.tolist() for x in afresh[:2]]
        cramped = _run(sample, _merging.EDSM, weighted, 12, _merging.GREEDY, True, most_deps, 1)
        assert [x.tolist() for x in cramped[:2]] == [x.tolist() for x in kept[:2]]


def test_the_kept_scores_hold_on_an_agents_own_samples(monkeypatch):
    """An EDSM agent's samples (every prefix of its traces labelled, one tree
    branching where the policy does) reach merges the small samples above
    rarely do: a node walked through before its parent was red, whose merge
    later moves a transition a kept score relied on. Every EDSM run of the
    agent folds its kept scores again and compares them."""
    import functools
    import sys

    import gymnasium as gym

    from nmrl.agents import make

    module = sys.modules["nmrl.learn.edsm"]
    monkeypatch.setattr(module, "_run", functools.partial(module._run, check=True))
    env = gym.make("nmrl/RobotWorld-v0", reward_spec="robot_world/reward4")
    agent = make("rmax+edsm", env, seed=0, epsilon_decay=1e-5, replan_interval=5_000)
    agent.learn(200_000)
    assert len(agent.automata) == 2  # it learned both, and no kept score was stale
