"""The state limit: every growing construction stops just past it, on both engine paths."""

from collections import deque

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.automata import (
    DEFAULT_MAX_STATES,
    DFA,
    Alphabet,
    _engine,
    concatenate,
    max_states,
    random_dfa,
    reverse,
    star,
    state_limit,
)
from nmrl.cli import main
from nmrl.errors import AutomatonError, SpecLimitError, StateLimitError
from nmrl.spec import parse_spec
from nmrl.spec.compile import compile_body
from nmrl.spec.parser import parse_body

AB = Alphabet.events(["a", "b", "c"])
PQ = Alphabet.propositions(["a", "b"])


def _paths(monkeypatch: pytest.MonkeyPatch, path: str) -> None:
    limit = 0 if path == "compiled" else 1 << 62
    monkeypatch.setattr(_engine, "_KERNEL_CELLS", limit)
    monkeypatch.setattr(_engine, "_LOADED_KERNEL_CELLS", limit)


def _threshold(build, start: int) -> int:
    """The smallest limit under which ``build()`` does not raise StateLimitError."""
    low, high = 0, start  # build fails at low (no automaton has 0 states) and works at high
    with state_limit(high):
        build()
    while high - low > 1:
        middle = (low + high) // 2
        try:
            with state_limit(middle):
                build()
        except StateLimitError as err:
            assert err.limit == middle
            low = middle
        else:
            high = middle
    return high


def _reachable_pairs(x: DFA, y: DFA) -> int:
    """The pairs of states of ``x`` and ``y`` reachable together (plain breadth-first search)."""
    start = (x.initial, y.initial)
    seen = {start}
    queue = deque([start])
    while queue:
        p, q = queue.popleft()
        for symbol in range(len(x.alphabet)):
            pair = (int(x.delta[p][symbol]), int(y.delta[q][symbol]))
            if pair not in seen:
                seen.add(pair)
                queue.append(pair)
    return len(seen)


dfas = st.builds(
    lambda n, seed: random_dfa(AB, n, seed=seed),
    st.integers(1, 12),
    st.integers(0, 2**32 - 1),
)


@given(dfas, dfas)
def test_a_product_stops_just_past_its_reachable_pairs_on_both_paths(x, y):
    pairs = _reachable_pairs(x, y)
    with pytest.MonkeyPatch.context() as monkeypatch:
        for path in ("interpreted", "compiled"):
            _paths(monkeypatch, path)
            for product in (x & y, x | y, x ^ y, x - y):
                assert product.n_states <= pairs
            assert _threshold(lambda: x & y, pairs) == pairs, path
            assert _threshold(lambda: x - y, pairs) == pairs, path


@pytest.mark.parametrize("seed", range(3))
def test_a_larger_product_stops_just_past_its_reachable_pairs_on_both_paths(seed):
    # Large enough for numpy's breadth-first exploration, not the small-table one.
    x, y = random_dfa(AB, 40, seed=seed), random_dfa(AB, 45, seed=seed + 100)
    pairs = _reachable_pairs(x, y)
    assert pairs * len(AB) > 4 * _engine._SMALL_CELLS
    with pytest.MonkeyPatch.context() as monkeypatch:
        for path in ("interpreted", "compiled"):
            _paths(monkeypatch, path)
            assert _threshold(lambda: x ^ y, pairs) == pairs, path


@given(dfas, dfas)
def test_subset_constructions_stop_past_the_states_they_build_on_both_paths(x, y):
    with pytest.MonkeyPatch.context() as monkeypatch:
        for path in ("interpreted", "compiled"):
            _paths(monkeypatch, path)
            # By Brzozowski's theorem the sets that reversal builds are the
            # states of the minimal DFA: the limit is met exactly there.
            assert _threshold(lambda: reverse(x), 1 << 16) == reverse(x).n_states, path
            # Star and concatenation build a complete DFA of their language
            # before minimising it (the kernels drop dead states and merge
            # universal ones, so the two paths may build different numbers).
            assert _threshold(lambda: star(x), 1 << 16) >= star(x).n_states, path
            built = _threshold(lambda: concatenate(x, y), 1 << 16)
            assert built >= concatenate(x, y).n_states, path


