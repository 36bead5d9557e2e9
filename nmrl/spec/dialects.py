"""LTLf written as other tools write it, read into nmrl's syntax tree.

``syntax="spot"`` reads a formula as Spot 2 does (``spot.formula``, then
``spot.from_ltlf`` for its finite-word meaning):

* atoms: identifiers (``a``, ``p_1``, ``A``) or double-quoted strings
  (``"door open"``); ``true``/``1`` and ``false``/``0``;
* Boolean operators: ``!`` ``~``; ``&`` ``&&`` ``/\\`` ``*``; ``|`` ``||``
  ``\\/`` ``+``; ``xor`` ``^``; ``->`` ``=>`` ``-->``; ``<->`` ``<=>``
  ``<-->``;
* temporal operators: ``X`` (in LTLf the *weak* next, nmrl's ``WX``),
  ``X[!]`` (the strong next, nmrl's ``X``), ``X[n]`` (n weak nexts), ``F`` and
  ``<>``, ``G`` and ``[]``, ``F[n:m]``, ``G[n:m]`` (``m`` may be ``$``), and the
  binary ``U``, ``R`` (also ``V``), ``W`` and ``M`` (strong release);
* precedence, loosest first: ``->`` and ``<->`` (right to left), ``|``,
  ``xor``, ``&``, then ``U R V W M`` (right to left), then the unary
  operators; as in Spot, ``F``, ``G`` and ``X`` before a letter or ``_``
  are operators (``GFa`` is ``G F a``, ``Xtrue`` is ``X true``; ``G1`` is a
  name), and a text that does not parse but is one identifier is that atom
  (``FX``).

SEREs and PSL (``{...}``, ``[*]``) are not LTLf and are refused. Errors give
the line and column.

``syntax="ltlf2dfa"`` reads a formula as ltlf2dfa 2 does
(``LTLfParser()(text)``), with a lark grammar of its tokens
(``grammars/ltlf2dfa.lark``): atoms ``[a-z][a-z0-9_]*``; ``true``,
``false`` and ``last`` in any case; ``!`` ``~``, ``&`` ``&&``, ``|`` ``||``,
``->`` ``=>``, ``<->`` ``<=>``; ``X`` (strong next, as nmrl's), ``WX``, ``F``,
``G``, ``U``, ``R``, an operator letter being one only where no lower-case
letter follows it. Loosest first: ``<->``, ``->``, ``|``, ``&``, ``U``,
``R``, the prefix operators. A chain of one operator means what it means in
ltlf2dfa: ``a -> b -> c`` is ``(a -> b) -> c``, ``a <-> b <-> c`` holds
when all three agree, ``U`` and ``R`` chains group to the right.

``syntax="lydia"`` reads a formula by Lydia's LTLf grammar and lexer (its
``lib/include/lydia/parser/ltlf`` bison and flex files): atoms
``[a-z_][a-z0-9_]*`` or ``"word"``; ``tt`` ``true``, ``ff`` ``false``,
``last``, ``end`` (true at no step of the word); ``!`` ``~``, ``&`` ``&&``,
``|`` ``||``, ``->`` ``=>``, ``<->`` ``<=>``; ``X[!]`` (strong next), ``X``
(weak next), ``F``, ``G``, ``U``, ``R`` ``V``. Loosest first: ``<->``
(left), ``->`` (right), ``U`` (left), ``R`` (left), ``|``, ``&``, the
prefix operators, so ``a U b | c`` is ``a U (b | c)``. Where Lydia's
scanner skips a character it has no rule for, and stops at a newline
between tokens, this reader reports the character and reads the newline as
a space.

Examples
--------
>>> parse_dialect("X[!] a xor b", "spot")
Not(arg=Equiv(left=Next(arg=Atom(name='a')), right=Atom(name='b')))
>>> parse_dialect("GFa", "spot")
Always(arg=Eventually(arg=Atom(name='a')))
"""

from __future__ import annotations

import re
import sys
from collections.abc import Callable
from functools import cache, partial
from typing import Any

import lark

from nmrl._resources import lalr_parser
from nmrl.errors import SpecSyntaxError
from nmrl.spec import ast

__all__ = ["SYNTAXES", "dialect_text", "parse_dialect"]

#: The formula syntaxes nmrl reads and writes besides its own.
SYNTAXES = ("spot", "ltlf2dfa", "lydia")

