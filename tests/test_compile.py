"""Compiled DFAs against the reference semantics, and canonicity of the compilers."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet
from nmrl.spec import ast, compile_body, in_language, parse_body
from nmrl.spec.compile import compile_regex
from nmrl.testing import alphabets, bodies, words

# Every test here runs on both paths of the automata engine (see conftest).
pytestmark = pytest.mark.usefixtures("engine_path")

LANGS = ast.LANGUAGES
small = alphabets(max_size=3)


@pytest.mark.parametrize("language", LANGS)
@given(data=st.data())
def test_compiled_dfa_agrees_with_the_reference_semantics(language, data):
    ab = data.draw(small)
    body = data.draw(bodies(language, ab.names, max_leaves=7))
    dfa = compile_body(body, language, ab)
    assert dfa.is_minimal()
    assert not dfa.accepts(())
    for word in data.draw(st.lists(words(ab, min_size=1, max_size=7), min_size=1, max_size=12)):
        props = [ab.propositions_of(ab.index(s)) for s in word]
        assert dfa.accepts(word) == in_language(body, language, props), (
            ast.to_text(body, language),
            word,
        )


@given(data=st.data())
def test_regex_dfa_keeps_the_empty_word_before_the_reward_drops_it(data):
    ab = data.draw(small)
    body = data.draw(bodies("regex", ab.names))
    assert compile_regex(body, ab).accepts(()) == in_language(body, "regex", [])


EQUIVALENT = [
    ("ltlf", "F p", "true U p"),
    ("ltlf", "G p", "! F ! p"),
    ("ltlf", "p R q", "!(!p U !q)"),
    ("ltlf", "p W q", "(p U q) | G p"),
    ("ltlf", "WX p", "last | X p"),
    ("ltlf", "X p", "!last & WX p"),
    ("ltlf", "F last", "true"),
    ("ltlf", "G F p", "F (last & p)"),
    ("ppltl", "O p", "true S p"),
    ("ppltl", "H p", "! O ! p"),
    ("ppltl", "WY p", "first | Y p"),
    ("ppltl", "O first", "true"),
    ("regex", "(a | b)*", "any*"),
    ("regex", "~none", "any*"),
    ("regex", "a{2,3}", "a a | a a a"),
    ("regex", "a+", "a a*"),
    ("regex", "[a & !a]", "none"),
    ("regex", "~(any* b any*)", "a*"),
]


@pytest.mark.parametrize(("language", "left", "right"), EQUIVALENT)
def test_equivalent_bodies_give_identical_dfas(language, left, right):
    ab = Alphabet.events(["a", "b"]) if language == "regex" else Alphabet.propositions(["p", "q"])
    assert compile_body(parse_body(left, language), language, ab) == compile_body(
        parse_body(right, language), language, ab
    )


@pytest.mark.parametrize(
    ("ltlf", "ppltl", "regex"),
    [
        ("F p", "O p", "any* [p] any*"),
        ("p U q", None, "[p]* [q] any*"),
        ("G !p", "H !p", "[!p]+"),
        ("F (p & last)", "p", "any* [p]"),
    ],
)
def test_same_language_across_the_three_languages(ltlf, ppltl, regex):
    ab = Alphabet.propositions(["p", "q"])
    target = compile_body(parse_body(regex, "regex"), "regex", ab)
    assert compile_body(parse_body(ltlf, "ltlf"), "ltlf", ab) == target
    if ppltl is not None:
        assert compile_body(parse_body(ppltl, "ppltl"), "ppltl", ab) == target


@pytest.mark.parametrize(
    ("text", "language", "states"),
    [
        ("any* a1{4} a3", "regex", 6),
        ("any* a3 a3 a2", "regex", 4),
        ("a1 U (a2 U (a3 U a4))", "ltlf", 5),
        ("O (a1 & Y O a2)", "ppltl", 3),
    ],
)
def test_known_sizes(text, language, states):
    ab = Alphabet.events(["a1", "a2", "a3", "a4"])
    assert compile_body(parse_body(text, language), language, ab).n_states == states


def test_ltlf_on_events_follows_one_event_per_step():
    ab = Alphabet.events(["a", "b"])
    dfa = compile_body(parse_body("a & b", "ltlf"), "ltlf", ab)
    assert dfa.is_empty()
    assert dfa == DFA.empty(ab)


# Propositional sub-formulas are compiled as one-step conditions, and F, G, U
# (O, H, S) over them have direct constructions. `& (last | !last)` (`first`
# in the past) makes an argument non-propositional with the same meaning, so
# the general constructions give the DFA to compare with.
PROPOSITIONAL_CASES = [
    ("ltlf", "F {0}"),
    ("ltlf", "G {0}"),
    ("ltlf", "{0} U {1}"),
    ("ltlf", "{1} R {0}"),
    ("ltlf", "{0} W {1}"),
    ("ltlf", "X {0} & {1}"),
    ("ppltl", "O {0}"),
    ("ppltl", "H {0}"),
    ("ppltl", "{0} S {1}"),
    ("ppltl", "Y {0} | {1}"),
]
PROPOSITIONAL_ARGS = [("p", "q"), ("!p & q", "p -> q"), ("true", "p <-> q"), ("false", "!q")]


@pytest.mark.parametrize(("language", "template"), PROPOSITIONAL_CASES)
@pytest.mark.parametrize("args", PROPOSITIONAL_ARGS)
@pytest.mark.parametrize("kind", ["events", "propositions"])
def test_propositional_arguments_match_the_general_constructions(language, template, args, kind):
    ab = Alphabet.events(["p", "q", "r"]) if kind == "events" else Alphabet.propositions(["p", "q"])
    marker = "(last | !last)" if language == "ltlf" else "(first | !first)"
    direct_text = template.format(*(f"({a})" for a in args))
    direct = compile_body(parse_body(direct_text, language), language, ab)
    wrapped = template.format(*(f"(({a}) & {marker})" for a in args))
    general = compile_body(parse_body(wrapped, language), language, ab)
    assert direct == general
