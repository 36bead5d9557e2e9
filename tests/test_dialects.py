"""LTLf in other tools' syntax: Spot's, read as Spot reads it."""

import random
import re

import pytest
from hypothesis import given, settings

from nmrl.automata import Alphabet
from nmrl.errors import SpecSemanticError, SpecSyntaxError
from nmrl.spec import compile_body, load_spec, parse_body, parse_spec
from nmrl.spec.dialects import dialect_text
from nmrl.spec.hoa import parse_hoa
from nmrl.testing import ltlf_formulas

PQR = Alphabet.propositions("pqr")


def ours(text, syntax="nmrl", alphabet=PQR):
    return compile_body(parse_body(text, "ltlf", syntax=syntax), "ltlf", alphabet)


@pytest.mark.parametrize(
    ("spot", "nmrl"),
    [
        ("X p", "WX p"),
        ("X[!] p", "X p"),
        ("X [!] p", "X p"),
        ("X[3] p", "WX WX WX p"),
        ("F[1:2] p", "WX (p | WX p)"),
        ("G[0:1] p", "p & WX p"),
        ("F[2:$] p", "WX WX F p"),
        ("GFp", "G F p"),
        ("XX[!]p & GF[1:2]q", "WX X p & G WX (q | WX q)"),
        ("FX(p) | Xtrue", "F WX p | WX true"),
        ("XFq & Gr", "WX F q & G r"),
        ("[]p -> <>q", "G p -> F q"),
        ("p && q || r", "(p & q) | r"),
        ("p /\\ q \\/ r", "(p & q) | r"),
        ("p * q + r", "(p & q) | r"),
        ("~p => q", "!p -> q"),
        ("p --> q <--> r", "p -> (q <-> r)"),
        ("p <=> q -> r", "p <-> (q -> r)"),
        ("p xor q & r", "!(p <-> (q & r))"),
        ("p | q xor r", "p | !(q <-> r)"),
        ("p ^ q -> r", "!(p <-> q) -> r"),
        ("p U q & r", "(p U q) & r"),
        ("p U q U r", "p U (q U r)"),
        ("p M q", "q U (p & q)"),
        ("p V q", "p R q"),
        ("p W q R r", "p W (q R r)"),
        ("!p U q", "(!p) U q"),
        ("X p U q", "(WX p) U q"),
        ("1 U p", "true U p"),
        ("p & 0", "false"),
        ('"p" & true', "p"),
    ],
)
def test_spot_syntax_reads_as_spot_reads_it(spot, nmrl):
    assert ours(spot, "spot") == ours(nmrl)


def test_operator_letters_glued_to_a_name_and_names_that_are_not():
    ab = Alphabet.propositions(["FX", "G1", "oo", "a_B"])
    assert ours("FX", "spot", ab) == ours("FX", alphabet=ab)
    assert ours("G1 & FG1", "spot", ab) == ours("G1 & F G1", alphabet=ab)
    assert ours("XFoo | Fa_B", "spot", ab) == ours("WX F oo | F a_B", alphabet=ab)
    spaced = Alphabet.propositions(["door open", "p"])
    assert parse_body('G "door open"', "ltlf", syntax="spot").arg.name == "door open"
    door = ours('G "door open"', "spot", spaced)
    assert door.accepts([{"door open"}, {"door open", "p"}]) and not door.accepts([{"p"}])


@pytest.mark.parametrize(
    ("text", "message", "where"),
    [
        ("p U", "unexpected the end of the formula", (1, 4)),
        ("p & (q | r", "expected ')'", (1, 11)),
        ("p\n  & q #", "unexpected character '#'", (2, 7)),
        ("{p;q}", "unexpected character '{'", (1, 1)),
        ("F[3:1] p", "the range [3:1] is empty", (1, 1)),
        ("p q", "unexpected 'q'", (1, 3)),
    ],
)
def test_bad_spot_formulas_are_located(text, message, where):
    with pytest.raises(SpecSyntaxError, match=re.escape(message)) as info:
        parse_body(text, "ltlf", syntax="spot", filename="f.ltl")
    assert (info.value.line, info.value.column) == where and info.value.filename == "f.ltl"