_TOKEN = re.compile(
    r"""(?P<ws>\s+)
      | (?P<quoted>"(?:[^"\\]|\\.)*")
      | (?P<range>[FG]\s*\[\s*[0-9]+\s*:\s*(?:[0-9]+|\$)\s*\])
      | (?P<xn>X\s*\[\s*(?:!|[0-9]+)\s*\])
      | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
      | (?P<op><-->|<->|<=>|-->|->|=>|\[\]|<>|&&|\|\||/\\|\\/|[!~&|*+^()01])
    """,
    re.VERBOSE,
)

_NOT, _AND, _OR, _XOR, _IMPLIES, _EQUIV = "!", "&", "|", "xor", "->", "<->"
_SPELLINGS = {
    "~": _NOT, "&&": _AND, "/\\": _AND, "*": _AND, "||": _OR, "\\/": _OR, "+": _OR,
    "^": _XOR, "=>": _IMPLIES, "-->": _IMPLIES, "<=>": _EQUIV, "<-->": _EQUIV,
    "[]": "G", "<>": "F", "V": "R", "1": "true", "0": "false",
}  # fmt: skip
_BINARY_TEMPORAL = frozenset("URWM")
_KEYWORDS = frozenset({"true", "false", "xor", "U", "R", "V", "W", "M", "X", "F", "G"})
_UNARY = frozenset({_NOT, "X", "F", "G"})
#: How deep a formula may nest (each level a few frames of this parser).
_MAX_DEPTH = max(100, sys.getrecursionlimit() // 8)


class _Token:
    __slots__ = ("column", "kind", "line", "text")

    def __init__(self, kind: str, text: str, line: int, column: int) -> None:
        self.kind, self.text, self.line, self.column = kind, text, line, column

    @property
    def pos(self) -> ast.Position:
        return ast.Position(self.line, self.column)


class _SpotParser:
    def __init__(self, text: str, filename: str) -> None:
        self.text = text
        self.filename = filename
        self.tokens = self._lex()
        self.at = 0
        self.depth = 0

    def error(self, message: str, line: int, column: int) -> SpecSyntaxError:
        return SpecSyntaxError(
            message, source=self.text, filename=self.filename, line=line, column=column
        )

    def _lex(self) -> list[_Token]:
        tokens: list[_Token] = []
        at, line, line_start = 0, 1, 0
        text = self.text
        while at < len(text):
            found = _TOKEN.match(text, at)
            column = at - line_start + 1
            if found is None:
                raise self.error(
                    f"unexpected character {text[at]!r} in a Spot formula", line, column
                )
            kind = found.lastgroup or ""
            word = found.group()
            if kind == "name" and word[0] in "FGX" and len(word) > 1 and not word[1].isdigit():
                # As Spot reads them, F, G and X before a letter or "_" are
                # operators: "GFa" is G F a ("G1" is a name).
                tokens.append(_Token("op", word[0], line, column))
                at += 1
                continue
            if kind == "name":
                tokens.extend(self._split_name(word, line, column))
            elif kind == "quoted":
                inner = re.sub(r"\\(.)", r"\1", word[1:-1])
                tokens.append(_Token("atom", inner, line, column))
            elif kind == "op":
                if word in "{}":  # pragma: no cover - not in the pattern
                    raise self.error("SEREs are not LTLf", line, column)
                tokens.append(_Token("op", _SPELLINGS.get(word, word), line, column))
            elif kind in ("range", "xn"):
                tokens.append(_Token(kind, re.sub(r"\s+", "", word), line, column))
            newlines = word.count("\n")
            if newlines:
                line += newlines
                line_start = at + word.rfind("\n") + 1
            at = found.end()
        tokens.append(_Token("end", "", line, len(text) - line_start + 1))
        return tokens

    @staticmethod
    def _split_name(word: str, line: int, column: int) -> list[_Token]:
        """An identifier: a keyword or an atom."""
        if word in ("true", "false"):
            return [_Token("op", word, line, column)]
        if word == "xor":
            return [_Token("op", _XOR, line, column)]
        if word in ("U", "R", "V", "W", "M", "X", "F", "G"):
            return [_Token("op", _SPELLINGS.get(word, word), line, column)]
        return [_Token("atom", word, line, column)]

    # -- the grammar, loosest first ------------------------------------------

    def peek(self) -> _Token:
        return self.tokens[self.at]

    def take(self) -> _Token:
        token = self.tokens[self.at]
        self.at += 1
        return token

    def parse(self) -> ast.Node:
        node = self.formula()
        token = self.peek()
        if token.kind != "end":
            raise self.error(f"unexpected {token.text!r}", token.line, token.column)
        return node

    def _nested(self, parse: Callable[[], ast.Node]) -> ast.Node:
        self.depth += 1
        if self.depth > _MAX_DEPTH:
            from nmrl.spec.compile import too_deep

            token = self.peek()
            error = too_deep(f"more than {_MAX_DEPTH}", token.pos)
            raise error.located(self.text, self.filename)
        try:
            return parse()
        finally:
            self.depth -= 1

    def implication(self) -> ast.Node:
        left = self.disjunction()
        token = self.peek()
        if token.kind == "op" and token.text in (_IMPLIES, _EQUIV):
            self.take()
            right = self._nested(self.implication)
            kind = ast.Implies if token.text == _IMPLIES else ast.Equiv
            return kind(left, right, pos=_at(left))
        return left

    def _chain(self, op: str, operand: Callable[[], ast.Node]) -> ast.Node:
        node = operand()
        while self.peek().kind == "op" and self.peek().text == op:
            self.take()
            right = operand()
            if op == _AND:
                node = ast.And(node, right, pos=_at(node))
            elif op == _OR:
                node = ast.Or(node, right, pos=_at(node))
            else:
                node = ast.Not(ast.Equiv(node, right, pos=_at(node)), pos=_at(node))
        return node

    def disjunction(self) -> ast.Node:
        return self._chain(_OR, self.exclusive)

    def exclusive(self) -> ast.Node:
        return self._chain(_XOR, self.conjunction)

    def conjunction(self) -> ast.Node:
        return self._chain(_AND, self.temporal)

    def temporal(self) -> ast.Node:
        left = self.unary()
        token = self.peek()
        if token.kind == "op" and token.text in _BINARY_TEMPORAL:
            self.take()
            right = self._nested(self.temporal)
            pos = _at(left)
            if token.text == "U":
                return ast.Until(left, right, pos=pos)
            if token.text == "R":
                return ast.Release(left, right, pos=pos)
            if token.text == "W":
                return ast.WeakUntil(left, right, pos=pos)
            return ast.Until(right, ast.And(left, right, pos=pos), pos=pos)  # a M b
        return left

    def unary(self) -> ast.Node:
        token = self.peek()
        pos = token.pos
        if token.kind == "op" and token.text in _UNARY:
            self.take()
            arg = self._nested(self.unary)
            if token.text == _NOT:
                return ast.Not(arg, pos=pos)
            if token.text == "X":
                return ast.WeakNext(arg, pos=pos)
            if token.text == "F":
                return ast.Eventually(arg, pos=pos)
            return ast.Always(arg, pos=pos)
        if token.kind == "xn":
            self.take()
            arg = self._nested(self.unary)
            inside = token.text[2:-1]
            if inside == "!":
                return ast.Next(arg, pos=pos)
            return _weak_nexts(arg, int(inside), pos)
        if token.kind == "range":
            self.take()
            arg = self._nested(self.unary)
            low_text, high_text = token.text[2:-1].split(":")
            low = int(low_text)
            high = None if high_text == "$" else int(high_text)
            if high is not None and high < low:
                raise self.error(f"the range [{low}:{high}] is empty", token.line, token.column)
            return _bounded(token.text[0], arg, low, high, pos)
        return self.atom()

    def formula(self) -> ast.Node:
        """A whole formula (inside parentheses, or the text)."""
        return self.implication()

    def atom(self) -> ast.Node:
        token = self.take()
        if token.kind == "atom":
            return ast.Atom(token.text, pos=token.pos)
        if token.kind == "op" and token.text in ("true", "false", "end"):
            # Lydia's "end" holds after the word's last step: at none of its steps.
            return ast.Truth(token.text == "true", pos=token.pos)
        if token.kind == "op" and token.text == "last":
            return ast.Last(pos=token.pos)
        if token.kind == "op" and token.text == "(":
            node = self._nested(self.formula)
            close = self.take()
            if close.kind != "op" or close.text != ")":
                raise self.error(
                    f"expected ')', not {close.text or 'the end'!r}", close.line, close.column
                )
            return node
        what = "the end of the formula" if token.kind == "end" else repr(token.text)
        raise self.error(
            f"unexpected {what}; expected an atom, a constant, '(' or a unary operator",
            token.line,
            token.column,
        )


def _at(node: ast.Node) -> ast.Position | None:
    """The position of a node (every node the parser builds has one)."""
    return getattr(node, "pos", None)


def _weak_nexts(arg: ast.Node, n: int, pos: ast.Position) -> ast.Node:
    for _ in range(n):
        arg = ast.WeakNext(arg, pos=pos)
    return arg


def _bounded(kind: str, arg: ast.Node, low: int, high: int | None, pos: ast.Position) -> ast.Node:
    """Spot's ``F[low:high] arg`` and ``G[low:high] arg`` (``high`` None: ``$``), weak nexts."""
    if high is None:
        inner: ast.Node = ast.Eventually(arg, pos=pos) if kind == "F" else ast.Always(arg, pos=pos)
    else:
        inner = arg
        for _ in range(high - low):
            step = ast.WeakNext(inner, pos=pos)
            inner = ast.Or(arg, step, pos=pos) if kind == "F" else ast.And(arg, step, pos=pos)
    return _weak_nexts(inner, low, pos)


def parse_dialect(text: str, syntax: str, *, filename: str = "<string>") -> ast.Node:
    """An LTLf formula written in another tool's ``syntax``, as nmrl's syntax tree.

    Parameters
    ----------
    text : str
        The formula.
    syntax : {"spot", "ltlf2dfa", "lydia"}
        Whose syntax it is written in (:data:`SYNTAXES`).
    filename : str
        Where it came from, for errors.

    Raises
    ------
    SpecSyntaxError
        If it is not a formula of that syntax, with its line and column.
    ValueError
        If ``syntax`` is not one nmrl reads.
    """
    if syntax not in SYNTAXES:
        raise ValueError(f"syntax must be one of {SYNTAXES}, not {syntax!r}")
    if syntax == "ltlf2dfa":
        return _read_ltlf2dfa(text, filename)
    if syntax == "lydia":
        return _LydiaParser(text, filename).parse()
    try:
        return _SpotParser(text, filename).parse()
    except SpecSyntaxError:
        # Spot reads a formula that does not parse, but is one identifier
        # (such as "FX"), as that atom.
        name = text.strip()
        if re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) and name not in _KEYWORDS:
            offset = len(text) - len(text.lstrip())
            before = text[:offset]
            line = before.count("\n") + 1
            column = offset - (before.rfind("\n") + 1) + 1
            return ast.Atom(name, pos=ast.Position(line, column))
        raise


