import itertools
import json

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from nmrl.automata import (
    DFA,
    Alphabet,
    concatenate,
    plus,
    power,
    random_dfa,
    reverse,
    star,
    without_empty_word,
)
from nmrl.errors import AutomatonError, FormatError
from nmrl.testing import alphabets, dfas, words

# Every test here runs on both paths of the automata engine (see conftest).
pytestmark = pytest.mark.usefixtures("engine_path")

AB = Alphabet.events("ab")
small_alphabets = alphabets(max_size=2)


def all_words(alphabet, max_len):
    for n in range(max_len + 1):
        yield from itertools.product(alphabet.symbols, repeat=n)


def moore_classes(dfa):
    """Independent oracle: the number of Myhill-Nerode classes of the reachable part."""
    reach = {dfa.initial}
    frontier = [dfa.initial]
    while frontier:
        q = frontier.pop()
        for t in dfa.delta[q].tolist():
            if t not in reach:
                reach.add(t)
                frontier.append(t)
    states = sorted(reach)
    cls = {q: int(dfa.accepting[q]) for q in states}
    while True:
        sig = {q: (cls[q], *(cls[t] for t in dfa.delta[q].tolist())) for q in states}
        ids = {s: i for i, s in enumerate(sorted(set(sig.values())))}
        new = {q: ids[sig[q]] for q in states}
        if len(set(new.values())) == len(set(cls.values())):
            return len(set(new.values()))
        cls = new


def test_constructor_validates():
    with pytest.raises(AutomatonError, match="columns"):
        DFA(alphabet=AB, delta=[[0]], accepting=[])
    with pytest.raises(AutomatonError, match="entries"):
        DFA(alphabet=AB, delta=[[0, 2]], accepting=[])
    with pytest.raises(AutomatonError, match="initial"):
        DFA(alphabet=AB, delta=[[0, 0]], initial=1, accepting=[])
    with pytest.raises(AutomatonError, match="accepting"):
        DFA(alphabet=AB, delta=[[0, 0]], accepting=[3])
    with pytest.raises(AutomatonError, match="shape"):
        DFA(alphabet=AB, delta=[[0, 0]], accepting=np.array([True, False]))
    with pytest.raises(AutomatonError, match="rectangular"):
        DFA(alphabet=AB, delta=[[0, 0], [0]], accepting=[])


def test_tables_are_read_only():
    dfa = DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1])
    with pytest.raises(ValueError):
        dfa.delta[0, 0] = 0
    with pytest.raises(ValueError):
        dfa.accepting[0] = True


def test_run_trace_accepts():
    dfa = DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1])
    assert dfa.trace("abba") == (0, 1, 0, 0, 1)
    assert dfa.run("ab") == 0
    assert dfa.accepts("ba") and not dfa.accepts("")
    assert dfa.accepts_indices([1, 0])


def test_simple_languages():
    assert DFA.empty(AB).is_empty()
    assert DFA.universal(AB).accepts("") and DFA.universal(AB).accepts("abba")
    eps = DFA.epsilon(AB)
    assert eps.accepts("") and not eps.accepts("a")
    assert DFA.symbols(AB, [False, False]).is_empty()


@given(dfas(small_alphabets, max_states=8), st.data())
def test_minimize_preserves_language(dfa, data):
    minimal = dfa.minimize()
    for word in data.draw(st.lists(words(dfa.alphabet, max_size=8), max_size=20)):
        assert minimal.accepts(word) == dfa.accepts(word)


@given(dfas(small_alphabets, max_states=10))
def test_minimize_is_minimal_idempotent_and_canonical(dfa):
    minimal = dfa.minimize()
    assert minimal.n_states == moore_classes(dfa)
    assert minimal.is_minimal()
    assert minimal.initial == 0
    assert minimal.is_minimal()


