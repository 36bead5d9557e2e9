"""The reference semantics: deciding a body on a trace directly, with no automaton.

These functions follow the definitions word for word and are deliberately
simple; the compilers are tested against them. A trace is a sequence of
symbols, each the set of propositions true at that step.

Examples
--------
>>> from nmrl.spec.parser import parse_body
>>> trace = [{"a"}, {"b"}, {"a", "c"}]
>>> ltlf_holds(parse_body("F (a & X b)", "ltlf"), trace)
True
>>> ppltl_holds(parse_body("c & Y b", "ppltl"), trace)
True
>>> regex_matches(parse_body("any* a", "regex"), trace)
True
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from functools import cache

from nmrl.spec import ast

__all__ = [
    "Trace",
    "holds",
    "in_language",
    "ltlf_holds",
    "paid_steps",
    "ppltl_holds",
    "regex_matches",
]

Trace = Sequence[Iterable[str]]


def holds(formula: ast.Node, symbol: frozenset[str]) -> bool:
    """Whether a propositional formula holds for one step's set of true propositions."""
    if isinstance(formula, ast.Atom):
        return formula.name in symbol
    result = _boolean(formula, lambda f, _: holds(f, symbol), 0)
    if result is not None:
        return result
    raise TypeError(f"{type(formula).__name__} is not propositional")


def _freeze(trace: Trace) -> tuple[frozenset[str], ...]:
    return tuple(frozenset((s,)) if isinstance(s, str) else frozenset(s) for s in trace)


def _boolean(node: ast.Node, sat: Callable[[ast.Node, int], bool], i: int) -> bool | None:
    """Shared connectives; None if ``node`` is not one of them."""
    if isinstance(node, ast.Truth):
        return node.value
    if isinstance(node, ast.Not):
        return not sat(node.arg, i)
    if isinstance(node, ast.And):
        return sat(node.left, i) and sat(node.right, i)
    if isinstance(node, ast.Or):
        return sat(node.left, i) or sat(node.right, i)
    if isinstance(node, ast.Implies):
        return (not sat(node.left, i)) or sat(node.right, i)
    if isinstance(node, ast.Equiv):
        return sat(node.left, i) == sat(node.right, i)
    return None


Sat = Callable[[ast.Node, int], bool]


def _decide(
    formula: ast.Node,
    trace: Trace,
    position: int | None,
    temporal: Callable[[ast.Node, int, Sat, int], bool | None],
    logic: str,
) -> bool:
    """Evaluate ``formula`` at ``position`` (default: the last) by the definitions.

    Atoms and the boolean connectives are shared; ``temporal(f, i, sat, n)``
    decides the logic's own operators (None if ``f`` is not one of them).
    """
    word = _freeze(trace)
    n = len(word)
    if n == 0:
        raise ValueError(f"{logic} is evaluated on non-empty traces")

    @cache
    def sat(f: ast.Node, i: int) -> bool:
        if isinstance(f, ast.Atom):
            return f.name in word[i]
        result = _boolean(f, sat, i)
        if result is None:
            result = temporal(f, i, sat, n)
        if result is None:
            raise TypeError(f"{type(f).__name__} is not a {logic} operator")
        return result

    return sat(formula, n - 1 if position is None else position)


def _until(left: ast.Node, right: ast.Node, i: int, sat: Sat, n: int) -> bool:
    return any(sat(right, j) and all(sat(left, k) for k in range(i, j)) for j in range(i, n))


def _ltlf_operator(f: ast.Node, i: int, sat: Sat, n: int) -> bool | None:
    if isinstance(f, ast.Last):
        return i == n - 1
    if isinstance(f, ast.Next):
        return i + 1 < n and sat(f.arg, i + 1)
    if isinstance(f, ast.WeakNext):
        return i + 1 >= n or sat(f.arg, i + 1)
    if isinstance(f, ast.Eventually):
        return any(sat(f.arg, j) for j in range(i, n))
    if isinstance(f, ast.Always):
        return all(sat(f.arg, j) for j in range(i, n))
    if isinstance(f, ast.Until):
        return _until(f.left, f.right, i, sat, n)
    if isinstance(f, ast.Release):
        return all(sat(f.right, j) or any(sat(f.left, k) for k in range(i, j)) for j in range(i, n))
    if isinstance(f, ast.WeakUntil):
        return _until(f.left, f.right, i, sat, n) or all(sat(f.left, j) for j in range(i, n))
    return None