_UNARY_TEXT: dict[str, dict[type[ast.Node], str]] = {
    "spot": {ast.Not: "!", ast.Next: "X[!]", ast.WeakNext: "X", ast.Eventually: "F",
             ast.Always: "G"},
    "ltlf2dfa": {ast.Not: "!", ast.Next: "X", ast.WeakNext: "WX", ast.Eventually: "F",
                 ast.Always: "G"},
    "lydia": {ast.Not: "!", ast.Next: "X[!]", ast.WeakNext: "X", ast.Eventually: "F",
              ast.Always: "G"},
}  # fmt: skip
_BINARY_TEXT: dict[str, dict[type[ast.Node], str]] = {
    "spot": {ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->", ast.Until: "U",
             ast.Release: "R", ast.WeakUntil: "W"},
    "ltlf2dfa": {ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->",
                 ast.Until: "U", ast.Release: "R"},
    "lydia": {ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->",
              ast.Until: "U", ast.Release: "R"},
}  # fmt: skip
_CONSTANT_TEXT = {
    "spot": ("1", "0", "!(X[!](1))"), "ltlf2dfa": ("true", "false", "last"),
    "lydia": ("tt", "ff", "last"),
}  # fmt: skip


def _spot_atom(name: str) -> str:
    plain = re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) and name not in _KEYWORDS
    # Spot reads F, G or X before a letter as an operator, so "Fa" is quoted.
    glued = name[0] in "FGX" and len(name) > 1 and not name[1].isdigit()
    if plain and not glued and name not in ("tt", "ff"):
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _lydia_atom(name: str) -> str:
    if re.fullmatch(r"[a-z_][a-z0-9_]*", name) and name not in _LYDIA_WORDS:
        return name
    if re.fullmatch(r"\w+", name, re.ASCII):
        return f'"{name}"'
    raise ValueError(f"lydia cannot name the atom {name!r} (its atoms are words)")