@pytest.mark.parametrize("path", ["interpreted", "compiled"])
@pytest.mark.parametrize(
    ("language", "body", "column"),
    [
        # F over a 9-state argument builds 65 sets: located at F, not at its argument.
        ("ltlf", "G (b -> X a) & F (a & X X X X X X b)", 16),
        ("ltlf", "(a U b) | !F (a & X X X X X X b)", 12),
        # A subset construction deep inside a regex.
        ("regex", "[b]* (any* a any{5}) b", 7),
    ],
)
def test_the_innermost_expression_past_the_limit_is_located(
    monkeypatch, path, language, body, column
):
    _paths(monkeypatch, path)
    parsed = parse_body(body, language)
    assert compile_body(parsed, language, PQ, max_states=1000).n_states > 1
    with pytest.raises(SpecLimitError) as caught:
        compile_body(parsed, language, PQ, max_states=40)
    assert (caught.value.line, caught.value.column) == (1, column)
    assert "more than 40 states" in caught.value.message and "--max-states" in caught.value.message


def test_ppltl_products_stop_at_the_limit_too():
    body = parse_body("O (a & Y Y Y Y b) & (a S b)", "ppltl")
    assert compile_body(body, "ppltl", PQ).n_states == 25
    with pytest.raises(SpecLimitError) as caught:
        compile_body(body, "ppltl", PQ, max_states=12)
    assert caught.value.line == 1 and caught.value.column is not None


def test_parse_spec_reports_the_limit_in_the_file_with_a_caret():
    text = "alphabet propositions { a b }\nreward r = 1 ltlf { F (a & X X X X X X b) }\n"
    assert parse_spec(text).rewards["r"].dfa.n_states == 65
    with pytest.raises(SpecLimitError) as caught:
        parse_spec(text, filename="big.nmr", max_states=64)
    lines = str(caught.value).splitlines()
    assert lines[0].startswith("big.nmr:2:21: error: the expression that starts here needs")
    assert lines[2] == "  " + " " * 20 + "^"


def test_the_cli_exits_2_past_the_limit_and_accepts_a_higher_one(tmp_path, capsys):
    spec = tmp_path / "big.nmr"
    spec.write_text("alphabet propositions { a b }\nreward r = 1 ltlf { F (a & X X X X X X b) }\n")
    assert main(["compile", str(spec), "--max-states", "50"]) == 2
    err = capsys.readouterr().err
    assert f"{spec}:2:21: error:" in err and "more than 50 states" in err and "Traceback" not in err
    assert main(["check", str(spec), "--trace", "a {} {} {} {} {} b", "--max-states", "50"]) == 2
    capsys.readouterr()
    assert main(["compile", str(spec), "--max-states", "100"]) == 0
    assert "65 states" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:  # argparse's error
        main(["compile", str(spec), "--max-states", "0"])
    assert exit_.value.code == 2
    assert "argument --max-states: must be at least 1, not 0" in capsys.readouterr().err


def test_state_limit_is_checked_and_restored():
    assert max_states() == DEFAULT_MAX_STATES
    with state_limit(10) as limit:
        assert limit == max_states() == 10
        with state_limit(None) as inner:
            assert inner == 10
        with pytest.raises(StateLimitError), state_limit(3):
            star(random_dfa(AB, 8, seed=1))
        assert max_states() == 10
    assert max_states() == DEFAULT_MAX_STATES
    for bad in (0, -1, 2.5, True, "10"):
        with pytest.raises(AutomatonError, match="positive integer"), state_limit(bad):
            pass


def test_the_kernels_stop_rather_than_build_past_the_limit():
    # Checking the result afterwards would give the same error; stopping early
    # is what keeps a construction of 2^30 sets from running out of memory.
    kernels = _engine._kernels()
    x = random_dfa(AB, 10, seed=3)
    table = _engine._int32(x.delta)
    accepting = _engine._flags(x.accepting)
    first = np.flatnonzero(accepting).astype(np.int64)
    start = np.zeros(x.n_states, dtype=bool)
    start[x.initial] = True
    every = np.ones(x.n_states, dtype=bool)
    weights = _engine._hash_coefficients(3)
    classes = np.arange(3, dtype=np.int64)
    rule = np.zeros((3, 2, 2, 2), dtype=bool)
    builds = {
        "product": lambda limit: kernels.product(table, table[::-1].copy(), 0, 0, limit)[0],
        "product_minimal": lambda limit: kernels.product_minimal(
            table, classes, accepting, 0, table, classes, ~accepting, 1, 2, 8, weights, limit
        )[0],
        "product_with_bit": lambda limit: kernels.product_with_bit(
            table, table, 0, 1, accepting, accepting, rule, limit
        )[0],
        "image_subsets": lambda limit: kernels.image_subsets(
            table, every, x.initial, first, accepting, limit
        )[0],
        "preimage_subsets": lambda limit: kernels.preimage_subsets(table, first, start, limit)[0],
    }
    for name, build in builds.items():
        whole = len(build(1 << 20))  # product_minimal: the minimal product, no larger
        assert whole > 3, name
        if name != "product_minimal":
            assert len(build(whole)) == whole, name
        assert len(build(whole - 1)) == 0, name
