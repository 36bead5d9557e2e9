"""Reward machines written in nmrl's own syntax, in a ``.nmr`` file.

A machine file declares its alphabet as a spec file does, the reward types
its edges pay (``reward NAME = NUMBER``, without a body), then the machine::

    alphabet propositions { e g n }
    reward delivered = 1
    machine {
        initial start
        terminal done
        start -> start   : !e & !n
        start -> coffee  : e & !n
        coffee -> coffee : !g & !n
        coffee -> done   : g & !n / delivered
    }

Each edge is ``FROM -> TO : GUARD``, and ``/ NAME, …`` after the guard names
the reward types it pays (Mealy's ``input / output``). A guard is
propositional: the alphabet's names, ``true``, ``false``, ``!``, ``&``, ``|``
and parentheses (``!`` binds tightest, then ``&``, then ``|``), read as in
specs (over events, a name holds exactly at the steps that emit it). States
are names or numbers. A symbol that no edge of a state matches leads to a
terminal state and pays nothing, as in the benchmarks' task files. The
grammar is ``grammars/machine.lark``; every error gives file, line and
column. See ``docs/spec-language.md``.

Examples
--------
>>> text = '''
... alphabet propositions { e g n }
... reward delivered = 1
... machine {
...     initial start
...     terminal done
...     start -> start : !e & !n
...     start -> coffee : e & !n
...     coffee -> coffee : !g & !n
...     coffee -> done : g & !n / delivered
... }'''
>>> rm = parse_nmr_machine(text)
>>> rm.names, rm.rewards([set(), {"e"}, set(), {"g"}])
(('delivered',), (0.0, 0.0, 0.0, 1.0))
>>> rm.rewards([{"e"}, {"n"}, {"g"}])  # the plant ends the episode
(0.0, 0.0)
>>> parse_nmr_machine(nmr_machine_text(rm)).minimize() == rm.minimize()
True
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import lark
import numpy as np
import numpy.typing as npt

from nmrl.automata.alphabet import Alphabet
from nmrl.automata.machine import RewardMachine
from nmrl.errors import AlphabetError, SpecSemanticError
from nmrl.spec._edges import guard_text, place_edge
from nmrl.spec.parser import syntax_error

__all__ = ["is_nmr_machine_text", "nmr_machine_text", "parse_nmr_machine"]

BoolArray = npt.NDArray[np.bool_]

#: Words of the machine syntax that cannot name a state, a symbol or a reward type.
MACHINE_KEYWORDS = frozenset(
    {"alphabet", "events", "propositions", "reward", "machine", "initial", "terminal"}
    | {"true", "false"}
)

# The alphabet, then only bodiless reward declarations, then ``machine {``: a
# spec's ``reward r = 1 regex {`` cannot match.
_HEAD = re.compile(
    r"\s*alphabet\s+\w+\s*\{[^{}]*\}\s*(?:reward\s+\w+\s*=\s*[^\s{}]+\s*)*machine\s*\{"
)


@cache
def _parser() -> lark.Lark:
    from nmrl._resources import lalr_parser

    return lalr_parser("machine", start="start", propagate_positions=True)


def _uncommented(text: str) -> str:
    return "\n".join(line.split("#", 1)[0] for line in text.splitlines())


def machine_keyword_at(text: str) -> tuple[int, int] | None:
    """The line and column of a machine text's ``machine`` keyword, or None if
    ``text`` is no machine in nmrl's syntax."""
    if not isinstance(text, str):
        return None
    plain = _uncommented(text)  # the same lines, and columns up to each comment
    found = _HEAD.match(plain)
    if found is None:
        return None
    offset = plain.rindex("machine", 0, found.end())
    line = plain.count("\n", 0, offset) + 1
    return line, offset - (plain.rfind("\n", 0, offset) + 1) + 1


def is_nmr_machine_text(text: str) -> bool:
    """Whether ``text`` is a machine in nmrl's syntax (not a spec, a task file or a name).

    Examples
    --------
    >>> is_nmr_machine_text("alphabet events { a } machine { initial 0 }")
    True
    >>> is_nmr_machine_text("alphabet events { a } reward r = 1 regex { a }")
    False
    """
    return machine_keyword_at(text) is not None


