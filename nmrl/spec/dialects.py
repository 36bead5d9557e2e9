"""LTLf written as other tools write it, read into nmrl's syntax tree.

Each syntax is read with a lark grammar of the tool's tokens and precedence
(``grammars/ltlf_spot.lark``, ``ltlf2dfa.lark``, ``ltlf_lydia.lark``).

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
(``LTLfParser()(text)``): atoms ``[a-z][a-z0-9_]*``; ``true``,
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
scanner skips a character it has no rule for, and returns a newline token
its grammar has no place for, this reader reports the character and reads
the newline as a space.

Examples
--------
>>> parse_dialect("X[!] a xor b", "spot")
Not(arg=Equiv(left=Next(arg=Atom(name='a')), right=Atom(name='b')))
>>> parse_dialect("GFa", "spot")
Always(arg=Eventually(arg=Atom(name='a')))
"""

from __future__ import annotations

import re
from collections.abc import Callable
from functools import cache
from typing import Any

import lark

from nmrl._resources import lalr_parser
from nmrl.errors import SpecSyntaxError
from nmrl.spec import ast

__all__ = ["SYNTAXES", "dialect_text", "parse_dialect", "reads"]

#: The formula syntaxes nmrl reads and writes besides its own.
SYNTAXES = ("spot", "ltlf2dfa", "lydia")

#: Which syntaxes also have a PPLTL form nmrl reads.
_PPLTL_TOO = {"spot": "", "lydia": "", "ltlf2dfa": " and PPLTL"}
#: Lydia's words that are not atoms.
_LYDIA_WORDS = frozenset({"tt", "ff", "true", "false", "last", "end"})
#: Spot's words that are not atoms.
_KEYWORDS = frozenset({"true", "false", "xor", "U", "R", "V", "W", "M", "X", "F", "G"})


def reads(syntax: str, language: str) -> bool:
    """Whether ``syntax`` is one nmrl reads bodies of ``language`` in (else nmrl's own).

    Examples
    --------
    >>> reads("ltlf2dfa", "ppltl"), reads("spot", "ppltl"), reads("nmrl", "ltlf")
    (True, False, False)
    """
    return syntax in SYNTAXES and (
        language == "ltlf" or (language, syntax) == ("ppltl", "ltlf2dfa")
    )


@cache
def _parser(grammar: str) -> lark.Lark:
    return lalr_parser(grammar, start="start", propagate_positions=True)


def _read(grammar: str, text: str, filename: str, convert: Callable[[Any], ast.Node]) -> ast.Node:
    """``text`` parsed by ``grammar`` and its tree converted, with located errors."""
    from nmrl.spec.parser import syntax_error

    parser = _parser(grammar)
    try:
        tree = parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, grammar, text, filename) from None
    try:
        return convert(tree.children[0])
    except RecursionError:
        from nmrl.spec.compile import too_deep

        raise too_deep("too", ast.Position(1, 1)).located(text, filename) from None
    except SpecSyntaxError as exc:
        raise exc.located(text, filename) from None


def _where(item: Any) -> ast.Position:
    if isinstance(item, lark.Token):
        return ast.Position(int(item.line or 1), int(item.column or 1))
    return ast.Position(int(getattr(item.meta, "line", 1)), int(getattr(item.meta, "column", 1)))


# -- Spot ----------------------------------------------------------------------

_SPOT_PREFIX: dict[str, Callable[..., ast.Node]] = {
    "!": ast.Not, "~": ast.Not, "X": ast.WeakNext, "F": ast.Eventually, "<>": ast.Eventually,
    "G": ast.Always, "[]": ast.Always,
}  # fmt: skip