def _ppltl_operator(f: ast.Node, i: int, sat: Sat, n: int) -> bool | None:
    if isinstance(f, ast.First):
        return i == 0
    if isinstance(f, ast.Yesterday):
        return i > 0 and sat(f.arg, i - 1)
    if isinstance(f, ast.WeakYesterday):
        return i == 0 or sat(f.arg, i - 1)
    if isinstance(f, ast.Once):
        return any(sat(f.arg, j) for j in range(i + 1))
    if isinstance(f, ast.Historically):
        return all(sat(f.arg, j) for j in range(i + 1))
    if isinstance(f, ast.Since):
        return any(
            sat(f.right, j) and all(sat(f.left, k) for k in range(j + 1, i + 1))
            for j in range(i + 1)
        )
    return None


def ltlf_holds(formula: ast.Node, trace: Trace, position: int = 0) -> bool:
    """Whether an LTLf formula holds at ``position`` (0-based) of a non-empty trace."""
    return _decide(formula, trace, position, _ltlf_operator, "LTLf")


def ppltl_holds(formula: ast.Node, trace: Trace, position: int | None = None) -> bool:
    """Whether a PPLTL formula holds at ``position`` (0-based; default: the last)."""
    return _decide(formula, trace, position, _ppltl_operator, "PPLTL")


def regex_matches(regex: ast.Node, trace: Trace) -> bool:
    """Whether the whole trace (possibly empty) is in the language of the regex."""
    word = _freeze(trace)

    @cache
    def match(r: ast.Node, i: int, j: int) -> bool:
        if isinstance(r, ast.Step):
            return j == i + 1 and holds(r.formula, word[i])
        if isinstance(r, ast.Epsilon):
            return i == j
        if isinstance(r, ast.Empty):
            return False
        if isinstance(r, ast.Concat):
            return any(match(r.left, i, k) and match(r.right, k, j) for k in range(i, j + 1))
        if isinstance(r, ast.Union_):
            return match(r.left, i, j) or match(r.right, i, j)
        if isinstance(r, ast.Intersection):
            return match(r.left, i, j) and match(r.right, i, j)
        if isinstance(r, ast.Complement):
            return not match(r.arg, i, j)
        if isinstance(r, ast.Repeat):
            return repeat(r.arg, r.low, r.high, i, j)
        raise TypeError(f"{type(r).__name__} is not a regex operator")

    def repeat(r: ast.Node, low: int, high: int | None, i: int, j: int) -> bool:
        # ends[c] = positions reachable from i by exactly c pieces. Beyond
        # low + (j - i) + 1 pieces nothing new is reachable: with an empty piece
        # the sets only grow, without one every piece consumes a step.
        limit = low + (j - i) + 1
        if high is not None:
            limit = min(limit, high)
        ends = {i}
        for count in range(limit + 1):
            if count >= low and j in ends:
                return True
            ends = {m for k in ends for m in range(k, j + 1) if match(r, k, m)}
            if not ends:
                return False
        return False

    return match(regex, 0, len(word))


def in_language(body: ast.Node, language: ast.Language, trace: Trace) -> bool:
    """Whether a trace is in the language of a reward body.

    For ``ltlf`` and ``ppltl`` the trace must be non-empty (the empty trace is
    in no formula's language); for ``regex`` any trace is allowed.
    """
    if language == "regex":
        return regex_matches(body, trace)
    if len(trace) == 0:
        return False
    if language == "ltlf":
        return ltlf_holds(body, trace)
    if language == "ppltl":
        return ppltl_holds(body, trace)
    raise ValueError(f"unknown language {language!r}")


def paid_steps(body: ast.Node, language: ast.Language, trace: Trace) -> list[int]:
    """The steps t ≥ 1 at which a reward with this body is paid along ``trace``.

    Examples
    --------
    >>> from nmrl.spec.parser import parse_body
    >>> paid_steps(parse_body("any* a b", "regex"), "regex", ["a", "b", "a", "b"])
    [2, 4]
    """
    return [t for t in range(1, len(trace) + 1) if in_language(body, language, trace[:t])]
