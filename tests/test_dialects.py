"""LTLf in other tools' syntax: Spot's, read as Spot reads it."""

import random
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import Alphabet
from nmrl.errors import SpecSemanticError, SpecSyntaxError
from nmrl.spec import compile_body, load_spec, parse_body, parse_spec
from nmrl.spec.dialects import dialect_text
from nmrl.spec.hoa import parse_hoa
from nmrl.testing import ltlf_formulas, ppltl_formulas

PQR = Alphabet.propositions("pqr")


def same(ours, theirs, formula):
    """Equal DFAs, or a failure that shows the shortest word on which they differ."""
    word = ours.counterexample(theirs)
    assert word is None, (
        f"{formula}: nmrl and the tool differ on {word!r} (nmrl: {ours.accepts(word)})"
    )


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
        ("p U", "unexpected end of text; expected '('", (1, 4)),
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
    with pytest.raises(SpecSyntaxError, match="unexpected end of text") as info:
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
    with pytest.raises(ValueError, match="one of LTLf and PPLTL, not of regex"):
        parse_body("a", "regex", syntax="ltlf2dfa")


# Atoms each tool can name ("Fr": Spot would split it unless nmrl quotes it).
ROUND_TRIP_ATOMS = {
    "spot": ["p", "q", "Fr"], "ltlf2dfa": ["p", "q", "r_1"], "lydia": ["p", "tt1", "Door"],
}  # fmt: skip


@pytest.mark.parametrize("syntax", sorted(ROUND_TRIP_ATOMS))
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_written_in_a_dialect_and_read_back(syntax, data):
    atoms = ROUND_TRIP_ATOMS[syntax]
    formula = data.draw(ltlf_formulas(atoms, max_leaves=8))
    ab = Alphabet.propositions(atoms)
    text = dialect_text(formula, syntax)
    assert compile_body(parse_body(text, "ltlf", syntax=syntax), "ltlf", ab) == compile_body(
        formula, "ltlf", ab
    )


def test_past_operators_have_no_spot_form():
    with pytest.raises(ValueError, match="Once has no spot LTLf form"):
        dialect_text(parse_body("O p", "ppltl"), "spot")


@pytest.mark.parametrize(
    ("text", "nmrl"),
    [
        ("a -> b -> c", "(a -> b) -> c"),
        ("a <-> b <-> c", "(a & b & c) | (!a & !b & !c)"),
        ("a <=> b", "a <-> b"),
        ("a U b U c", "a U (b U c)"),
        ("a R b R c", "a R (b R c)"),
        ("a U b R c", "a U (b R c)"),
        ("a R b U c", "(a R b) U c"),
        ("G a & b", "(G a) & b"),
        ("GF a", "G F a"),
        ("X a & WX b", "X a & WX b"),
        ("~a || b && c => d", "(!a | (b & c)) -> d"),
        ("TRUE & Last | False", "(true & last) | false"),
        ("p1_x U p2", "p1_x U p2"),
    ],
)
def test_ltlf2dfa_syntax_reads_as_ltlf2dfa_reads_it(text, nmrl):
    atoms = sorted(set(re.findall(r"[a-z][a-z0-9_]*", nmrl)) - {"true", "false", "last"})
    ab = Alphabet.propositions(atoms or ["a"])
    assert ours(text, "ltlf2dfa", ab) == ours(nmrl, alphabet=ab)


@pytest.mark.parametrize(
    ("text", "where"),
    [("lastly", (1, 5)), ("Ga", (1, 1)), ("a U", (1, 4)), ("A & b", (1, 1)), ("GFa", (1, 2))],
)
def test_ltlf2dfa_refuses_what_ltlf2dfa_refuses(text, where):
    with pytest.raises(SpecSyntaxError) as info:
        parse_body(text, "ltlf", syntax="ltlf2dfa")
    assert (info.value.line, info.value.column) == where


def test_ltlf2dfa_cannot_name_every_atom():
    from nmrl.spec import ast

    for name in ("Door", "lastly", "true_door", "door open"):
        with pytest.raises(ValueError, match="cannot name the atom"):
            dialect_text(ast.Always(ast.Atom(name)), "ltlf2dfa")