@given(dfas(small_alphabets, max_states=8), st.randoms(use_true_random=False))
def test_equal_languages_give_identical_minimal_dfas(dfa, rnd):
    # Renumber the states at random and add an unreachable copy of everything.
    n = dfa.n_states
    perm = list(range(2 * n))
    rnd.shuffle(perm)
    delta = np.zeros((2 * n, len(dfa.alphabet)), dtype=np.int64)
    accepting = np.zeros(2 * n, dtype=bool)
    for copy in range(2):
        for q in range(n):
            delta[perm[q + copy * n]] = [perm[t + copy * n] for t in dfa.delta[q].tolist()]
            accepting[perm[q + copy * n]] = dfa.accepting[q]
    other = DFA(alphabet=dfa.alphabet, delta=delta, initial=perm[dfa.initial], accepting=accepting)
    assert other.minimize() == dfa.minimize()


@given(dfas(small_alphabets, max_states=6), st.data())
def test_boolean_operations_match_their_definitions(a, data):
    b = data.draw(dfas(a.alphabet, max_states=6))
    for word in data.draw(st.lists(words(a.alphabet, max_size=7), max_size=15)):
        x, y = a.accepts(word), b.accepts(word)
        assert (a & b).accepts(word) == (x and y)
        assert (a | b).accepts(word) == (x or y)
        assert (a ^ b).accepts(word) == (x != y)
        assert (a - b).accepts(word) == (x and not y)
        assert (~a).accepts(word) == (not x)


@given(dfas(small_alphabets, max_states=6), st.data())
def test_algebra_laws(a, data):
    b = data.draw(dfas(a.alphabet, max_states=6))
    assert ~(a & b) == (~a | ~b)
    assert ~(a | b) == (~a & ~b)
    assert ~~a == a.minimize()
    assert (a ^ b).is_empty() == a.equivalent(b)
    assert (a - b) == (a & ~b)
    assert (a & a) == a.minimize()


@given(dfas(small_alphabets, max_states=6), st.data())
def test_counterexample_is_a_shortest_difference(a, data):
    b = data.draw(dfas(a.alphabet, max_states=6))
    word = a.counterexample(b)
    if word is None:
        assert a.minimize() == b.minimize()
        return
    assert a.accepts(word) != b.accepts(word)
    for shorter in all_words(a.alphabet, len(word) - 1):
        assert a.accepts(shorter) == b.accepts(shorter)
    # Among words of that length, it is the first in alphabet order.
    for same in itertools.product(a.alphabet.symbols, repeat=len(word)):
        if same == tuple(word):
            break
        assert a.accepts(same) == b.accepts(same)


@given(dfas(small_alphabets, max_states=6))
def test_shortest_word(dfa):
    word = dfa.shortest_word()
    if word is None:
        assert dfa.is_empty()
        return
    assert dfa.accepts(word)
    for shorter in all_words(dfa.alphabet, len(word) - 1):
        assert not dfa.accepts(shorter)


def split_points(word):
    return [(word[:i], word[i:]) for i in range(len(word) + 1)]


@given(dfas(small_alphabets, max_states=5), st.data())
def test_concatenation_star_reverse_match_definitions(a, data):
    b = data.draw(dfas(a.alphabet, max_states=5))
    ab_ = concatenate(a, b)
    a_star = star(a)
    a_plus = plus(a)
    a_rev = reverse(a)

    def in_star(word, allow_empty):
        if not word:
            return allow_empty or a.accepts(())
        return any(
            a.accepts(word[:i]) and in_star(word[i:], True) for i in range(1, len(word) + 1)
        ) or (a.accepts(()) and a.accepts(word))

    for word in data.draw(st.lists(words(a.alphabet, max_size=6), max_size=12)):
        assert ab_.accepts(word) == any(
            a.accepts(u) and b.accepts(v) for u, v in split_points(word)
        )
        assert a_star.accepts(word) == in_star(word, True)
        assert a_plus.accepts(word) == in_star(word, False)
        assert a_rev.accepts(word) == a.accepts(tuple(reversed(word)))
    assert reverse(a_rev) == a.minimize()
    assert a_rev.is_minimal()