def _ltlf2dfa_atom(name: str) -> str:
    # ltlf2dfa's names are lower case; one that starts with a keyword would
    # be read as the keyword and the rest.
    keyword = re.match(r"(?i:true|false|last)", name)
    if not re.fullmatch(r"[a-z][a-z0-9_]*", name) or keyword:
        raise ValueError(f"ltlf2dfa cannot name the atom {name!r} (its atoms are [a-z][a-z0-9_]*)")
    return name


def dialect_text(node: ast.Node, syntax: str) -> str:
    """An LTLf formula written in another tool's ``syntax``, fully parenthesised.

    :func:`parse_dialect` (and the tool itself) reads it back as the same
    formula. In Spot's syntax nmrl's ``X`` is written ``X[!]``, its ``WX``
    ``X``, ``last`` ``!X[!] 1``; in ltlf2dfa's ``a W b`` becomes
    ``(a U b) | G a``.

    Raises
    ------
    ValueError
        If ``syntax`` is not one nmrl writes, the formula has past
        operators (PPLTL), or an atom the tool cannot name.

    Examples
    --------
    >>> from nmrl.spec import parse_body
    >>> dialect_text(parse_body("G (a -> X b) & WX last", "ltlf"), "spot")
    '(G((a) -> (X[!](b)))) & (X(!(X[!](1))))'
    """
    if syntax not in SYNTAXES:
        raise ValueError(f"syntax must be one of {SYNTAXES}, not {syntax!r}")
    unary, binary = _UNARY_TEXT[syntax], _BINARY_TEXT[syntax]
    true, false, last = _CONSTANT_TEXT[syntax]
    atom = {"spot": _spot_atom, "ltlf2dfa": _ltlf2dfa_atom, "lydia": _lydia_atom}[syntax]
    out: list[str] = []
    stack: list[ast.Node | str] = [node]
    while stack:  # without recursion: bodies may nest deep
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, ast.Atom):
            out.append(atom(item.name))
        elif isinstance(item, ast.Truth):
            out.append(true if item.value else false)
        elif isinstance(item, ast.Last):
            out.append(last)
        elif type(item) in unary:
            stack.extend([")", item.arg, unary[type(item)] + "("])  # type: ignore[attr-defined]
        elif type(item) in binary:
            left, right = item.left, item.right  # type: ignore[attr-defined]
            stack.extend([")", right, f") {binary[type(item)]} (", left, "("])
        elif isinstance(item, ast.WeakUntil):  # not theirs: (a U b) | G a
            a, b = item.left, item.right
            stack.append(ast.Or(ast.Until(a, b), ast.Always(a)))
        else:
            raise ValueError(f"{type(item).__name__} has no {syntax} LTLf form")
    return "".join(out)