@pytest.mark.parametrize(
    ("text", "nmrl"),
    [
        ("a U b | c", "a U (b | c)"),
        ("a | b U c", "(a | b) U c"),
        ("a U b U c", "(a U b) U c"),
        ("a -> b -> c", "a -> (b -> c)"),
        ("a <-> b -> c", "a <-> (b -> c)"),
        ("a -> b U c", "a -> (b U c)"),
        ("a U b R c", "a U (b R c)"),
        ("a R b U c", "(a R b) U c"),
        ("F a U b", "(F a) U b"),
        ("X[!] a & X b", "X a & WX b"),
        ("GFa V b", "(G F a) R b"),
        ("tt & true -> ff | false | end", "true -> false"),
        ("~a || b && c => last", "(!a | (b & c)) -> last"),
        ('"Door" & lastly', "Door & lastly"),
    ],
)
def test_lydia_syntax_reads_by_lydias_grammar(text, nmrl):
    atoms = sorted(set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", nmrl)) - {"true", "false", "last"})
    atoms = [a for a in atoms if a not in ("U", "R", "F", "G", "X", "WX")]
    ab = Alphabet.propositions(atoms or ["a"])
    assert ours(text, "lydia", ab) == ours(nmrl, alphabet=ab)


@pytest.mark.parametrize(("text", "where"), [("A & b", (1, 1)), ("a & (b", (1, 7)), ("1", (1, 1))])
def test_lydia_refuses_with_a_place(text, where):
    with pytest.raises(SpecSyntaxError) as info:
        parse_body(text, "ltlf", syntax="lydia")
    assert (info.value.line, info.value.column) == where


@pytest.mark.parametrize(
    ("text", "nmrl"),
    [
        ("a S b S c", "a S (b S c)"),
        ("a P b", "!(!a S !b)"),
        ("Y a & start", "Y a & first"),
        ("WY a | H b -> O c", "(WY a | H b) -> O c"),
        ("Start <=> ~Y TRUE", "first <-> !Y true"),
    ],
)
def test_ltlf2dfa_ppltl_reads_as_ltlf2dfa_reads_it(text, nmrl):
    ab = Alphabet.propositions("abc")
    theirs = parse_body(text, "ppltl", syntax="ltlf2dfa")
    assert compile_body(theirs, "ppltl", ab) == compile_body(parse_body(nmrl, "ppltl"), "ppltl", ab)


@settings(max_examples=100, deadline=None)
@given(formula=ppltl_formulas(["p", "q", "r_1"], max_leaves=8))
def test_ppltl_written_in_ltlf2dfa_syntax_and_read_back(formula):
    ab = Alphabet.propositions(["p", "q", "r_1"])
    text = dialect_text(formula, "ltlf2dfa")
    back = parse_body(text, "ppltl", syntax="ltlf2dfa")
    assert compile_body(back, "ppltl", ab) == compile_body(formula, "ppltl", ab), text


def test_ltlf2dfa_ppltl_refuses_what_it_refuses():
    with pytest.raises(SpecSyntaxError) as info:
        parse_body("a S b P c", "ppltl", syntax="ltlf2dfa")  # an S chain's right side is prefix
    assert (info.value.line, info.value.column) == (1, 7)


def _mona_dfa(text, alphabet):
    """The DFA of ltlf2dfa's MONA output (``to_dfa(mona_dfa_out=True)``), over non-empty words.

    MONA's state 0 only reads the empty prefix (ltlf2dfa draws the automaton
    from state 1); each transition gives one bit per free variable (the
    atoms, upper-cased), X for either.
    """
    variables = [v.lower() for v in re.search(r"free variables:(.*)", text).group(1).split()]
    accepting = {int(q) for q in re.search(r"Accepting states:(.*)", text).group(1).split()}
    moves = re.findall(r"State (\d+): ([01X]*) -> state (\d+)", text)
    n = 1 + max(max(int(a), int(b)) for a, _, b in moves)
    delta = [[0] * len(alphabet) for _ in range(n + 1)]
    for symbol in range(len(alphabet)):
        true = alphabet.propositions_of(symbol)
        bits = ["1" if v in true else "0" for v in variables]
        for q, pattern, t in moves:
            if all(p in ("X", b) for p, b in zip(pattern, bits, strict=True)):
                delta[int(q)][symbol] = int(t)
        delta[n][symbol] = delta[1][symbol]  # a fresh start: state 1 not accepting
    from nmrl.automata import DFA

    return DFA(alphabet=alphabet, delta=delta, initial=n, accepting=sorted(accepting)).minimize()


def test_ltlf2dfa_itself_on_random_formulas():
    ltlf2dfa = pytest.importorskip("ltlf2dfa.parser.ltlf", reason="ltlf2dfa is not installed")
    import shutil

    if shutil.which("mona") is None:
        pytest.skip("MONA is not installed (Debian: apt-get install mona)")
    parser = ltlf2dfa.LTLfParser()
    rng = random.Random(2027)
    ab = Alphabet.propositions(["p", "q", "r"])
    strategy_atoms = ["p", "q", "r"]
    for _ in range(40):
        text = _random_ltlf2dfa(rng, strategy_atoms, 6)
        expected = _mona_dfa(parser(text).to_dfa(mona_dfa_out=True), ab)
        same(ours(text, "ltlf2dfa", ab), expected, text)
        # And ltlf2dfa reads what nmrl writes as the same formula.
        written = dialect_text(parse_body(text, "ltlf", syntax="ltlf2dfa"), "ltlf2dfa")
        same(expected, _mona_dfa(parser(written).to_dfa(mona_dfa_out=True), ab), written)
    # Its PPLTL, which MONA reads at the last step: a reward's meaning.
    past = pytest.importorskip("ltlf2dfa.parser.ppltl").PPLTLParser()
    checked = 0
    while checked < 30:
        text = _random_ltlf2dfa(rng, strategy_atoms, 6, past=True)
        try:
            expected = _mona_dfa(past(text).to_dfa(mona_dfa_out=True), ab)
        except RecursionError:  # ltlf2dfa 2 cannot negate "start" (its negate recurses)
            continue
        body = parse_body(text, "ppltl", syntax="ltlf2dfa")
        same(compile_body(body, "ppltl", ab), expected, text)
        checked += 1


def _random_ltlf2dfa(rng, atoms, size, past=False):
    """A random formula in ltlf2dfa's LTLf (or PPLTL) syntax, parenthesised at random."""
    if size <= 1:
        return rng.choice([*atoms, "true", "false", "start" if past else "last"])
    if rng.random() < 0.35:
        ops = ["H ", "O ", "Y ", "WY "] if past else ["G ", "F ", "X ", "WX "]
        return rng.choice([*ops, "!", "~"]) + _random_ltlf2dfa(rng, atoms, size - 1, past)
    temporal = [" S ", " P "] if past else [" U ", " R "]
    op = rng.choice([" & ", " | ", " -> ", " <-> ", " && ", " => ", *temporal])
    left = rng.randint(1, size - 1)
    right = _random_ltlf2dfa(rng, atoms, size - left, past)
    if op == " S " and not right.startswith("("):
        right = f"({right})"  # an S chain's right side is a prefix formula there
    text = _random_ltlf2dfa(rng, atoms, left, past) + op + right
    return f"({text})" if rng.random() < 0.4 else text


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
        same(ours(text, "spot"), expected, text)


@settings(max_examples=60, deadline=None)
@given(formula=ltlf_formulas(["p", "q", "Fr"], max_leaves=8))
def test_spot_reads_what_nmrl_writes(formula):
    ab = Alphabet.propositions(["p", "q", "Fr"])
    text = dialect_text(formula, "spot")
    automaton = spot.translate(spot.from_ltlf(spot.formula(text)), "deterministic", "sbacc")
    theirs = parse_hoa(spot.to_finite(automaton).to_str("hoa"), alphabet=ab)
    same(compile_body(formula, "ltlf", ab), theirs, text)
