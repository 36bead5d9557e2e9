"""Formula families for the compile benchmark: LTLf texts that grow with n.

Each family gives, for n = 1, 2, ..., the formula in nmrl's syntax, in the
syntax Spot and ltlf2dfa read, and the propositions it uses. The syntaxes
differ only in how "last" is written (``!X true`` for the other tools).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["FAMILIES", "Family"]


@dataclass(frozen=True)
class Family:
    """A family of formulas indexed by n."""

    name: str
    description: str
    language: str
    make: Callable[[int], tuple[str, list[str]]]


def _conjunction(n: int) -> tuple[str, list[str]]:
    props = [f"p{i}" for i in range(1, n + 1)]
    return " & ".join(f"F {p}" for p in props), props


def _nested(n: int) -> tuple[str, list[str]]:
    props = [f"p{i}" for i in range(1, n + 1)]
    text = f"F {props[-1]}"
    for p in reversed(props[:-1]):
        text = f"F ({p} & {text})"
    return text, props


def _window(n: int) -> tuple[str, list[str]]:
    return "G (a -> " + "X " * n + "b)", ["a", "b"]


def _until_chain(n: int) -> tuple[str, list[str]]:
    props = [f"p{i}" for i in range(1, n + 1)]
    text = props[-1]
    for p in reversed(props[:-1]):
        text = f"{p} U ({text})" if " " in text else f"{p} U {text}"
    return text, props


def _counter(n: int) -> tuple[str, list[str]]:
    bits = [f"b{i}" for i in range(n)]
    init = " & ".join(f"!{b}" for b in bits)
    steps = []
    for i, b in enumerate(bits):
        carry = " & ".join(bits[:i])
        if i == 0:
            steps.append(f"({b} <-> X !{b})")
        else:
            steps.append(f"(({b} <-> X {b}) <-> !({carry}))")
    increment = "G ((X true) -> (" + " & ".join(steps) + "))"
    goal = "F (" + " & ".join(bits) + ")"
    return f"({init}) & {increment} & {goal}", bits


def _suffix(n: int) -> tuple[str, list[str]]:
    # The language of the regex any* a any{n}, written in LTLf.
    return "F (a & " + "X " * n + "!X true)", ["a"]


def _regex_suffix(n: int) -> tuple[str, list[str]]:
    return "any* a any{" + str(n) + "}", ["a"]


FAMILIES = [
    Family("conjunction", "F p1 & ... & F pn", "ltlf", _conjunction),
    Family("nested", "F(p1 & F(p2 & ... F pn))", "ltlf", _nested),
    Family("window", "G(a -> X^n b)", "ltlf", _window),
    Family("until", "p1 U (p2 U (... U pn))", "ltlf", _until_chain),
    Family("counter", "n-bit counter from 0 that reaches all ones", "ltlf", _counter),
    Family("suffix", "F(a & X^n last): the language of any* a any{n}", "ltlf", _suffix),
    Family("regex", "any* a any{n} (regex; nmrl only)", "regex", _regex_suffix),
]