class _Reader:
    def __init__(self, text: str, filename: str) -> None:
        self.text, self.filename = text, filename

    def error(self, message: str, token: lark.Token) -> SpecSemanticError:
        return self.error_at(message, token.line or 1, token.column or 1)

    def error_at(self, message: str, line: int, column: int) -> SpecSemanticError:
        return SpecSemanticError(
            message, source=self.text, filename=self.filename, line=line, column=column
        )

    def alphabet(self, node: Any) -> Alphabet:
        kind, *names = node.children
        seen: dict[str, lark.Token] = {}
        for token in names:
            if token.value in MACHINE_KEYWORDS:
                raise self.error(f"{token.value!r} is a keyword, not a name", token)
            if token.value in seen:
                raise self.error(f"{token.value!r} is declared twice in the alphabet", token)
            seen[token.value] = token
        if not names:
            raise self.error("the alphabet declares no name", kind)
        try:
            if kind.value == "events":
                return Alphabet.events([t.value for t in names])
            return Alphabet.propositions([t.value for t in names])
        except AlphabetError as exc:
            raise self.error(str(exc), kind) from None

    def holds(self, node: Any, alphabet: Alphabet) -> BoolArray:
        """The symbols on which a guard holds."""
        k = len(alphabet)
        kind = node.data
        if kind == "g_true":
            return np.ones(k, dtype=bool)
        if kind == "g_false":
            return np.zeros(k, dtype=bool)
        if kind == "g_name":
            token = node.children[0]
            if token.value not in alphabet.names:
                raise self.error(
                    f"{token.value!r} is not in the alphabet ({' '.join(alphabet.names)})", token
                )
            return alphabet.holds(token.value)
        parts = [c for c in node.children if isinstance(c, lark.Tree)]
        if kind == "g_not":
            return ~self.holds(parts[0], alphabet)
        left, right = (self.holds(p, alphabet) for p in parts)
        return left & right if kind == "g_and" else left | right


def parse_nmr_machine(text: str, *, filename: str = "<string>") -> RewardMachine:
    """Read a reward machine written in nmrl's syntax (see the module's docstring).

    Returns
    -------
    RewardMachine
        Over the declared alphabet; its states numbered in the order the
        file first names them, with one more terminal state if some symbol
        has no edge; its reward types the declared ones, in their order.

    Raises
    ------
    SpecSyntaxError
        If the text does not follow the grammar.
    SpecSemanticError
        A name not in the alphabet, an undeclared or twice-declared reward
        type, no ``initial`` or two, an edge out of a terminal state, or two
        edges of one state that match one symbol and disagree (naming the
        other's line).

    Examples
    --------
    >>> parse_nmr_machine("alphabet events { a b } machine { initial 0  0 -> 1 : c }")
    Traceback (most recent call last):
        ...
    nmrl.errors.SpecSemanticError: <string>:1:55: error: 'c' is not in the alphabet (a b)...
    """
    parser = _parser()
    try:
        tree: Any = parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, "machine", text, filename) from None
    reader = _Reader(text, filename)
    alphabet_node, *declared, machine = tree.children
    alphabet = reader.alphabet(alphabet_node)
    types: dict[str, tuple[int, float]] = {}
    for node in declared:
        name, number = node.children
        if name.value in MACHINE_KEYWORDS:
            raise reader.error(f"{name.value!r} is a keyword, not a reward name", name)
        if name.value in types:
            raise reader.error(f"the reward type {name.value!r} is declared twice", name)
        value = float(number)
        if not np.isfinite(value):
            raise reader.error(f"the reward {number.value} is not a finite number", number)
        types[name.value] = (len(types), value)
    states: dict[str, int] = {}

    def state(token: lark.Token) -> int:
        return states.setdefault(token.value, len(states))

    initial: lark.Token | None = None
    terminal_tokens: list[lark.Token] = []
    edges = []
    for statement in machine.children:
        if statement.data == "initial":
            token = statement.children[0]
            if initial is not None:
                raise reader.error(f"a second initial state (the first is {initial.value})", token)
            initial = token
            state(token)
        elif statement.data == "terminal":
            for token in statement.children:
                terminal_tokens.append(token)
                state(token)
        else:
            source, _, target, guard, *pays = statement.children
            state(source)
            state(target)
            fired = 0
            for token in pays[0].children if pays else ():
                if token.value not in types:
                    declared_names = ", ".join(types) or "none"
                    raise reader.error(
                        f"the reward type {token.value!r} is not declared "
                        f"(`reward {token.value} = NUMBER`; declared: {declared_names})",
                        token,
                    )
                fired |= 1 << types[token.value][0]
            edges.append((source, target, reader.holds(guard, alphabet), fired))
    if initial is None:
        raise reader.error_at(
            "the machine has no initial state (`initial NAME`)",
            machine.meta.line,
            machine.meta.column,
        )
    terminal_names = {t.value for t in terminal_tokens}
    n, k = len(states), len(alphabet)
    delta = np.full((n + 1, k), n, dtype=np.int64)
    fired_table = np.zeros((n + 1, k), dtype=np.int64)
    owner = np.full((n + 1, k), -1, dtype=np.int64)
    for index, (source, target, mask, fired) in enumerate(edges):
        if source.value in terminal_names:
            raise reader.error(
                f"state {source.value} is terminal: the episode ends there, so its edges "
                "would never be read",
                source,
            )
        u, v = states[source.value], states[target.value]
        clash = place_edge(delta, fired_table, owner, u, v, mask, fired, index)
        if clash is not None:
            other, symbol = edges[clash[0]][0], alphabet.display(clash[1])
            raise reader.error(
                f"this edge and the one on line {other.line} both leave state {source.value} "
                f"on {symbol}, to different states or paying differently",
                source,
            )
    terminal = np.zeros(n + 1, dtype=bool)
    terminal[[states[name] for name in terminal_names]] = True
    terminal[n] = True  # where unmatched symbols lead
    # Terminal states' rows are never read: loops that pay nothing, needing
    # no state for unmatched symbols.
    ends = np.flatnonzero(terminal[:n])
    delta[ends] = ends[:, None]
    if not (delta[:n] == n).any():
        delta, fired_table, terminal = delta[:n], fired_table[:n], terminal[:n]
    values = [value for _, value in types.values()]
    return RewardMachine(
        alphabet=alphabet,
        delta=delta,
        fired=fired_table,
        values=values,
        names=list(types),
        terminal=terminal,
        initial=states[initial.value],
    )