@given(
    dfas(small_alphabets, max_states=4),
    st.integers(0, 3),
    st.integers(0, 2),
    st.booleans(),
    st.data(),
)
def test_power(a, low, extra, unbounded, data):
    high = None if unbounded else low + extra
    p = power(a, low, high)

    def pieces(word, k):
        if k == 0:
            return len(word) == 0
        return any(a.accepts(word[:i]) and pieces(word[i:], k - 1) for i in range(len(word) + 1))

    for word in data.draw(st.lists(words(a.alphabet, max_size=5), max_size=10)):
        top = high if high is not None else low + len(word) + 1
        assert p.accepts(word) == any(pieces(word, k) for k in range(low, top + 1))


@given(dfas(small_alphabets, max_states=5))
def test_without_empty_word(a):
    b = without_empty_word(a)
    assert not b.accepts(())
    assert (a - DFA.epsilon(a.alphabet)) == b


def test_combining_different_alphabets_is_an_error():
    with pytest.raises(AutomatonError, match="different alphabets"):
        DFA.universal(AB) & DFA.universal(Alphabet.events("abc"))


def test_random_dfa_is_seeded():
    assert random_dfa(AB, 20, seed=7) == random_dfa(AB, 20, seed=7)
    assert random_dfa(AB, 20, seed=7) != random_dfa(AB, 20, seed=8)
    rng = np.random.default_rng(3)
    assert random_dfa(AB, 5, seed=rng).n_states == 5
    with pytest.raises(ValueError):
        random_dfa(AB, 0)


weird_names = st.text(
    alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), min_size=1, max_size=6
)
weird_alphabets = st.one_of(
    st.lists(weird_names, min_size=1, max_size=3, unique=True).map(Alphabet.events),
    st.lists(weird_names, min_size=1, max_size=2, unique=True).map(Alphabet.propositions),
)


@given(dfas(weird_alphabets, max_states=5))
def test_json_round_trip(dfa):
    assert DFA.from_json(json.dumps(dfa.to_json())) == dfa


@given(dfas(weird_alphabets, max_states=5))
def test_dot_round_trip_whatever_the_symbol_names(dfa):
    assert DFA.from_dot(dfa.to_dot(), alphabet=dfa.alphabet) == dfa


def test_dot_quotes_labels():
    ab = Alphabet.events(['say "hi"', "back\\slash", "a,b"])
    dot = DFA.universal(ab).to_dot()
    assert '\\"hi\\"' in dot and "back\\\\\\\\slash" in dot and "a\\\\,b" in dot


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ("{", "not JSON"),
        ("[]", "JSON object"),
        ({"alphabet": ["a"]}, "missing key"),
        (
            {"alphabet": ["a"], "states": 1, "initial": 0, "accepting": [], "delta": [[1]]},
            r"delta\[0\]\[0\]: expected a state from 0 to 0, got 1",
        ),
        (
            {"alphabet": ["a"], "states": 1, "initial": 0, "accepting": [], "delta": [[0, 0]]},
            r"delta\[0\]",
        ),
        (
            {"alphabet": ["a"], "states": "1", "initial": 0, "accepting": [], "delta": [[0]]},
            "states",
        ),
        (
            {"alphabet": ["a"], "states": 1, "initial": 0, "accepting": [True], "delta": [[0]]},
            "accepting",
        ),
    ],
)
def test_bad_json_names_the_problem(data, message):
    with pytest.raises(FormatError, match=message):
        DFA.from_json(data if isinstance(data, str) else json.dumps(data))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("digraph {", "not DOT"),
        ('digraph { 0 -> 0 [label="a, b"]; }', "__start"),
        ('digraph { __start -> 0; 0 -> 0 [label="a"]; }', "no transition"),
        ('digraph { __start -> 0; 0 -> 0 [label="a, b, c"]; }', "not a symbol"),
        ('digraph { __start -> 0; 0 -> 0 [label="a, b"]; 0 -> 0 [label="a"]; }', "two transitions"),
    ],
)
def test_bad_dot(text, message):
    with pytest.raises(FormatError, match=message):
        DFA.from_dot(text, alphabet=AB)