def test_a_spec_file_in_spot_syntax_with_errors_where_they_stand(tmp_path):
    text = "alphabet propositions { p q }\nreward r = 1 ltlf { GFp -> X[!] q }\n"
    spec = parse_spec(text, syntax="spot")
    assert spec.rewards["r"].dfa == ours("G F p -> X q", alphabet=Alphabet.propositions("pq"))
    # The same body in nmrl's syntax is an error: X[!] is not nmrl's.
    with pytest.raises(SpecSyntaxError):
        parse_spec(text)
    bad = "alphabet propositions { p q }\nreward r = 1 ltlf {\n  p U }\n"
    with pytest.raises(SpecSyntaxError, match="unexpected the end") as info:
        parse_spec(bad, syntax="spot", filename="bad.nmr")
    assert (info.value.filename, info.value.line, info.value.column) == ("bad.nmr", 3, 7)
    unknown = "alphabet propositions { p q }\nreward r = 1 ltlf { G s }\n"
    with pytest.raises(SpecSemanticError) as info:
        parse_spec(unknown, syntax="spot")
    assert (info.value.line, info.value.column) == (2, 23)
    path = tmp_path / "s.nmr"
    path.write_text(text)
    assert load_spec(path, syntax="spot").rewards["r"].dfa == spec.rewards["r"].dfa
    with pytest.raises(ValueError, match="syntax must be"):
        parse_spec(text, syntax="lydia-ish")
    with pytest.raises(ValueError, match="one of LTLf"):
        parse_body("a", "regex", syntax="spot")


@settings(max_examples=150, deadline=None)
@given(formula=ltlf_formulas(["p", "q", "Fr"], max_leaves=8))
def test_written_in_spot_syntax_and_read_back(formula):
    ab = Alphabet.propositions(["p", "q", "Fr"])
    text = dialect_text(formula, "spot")
    assert compile_body(parse_body(text, "ltlf", syntax="spot"), "ltlf", ab) == compile_body(
        formula, "ltlf", ab
    )


def test_past_operators_have_no_spot_form():
    with pytest.raises(ValueError, match="Once has no spot LTLf form"):
        dialect_text(parse_body("O p", "ppltl"), "spot")


spot = pytest.importorskip("spot", reason="Spot's wheel (spottl) is not installed")


def _respelled(text, rng):
    """Spot's text with Spot's other spellings of its operators, some X made strong."""
    swaps = [("&", ["&", "&&", "/\\", "*"]), ("|", ["|", "||", "\\/", "+"]),
             ("->", ["->", "=>", "-->"]), ("<->", ["<->", "<=>", "<-->"])]  # fmt: skip
    out = []
    i = 0
    while i < len(text):
        for op, spellings in sorted(swaps, key=lambda s: -len(s[0])):
            if text.startswith(op, i) and not (op == "->" and text.startswith("<->", i - 1)):
                out.append(rng.choice(spellings))
                i += len(op)
                break
        else:
            if text[i] == "X" and rng.random() < 0.5:
                out.append("X[!]")
            elif text[i] == "G" and rng.random() < 0.3:
                out.append("[]")
            else:
                out.append(text[i])
            i += 1
    return "".join(out)


def test_spot_itself_reads_random_formulas_as_nmrl_does():
    rng = random.Random(2026)
    formulas = spot.randltl(
        ["p", "q", "r"], seed=7, tree_size=(4, 16), simplify=0,
        ltl_priorities="xor=1,M=1,W=1,R=1,equiv=1,implies=1",
    )  # fmt: skip
    for checked, formula in enumerate(formulas):
        if checked == 80:
            break
        text = _respelled(formula.to_str("spot"), rng)
        theirs = spot.formula(text)
        automaton = spot.translate(spot.from_ltlf(theirs), "deterministic", "sbacc")
        expected = parse_hoa(spot.to_finite(automaton).to_str("hoa"), alphabet=PQR)
        assert ours(text, "spot") == expected, text


@settings(max_examples=60, deadline=None)
@given(formula=ltlf_formulas(["p", "q", "Fr"], max_leaves=8))
def test_spot_reads_what_nmrl_writes(formula):
    ab = Alphabet.propositions(["p", "q", "Fr"])
    text = dialect_text(formula, "spot")
    automaton = spot.translate(spot.from_ltlf(spot.formula(text)), "deterministic", "sbacc")
    theirs = parse_hoa(spot.to_finite(automaton).to_str("hoa"), alphabet=ab)
    assert theirs == compile_body(formula, "ltlf", ab), text
