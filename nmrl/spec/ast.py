"""The abstract syntax of reward bodies: frozen dataclasses.

One set of propositional nodes (:class:`Atom`, :class:`Truth`, :class:`Not`,
:class:`And`, :class:`Or`, :class:`Implies`, :class:`Equiv`) serves the three
languages; LTLf adds future operators, PPLTL past operators, and regular
expressions are built from :class:`Step` (one step whose symbol satisfies a
propositional formula) and the regular operators.

Nodes compare and hash by structure; the source position (``pos``) is carried
for error messages only and takes no part in equality.

Examples
--------
>>> Until(Atom("p"), Atom("q")) == Until(Atom("p", pos=Position(1, 5)), Atom("q"))
True
>>> to_text(Concat(Repeat(Step(Truth(True)), 0, None), Step(Atom("a"))), "regex")
'(any* a)'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

__all__ = [
    "LANGUAGES",
    "Always",
    "And",
    "Atom",
    "Body",
    "Complement",
    "Concat",
    "Empty",
    "Epsilon",
    "Equiv",
    "Eventually",
    "First",
    "Formula",
    "Historically",
    "Implies",
    "Intersection",
    "Language",
    "Last",
    "Next",
    "Node",
    "Not",
    "Once",
    "Or",
    "Position",
    "Regex",
    "Release",
    "Repeat",
    "Since",
    "Step",
    "Truth",
    "Union_",
    "Until",
    "WeakNext",
    "WeakUntil",
    "WeakYesterday",
    "Yesterday",
    "atoms",
    "to_text",
]

Language = Literal["regex", "ltlf", "ppltl"]
LANGUAGES: tuple[Language, ...] = ("regex", "ltlf", "ppltl")


@dataclass(frozen=True)
class Position:
    """A 1-based line and column in a source text."""

    line: int
    column: int


def _pos() -> Position | None:
    return field(default=None, compare=False, repr=False, kw_only=True)  # type: ignore[no-any-return]


@dataclass(frozen=True)
class Node:
    """Base class of all syntax nodes."""


# -- propositional and shared logic nodes -------------------------------------


@dataclass(frozen=True)
class Atom(Node):
    """An atomic proposition: true at a step iff it is in the step's symbol."""

    name: str
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Truth(Node):
    """The constant ``true`` or ``false``."""

    value: bool
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Not(Node):
    """Negation ``!φ``."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class And(Node):
    """Conjunction ``φ & ψ``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Or(Node):
    """Disjunction ``φ | ψ``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Implies(Node):
    """Implication ``φ -> ψ``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Equiv(Node):
    """Equivalence ``φ <-> ψ``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


# -- LTLf ---------------------------------------------------------------------


@dataclass(frozen=True)
class Next(Node):
    """Strong next ``X φ``: there is a next position and φ holds there."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class WeakNext(Node):
    """Weak next ``WX φ``: this is the last position, or φ holds at the next."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Eventually(Node):
    """``F φ``: φ holds now or at some later position."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Always(Node):
    """``G φ``: φ holds now and at every later position."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Until(Node):
    """``φ U ψ``: ψ holds at some position j ≥ now, and φ at all positions before j."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Release(Node):
    """``φ R ψ``: ψ holds up to and including the first position where φ holds (or always)."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class WeakUntil(Node):
    """``φ W ψ``: φ U ψ, or φ at every position from now on."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Last(Node):
    """``last``: the current position is the last one."""

    pos: Position | None = _pos()


# -- PPLTL --------------------------------------------------------------------