def test_hand_edited_dot_is_read():
    text = """
    // a comment
    digraph G { node [shape = doublecircle]; __start [shape=point]; __start -> 0;
      0 -> 1 [label = "a"] ; 0 -> 0 [label="b"]
      1 -> 1 [label="a, b"]; 0 [shape=circle] }
    """
    dfa = DFA.from_dot(text, alphabet=AB)
    assert dfa.accepting_states == (1,)
    assert dfa.accepts("ba") and not dfa.accepts("bb")


def test_to_networkx():
    dfa = DFA(alphabet=AB, delta=[[1, 0], [1, 0]], accepting=[1])
    g = dfa.to_networkx()
    assert sorted(g.edges(keys=True)) == [(0, 0, 1), (0, 1, 0), (1, 0, 1), (1, 1, 0)]
    assert g.nodes[0]["initial"] and g.nodes[1]["accepting"]
    assert g.graph["alphabet"] == AB


def test_large_alphabet_product_uses_symbol_classes():
    ab = Alphabet.propositions([f"p{i}" for i in range(12)])
    last_p0 = DFA(alphabet=ab, delta=np.tile(ab.holds("p0").astype(int), (2, 1)), accepting=[1])
    last_p11 = DFA(alphabet=ab, delta=np.tile(ab.holds("p11").astype(int), (2, 1)), accepting=[1])
    both = last_p0 & last_p11
    assert both.n_states == 2
    assert both.accepts([{"p0", "p11"}]) and not both.accepts([{"p0"}])


@given(st.data())
def test_equivalence_respects_states_added_by_relabelling(data):
    ab = data.draw(small_alphabets)
    a = data.draw(dfas(ab, max_states=6))
    assume(a.n_states > 1)
    assert a.equivalent(a.canonical())
    assert a.counterexample(a.minimize()) is None


@pytest.mark.parametrize("seed", [0, 5])
def test_large_random_dfas_reverse_and_minimise_consistently(seed):
    # Large sets of states (the dictionary path of the subset construction),
    # and deep partitions (the Hopcroft fallback after Moore's rounds).
    ab = Alphabet.events("abc")
    # Reversing a random DFA multiplies its size quickly (20 states give
    # thousands), and its sets hold more states than fit in one packed integer.
    dfa = random_dfa(ab, 20, seed=seed, accepting_probability=0.8)
    rev = reverse(dfa)
    assert reverse(rev) == dfa.minimize()
    rng = np.random.default_rng(seed)
    for _ in range(200):
        word = ab.decode(rng.integers(0, 3, size=rng.integers(0, 12)))
        assert rev.accepts(word[::-1]) == dfa.accepts(word)


@pytest.mark.parametrize("length", [1, 5, 60, 300])
def test_deep_chains_minimise_exactly(length):
    # Counting a fixed length needs as many Moore rounds as states: the
    # Hopcroft fallback takes over.
    from nmrl.automata._engine import hopcroft, hopcroft_blocks, moore_rounds

    ab = Alphabet.events("ab")
    n = length + 2
    delta = np.array([[min(q + 1, n - 1)] * 2 for q in range(n)])
    delta[length] = [length + 1, length + 1]
    accepting = np.zeros(n, dtype=bool)
    accepting[length] = True
    chain = DFA(alphabet=ab, delta=delta, accepting=accepting)
    padded = chain | DFA(alphabet=ab, delta=delta, accepting=accepting)
    assert padded.n_states == n == moore_classes(chain)
    blocks, count, stable = moore_rounds(chain.delta, chain.accepting, 3)
    assert stable == (length < 3)
    for finish in (hopcroft, hopcroft_blocks):
        _, n_blocks = finish(chain.delta, blocks)
        assert n_blocks == n


@given(dfas(small_alphabets, max_states=10))
def test_both_hopcroft_variants_agree_with_the_oracle(dfa):
    from nmrl.automata._engine import canonical_tables, hopcroft, hopcroft_blocks

    delta, accepting = canonical_tables(dfa.delta, dfa.accepting, dfa.initial)
    expected = moore_classes(dfa)
    for refine in (hopcroft, hopcroft_blocks):
        blocks, n_blocks = refine(delta, accepting.astype(np.int64))
        assert n_blocks == expected == len(set(blocks.tolist()))