# -- ltlf2dfa ------------------------------------------------------------------


@cache
def _ltlf2dfa_parser() -> lark.Lark:
    return lalr_parser("ltlf2dfa", start="start", propagate_positions=True)


def _read_ltlf2dfa(text: str, filename: str) -> ast.Node:
    from nmrl.spec.parser import syntax_error

    parser = _ltlf2dfa_parser()
    try:
        tree = parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, "ltlf2dfa", text, filename) from None
    try:
        return _from_ltlf2dfa(tree.children[0])
    except RecursionError:
        from nmrl.spec.compile import too_deep

        raise too_deep("too", ast.Position(1, 1)).located(text, filename) from None


def _where(item: Any) -> ast.Position:
    if isinstance(item, lark.Token):
        return ast.Position(int(item.line or 1), int(item.column or 1))
    return ast.Position(int(getattr(item.meta, "line", 1)), int(getattr(item.meta, "column", 1)))


_LTLF2DFA_PREFIX: dict[str, Callable[..., ast.Node]] = {
    "ALWAYS": ast.Always, "EVENTUALLY": ast.Eventually, "NEXT": ast.Next,
    "WEAK_NEXT": ast.WeakNext, "NOT": ast.Not,
}  # fmt: skip


def _from_ltlf2dfa(item: Any) -> ast.Node:
    pos = _where(item)
    if item.data == "d_atom":
        token = item.children[0]
        if token.type == "SYMBOL_NAME":
            return ast.Atom(str(token), pos=pos)
        if token.type == "LAST":
            return ast.Last(pos=pos)
        return ast.Truth(token.type == "TRUE", pos=pos)
    if item.data == "d_prefix":
        return _LTLF2DFA_PREFIX[item.children[0].type](_from_ltlf2dfa(item.children[1]), pos=pos)
    if item.data == "d_unary":  # ( formula )
        return _from_ltlf2dfa(item.children[1])
    parts = [_from_ltlf2dfa(c) for c in item.children[::2]]
    kind = item.data
    if kind == "d_equivalence":
        if len(parts) == 2:
            return ast.Equiv(parts[0], parts[1], pos=pos)
        every = _fold(ast.And, parts, pos)
        none = _fold(ast.And, [ast.Not(p, pos=pos) for p in parts], pos)
        return ast.Or(every, none, pos=pos)
    if kind in ("d_until", "d_release"):
        node = parts[-1]
        temporal: Callable[..., ast.Node] = ast.Until if kind == "d_until" else ast.Release
        for left in reversed(parts[:-1]):
            node = temporal(left, node, pos=pos)
        return node
    binary = {"d_implication": ast.Implies, "d_or": ast.Or, "d_and": ast.And}[kind]
    return _fold(binary, parts, pos)


