"""The public hypothesis strategies validate their arguments and draw what they promise."""

import pytest
from hypothesis import given
from hypothesis.errors import InvalidArgument

from nmrl.automata import Alphabet
from nmrl.spec import KEYWORDS, ast, parse_body, parse_spec
from nmrl.testing import alphabets, bodies, dfas, names, spec_texts, words

AB = Alphabet.events("ab")


@pytest.mark.parametrize(
    "make",
    [
        lambda: alphabets(min_size=0),
        lambda: alphabets(min_size=3, max_size=2),
        lambda: alphabets(kinds=("letters",)),
        lambda: words("ab"),
        lambda: words(AB, min_size=-1),
        lambda: dfas(AB, min_states=0),
        lambda: dfas(AB, min_states=4, max_states=3),
        lambda: dfas("ab"),
        lambda: bodies("ltl", ["p"]),
        lambda: bodies("ltlf", []),
        lambda: spec_texts(min_rewards=0),
        lambda: spec_texts(languages=("sql",)),
    ],
)
def test_bad_arguments_raise_invalid_argument(make):
    with pytest.raises(InvalidArgument):
        make().example()


@given(names())
def test_names_are_identifiers_not_keywords(name):
    assert name.isidentifier() and name not in KEYWORDS


@given(alphabets(kinds=("propositions",), min_size=2, max_size=3))
def test_alphabets_respect_bounds(ab):
    assert ab.kind == "propositions" and 2 <= len(ab.names) <= 3


@given(words(AB, min_size=2, max_size=4))
def test_words_respect_bounds(word):
    assert 2 <= len(word) <= 4 and set(word) <= {"a", "b"}


@given(dfas(AB, min_states=3, max_states=5))
def test_dfas_respect_bounds(dfa):
    assert 3 <= dfa.n_states <= 5 and dfa.alphabet == AB


@given(dfas(AB, max_states=6, minimal=True))
def test_minimal_dfas_are_minimal(dfa):
    assert dfa.is_minimal()


@pytest.mark.parametrize("language", ast.LANGUAGES)
@given(data=__import__("hypothesis").strategies.data())
def test_bodies_use_only_the_given_atoms(language, data):
    body = data.draw(bodies(language, ["x", "y"]))
    assert ast.atoms(body) <= {"x", "y"}
    assert parse_body(ast.to_text(body, language), language) == body


@given(spec_texts(AB, languages=("ppltl",), min_rewards=2, max_rewards=2))
def test_spec_texts_respect_arguments(text):
    spec = parse_spec(text)
    assert spec.alphabet == AB and len(spec.rewards) == 2
    assert {r.language for r in spec.rewards.values()} == {"ppltl"}