def _from_spot(item: Any) -> ast.Node:
    pos = _where(item)
    kind = item.data
    if kind == "s_name":
        token = item.children[0]
        if token.type == "QUOTED":
            return ast.Atom(re.sub(r"\\(.)", r"\1", str(token)[1:-1]), pos=pos)
        return ast.Atom(str(token), pos=pos)
    if kind == "s_constant":
        return ast.Truth(item.children[0].type == "TRUE", pos=pos)
    if kind == "s_atom":  # ( formula )
        return _from_spot(item.children[1])
    if kind == "s_prefix":
        token, arg = item.children[0], _from_spot(item.children[1])
        text = re.sub(r"\s+", "", str(token))
        if token.type == "PREFIX":
            return _SPOT_PREFIX[text](arg, pos=pos)
        inside = text[2:-1]
        if token.type == "NEXT_BRACKET":
            return ast.Next(arg, pos=pos) if inside == "!" else _weak_nexts(arg, int(inside), pos)
        low_text, high_text = inside.split(":")
        low, high = int(low_text), None if high_text == "$" else int(high_text)
        if high is not None and high < low:
            raise SpecSyntaxError(
                f"the range [{low}:{high}] is empty", line=token.line, column=token.column
            )
        return _bounded(text[0], arg, low, high, pos)
    left, token, right = item.children
    a, b = _from_spot(left), _from_spot(right)
    op = str(token)
    if token.type == "IMPLICATION":
        return (ast.Equiv if "<" in op else ast.Implies)(a, b, pos=pos)
    if token.type == "OR":
        return ast.Or(a, b, pos=pos)
    if token.type == "AND":
        return ast.And(a, b, pos=pos)
    if token.type == "XOR":
        return ast.Not(ast.Equiv(a, b, pos=pos), pos=pos)
    if op == "U":
        return ast.Until(a, b, pos=pos)
    if op in ("R", "V"):
        return ast.Release(a, b, pos=pos)
    if op == "W":
        return ast.WeakUntil(a, b, pos=pos)
    return ast.Until(b, ast.And(a, b, pos=pos), pos=pos)  # a M b, the strong release


def _read_spot(text: str, filename: str) -> ast.Node:
    try:
        return _read("ltlf_spot", text, filename, _from_spot)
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


# -- Lydia ---------------------------------------------------------------------

_LYDIA_PREFIX: dict[str, Callable[..., ast.Node]] = {
    "X[!]": ast.Next, "X": ast.WeakNext, "F": ast.Eventually, "G": ast.Always, "!": ast.Not,
    "~": ast.Not,
}  # fmt: skip
_LYDIA_BINARY: dict[str, Callable[..., ast.Node]] = {
    "EQUIVALENCE": ast.Equiv, "IMPLICATION": ast.Implies, "UNTIL": ast.Until,
    "RELEASE": ast.Release, "OR": ast.Or, "AND": ast.And,
}  # fmt: skip


def _from_lydia(item: Any) -> ast.Node:
    pos = _where(item)
    kind = item.data
    if kind == "y_name":
        token = item.children[0]
        name = str(token)[1:-1] if token.type == "QUOTED" else str(token)
        return ast.Atom(name, pos=pos)
    if kind == "y_constant":
        word = str(item.children[0])
        if word == "last":
            return ast.Last(pos=pos)
        # "end" holds after the word's last step: at none of its steps.
        return ast.Truth(word in ("tt", "true"), pos=pos)
    if kind == "y_atom":  # ( formula )
        return _from_lydia(item.children[1])
    if kind == "y_prefix":
        return _LYDIA_PREFIX[str(item.children[0])](_from_lydia(item.children[1]), pos=pos)
    left, token, right = item.children
    return _LYDIA_BINARY[token.type](_from_lydia(left), _from_lydia(right), pos=pos)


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


def parse_dialect(
    text: str, syntax: str, *, filename: str = "<string>", language: ast.Language = "ltlf"
) -> ast.Node:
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
    if language == "ppltl" and syntax == "ltlf2dfa":
        return _read("ppltl_ltlf2dfa", text, filename, _from_ltlf2dfa)
    if language != "ltlf":
        raise ValueError(
            f"the {syntax} syntax is one of LTLf{_PPLTL_TOO[syntax]}, not of {language}"
        )
    if syntax == "ltlf2dfa":
        return _read("ltlf2dfa", text, filename, _from_ltlf2dfa)
    if syntax == "lydia":
        return _read("ltlf_lydia", text, filename, _from_lydia)
    return _read_spot(text, filename)


