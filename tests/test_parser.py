import pytest
from hypothesis import given
from hypothesis import strategies as st

from nmrl.errors import NmrlError, SpecError, SpecSemanticError, SpecSyntaxError
from nmrl.spec import ast, parse_body, parse_spec
from nmrl.spec.ast import (
    And,
    Atom,
    Complement,
    Concat,
    Equiv,
    Eventually,
    Implies,
    Intersection,
    Next,
    Not,
    Or,
    Release,
    Repeat,
    Since,
    Step,
    Truth,
    Union_,
    Until,
    WeakUntil,
    Yesterday,
)
from nmrl.spec.parser import parse_spec_tree
from nmrl.testing import bodies, from_spec_grammar, spec_texts

a, b, c = (Step(Atom(x)) for x in "abc")
p, q, r = (Atom(x) for x in "pqr")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a b | c", Union_(Concat(a, b), c)),
        ("a | b & c", Union_(a, Intersection(b, c))),
        ("a b & c", Intersection(Concat(a, b), c)),
        ("~a b", Concat(Complement(a), b)),
        ("~a*", Complement(Repeat(a, 0, None))),
        ("a b*", Concat(a, Repeat(b, 0, None))),
        ("(a b)+", Repeat(Concat(a, b), 1, None)),
        ("a?{2}", Repeat(Repeat(a, 0, 1), 2, 2)),
        ("a{2,}", Repeat(a, 2, None)),
        ("a{1,3}", Repeat(a, 1, 3)),
        ("a b c", Concat(Concat(a, b), c)),
        (". any", Concat(Step(Truth(True)), Step(Truth(True)))),
        ("[a & !b | c]", Step(Or(And(Atom("a"), Not(Atom("b"))), Atom("c")))),
        ("eps | none", Union_(ast.Epsilon(), ast.Empty())),
    ],
)
def test_regex_precedence(text, expected):
    assert parse_body(text, "regex") == expected


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("p U q U r", Until(p, Until(q, r))),
        ("p & q U r", And(p, Until(q, r))),
        ("!p U q", Until(Not(p), q)),
        ("X p U q", Until(Next(p), q)),
        ("p | q & r", Or(p, And(q, r))),
        ("p -> q -> r", Implies(p, Implies(q, r))),
        ("p <-> q <-> r", Equiv(p, Equiv(q, r))),
        ("p | q -> r <-> p", Equiv(Implies(Or(p, q), r), p)),
        ("p R q W r", Release(p, WeakUntil(q, r))),
        ("F (p & q)", Eventually(And(p, q))),
        ("Fp", Atom("Fp")),
    ],
)
def test_ltlf_precedence(text, expected):
    assert parse_body(text, "ltlf") == expected


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("p S q S r", Since(p, Since(q, r))),
        ("Y p S q & r", And(Since(Yesterday(p), q), r)),
    ],
)
def test_ppltl_precedence(text, expected):
    assert parse_body(text, "ppltl") == expected


def test_operators_of_one_logic_are_not_in_the_other():
    with pytest.raises(SpecSyntaxError):
        parse_body("p S q", "ltlf")
    with pytest.raises(SpecSyntaxError):
        parse_body("p U q", "ppltl")


def test_comments_and_free_layout():
    spec = parse_spec(
        "# header\nalphabet   events {\n a # first\n b }\n\n"
        "reward r=1 regex{a#tail\n b}reward s = -2.5e1 ltlf { F b }"
    )
    assert list(spec.rewards) == ["r", "s"]
    assert spec.rewards["s"].value == -25.0


@pytest.mark.parametrize("language", ast.LANGUAGES)
@given(data=st.data())
def test_printed_bodies_parse_back(language, data):
    body = data.draw(bodies(language, ["p", "q", "r"]))
    assert parse_body(ast.to_text(body, language), language) == body


def located(text, cls, line, at, fragment):
    """Parse ``text``; the error must point at the first ``at`` on ``line`` (``""``: its end)."""
    with pytest.raises(cls) as info:
        parse_spec(text, filename="reward.nmr")
    err = info.value
    source_line = text.splitlines()[line - 1]
    column = source_line.index(at) + 1 if at else len(source_line) + 1
    assert (err.filename, err.line, err.column) == ("reward.nmr", line, column)
    assert fragment in err.message
    rendered = str(err).splitlines()
    assert rendered[0].startswith(f"reward.nmr:{line}:{column}: error:")
    assert rendered[1] == "  " + source_line
    assert rendered[2] == "  " + " " * (column - 1) + "^"
    return err


def test_syntax_error_is_located():
    located(
        "alphabet events { a }\nreward r = 1 regex { a ) }",
        SpecSyntaxError,
        2,
        ")",
        "unexpected ')'",
    )


def test_unexpected_end_is_located_at_the_end():
    err = located(
        "alphabet events { a }\nreward r = 1 regex { a", SpecSyntaxError, 2, "", "not closed"
    )
    assert "end of text" in err.message


def test_undeclared_atom():
    located(
        "alphabet events { a b }\nreward r = 1 ltlf { a U c }",
        SpecSemanticError,
        2,
        "c",
        "'c' is not declared",
    )


