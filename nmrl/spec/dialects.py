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

from nmrl.errors import SpecSyntaxError
from nmrl.spec import ast

__all__ = ["SYNTAXES", "dialect_text", "parse_dialect"]

#: The formula syntaxes nmrl reads besides its own.
SYNTAXES = ("spot",)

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
        node = self.implication()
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

    def atom(self) -> ast.Node:
        token = self.take()
        if token.kind == "atom":
            return ast.Atom(token.text, pos=token.pos)
        if token.kind == "op" and token.text in ("true", "false"):
            return ast.Truth(token.text == "true", pos=token.pos)
        if token.kind == "op" and token.text == "(":
            node = self._nested(self.implication)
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
    syntax : {"spot"}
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


_SPOT_UNARY: dict[type[ast.Node], str] = {
    ast.Not: "!", ast.Next: "X[!]", ast.WeakNext: "X", ast.Eventually: "F", ast.Always: "G",
}  # fmt: skip
_SPOT_BINARY: dict[type[ast.Node], str] = {
    ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->",
    ast.Until: "U", ast.Release: "R", ast.WeakUntil: "W",
}  # fmt: skip


def _spot_atom(name: str) -> str:
    plain = re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) and name not in _KEYWORDS
    # Spot reads F, G or X before a letter as an operator, so "Fa" is quoted.
    glued = name[0] in "FGX" and len(name) > 1 and not name[1].isdigit()
    if plain and not glued and name not in ("tt", "ff"):
        return name
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dialect_text(node: ast.Node, syntax: str) -> str:
    """An LTLf formula written in another tool's ``syntax``, fully parenthesised.

    :func:`parse_dialect` (and the tool itself) reads it back as the same
    formula: nmrl's ``X`` is written ``X[!]``, its ``WX`` ``X``, ``last``
    ``!X[!] 1``.

    Raises
    ------
    ValueError
        If ``syntax`` is not one nmrl writes, or the formula has past
        operators (PPLTL), which Spot's LTLf has not.

    Examples
    --------
    >>> from nmrl.spec import parse_body
    >>> dialect_text(parse_body("G (a -> X b) & WX last", "ltlf"), "spot")
    '(G((a) -> (X[!](b)))) & (X(!(X[!](1))))'
    """
    if syntax not in SYNTAXES:
        raise ValueError(f"syntax must be one of {SYNTAXES}, not {syntax!r}")
    out: list[str] = []
    stack: list[ast.Node | str] = [node]
    while stack:  # without recursion: bodies may nest deep
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, ast.Atom):
            out.append(_spot_atom(item.name))
        elif isinstance(item, ast.Truth):
            out.append("1" if item.value else "0")
        elif isinstance(item, ast.Last):
            out.append("!(X[!](1))")
        elif type(item) in _SPOT_UNARY:
            stack.extend([")", item.arg, _SPOT_UNARY[type(item)] + "("])  # type: ignore[attr-defined]
        elif type(item) in _SPOT_BINARY:
            left, right = item.left, item.right  # type: ignore[attr-defined]
            stack.extend([")", right, f") {_SPOT_BINARY[type(item)]} (", left, "("])
        else:
            raise ValueError(f"{type(item).__name__} has no {syntax} LTLf form")
    return "".join(out)