_UNARY_TEXT: dict[str, dict[type[ast.Node], str]] = {
    "spot": {ast.Not: "!", ast.Next: "X[!]", ast.WeakNext: "X", ast.Eventually: "F",
             ast.Always: "G"},
    "ltlf2dfa": {ast.Not: "!", ast.Next: "X", ast.WeakNext: "WX", ast.Eventually: "F",
                 ast.Always: "G", ast.Yesterday: "Y", ast.WeakYesterday: "WY", ast.Once: "O",
                 ast.Historically: "H"},
    "lydia": {ast.Not: "!", ast.Next: "X[!]", ast.WeakNext: "X", ast.Eventually: "F",
              ast.Always: "G"},
}  # fmt: skip
_BINARY_TEXT: dict[str, dict[type[ast.Node], str]] = {
    "spot": {ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->", ast.Until: "U",
             ast.Release: "R", ast.WeakUntil: "W"},
    "ltlf2dfa": {ast.And: "&", ast.Or: "|", ast.Implies: "->", ast.Equiv: "<->",
                 ast.Until: "U", ast.Release: "R", ast.Since: "S"},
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
        elif isinstance(item, ast.First) and syntax == "ltlf2dfa":
            out.append("start")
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


def _past_release(a: ast.Node, b: ast.Node, *, pos: ast.Position) -> ast.Node:
    """ltlf2dfa's ``a P b``: ``!(!a S !b)``."""
    return ast.Not(ast.Since(ast.Not(a, pos=pos), ast.Not(b, pos=pos), pos=pos), pos=pos)


# ltlf2dfa's two grammars (grammars/ltlf2dfa.lark, rules d_*, and
# ppltl_ltlf2dfa.lark, rules p_*) share one reading: their token names differ.
_LTLF2DFA_PREFIX: dict[str, Callable[..., ast.Node]] = {
    "ALWAYS": ast.Always, "EVENTUALLY": ast.Eventually, "NEXT": ast.Next,
    "WEAK_NEXT": ast.WeakNext, "HISTORICALLY": ast.Historically, "ONCE": ast.Once,
    "BEFORE": ast.Yesterday, "WEAK_BEFORE": ast.WeakYesterday, "NOT": ast.Not,
}  # fmt: skip
_LTLF2DFA_CONSTANT: dict[str, Callable[..., ast.Node]] = {"LAST": ast.Last, "START": ast.First}
#: The chains that group to the right.
_LTLF2DFA_TEMPORAL: dict[str, Callable[..., ast.Node]] = {
    "d_until": ast.Until, "d_release": ast.Release, "p_since": ast.Since,
    "p_pastrelease": _past_release,
}  # fmt: skip
_LTLF2DFA_BOOLEAN: dict[str, Callable[..., ast.Node]] = {
    "implication": ast.Implies, "or": ast.Or, "and": ast.And,
}  # fmt: skip


def _from_ltlf2dfa(item: Any) -> ast.Node:
    """A tree of either ltlf2dfa grammar as nmrl's syntax tree."""
    pos = _where(item)
    kind = item.data[2:]
    if kind == "atom":
        token = item.children[0]
        if token.type == "SYMBOL_NAME":
            return ast.Atom(str(token), pos=pos)
        if token.type in _LTLF2DFA_CONSTANT:
            return _LTLF2DFA_CONSTANT[token.type](pos=pos)
        return ast.Truth(token.type == "TRUE", pos=pos)
    if kind == "prefix":
        return _LTLF2DFA_PREFIX[item.children[0].type](_from_ltlf2dfa(item.children[1]), pos=pos)
    if kind == "unary":  # ( formula )
        return _from_ltlf2dfa(item.children[1])
    parts = [_from_ltlf2dfa(c) for c in item.children[::2]]
    if kind == "equivalence":
        return _equivalence(parts, pos)
    temporal = _LTLF2DFA_TEMPORAL.get(item.data)
    if temporal is not None:
        node = parts[-1]
        for left in reversed(parts[:-1]):
            node = temporal(left, node, pos=pos)
        return node
    return _fold(_LTLF2DFA_BOOLEAN[kind], parts, pos)


def _equivalence(parts: list[ast.Node], pos: ast.Position) -> ast.Node:
    """ltlf2dfa's ``a <-> b <-> ...``: all of them agree."""
    if len(parts) == 2:
        return ast.Equiv(parts[0], parts[1], pos=pos)
    every = _fold(ast.And, parts, pos)
    none = _fold(ast.And, [ast.Not(p, pos=pos) for p in parts], pos)
    return ast.Or(every, none, pos=pos)


def _fold(binary: Callable[..., ast.Node], parts: list[ast.Node], pos: ast.Position) -> ast.Node:
    node = parts[0]
    for right in parts[1:]:
        node = binary(node, right, pos=pos)
    return node