def test_undeclared_atom_hint():
    located(
        "alphabet events { a b }\nreward r = 1 ltlf { Fa }",
        SpecSemanticError,
        2,
        "Fa",
        "did you mean 'F a'",
    )


def test_duplicate_reward_name():
    located(
        "alphabet events { a }\nreward r = 1 regex { a }\nreward r = 2 regex { a a }",
        SpecSemanticError,
        3,
        "r =",
        "declared twice",
    )


def test_duplicate_alphabet_name():
    located(
        "alphabet events { a b a }\nreward r = 1 regex { a }",
        SpecSemanticError,
        1,
        "a }",
        "declared twice",
    )


@pytest.mark.parametrize("number", ["1e999", "-1e400"])
def test_non_finite_number(number):
    located(
        f"alphabet events {{ a }}\nreward r = {number} regex {{ a }}",
        SpecSemanticError,
        2,
        number,
        "finite",
    )


def test_malformed_number():
    located(
        "alphabet events { a }\nreward r = 1.0.0 regex { a }",
        SpecSyntaxError,
        2,
        ".0 ",
        "unexpected",
    )


def test_missing_number():
    err = located(
        "alphabet events { a }\nreward r = regex { a }", SpecSyntaxError, 2, "regex", "value"
    )
    assert "number" in err.message


def test_empty_alphabet():
    located(
        "alphabet events { }\nreward r = 1 regex { eps }",
        SpecSemanticError,
        1,
        "events",
        "no symbols",
    )


def test_keyword_as_name():
    located(
        "alphabet events { a F }\nreward r = 1 regex { a }", SpecSemanticError, 1, "F", "keyword"
    )


def test_no_reward():
    located("alphabet events { a }\n", SpecSemanticError, 1, "", "no reward")


def test_unknown_language():
    located(
        "alphabet events { a }\nreward r = 1 ltl { a }",
        SpecSyntaxError,
        2,
        "ltl",
        "'regex', 'ltlf' or 'ppltl'",
    )


def test_missing_alphabet():
    located("reward r = 1 regex { a }", SpecSyntaxError, 1, "reward", "starts with 'alphabet")


def test_empty_body():
    located(
        "alphabet events { a }\nreward r = 1 regex { }", SpecSyntaxError, 2, "}", "body is empty"
    )


def test_bad_repetition_bounds():
    located(
        "alphabet events { a }\nreward r = 1 regex { a{3,1} }",
        SpecSemanticError,
        2,
        "1}",
        "upper bound",
    )


def test_unexpected_character():
    located(
        "alphabet events { a }\nreward r = 1 regex { a $ }",
        SpecSyntaxError,
        2,
        "$",
        "unexpected character '$'",
    )


@given(st.text(max_size=80))
def test_parser_raises_only_nmrl_errors_on_arbitrary_text(text):
    try:
        parse_spec(text)
    except NmrlError as exc:
        assert isinstance(exc, SpecError)
        assert exc.line is not None


@given(from_spec_grammar())
def test_parser_raises_only_nmrl_errors_on_grammar_shaped_text(text):
    try:
        parse_spec_tree(text)
    except NmrlError as exc:
        assert isinstance(exc, SpecError)


@given(spec_texts())
def test_generated_spec_texts_are_valid(text):
    spec = parse_spec(text)
    assert spec.rewards
    for reward in spec.rewards.values():
        assert not reward.dfa.accepts(())


def _positions(parsed):
    """Every position a parsed spec holds: its names', and every node's of every body."""
    from nmrl.spec import ast as spec_ast

    found = [parsed.alphabet_pos, *parsed.name_positions]
    for reward in parsed.rewards:
        found += [reward.name_pos, reward.body_pos]
        stack = [reward.body]
        while stack:
            node = stack.pop()
            found.append((type(node).__name__, getattr(node, "pos", None)))
            stack.extend(spec_ast.children(node))
    return found


def _both_ways(text):
    """The scanner's reading of a spec text (None where it declines) and the grammar's."""
    from nmrl.spec.parser import _Outline, _parse

    try:
        fast = _Outline(text).read()
    except NmrlError:
        fast = None
    try:
        full = _parse(text, "spec", "<string>")
    except NmrlError:
        full = None
    return fast, full


@given(text=spec_texts(max_rewards=4))
def test_the_scanner_reads_a_spec_as_the_grammar_does(text):
    fast, full = _both_ways(text)
    assert full is not None and fast == full
    assert _positions(fast) == _positions(full)


@given(data=st.data())
def test_the_scanner_never_accepts_what_the_grammar_refuses(data):
    """On mutated texts the scanner either declines or reads exactly what the grammar reads."""
    text = data.draw(spec_texts(max_rewards=3))
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(text)))
        piece = data.draw(st.sampled_from(
            ["{", "}", "#", "\n", " ", "reward", "=", "1", "-", "a", "{2}", "regex", "X", "(", ""]
        ))  # fmt: skip
        cut = data.draw(st.integers(0, 3))
        text = text[:at] + piece + text[at + cut :]
    fast, full = _both_ways(text)
    if fast is not None:
        assert fast == full and _positions(fast) == _positions(full)