def nmr_machine_text(machine: RewardMachine) -> str:
    """A machine in nmrl's syntax; :func:`parse_nmr_machine` reads back a machine
    that minimises to the same machine (it numbers states as the text first
    names them).

    States are ``u0``, ``u1``, … in the machine's numbering; each state's
    symbols are grouped by edge (target and reward types), one guard per
    group. The reward types' names must be identifiers and not keywords
    (``value_name``'s ``"1"`` is written ``r1``).

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> rm = RewardMachine(alphabet=Alphabet.events("ab"), delta=[[1, 0], [1, 1]],
    ...                    fired=[[0, 0], [1, 0]], values=[2.5], names=["paid"], terminal=[1])
    >>> print(nmr_machine_text(rm), end="")
    alphabet events { a b }
    reward paid = 2.5
    machine {
        initial u0
        terminal u1
        u0 -> u1 : a
        u0 -> u0 : b
    }
    """
    alphabet = machine.alphabet
    names: list[str] = []
    for name in machine.names:
        written = _type_name(name)
        while written in names:
            written += "_"
        names.append(written)
    lines = [f"alphabet {alphabet.kind} {{ {' '.join(alphabet.names)} }}"]
    lines += [
        f"reward {name} = {value!r}" for name, value in zip(names, machine.values, strict=True)
    ]
    lines += ["machine {", f"    initial u{machine.initial}"]
    terminal = np.flatnonzero(machine.terminal)
    if terminal.size:
        lines.append("    terminal " + ", ".join(f"u{u}" for u in terminal))
    delta, fired = machine.delta, machine.fired
    for u in range(machine.n_states):
        if machine.terminal[u]:
            continue
        groups = dict.fromkeys(zip(delta[u].tolist(), fired[u].tolist(), strict=True))
        for target, bits in groups:
            mask = (delta[u] == target) & (fired[u] == bits)
            pays = [names[j] for j in range(len(names)) if bits >> j & 1]
            paid = f" / {', '.join(pays)}" if pays else ""
            guard = guard_text(alphabet, mask, nothing=None, true="true", spaced=True)
            lines.append(f"    u{u} -> u{target} : {guard}{paid}")
    lines.append("}")
    return "\n".join(lines) + "\n"


_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _type_name(name: str) -> str:
    """A reward type's name as the syntax can write it."""
    if _IDENTIFIER.fullmatch(name) and name not in MACHINE_KEYWORDS:
        return name
    cleaned = re.sub(r"[^A-Za-z0-9_]", "_", name)
    return f"r{cleaned}"
