"""Parsing spec texts and reward bodies with lark.

The grammars live in ``grammars/*.lark`` (one per language, plus ``spec.lark``
for whole files). The LALR parsers build the frozen dataclasses of
:mod:`nmrl.spec.ast` as they reduce, without a parse tree in between; every
syntax error becomes a :class:`SpecSyntaxError` carrying file, line, column
and a caret excerpt.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable
from dataclasses import dataclass, fields
from functools import cache, partial
from typing import Any

import lark
from lark import Token, Transformer

from nmrl._resources import lalr_parser
from nmrl.errors import NmrlTypeError, SpecError, SpecSemanticError, SpecSyntaxError
from nmrl.spec import ast

__all__ = ["KEYWORDS", "ParsedReward", "ParsedSpec", "parse_body", "parse_spec_tree"]

#: Words that cannot name an event, a proposition or a reward.
KEYWORDS = frozenset(
    {
        "alphabet", "events", "propositions", "reward", "regex", "ltlf", "ppltl",
        "any", "eps", "none", "true", "false", "last", "first",
        "X", "WX", "F", "G", "U", "R", "W", "Y", "WY", "O", "H", "S",
    }
)  # fmt: skip


@dataclass(frozen=True)
class ParsedReward:
    """A reward declaration as written: name, value, language and body."""

    name: str
    value: float
    language: ast.Language
    body: ast.Node
    name_pos: ast.Position
    body_pos: ast.Position


@dataclass(frozen=True)
class ParsedSpec:
    """A spec file as written (before semantic checks and compilation)."""

    alphabet_kind: str
    alphabet_names: tuple[str, ...]
    name_positions: tuple[ast.Position, ...]
    alphabet_pos: ast.Position
    rewards: tuple[ParsedReward, ...]


@cache
def _parser(start: str) -> lark.Lark:
    """The LALR parser of a grammar; it builds the AST as it reduces.

    Every grammar keeps all its tokens, so that a node can take the position
    of its first token: lark's inline transformers get no positions of their
    own.
    """
    transformer = _ToAst()
    if start == "spec":
        return lalr_parser("spec", keep_all_tokens=True, start="start", transformer=transformer)
    # A body's grammar has no terminals that only the parser state can tell
    # apart, so the basic lexer (faster than the contextual one) reads it.
    return lalr_parser(
        start, lexer="basic", keep_all_tokens=True, start=start, transformer=transformer
    )


def _position(item: Any) -> ast.Position:
    line = getattr(item, "line", None)
    column = getattr(item, "column", None)
    return ast.Position(int(line or 1), int(column or 1))


#: Terminals whose text the AST needs; the other tokens (keywords,
#: punctuation) only give positions.
_VALUE_TERMINALS = frozenset({"NAME", "INT", "NUMBER", "ALPHABET_KIND"})

#: The rules whose only unnamed alternative is ``"(" expression ")"``.
_PARENTHESISED = frozenset({"l_atom", "p_atom", "r_atom"})


class _ToAst(Transformer[Token, Any]):
    """AST nodes built as the parser reduces; rule names may carry a ``regex__`` namespace.

    A node's position is that of its first token (parentheses around it
    aside). Errors are raised without the source text, which :func:`_parse`
    adds.
    """

    def _error(self, message: str, pos: ast.Position) -> SpecSemanticError:
        return SpecSemanticError(message, line=pos.line, column=pos.column)

    def _name(self, token: Token, what: str) -> str:
        name = str(token)
        if name in KEYWORDS:
            raise self._error(f"{name!r} is a keyword and cannot name {what}", _position(token))
        return name

    def __getattr__(self, name: str) -> Callable[[list[Any]], Any]:
        # lark asks for one callback per rule name. Rules without one (those
        # it inlines into their parent, such as ``NAME*``) build lark trees.
        rule = name.rsplit("__", 1)[-1]
        if rule in _PARENTHESISED:
            return partial(self._reduce, self._inner)
        method = getattr(type(self), f"rule_{rule.rstrip('_')}", None)
        if name.startswith("_") or method is None:
            raise AttributeError(name)
        return partial(self._reduce, partial(method, self))

    @staticmethod
    def _reduce(
        method: Callable[[list[Any], ast.Position | None], Any], children: list[Any]
    ) -> Any:
        head = children[0] if children else None
        pos = _position(head) if isinstance(head, Token) else getattr(head, "pos", None)
        kept = [
            c
            for c in children
            if not isinstance(c, Token) or c.type.rsplit("__", 1)[-1] in _VALUE_TERMINALS
        ]
        node = method(kept, pos)
        if isinstance(node, ast.Node):
            # The tree's height, kept on each node as it is built: a body too
            # deep to compile stops the parse where it gets too deep, rather
            # than after the whole body is read.
            height = 0
            for c in kept:
                if c is node:  # parentheses: the inner node itself
                    return node
                if isinstance(c, ast.Node):
                    height = max(height, c.__dict__.get("_height", 0))
            if height >= sys.getrecursionlimit():
                # Deeper than any compiler can recurse (a frame a level at least).
                from nmrl.spec.compile import too_deep

                raise too_deep(f"more than {sys.getrecursionlimit()}", pos)
            node.__dict__["_height"] = height + 1  # frozen: not through setattr
        return node

    @staticmethod
    def _inner(c: list[Any], pos: ast.Position | None) -> Any:
        (node,) = c
        return node

    # -- spec file --------------------------------------------------------

    def rule_start(self, c: list[Any], pos: ast.Position | None) -> ParsedSpec:
        kind, names, name_positions, alphabet_pos = c[0]
        return ParsedSpec(kind, names, name_positions, alphabet_pos, tuple(c[1:]))

    def rule_alphabet(self, c: list[Any], pos: ast.Position | None) -> Any:
        kind_token = c[0]
        tokens = c[1:]
        names = tuple(self._name(t, "an alphabet symbol") for t in tokens)
        return str(kind_token), names, tuple(_position(t) for t in tokens), _position(kind_token)

    def _reward(self, c: list[Any], language: ast.Language, pos: ast.Position | None) -> Any:
        name_token, number, body = c
        try:
            value = float(str(number))
        except ValueError:  # pragma: no cover - the NUMBER terminal is always a float
            raise self._error(f"{number!s} is not a number", _position(number)) from None
        if not math.isfinite(value):
            raise self._error(
                f"the reward value {number!s} is not a finite number", _position(number)
            )
        mantissa = str(number).lower().split("e")[0]
        if value == 0 and mantissa.strip("+-0.") != "":
            raise self._error(
                f"the reward value {number!s} is too small: it rounds to 0", _position(number)
            )
        value += 0.0  # -0 is 0
        body_pos = getattr(body, "pos", None) or _position(number)
        return ParsedReward(
            self._name(name_token, "a reward"), value, language, body, _position(name_token),
            body_pos,
        )  # fmt: skip

    def rule_regex_reward(self, c: list[Any], pos: ast.Position | None) -> Any:
        return self._reward(c, "regex", pos)

    def rule_ltlf_reward(self, c: list[Any], pos: ast.Position | None) -> Any:
        return self._reward(c, "ltlf", pos)

    def rule_ppltl_reward(self, c: list[Any], pos: ast.Position | None) -> Any:
        return self._reward(c, "ppltl", pos)

    # -- shared propositional / logic --------------------------------------

    def rule_atom(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Atom(self._name(c[0], "an atom"), pos=_position(c[0]))

    def rule_true(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Truth(True, pos=pos)

    def rule_false(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Truth(False, pos=pos)

    def rule_last(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Last(pos=pos)

    def rule_first(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.First(pos=pos)

    def rule_not(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Not(c[0], pos=pos)

    def rule_and(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.And(c[0], c[1], pos=pos)

    def rule_or(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Or(c[0], c[1], pos=pos)

    def rule_implies(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Implies(c[0], c[1], pos=pos)

    def rule_equiv(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Equiv(c[0], c[1], pos=pos)

    # -- LTLf ------------------------------------------------------------------

    def rule_next(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Next(c[0], pos=pos)

    def rule_weak_next(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.WeakNext(c[0], pos=pos)

    def rule_eventually(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Eventually(c[0], pos=pos)

    def rule_always(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Always(c[0], pos=pos)

    def rule_until(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Until(c[0], c[1], pos=pos)

    def rule_release(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Release(c[0], c[1], pos=pos)

    def rule_weak_until(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.WeakUntil(c[0], c[1], pos=pos)

    # -- PPLTL -----------------------------------------------------------------

    def rule_yesterday(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Yesterday(c[0], pos=pos)

    def rule_weak_yesterday(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.WeakYesterday(c[0], pos=pos)

    def rule_once(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Once(c[0], pos=pos)

    def rule_historically(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Historically(c[0], pos=pos)

    def rule_since(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Since(c[0], c[1], pos=pos)

    # -- regex -----------------------------------------------------------------

    def rule_step_atom(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        p = _position(c[0])
        return ast.Step(ast.Atom(self._name(c[0], "an atom"), pos=p), pos=p)

    def rule_step_any(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Step(ast.Truth(True, pos=pos), pos=pos)

    def rule_step_formula(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Step(c[0], pos=pos)

    def rule_epsilon(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Epsilon(pos=pos)

    def rule_nothing(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Empty(pos=pos)

    def rule_concat(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Concat(c[0], c[1], pos=pos)

    def rule_union(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Union_(c[0], c[1], pos=pos)

    def rule_intersection(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Intersection(c[0], c[1], pos=pos)

    def rule_complement(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Complement(c[0], pos=pos)

    def rule_star(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Repeat(c[0], 0, None, pos=pos)

    def rule_plus(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Repeat(c[0], 1, None, pos=pos)

    def rule_optional(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Repeat(c[0], 0, 1, pos=pos)

    def _count(self, token: Token) -> int:
        value = int(str(token))
        if value > _MAX_REPEAT:
            raise self._error(
                f"repetition count {value} is larger than the limit {_MAX_REPEAT}",
                _position(token),
            )
        return value

    def rule_repeat_exact(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        n = self._count(c[1])
        return ast.Repeat(c[0], n, n, pos=pos)

    def rule_repeat_at_least(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        return ast.Repeat(c[0], self._count(c[1]), None, pos=pos)

    def rule_repeat_between(self, c: list[Any], pos: ast.Position | None) -> ast.Node:
        low, high = self._count(c[1]), self._count(c[2])
        if high < low:
            raise self._error(
                f"repetition {{{low},{high}}} has its upper bound below its lower bound",
                _position(c[2]),
            )
        return ast.Repeat(c[0], low, high, pos=pos)


#: The largest repetition count accepted in ``{n}``, ``{n,}`` and ``{n,m}``.
_MAX_REPEAT = 10_000

_TERMINAL_NAMES = {
    "NAME": "a name",
    "INT": "a whole number",
    "NUMBER": "a number",
    "ALPHABET_KIND": "'events' or 'propositions'",
    "$END": "the end of the text",
    # The other tools' LTLf grammars (grammars/ltlf_*.lark, ltlf2dfa.lark).
    "PREFIX": "a prefix operator",
    "NEXT_BRACKET": "X[!] or X[n]",
    "RANGE": "F[n:m] or G[n:m]",
    "TRUE": "true",
    "FALSE": "false",
    "QUOTED": "a quoted name",
    "SYMBOL": "a name",
    "SYMBOL_NAME": "a name",
    "CONSTANT": "a constant",
    "TEMPORAL": "U, R, V, W or M",
    "IMPLICATION": "'->' or '<->'",
    "EQUIVALENCE": "'<->'",
    "IMPLY": "'->'",
    "AND": "'&'",
    "OR": "'|'",
    "XOR": "'xor'",
    "UNTIL": "'U'",
    "RELEASE": "'R'",
    "ALWAYS": "'G'",
    "EVENTUALLY": "'F'",
    "NEXT": "'X'",
    "WEAK_NEXT": "'WX'",
    "NOT": "'!'",
    "LAST": "'last'",
    "LSEPARATOR": "'('",
    "RSEPARATOR": "')'",
}

# Common mistakes, recognised by the parser state they leave it in.
_EXAMPLES: dict[str, list[str]] = {
    "a spec file starts with 'alphabet events { ... }' or 'alphabet propositions { ... }'": [
        "reward r = 1 regex { a }",
        "alphabet { a }",
        "alphabet a b",
    ],
    "a spec file has exactly one alphabet declaration": [
        "alphabet events { a } alphabet events { b }",
    ],
    "expected '=' and the reward value after the reward name": [
        "alphabet events { a } reward r 1 regex { a }",
        "alphabet events { a } reward r regex { a }",
    ],
    "expected the reward value (a number) after '='": [
        "alphabet events { a } reward r = regex { a }",
        "alphabet events { a } reward r = x regex { a }",
    ],
    "expected the body's language after the value: 'regex', 'ltlf' or 'ppltl'": [
        "alphabet events { a } reward r = 1 { a }",
        "alphabet events { a } reward r = 1 ltl { a }",
        "alphabet events { a } reward r = 1 LTLf { a }",
    ],
    "expected '{' to open the reward body": [
        "alphabet events { a } reward r = 1 regex a",
        "alphabet events { a } reward r = 1 ltlf a",
        "alphabet events { a } reward r = 1 ppltl a",
    ],
    "the reward body is not closed with '}'": [
        "alphabet events { a } reward r = 1 regex { a",
        "alphabet events { a } reward r = 1 regex { a b",
        "alphabet events { a } reward r = 1 regex { (a)",
        "alphabet events { a } reward r = 1 ltlf { a",
        "alphabet events { a } reward r = 1 ltlf { F a",
        "alphabet events { a } reward r = 1 ppltl { a",
        "alphabet events { a } reward r = 1 ppltl { O a",
    ],
    "the alphabet is not closed with '}'": [
        "alphabet events { a",
        "alphabet events { a reward",
    ],
    "the reward body is empty": [
        "alphabet events { a } reward r = 1 regex { }",
        "alphabet events { a } reward r = 1 ltlf { }",
        "alphabet events { a } reward r = 1 ppltl { }",
    ],
}


def _describe_expected(parser: lark.Lark, expected: set[str]) -> str:
    items: list[str] = []
    for name in sorted(expected):
        base = name.rsplit("__", 1)[-1]
        if base in _TERMINAL_NAMES:
            items.append(_TERMINAL_NAMES[base])
            continue
        try:
            pattern = parser.get_terminal(name).pattern
        except KeyError:
            items.append(base)
            continue
        if isinstance(pattern, lark.lexer.PatternStr):
            items.append(repr(pattern.value))
        else:
            items.append(base)
    unique = sorted(set(items))
    if len(unique) > 8:
        unique = [*unique[:8], "..."]
    return ", ".join(unique)


def syntax_error(
    exc: lark.exceptions.UnexpectedInput, parser: lark.Lark, start: str, source: str, filename: str
) -> SpecSyntaxError:
    """The located error for lark's ``exc`` while ``parser`` read ``source`` from ``start``.

    It says what was found and what the grammar expected there; spec files
    also name a common mistake when the parser state matches one.
    """
    line, column = exc.line, exc.column
    if isinstance(exc, lark.exceptions.UnexpectedCharacters):
        offset = exc.pos_in_stream or 0
        char = source[offset] if offset < len(source) else ""
        message = f"unexpected character {char!r}"
        if exc.allowed:
            message += f"; expected {_describe_expected(parser, set(exc.allowed))}"
    elif isinstance(exc, lark.exceptions.UnexpectedToken):
        token = exc.token
        if token.type == "$END":
            message = "unexpected end of text"
            lines = source.splitlines() or [""]
            line, column = len(lines), len(lines[-1]) + 1
        else:
            message = f"unexpected {str(token)!r}"
        message += f"; expected {_describe_expected(parser, set(exc.expected))}"
        if start == "spec":
            try:
                label = exc.match_examples(_parse_example, _EXAMPLES, use_accepts=True)
            except TypeError:
                # lark 1.3's match_examples formats a parser state with %d in a
                # debug message when two examples share a state but not what
                # they accept; the error then goes without its label.
                label = None
            if label is not None:
                message = f"{label} ({message})"
    else:  # pragma: no cover - lark raises only the two kinds above with LALR
        message = str(exc)
    if line is None or line < 1:
        line, column = 1, 1
    return SpecSyntaxError(message, source=source, filename=filename, line=line, column=column)


def _parse_example(text: str) -> Any:
    # Only the syntax error of an example counts (lark compares parser states,
    # so the examples go through the same parser instance).
    try:
        return _parser("spec").parse(text)
    except SpecSemanticError:
        return None


def _parse(text: str, start: str, filename: str) -> Any:
    if not isinstance(text, str):
        raise NmrlTypeError(f"a spec text is a str, not {type(text).__name__}")
    parser = _parser(start)
    try:
        return parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, start, text, filename) from None
    except SpecSemanticError as exc:
        raise exc.located(text, filename) from None


def parse_spec_tree(text: str, *, filename: str = "<string>", syntax: str = "nmrl") -> ParsedSpec:
    """Parse a whole spec file into its declarations (no semantic checks).

    The declarations are read by a scanner of regular expressions, and each
    distinct body text is parsed once by its language's grammar, its nodes
    then placed where the body stands in the file. Whatever the scanner does
    not read (a syntax error among others) is parsed whole with the spec
    grammar, which gives the same result or the error.

    With ``syntax`` other than ``"nmrl"`` (see :func:`parse_body`), the LTLf
    bodies are read in that tool's syntax.

    Raises
    ------
    SpecSyntaxError
        If the text does not follow the grammar.
    """
    if not isinstance(text, str):
        raise NmrlTypeError(f"a spec text is a str, not {type(text).__name__}")
    _check_syntax(syntax)
    if syntax != "nmrl":
        # No whole-file parse to fall back on: the spec grammar reads nmrl's
        # LTLf, which would give another body another meaning.
        outlined = _Outline(text, syntax, filename).read()
        if outlined is None:
            _parse(text, "spec", filename)  # the declarations' syntax error, if any
            raise SpecSyntaxError(
                "the declarations could not be read", source=text, filename=filename,
                line=1, column=1,
            )  # fmt: skip
        return outlined
    try:
        outlined = _Outline(text).read()
    except (lark.exceptions.LarkError, SpecSyntaxError, SpecSemanticError):
        outlined = None
    if outlined is not None:
        return outlined
    return _parse(text, "spec", filename)  # type: ignore[no-any-return]


def _check_syntax(syntax: str) -> None:
    from nmrl.spec.dialects import SYNTAXES

    if syntax != "nmrl" and syntax not in SYNTAXES:
        raise ValueError(f"syntax must be 'nmrl' or one of {SYNTAXES}, not {syntax!r}")


_WORD_END = r"(?![A-Za-z0-9_])"
_SKIP = re.compile(r"(?:[ \t\f\r\n]+|#[^\n]*)*")
_ALPHABET = re.compile(r"alphabet" + _WORD_END)
_KIND = re.compile(r"(?:events|propositions)" + _WORD_END)
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_REWARD = re.compile(r"reward" + _WORD_END)
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_LANGUAGE = re.compile(r"(?:regex|ltlf|ppltl)" + _WORD_END)
# A body's own braces are a repetition's bounds ({2}, {2,}, {2,5}); a comment
# runs to the end of its line and may hold any. The alternatives start with
# different characters, so every quantifier is possessive: nothing to
# backtrack into, and no backtracking state kept for a long body.
_BODY = re.compile(r"\{(?:[^{}#]++|#[^\n]*+|\{[ \t\f\r\n0-9,]*+\})*+\}")
#: Bodies taller than this are left to the whole-file parse (moving them recurses).
_MOVED_HEIGHT = 200


class _Outline:
    """The declarations of a spec text read by regular expressions, or None where they fail."""

    def __init__(self, text: str, syntax: str = "nmrl", filename: str = "<string>") -> None:
        self.text = text
        self.syntax = syntax
        self.filename = filename
        self.at = 0
        self.line = 1
        self.line_start = 0  # the offset of the current line's first character
        self.bodies: dict[tuple[str, str], Any] = {}

    def _token(self, pattern: re.Pattern[str], kind: str) -> Token | None:
        self.at = _SKIP.match(self.text, self.at).end()  # type: ignore[union-attr]
        found = pattern.match(self.text, self.at)
        if found is None:
            return None
        start = found.start()
        newlines = self.text.count("\n", self.line_start, start)
        if newlines:
            self.line += newlines
            self.line_start = self.text.rfind("\n", 0, start) + 1
        token = Token(kind, found.group(), start, self.line, start - self.line_start + 1)
        self.at = found.end()
        newlines = token.count("\n")
        if newlines:
            self.line += newlines
            self.line_start = self.text.rfind("\n", 0, self.at) + 1
        return token

    def _literal(self, char: str) -> bool:
        self.at = _SKIP.match(self.text, self.at).end()  # type: ignore[union-attr]
        if self.text.startswith(char, self.at):
            self.at += 1
            return True
        return False

    def _body(self, text: str, language: str, token: Token) -> Any:
        from nmrl.spec.dialects import reads

        if not reads(self.syntax, language):
            return _parse(text, language, "<body>")
        from nmrl.spec.dialects import parse_dialect

        try:
            return parse_dialect(text, self.syntax, filename="<body>", language=language)  # type: ignore[arg-type]
        except SpecError as exc:  # placed where the body stands in the file
            line = int(token.line or 1) + (exc.line or 1) - 1
            column = (exc.column or 1) + (int(token.column or 1) if exc.line in (None, 1) else 0)
            raise type(exc)(
                exc.message, source=self.text, filename=self.filename, line=line, column=column
            ) from None

    def read(self) -> ParsedSpec | None:
        make = _ToAst()
        if self._token(_ALPHABET, "ALPHABET") is None:
            return None
        kind = self._token(_KIND, "ALPHABET_KIND")
        if kind is None or not self._literal("{"):
            return None
        names = []
        while not self._literal("}"):
            name = self._token(_NAME, "NAME")
            if name is None:
                return None
            make._name(name, "an alphabet symbol")
            names.append(name)
        rewards = []
        while self._token(_REWARD, "REWARD") is not None:
            name = self._token(_NAME, "NAME")
            if name is None or not self._literal("="):
                return None
            number = self._token(_NUMBER, "NUMBER")
            language = self._token(_LANGUAGE, "LANGUAGE")
            body = self._token(_BODY, "BODY") if number and language else None
            if body is None:
                return None
            key = (str(language), body[1:-1])
            relative = self.bodies.get(key)
            if relative is None:
                relative = self.bodies[key] = self._body(key[1], key[0], body)
            if self.syntax == "nmrl" and relative.__dict__.get("_height", 0) > _MOVED_HEIGHT:
                return None
            moved = _moved(relative, int(body.line or 1), int(body.column or 1) + 1)
            rewards.append(make._reward([name, number, moved], key[0], None))  # type: ignore[arg-type]
        if _SKIP.match(self.text, self.at).end() != len(self.text):  # type: ignore[union-attr]
            return None
        return ParsedSpec(
            str(kind),
            tuple(str(t) for t in names),
            tuple(_position(t) for t in names),
            _position(kind),
            tuple(rewards),
        )


def _moved(node: Any, line: int, column: int) -> Any:
    """A copy of a body's tree, its positions moved from the body's start to (line, column).

    Copied through the instances' dictionaries: nodes are frozen, and this
    runs for every node of every reward.
    """
    kind = type(node)
    names = _FIELDS.get(kind)
    if names is None:
        names = _FIELDS[kind] = tuple(f.name for f in fields(kind))
    state = dict(node.__dict__)
    for name in names:
        value = state[name]
        if isinstance(value, ast.Node):
            state[name] = _moved(value, line, column)
        elif isinstance(value, ast.Position):
            shift = column - 1 if value.line == 1 else 0
            state[name] = ast.Position(value.line + line - 1, value.column + shift)
    copy = object.__new__(kind)
    copy.__dict__.update(state)
    return copy


_FIELDS: dict[type, tuple[str, ...]] = {}


def parse_body(
    text: str, language: ast.Language, *, filename: str = "<string>", syntax: str = "nmrl"
) -> ast.Node:
    """Parse one reward body (the text between the braces) of the given language.

    ``syntax`` reads an LTLf body as another tool writes it: ``"spot"`` as
    Spot does (:mod:`nmrl.spec.dialects`; its ``X`` is nmrl's weak ``WX``,
    its ``X[!]`` nmrl's ``X``). Regular expressions and PPLTL have nmrl's
    syntax only.

    Examples
    --------
    >>> parse_body("p U X q", "ltlf")
    Until(left=Atom(name='p'), right=Next(arg=Atom(name='q')))
    >>> parse_body("a{2,}", "regex")
    Repeat(arg=Step(formula=Atom(name='a')), low=2, high=None)

    Raises
    ------
    SpecSyntaxError
        If the text is not a body of that language.
    """
    if language not in ast.LANGUAGES:
        raise ValueError(f"language must be one of {ast.LANGUAGES}, not {language!r}")
    _check_syntax(syntax)
    if syntax != "nmrl":
        from nmrl.spec.dialects import parse_dialect

        return parse_dialect(text, syntax, filename=filename, language=language)
    return _parse(text, language, filename)  # type: ignore[no-any-return]