@dataclass(frozen=True)
class Yesterday(Node):
    """Strong yesterday ``Y φ``: there is a previous position and φ held there."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class WeakYesterday(Node):
    """Weak yesterday ``WY φ``: this is the first position, or φ held at the previous."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Once(Node):
    """``O φ``: φ holds now or held at some earlier position."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Historically(Node):
    """``H φ``: φ holds now and held at every earlier position."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Since(Node):
    """``φ S ψ``: ψ held at some position j ≤ now, and φ at every position after j."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class First(Node):
    """``first``: the current position is the first one."""

    pos: Position | None = _pos()


# -- regular expressions ------------------------------------------------------


@dataclass(frozen=True)
class Step(Node):
    """One step whose symbol satisfies a propositional formula (``p``, ``any``, ``[φ]``)."""

    formula: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Epsilon(Node):
    """``eps``: the empty word."""

    pos: Position | None = _pos()


@dataclass(frozen=True)
class Empty(Node):
    """``none``: the empty language."""

    pos: Position | None = _pos()


@dataclass(frozen=True)
class Concat(Node):
    """Concatenation by juxtaposition."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Union_(Node):
    """Union ``r | s``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Intersection(Node):
    """Intersection ``r & s``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Complement(Node):
    """Complement ``~r``, relative to all words."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class Repeat(Node):
    """Repetition ``r{low,high}`` (``high=None``: unbounded).

    ``*`` is ``{0,}``, ``+`` is ``{1,}`` and ``?`` is ``{0,1}``.
    """

    arg: Node
    low: int
    high: int | None
    pos: Position | None = _pos()


Formula = Node
Regex = Node
Body = Formula | Regex

_UNARY_LOGIC: dict[type[Node], str] = {
    Not: "!",
    Next: "X",
    WeakNext: "WX",
    Eventually: "F",
    Always: "G",
    Yesterday: "Y",
    WeakYesterday: "WY",
    Once: "O",
    Historically: "H",
}
_BINARY_LOGIC: dict[type[Node], str] = {
    And: "&",
    Or: "|",
    Implies: "->",
    Equiv: "<->",
    Until: "U",
    Release: "R",
    WeakUntil: "W",
    Since: "S",
}


def atoms(node: Node) -> set[str]:
    """The names of the atoms a body uses.

    Examples
    --------
    >>> sorted(atoms(Until(Atom("p"), Not(Atom("q")))))
    ['p', 'q']
    """
    found: set[str] = set()
    stack: list[Node] = [node]
    while stack:
        current = stack.pop()
        if isinstance(current, Atom):
            found.add(current.name)
        for child in children(current):
            stack.append(child)
    return found


def children(node: Node) -> tuple[Node, ...]:
    """The direct sub-nodes of a node."""
    for name in ("arg", "formula"):
        child = getattr(node, name, None)
        if isinstance(child, Node):
            return (child,)
    left = getattr(node, "left", None)
    right = getattr(node, "right", None)
    if isinstance(left, Node) and isinstance(right, Node):
        return (left, right)
    return ()


def _logic_text(node: Node) -> str:
    if isinstance(node, Atom):
        return node.name
    if isinstance(node, Truth):
        return "true" if node.value else "false"
    if isinstance(node, Last):
        return "last"
    if isinstance(node, First):
        return "first"
    op = _UNARY_LOGIC.get(type(node))
    if op is not None:
        return f"{op} {_logic_text(node.arg)}"  # type: ignore[attr-defined]
    op = _BINARY_LOGIC.get(type(node))
    if op is not None:
        left = _logic_text(node.left)  # type: ignore[attr-defined]
        right = _logic_text(node.right)  # type: ignore[attr-defined]
        return f"({left} {op} {right})"
    raise TypeError(f"{type(node).__name__} is not a formula node")


def _regex_text(node: Node) -> str:
    if isinstance(node, Step):
        f = node.formula
        if isinstance(f, Atom):
            return f.name
        if isinstance(f, Truth) and f.value:
            return "any"
        return f"[{_logic_text(f)}]"
    if isinstance(node, Epsilon):
        return "eps"
    if isinstance(node, Empty):
        return "none"
    if isinstance(node, Concat):
        return f"({_regex_text(node.left)} {_regex_text(node.right)})"
    if isinstance(node, Union_):
        return f"({_regex_text(node.left)} | {_regex_text(node.right)})"
    if isinstance(node, Intersection):
        return f"({_regex_text(node.left)} & {_regex_text(node.right)})"
    if isinstance(node, Complement):
        return f"~{_regex_text(node.arg)}"
    if isinstance(node, Repeat):
        inner = _regex_text(node.arg)
        if not (inner.startswith("(") or inner.isidentifier()):
            inner = f"({inner})"
        if (node.low, node.high) == (0, None):
            return f"{inner}*"
        if (node.low, node.high) == (1, None):
            return f"{inner}+"
        if (node.low, node.high) == (0, 1):
            return f"{inner}?"
        if node.high is None:
            return f"{inner}{{{node.low},}}"
        if node.high == node.low:
            return f"{inner}{{{node.low}}}"
        return f"{inner}{{{node.low},{node.high}}}"
    raise TypeError(f"{type(node).__name__} is not a regex node")


def to_text(node: Node, language: Language) -> str:
    """Concrete syntax of a body, fully parenthesised, that parses back to ``node``.

    Examples
    --------
    >>> to_text(Since(Atom("p"), Yesterday(Atom("q"))), "ppltl")
    '(p S Y q)'
    """
    if language == "regex":
        return _regex_text(node)
    return _logic_text(node)
