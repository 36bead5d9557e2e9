"""HOA in and out: round trips, Spot's own output, located errors, and Spot itself where it installs."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import DFA, Alphabet
from nmrl.errors import AlphabetError, SpecFileError, SpecSemanticError, SpecSyntaxError
from nmrl.spec import compile_body, parse_body
from nmrl.spec.hoa import hoa_text, load_hoa, parse_hoa
from nmrl.testing import dfas

PQ = Alphabet.propositions("pq")
PQR = Alphabet.propositions("pqr")
EVENTS = Alphabet.events(["go", "stop", "wait"])


def same(ours, theirs, formula):
    """Equal DFAs, or a failure that shows the shortest word on which they differ."""
    word = ours.counterexample(theirs)
    assert word is None, (
        f"{formula}: nmrl and the tool differ on {word!r} (nmrl: {ours.accepts(word)})"
    )


def ltlf(formula, alphabet):
    return compile_body(parse_body(formula, "ltlf"), "ltlf", alphabet)


@settings(max_examples=60, deadline=None)
@given(dfa=st.sampled_from([PQ, PQR]).flatmap(lambda ab: dfas(ab, max_states=6)))
def test_round_trip_over_propositions(dfa):
    assert parse_hoa(hoa_text(dfa)) == dfa.minimize()


@settings(max_examples=40, deadline=None)
@given(dfa=dfas(EVENTS, max_states=6))
def test_round_trip_over_events_given_the_alphabet(dfa):
    text = hoa_text(dfa, name='events "go", "stop"')
    assert parse_hoa(text, alphabet=EVENTS) == dfa.minimize()
    assert parse_hoa(text) == dfa.minimize()  # its nmrl-alphabet header says so
    # Read as propositions, a valuation that is no event is rejected.
    props = parse_hoa(text, alphabet=Alphabet.propositions(EVENTS.names))
    assert not props.accepts([{"go", "stop"}]) and not props.accepts([set()])


def test_names_with_quotes_and_backslashes_survive():
    ab = Alphabet.propositions(['say "hi"', "back\\slash"])
    dfa = DFA(alphabet=ab, delta=[[0, 1, 0, 1], [1, 1, 1, 1]], accepting=[1])
    assert parse_hoa(hoa_text(dfa)) == dfa.minimize()


# F(a & X[!] b) and G(a -> F b) & F c, as Spot 2.13 writes them:
# spot.to_finite(spot.translate(spot.from_ltlf(f), "deterministic", "sbacc")).
SPOT_FINITE = """HOA: v1
States: 3
Start: 0
AP: 2 "a" "b"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: trans-labels explicit-labels state-acc complete
properties: deterministic
--BODY--
State: 0
[!0] 0
[0] 1
State: 1
[!0&!1] 0
[0&!1] 1
[1] 2
State: 2 {0}
[t] 2
--END--
"""

SPOT_FINITE_2 = """HOA: v1
States: 4
Start: 2
AP: 3 "c" "a" "b"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: trans-labels explicit-labels state-acc complete
properties: deterministic
--BODY--
State: 0 {0}
[!1 | 2] 0
[1&!2] 1
State: 1
[2] 0
[!2] 1
State: 2
[0&!1 | 0&2] 0
[0&1&!2] 1
[!0&!1 | !0&2] 2
[!0&1&!2] 3
State: 3
[0&2] 0
[0&!2] 1
[!0&2] 2
[!0&!2] 3
--END--
"""

# F(a & X[!] b) before to_finite: Spot's alive convention.
SPOT_ALIVE = """HOA: v1
States: 4
Start: 1
AP: 3 "alive" "a" "b"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: trans-labels explicit-labels state-acc deterministic weak
--BODY--
State: 0 {0}
[!0] 0
State: 1
[0&!1] 1
[0&1] 2
State: 2
[0&!1&!2] 1
[0&1&!2] 2
[0&2] 3
State: 3
[!0] 0
[0] 3
--END--
"""


def test_spot_output_is_read_as_spot_means_it():
    ab = Alphabet.propositions("ab")
    assert parse_hoa(SPOT_FINITE) == ltlf("F (a & X b)", ab)
    assert parse_hoa(SPOT_ALIVE) == ltlf("F (a & X b)", ab)
    cab = Alphabet.propositions("cab")
    assert parse_hoa(SPOT_FINITE_2) == ltlf("G (a -> F b) & F c", cab)
    # Over another order of the same propositions, or more of them.
    assert parse_hoa(SPOT_FINITE_2, alphabet=Alphabet.propositions("abcd")) == ltlf(
        "G (a -> F b) & F c", Alphabet.propositions("abcd")
    )


def test_nondeterminism_and_implicit_labels_are_read():
    # Two start states: "p first" or "q last"; and implicit labels (one
    # edge per valuation, in binary order) on states 2 and 3.
    text = """HOA: v1