def test_hash_collisions_fall_back_to_exact_comparison(monkeypatch):
    # Every hash equal: the grouping of columns and the Moore rounds must
    # notice and redo the work exactly.
    from nmrl.automata import _engine

    ab = Alphabet.propositions(["p", "q", "r", "s", "t", "u"])
    dfa = random_dfa(ab, 90, seed=4)
    expected = dfa.minimize()
    monkeypatch.setattr(
        _engine, "_row_hashes", lambda rows: np.zeros(rows.shape[0], dtype=np.uint64)
    )
    assert dfa.minimize() == expected
    assert moore_classes(dfa) == expected.n_states


def _two_chains(length: int) -> DFA:
    """States p and q that both enter chains B and C, on opposite symbols.

    B accepts after ``length`` more symbols and C after ``length + 1``, so
    telling p from q takes ``length + 2`` Moore rounds, and a Hopcroft that
    ignores which class enters a block cannot tell them apart at all.
    """
    ab = Alphabet.events("ab")
    b0, c0 = 3, 3 + length + 1
    sink = c0 + length + 2
    n = sink + 1
    delta = np.zeros((n, 2), dtype=np.int64)
    delta[0] = [1, 2]
    delta[1] = [b0, c0]  # p: a -> B, b -> C
    delta[2] = [c0, b0]  # q: a -> C, b -> B
    for q in range(b0, sink):
        end = q in (b0 + length, c0 + length + 1)
        delta[q] = sink if end else q + 1
    delta[sink] = sink
    accepting = np.zeros(n, dtype=bool)
    accepting[[b0 + length, c0 + length + 1]] = True
    return DFA(alphabet=ab, delta=delta, accepting=accepting)


def test_colliding_hopcroft_weights_fall_back_to_the_exact_hopcroft(monkeypatch):
    # All class weights zero: the compiled Hopcroft sees only whether a state
    # enters a block, not on which class, so it leaves p and q together. Its
    # check must notice, and the exact Hopcroft finishes.
    from nmrl.automata import _engine, _kernels

    dfa = _two_chains(20)
    expected = moore_classes(dfa)
    table, _ = dfa._compressed()
    zero = np.zeros(table.shape[1], dtype=np.uint64)
    *_, ok = _kernels.minimal(_engine._int32(table), dfa.accepting, 0, 8, zero)
    assert not ok
    monkeypatch.setattr(_engine, "_KERNEL_CELLS", 0)
    monkeypatch.setattr(_engine, "_hash_coefficients", lambda m: np.zeros(m, dtype=np.uint64))
    result = dfa.minimize()
    assert result.n_states == expected
    assert result.equivalent(dfa)


@given(data=st.data())
def test_the_one_word_subset_kernel_builds_the_generic_kernels_sets(data):
    """Up to 64 states the subset construction holds each set in one word; it
    must build the same sets, in the same order, and stop at the same limit."""
    from nmrl.automata import _kernels

    w = data.draw(st.integers(1, _kernels.BIT_STATES))
    m = data.draw(st.integers(1, 4))
    table = np.array(
        data.draw(st.lists(st.lists(st.integers(0, w - 1), min_size=m, max_size=m),
                           min_size=w, max_size=w)),
        dtype=np.int32,
    )  # fmt: skip
    flags = st.lists(st.booleans(), min_size=w, max_size=w)
    rule_mask = np.array(data.draw(flags), dtype=bool)
    final = np.array(data.draw(flags), dtype=bool)
    target = data.draw(st.integers(-1, w - 1))
    first = np.array(sorted(data.draw(st.sets(st.integers(0, w - 1), min_size=1))), dtype=np.int64)
    limit = data.draw(st.sampled_from([2, 10, 1000]))
    generic = _kernels.image_subsets(table, rule_mask, target, first, final, limit)
    small = _kernels.image_subsets_small(table, rule_mask, target, first, final, limit)
    assert np.array_equal(generic[0], small[0]) and np.array_equal(generic[1], small[1])
