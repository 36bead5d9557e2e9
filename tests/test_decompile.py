"""DFAs read back as regular expressions that compile to the same DFAs."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet
from nmrl.spec import compile_body, compile_regex, load_spec, parse_body
from nmrl.spec.decompile import dfa_ppltl, dfa_regex
from nmrl.testing import dfas

EVENTS = Alphabet.events(["a", "b", "c"])
PQ = Alphabet.propositions("pq")


def regex_dfa(text, alphabet):
    """The whole language of a regex, the empty word included."""
    return compile_regex(parse_body(text, "regex"), alphabet)


@settings(max_examples=200, deadline=None)
@given(dfa=st.sampled_from([EVENTS, PQ]).flatmap(lambda ab: dfas(ab, max_states=6)))
def test_the_regex_compiles_back_to_the_dfa(dfa):
    text = dfa_regex(dfa)
    assert regex_dfa(text, dfa.alphabet) == dfa.minimize(), text


@pytest.mark.parametrize(
    ("spec", "reward", "regex"),
    [
        ("bandit/reward1", "four_then_three", "any* a1{4} a3"),
        ("bandit/reward2", "four_then_three_delayed", "any* a1{4} a3 any{3}"),
        ("bandit/reward3", "three_three_two", "any* a3{2} a2"),
        ("robot_world/reward3", "pick_after_two_rights", "any* right noop* right noop* pick"),
        # A PPLTL spec (pick & Y O (clean & Y O clean)), read back as its regex.
        ("robot_world/reward1", "pick_after_cleaning", "any* clean any* clean any* pick"),
    ],
)
def test_the_papers_rewards_read_like_their_specs(spec, reward, regex):
    assert dfa_regex(load_spec(spec).rewards[reward].dfa) == regex


def test_the_edge_cases():
    assert dfa_regex(DFA.empty(EVENTS)) == "none"
    assert dfa_regex(DFA.epsilon(EVENTS)) == "eps"
    assert dfa_regex(DFA.universal(EVENTS)) == "any*"
    assert regex_dfa(dfa_regex(DFA.universal(PQ) - DFA.epsilon(PQ)), PQ) == (
        DFA.universal(PQ) - DFA.epsilon(PQ)
    )
    assert dfa_regex(regex_dfa("a any*", EVENTS)) == "a any*"
    assert dfa_regex(regex_dfa("any* a any* [b | c] any*", EVENTS)) == "any* a any* [!a] any*"
    assert dfa_regex(regex_dfa("[p & !q] q", PQ)) == "[p & !q] q"


@settings(max_examples=100, deadline=None)
@given(dfa=dfas(EVENTS, max_states=5))
def test_a_ppltl_formula_found_is_the_dfa(dfa):
    formula = dfa_ppltl(dfa)
    if formula is not None:
        assert compile_body(parse_body(formula, "ppltl"), "ppltl", EVENTS) == dfa.minimize()


def test_ppltl_of_the_papers_rewards():
    spec = load_spec("bandit/reward1")
    assert dfa_ppltl(spec.rewards["four_then_three"].dfa) == "a3 & Y (a1 & Y (a1 & Y (a1 & Y a1)))"
    assert dfa_ppltl(load_spec("bandit/reward2").rewards["four_then_three_delayed"].dfa) is None
    assert dfa_ppltl(regex_dfa("any* a any* b any*", EVENTS)) == "O (b & Y O a)"


def test_a_dfa_too_large_for_a_regex_is_refused():
    from nmrl.automata import random_dfa
    from nmrl.errors import AutomatonError

    big = random_dfa(EVENTS, 40, seed=3, minimal=True)
    with pytest.raises(AutomatonError, match="too large to write as a regular expression"):
        dfa_regex(big)