States: 4
Start: 0
Start: 2
AP: 2 "p" "q"
Acceptance: 1 Inf(0)
--BODY--
State: 0
[0] 1
State: 1 {0}
[t] 1
State: 2
2 2 3 3
State: 3 {0}
2 2 3 3
--END--
"""
    dfa = parse_hoa(text)
    assert dfa == ltlf("p | F (q & last)", PQ)


def test_acceptance_conditions_on_state_marks():
    text = """HOA: v1
States: 3
Start: 0
AP: 1 "p"
Acceptance: 2 Fin(0) & Inf(1)
--BODY--
State: 0 {0 1}
[0] 1
[!0] 2
State: 1 {1}
[t] 0
State: 2 {0}
[t] 2
--END--
"""
    dfa = parse_hoa(text)
    assert dfa.accepts([{"p"}]) and not dfa.accepts([{"p"}, set()]) and not dfa.accepts([])
    assert not dfa.accepts([set()])


def test_aliases_and_comments():
    text = """HOA: v1 /* a comment */
States: 2
Start: 0
AP: 2 "p" "q"
Alias: @both 0 & 1
Alias: @either @both | !0 & 1 | 0 & !1
Acceptance: 1 Inf(0)
--BODY--
State: [@either] 0 "waiting"
1
State: 1 {0}
--END--
"""
    assert parse_hoa(text) == ltlf("(p | q) & last", PQ)


@pytest.mark.parametrize(
    ("text", "error", "message", "where"),
    [
        (
            "HOA: v1\nStates: 1\n--BODY--\nState: 0\n[0 & ] 0\n--END--\n",
            SpecSyntaxError,
            "unexpected ']'",
            (5, 6),
        ),
        (
            'HOA: v1\nAP: 1 "p"\n--BODY--\nState: 0\n[1] 0\n--END--\n',
            SpecSemanticError,
            "proposition 1 is not declared",
            (5, 2),
        ),
        (
            'HOA: v1\nAP: 2 "p"\n--BODY--\n--END--\n',
            SpecSemanticError,
            "declares 2 propositions but names 1",
            (2, 5),
        ),
        ("HOA: v1\nStart: 0&1\n--BODY--\n--END--\n", SpecSemanticError, "alternation", (2, 10)),
        (
            'HOA: v1\nAP: 1 "p"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0] 0 {0}\n--END--\n',
            SpecSemanticError,
            "marks on an edge",
            (6, 7),
        ),
        (
            'HOA: v1\nAP: 1 "p"\n--BODY--\nState: 0\n[@x] 0\n--END--\n',
            SpecSemanticError,
            "alias @x is not defined",
            (5, 2),
        ),
        (
            'HOA: v1\nStates: 1\nAP: 1 "p"\n--BODY--\nState: 0\n[0] 3\n--END--\n',
            SpecSemanticError,
            "state 3 is not below States: 1",
            (6, 5),
        ),
        ("HOA: v2\n--BODY--\n--END--\n", SpecSemanticError, "version v2", (1, 6)),
        (
            "HOA: v1\nTool-Mode: fast\n--BODY--\n--END--\n",
            SpecSemanticError,
            "header Tool-Mode: is not supported",
            (2, 1),
        ),
        (
            "HOA: v1\nnmrl-alphabet: letters\n--BODY--\n--END--\n",
            SpecSemanticError,
            "nmrl-alphabet: is followed by events or propositions",
            (2, 1),
        ),
        (
            'HOA: v1\nAP: 1 "p"\nAcceptance: 1 Inf(3)\n--BODY--\n--END--\n',
            SpecSemanticError,
            "acceptance set 3 is not declared",
            (3, 19),
        ),
    ],
)
def test_bad_input_is_located(text, error, message, where):
    with pytest.raises(error, match=message) as info:
        parse_hoa(text, filename="aut.hoa")
    assert (info.value.line, info.value.column) == where
    assert info.value.filename == "aut.hoa"


@settings(max_examples=300, deadline=None)
@given(
    cut=st.integers(0, len(SPOT_FINITE_2)),
    length=st.integers(0, 12),
    insert=st.text(alphabet='0123456789 &|!t[]{}()"@:-\nFInfAPStae', max_size=8),
)
def test_damaged_files_give_errors_never_tracebacks(cut, length, insert):
    text = SPOT_FINITE_2[:cut] + insert + SPOT_FINITE_2[cut + length :]
    try:
        parse_hoa(text, filename="damaged.hoa")
    except (SpecSyntaxError, SpecSemanticError) as error:
        assert error.filename == "damaged.hoa" and error.line is not None
    except AlphabetError:
        pass


def test_an_alphabet_without_a_proposition_of_the_file_is_refused():
    with pytest.raises(AlphabetError, match="'b' of the automaton is not in the alphabet"):
        parse_hoa(SPOT_FINITE, alphabet=Alphabet.propositions("a"))


def test_load_hoa(tmp_path):
    path = tmp_path / "aut.hoa"
    path.write_text(SPOT_FINITE)
    assert load_hoa(path) == ltlf("F (a & X b)", Alphabet.propositions("ab"))
    with pytest.raises(SpecFileError):
        load_hoa(tmp_path / "missing.hoa")


spot = pytest.importorskip("spot", reason="Spot's wheel (spottl) is not installed")


def _nmrl_syntax(formula):
    """Spot's fully parenthesised LTLf in nmrl's syntax (Spot's X is the weak next)."""
    text = formula.to_str("spot", parenth=True)
    for spot_op, ours in (("X[!]", "\0"), ("X", "WX"), ("\0", "X"), ("1", "true"), ("0", "false")):
        text = text.replace(spot_op, ours)
    return text


def test_spot_itself_on_random_ltlf_formulas():
    props = ["p", "q", "r"]
    alphabet = Alphabet.propositions(props)
    formulas = spot.randltl(
        props,
        seed=2026,
        tree_size=(4, 14),
        ltl_priorities="xor=0,M=0,equiv=1,implies=1",
        simplify=0,
    )
    checked = 0
    for formula in formulas:
        if checked == 60:
            break
        ours = ltlf(_nmrl_syntax(formula), alphabet)
        automaton = spot.translate(spot.from_ltlf(formula), "deterministic", "sbacc")
        finite = spot.to_finite(automaton).to_str("hoa")
        same(ours, parse_hoa(finite, alphabet=alphabet), formula)
        if "alive" in [str(ap) for ap in automaton.ap()]:  # (Spot drops it from constants)
            same(ours, parse_hoa(automaton.to_str("hoa"), alphabet=alphabet), formula)
        # And back: Spot reads nmrl's text, and writes it again as the same automaton.
        back = spot.automaton(hoa_text(ours)).to_str("hoa")
        same(ours, parse_hoa(back, alphabet=alphabet), formula)
        checked += 1
    assert checked == 60
