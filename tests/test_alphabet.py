import numpy as np
import pytest

from nmrl.automata import Alphabet
from nmrl.errors import AlphabetError, FormatError


def test_events_alphabet_order_and_index():
    ab = Alphabet.events(["a1", "a2", "a3"])
    assert ab.symbols == ("a1", "a2", "a3")
    assert ab.index("a2") == 1
    assert ab.index({"a3"}) == 2
    assert ab.propositions_of(0) == frozenset({"a1"})
    assert ab.holds("a2").tolist() == [False, True, False]


def test_propositions_alphabet_is_binary_counting_in_declaration_order():
    ab = Alphabet.propositions(["p", "q", "r"])
    assert len(ab) == 8
    assert ab[0] == frozenset()
    assert ab[1] == frozenset({"p"})
    assert ab[2] == frozenset({"q"})
    assert ab[3] == frozenset({"p", "q"})
    assert ab[4] == frozenset({"r"})
    assert ab.index(["r", "p"]) == 5
    assert ab.holds("r").tolist() == [False] * 4 + [True] * 4


@pytest.mark.parametrize(
    "make",
    [
        lambda: Alphabet.events([]),
        lambda: Alphabet.events(["a", "a"]),
        lambda: Alphabet.events([""]),
        lambda: Alphabet.propositions([f"p{i}" for i in range(17)]),
        lambda: Alphabet(kind="letters", names=["a"]),  # type: ignore[arg-type]
    ],
)
def test_malformed_alphabets_are_rejected(make):
    with pytest.raises(AlphabetError):
        make()


def test_unknown_symbols_are_rejected_with_a_clear_message():
    with pytest.raises(AlphabetError, match="'x' is not an event"):
        Alphabet.events("ab").index("x")
    with pytest.raises(AlphabetError, match="unknown propositions"):
        Alphabet.propositions("pq").index({"z"})
    with pytest.raises(AlphabetError, match="set of propositions"):
        Alphabet.propositions("pq").index("p")
    assert "x" not in Alphabet.events("ab")


@pytest.mark.parametrize(
    "ab", [Alphabet.events(["x", "y z"]), Alphabet.propositions(["q", "p", "r"])]
)
def test_json_round_trip(ab):
    assert Alphabet.from_json(ab.to_json()) == ab


@pytest.mark.parametrize(
    "data", [[], "ab", [["p"], []], [[], ["p"], ["q"]], [[], ["p"], ["q"], ["q", "r"]], [1, 2]]
)
def test_bad_alphabet_json(data):
    with pytest.raises(FormatError):
        Alphabet.from_json(data)


def test_encode_decode():
    ab = Alphabet.propositions(["p", "q"])
    word = (frozenset({"q"}), frozenset(), frozenset({"p", "q"}))
    assert ab.encode(word).dtype == np.int32
    assert ab.decode(ab.encode(word)) == word