def _fold(binary: Callable[..., ast.Node], parts: list[ast.Node], pos: ast.Position) -> ast.Node:
    node = parts[0]
    for right in parts[1:]:
        node = binary(node, right, pos=pos)
    return node


# -- Lydia ---------------------------------------------------------------------

_LYDIA_TOKEN = re.compile(
    r"""(?P<ws>\s+)
      | (?P<op>X\[!\]|<=>|<->|=>|->|&&|\|\||[XURVFG&|!~()])
      | (?P<name>[a-z_][a-z0-9_]*)
      | (?P<quoted>"\w+")
    """,
    re.VERBOSE,
)
_LYDIA_WORDS = {"tt": "true", "true": "true", "ff": "false", "false": "false",
                "last": "last", "end": "end"}  # fmt: skip
_LYDIA_SPELLINGS = {"<=>": _EQUIV, "<->": _EQUIV, "=>": _IMPLIES, "->": _IMPLIES, "&&": _AND,
                    "&": _AND, "||": _OR, "|": _OR, "~": _NOT, "V": "R"}  # fmt: skip
#: Lydia's binary operators: (precedence, whether they group to the left).
_LYDIA_BINARY = {_EQUIV: (1, True), _IMPLIES: (2, False), "U": (3, True), "R": (4, True),
                 _OR: (5, True), _AND: (6, True)}  # fmt: skip


class _LydiaParser(_SpotParser):
    """Lydia's LTLf: its tokens, and its bison precedence climbed."""

    def _lex(self) -> list[_Token]:
        tokens: list[_Token] = []
        at, line, line_start = 0, 1, 0
        text = self.text
        while at < len(text):
            found = _LYDIA_TOKEN.match(text, at)
            column = at - line_start + 1
            if found is None:
                raise self.error(
                    f"unexpected character {text[at]!r} in a Lydia formula", line, column
                )
            kind, word = found.lastgroup or "", found.group()
            if kind == "op":
                tokens.append(_Token("op", _LYDIA_SPELLINGS.get(word, word), line, column))
            elif kind == "name":
                keyword = _LYDIA_WORDS.get(word)
                tokens.append(_Token("op" if keyword else "atom", keyword or word, line, column))
            elif kind == "quoted":
                tokens.append(_Token("atom", word[1:-1], line, column))
            newlines = word.count("\n")
            if newlines:
                line += newlines
                line_start = at + word.rfind("\n") + 1
            at = found.end()
        tokens.append(_Token("end", "", line, len(text) - line_start + 1))
        return tokens

    def formula(self) -> ast.Node:
        return self.climb(1)

    def climb(self, lowest: int) -> ast.Node:
        left = self.prefix()
        while True:
            token = self.peek()
            rule = _LYDIA_BINARY.get(token.text) if token.kind == "op" else None
            if rule is None or rule[0] < lowest:
                return left
            self.take()
            precedence, to_left = rule
            right = self._nested(partial(self.climb, precedence + 1 if to_left else precedence))
            left = _LYDIA_NODES[token.text](left, right, pos=_at(left))

    def prefix(self) -> ast.Node:
        token = self.peek()
        if token.kind == "op" and token.text in ("X[!]", "X", "F", "G", _NOT):
            self.take()
            arg = self._nested(self.prefix)
            return _LYDIA_NODES[token.text](arg, pos=token.pos)
        return self.atom()


_LYDIA_NODES: dict[str, Callable[..., ast.Node]] = {
    _EQUIV: ast.Equiv, _IMPLIES: ast.Implies, "U": ast.Until, "R": ast.Release, _OR: ast.Or,
    _AND: ast.And, "X[!]": ast.Next, "X": ast.WeakNext, "F": ast.Eventually, "G": ast.Always,
    _NOT: ast.Not,
}  # fmt: skip
