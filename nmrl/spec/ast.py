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


# Nodes of one shape share one dataclass: each of its subclasses only names
# itself (and compares unequal to the others: a dataclass's ``__eq__`` wants
# the same class). Creating a dataclass costs about 2 ms, and the spec
# package is on every command's start-up path.


@dataclass(frozen=True)
class _Leaf(Node):
    """A node without sub-nodes or values (``last``, ``first``, ``eps``, ``none``)."""

    pos: Position | None = _pos()


@dataclass(frozen=True)
class _Unary(Node):
    """A node with one sub-node, ``arg``."""

    arg: Node
    pos: Position | None = _pos()


@dataclass(frozen=True)
class _Binary(Node):
    """A node with two sub-nodes, ``left`` and ``right``."""

    left: Node
    right: Node
    pos: Position | None = _pos()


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


class Not(_Unary):
    """Negation ``!φ``."""


class And(_Binary):
    """Conjunction ``φ & ψ``."""


class Or(_Binary):
    """Disjunction ``φ | ψ``."""


class Implies(_Binary):
    """Implication ``φ -> ψ``."""


class Equiv(_Binary):
    """Equivalence ``φ <-> ψ``."""


# -- LTLf ---------------------------------------------------------------------


class Next(_Unary):
    """Strong next ``X φ``: there is a next position and φ holds there."""


class WeakNext(_Unary):
    """Weak next ``WX φ``: this is the last position, or φ holds at the next."""


class Eventually(_Unary):
    """``F φ``: φ holds now or at some later position."""


class Always(_Unary):
    """``G φ``: φ holds now and at every later position."""


class Until(_Binary):
    """``φ U ψ``: ψ holds at some position j ≥ now, and φ at all positions before j."""


class Release(_Binary):
    """``φ R ψ``: ψ holds up to and including the first position where φ holds (or always)."""


class WeakUntil(_Binary):
    """``φ W ψ``: φ U ψ, or φ at every position from now on."""


class Last(_Leaf):
    """``last``: the current position is the last one."""


# -- PPLTL --------------------------------------------------------------------


class Yesterday(_Unary):
    """Strong yesterday ``Y φ``: there is a previous position and φ held there."""


class WeakYesterday(_Unary):
    """Weak yesterday ``WY φ``: this is the first position, or φ held at the previous."""


class Once(_Unary):
    """``O φ``: φ holds now or held at some earlier position."""


class Historically(_Unary):
    """``H φ``: φ holds now and held at every earlier position."""


class Since(_Binary):
    """``φ S ψ``: ψ held at some position j ≤ now, and φ at every position after j."""


class First(_Leaf):
    """``first``: the current position is the first one."""


# -- regular expressions ------------------------------------------------------


@dataclass(frozen=True)
class Step(Node):
    """One step whose symbol satisfies a propositional formula (``p``, ``any``, ``[φ]``)."""

    formula: Node
    pos: Position | None = _pos()


class Epsilon(_Leaf):
    """``eps``: the empty word."""


class Empty(_Leaf):
    """``none``: the empty language."""


class Concat(_Binary):
    """Concatenation by juxtaposition."""


class Union_(_Binary):
    """Union ``r | s``."""


class Intersection(_Binary):
    """Intersection ``r & s``."""


class Complement(_Unary):
    """Complement ``~r``, relative to all words."""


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
    if isinstance(node, _Binary):
        return (node.left, node.right)
    if isinstance(node, (_Unary, Repeat)):
        return (node.arg,)
    if isinstance(node, Step):
        return (node.formula,)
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
    if op is not None and isinstance(node, _Unary):
        return f"{op} {_logic_text(node.arg)}"
    op = _BINARY_LOGIC.get(type(node))
    if op is not None and isinstance(node, _Binary):
        left = _logic_text(node.left)
        right = _logic_text(node.right)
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
