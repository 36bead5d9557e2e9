"""Finite-word automata in the Hanoi Omega-Automata format (HOA v1), as Spot writes them.

HOA is the format automata tools exchange (https://adl.github.io/hoaf/).
For finite words nmrl reads it as Spot writes a finite automaton
(``spot.to_finite(spot.translate(spot.from_ltlf(f), ...))``): a state is
accepting when its acceptance marks satisfy the ``Acceptance:`` condition
(``Inf(0)`` with the marks ``{0}`` in Spot's output), a valuation that no
edge of a state matches leads to a rejecting sink, and edges are labelled
with Boolean formulas over the atomic propositions (``AP:``), by index.
Several start states, and several edges of a state on one valuation, are
read as a nondeterministic automaton and determinised.

Spot's LTLf automata *before* ``to_finite`` carry its ``alive`` convention:
an extra proposition ``alive`` holds on the steps of the finite word and
fails forever after it. Such a file is read as ``to_finite`` would: a state
accepts when a Büchi run over ``!alive`` steps from it is accepting, and the
word's steps are the ``alive`` ones.

Not read: alternation (``&`` between start or target states), acceptance
marks on edges (a finite word ends in a state, not on an edge), and more
propositions than a propositions alphabet holds. The reader uses a lark
grammar (``grammars/hoa.lark``); errors give the file, line and column.

Examples
--------
>>> from nmrl.spec import compile_body, parse_body
>>> from nmrl.automata import Alphabet
>>> dfa = compile_body(parse_body("F (a & X b)", "ltlf"), "ltlf", Alphabet.propositions("ab"))
>>> print(hoa_text(dfa), end="")
HOA: v1
States: 3
Start: 0
AP: 2 "a" "b"
acc-name: Buchi
Acceptance: 1 Inf(0)
properties: trans-labels explicit-labels state-acc complete deterministic
--BODY--
State: 0
[!0] 0
[0] 1
State: 1
[!0&!1] 0
[0&!1] 1
[1] 2
State: 2 {0}
[t] 2
--END--
>>> parse_hoa(hoa_text(dfa)) == dfa
True
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import lark
import numpy as np
import numpy.typing as npt

from nmrl._limits import max_states
from nmrl._resources import lalr_parser
from nmrl.automata.alphabet import MAX_PROPOSITIONS, Alphabet
from nmrl.automata.dfa import DFA
from nmrl.errors import AlphabetError, SpecSemanticError, StateLimitError
from nmrl.spec._edges import cubes
from nmrl.spec.parser import syntax_error
from nmrl.spec.specfile import read_located

__all__ = ["hoa_text", "load_hoa", "parse_hoa"]

BoolArray = npt.NDArray[np.bool_]

#: Spot's name for the proposition that holds while the finite word lasts.
ALIVE = "alive"
#: The most propositions a file may have (its labels are read over all valuations).
_MAX_AP = 20


@cache
def _parser() -> lark.Lark:
    return lalr_parser("hoa", start="start")


def _unquote(token: lark.Token) -> str:
    text = str(token)[1:-1]
    out, i = [], 0
    while i < len(text):
        if text[i] == "\\" and i + 1 < len(text):
            i += 1
        out.append(text[i])
        i += 1
    return "".join(out)


def _quote(name: str) -> str:
    return '"' + name.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _tokens(node: Any, kind: str) -> list[lark.Token]:
    return [c for c in node.children if isinstance(c, lark.Token) and c.type == kind]


class _Reader:
    """The meaning of one parsed HOA text."""

    def __init__(self, text: str, filename: str) -> None:
        self.text = text
        self.filename = filename
        self.n_states: int | None = None
        self.start: list[int] = []
        self.start_tokens: list[lark.Token] = []
        self.names: list[str] | None = None
        self.aliases: dict[str, Any] = {}
        self.n_sets = 0
        self.condition: Any = None
        self.seen: dict[str, lark.Token] = {}
        self.kind = "propositions"

    def error(self, message: str, token: Any) -> SpecSemanticError:
        """A located error at ``token`` (a lark token: it has a line and column)."""
        return SpecSemanticError(
            message, source=self.text, filename=self.filename, line=token.line, column=token.column
        )

    def once(self, token: lark.Token) -> None:
        if str(token) in self.seen:
            raise self.error(f"{token} is given twice", token)
        self.seen[str(token)] = token

    # -- the header ----------------------------------------------------------

    def header(self, item: Any) -> None:
        head = item.children[0]
        kind = item.data
        if kind == "h_states":
            self.once(head)
            self.n_states = int(item.children[1])
        elif kind == "h_start":
            numbers = _tokens(item, "INT")
            if len(numbers) > 1:
                raise self.error(
                    "a conjunction of start states (alternation) is not supported", numbers[1]
                )
            self.start.append(int(numbers[0]))
            self.start_tokens.append(numbers[0])
        elif kind == "h_ap":
            self.once(head)
            count, names = item.children[1], [_unquote(t) for t in _tokens(item, "STRING")]
            if int(count) != len(names):
                raise self.error(f"AP: declares {count} propositions but names {len(names)}", count)
            if len(set(names)) != len(names):
                raise self.error("AP: names a proposition twice", count)
            self.names = names
        elif kind == "h_alias":
            name = item.children[1]
            if str(name) in self.aliases:
                raise self.error(f"alias {name} is defined twice", name)
            self.aliases[str(name)] = item.children[2]
        elif kind == "h_acceptance":
            self.once(head)
            self.n_sets = int(item.children[1])
            self.condition = item.children[2]
            for node in self.condition.iter_subtrees():
                if node.data == "acc_set":
                    self.declared(next(t for t in _tokens(node, "INT")))
        elif str(head) == "nmrl-alphabet:":
            values = item.children[1:]
            if len(values) != 1 or str(values[0]) not in ("events", "propositions"):
                raise self.error("nmrl-alphabet: is followed by events or propositions", head)
            self.kind = str(values[0])
        elif str(head)[0].isupper():
            # HOA: unknown headers that start with an upper-case letter change
            # the meaning of the automaton, so they may not be ignored.
            raise self.error(f"the header {head} is not supported", head)

    # -- labels and acceptance ---------------------------------------------

    def label(
        self, node: Any, codes: npt.NDArray[np.int64], aliases: tuple[str, ...] = ()
    ) -> BoolArray:
        """The valuations (``codes``: bit i for proposition i) on which a label holds."""
        kind = node.data
        if kind == "l_or":
            parts = [c for c in node.children if isinstance(c, lark.Tree)]
            out = self.label(parts[0], codes, aliases)
            for part in parts[1:]:
                out = out | self.label(part, codes, aliases)
            return out
        if kind == "l_and":
            parts = [c for c in node.children if isinstance(c, lark.Tree)]
            out = self.label(parts[0], codes, aliases)
            for part in parts[1:]:
                out = out & self.label(part, codes, aliases)
            return out
        if kind == "l_not":
            return ~self.label(node.children[1], codes, aliases)
        token = node.children[0]
        if kind == "l_const":
            return np.full(codes.size, str(token) == "t")
        if kind == "l_ap":
            i = int(token)
            n = len(self.names or ())
            if i >= n:
                raise self.error(f"proposition {i} is not declared (AP: declares {n})", token)
            return (codes >> i & 1).astype(bool)
        # l_alias
        name = str(token)
        if name not in self.aliases:
            raise self.error(f"alias {name} is not defined", token)
        if name in aliases:
            raise self.error(f"alias {name} is defined in terms of itself", token)
        return self.label(self.aliases[name], codes, (*aliases, name))

    def accepts(self, node: Any, marks: frozenset[int]) -> bool:
        """Whether a run ending in a state with ``marks`` satisfies the condition."""
        kind = node.data
        if kind == "acc_or":
            return any(self.accepts(c, marks) for c in node.children if isinstance(c, lark.Tree))
        if kind == "acc_conj":
            return all(self.accepts(c, marks) for c in node.children if isinstance(c, lark.Tree))
        if kind == "acc_const":
            return str(node.children[0]) == "t"
        # acc_set: Inf ( !? INT )
        kind_token = node.children[0]
        number = next(t for t in _tokens(node, "INT"))
        negated = any(isinstance(c, lark.Token) and c.type == "BANG" for c in node.children)
        inside = (int(number) in marks) != negated
        return inside if str(kind_token) == "Inf" else not inside

    def marks(self, node: Any | None) -> frozenset[int]:
        if node is None:
            return frozenset()
        for token in _tokens(node, "INT"):
            self.declared(token)
        return frozenset(int(t) for t in _tokens(node, "INT"))

    def declared(self, token: lark.Token) -> None:
        if int(token) >= self.n_sets:
            raise self.error(
                f"acceptance set {token} is not declared (Acceptance: declares {self.n_sets})",
                token,
            )


def _buchi_nonempty(
    edges: list[list[tuple[BoolArray, int]]], accepting: list[bool], keep: BoolArray
) -> list[bool]:
    """The states with an accepting run (state-based Büchi) over the valuations ``keep``."""
    n = len(edges)
    succ = [sorted({t for mask, t in edges[q] if (mask & keep).any()}) for q in range(n)]

    # An accepting state that reaches itself lies on an accepting cycle.
    def reach(q: int) -> set[int]:
        seen, stack = set(), list(succ[q])
        while stack:
            v = stack.pop()
            if v not in seen:
                seen.add(v)
                stack.extend(succ[v])
        return seen

    reach_of = [reach(q) for q in range(n)]
    cyclic = {q for q in range(n) if accepting[q] and q in reach_of[q]}
    return [bool(cyclic & (reach_of[q] | {q})) for q in range(n)]


def parse_hoa(text: str, *, alphabet: Alphabet | None = None, filename: str = "<string>") -> DFA:
    """The minimal DFA of a finite-word automaton written in HOA.

    Parameters
    ----------
    text : str
        The HOA text (one automaton).
    alphabet : Alphabet, optional
        The DFA's alphabet. By default the propositions of ``AP:``, in their
        order (Spot's ``alive`` left out), or those names as events if the
        file says ``nmrl-alphabet: events`` (as :func:`hoa_text` writes an
        events alphabet). Over a given alphabet each symbol
        is the valuation that makes its propositions true (an event: only
        itself); every proposition of the file must be one of its names.
    filename : str
        Where the text came from, for errors.

    Raises
    ------
    SpecSyntaxError
        If the text is not HOA, with the file, line and column.
    SpecSemanticError
        If it is HOA that nmrl does not read (alternation, edge marks, an
        undeclared proposition, acceptance set or alias), located likewise.
    AlphabetError
        If a proposition of the file is not in ``alphabet``.

    Examples
    --------
    >>> text = '''HOA: v1
    ... States: 2
    ... Start: 0
    ... AP: 1 "p"
    ... Acceptance: 1 Inf(0)
    ... --BODY--
    ... State: 0
    ... [0] 1
    ... State: 1 {0}
    ... [t] 1
    ... --END--'''
    >>> dfa = parse_hoa(text)
    >>> dfa.accepts([{"p"}, set()]), dfa.accepts([set(), {"p"}])
    (True, False)
    """
    parser = _parser()
    try:
        tree = parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, "hoa", text, filename) from None
    reader = _Reader(text, filename)
    first: Any = tree.children[0]
    version: lark.Token = first.children[1]
    if str(version) != "v1":
        raise reader.error(f"HOA version {version} is not supported (only v1)", version)
    states: list[Any] = []
    for child in tree.children[1:]:
        if not isinstance(child, lark.Tree):
            continue
        if child.data == "state":
            states.append(child)
        elif child.data != "format_version":
            reader.header(child)
    names = reader.names or []
    n_props = len(names)
    if n_props > _MAX_AP:
        raise reader.error(
            f"{n_props} propositions are more than nmrl reads ({_MAX_AP})", reader.seen["AP:"]
        )
    codes = np.arange(1 << n_props, dtype=np.int64)
    condition = reader.condition

    # The states, their marks and edges (a mask over the file's valuations each).
    numbered: dict[int, Any] = {}
    for node in states:
        number = next(c for c in node.children if isinstance(c, lark.Token) and c.type == "INT")
        if int(number) in numbered:
            raise reader.error(f"state {number} is defined twice", number)
        numbered[int(number)] = (number, node)
    n = reader.n_states
    if n is None:
        mentioned = set(numbered) | set(reader.start)
        n = max(mentioned) + 1 if mentioned else 0
    for q, (number, _) in numbered.items():
        if q >= n:
            raise reader.error(f"state {q} is not below States: {n}", number)
    start = reader.start
    for q, token in zip(start, reader.start_tokens, strict=True):
        if q >= n:
            raise reader.error(f"start state {q} is not below States: {n}", token)
    edges: list[list[tuple[BoolArray, int]]] = [[] for _ in range(n)]
    accepting = [False] * n
    for q, (number, node) in numbered.items():
        state_label = next(
            (c for c in node.children if isinstance(c, lark.Tree) and c.data == "label"), None
        )
        state_sig = next(
            (c for c in node.children if isinstance(c, lark.Tree) and c.data == "acc_sig"), None
        )
        marks = reader.marks(state_sig)
        accepting[q] = condition is not None and reader.accepts(condition, marks)
        own = [c for c in node.children if isinstance(c, lark.Tree) and c.data == "edge"]
        guard = reader.label(state_label.children[1], codes) if state_label is not None else None
        implicit = [
            e
            for e in own
            if not any(isinstance(c, lark.Tree) and c.data == "label" for c in e.children)
        ]
        if implicit and len(implicit) != len(own):
            raise reader.error(f"state {q} mixes labelled and unlabelled edges", number)
        if implicit and guard is None and len(own) != codes.size:
            raise reader.error(
                f"state {q} has {len(own)} unlabelled edges; implicit labels need one for each "
                f"of the {codes.size} valuations",
                number,
            )
        for i, edge in enumerate(own):
            targets = _tokens(edge, "INT")
            if len(targets) > 1:
                raise reader.error(
                    "a conjunction of target states (alternation) is not supported", targets[1]
                )
            sig = next(
                (c for c in edge.children if isinstance(c, lark.Tree) and c.data == "acc_sig"), None
            )
            if sig is not None:
                raise reader.error(
                    "acceptance marks on an edge: a finite word ends in a state, so nmrl reads "
                    "marks on states only (Spot writes them so with to_finite, or the 'sbacc' "
                    "option)",
                    sig.children[0],
                )
            target = int(targets[0])
            if target >= n:
                raise reader.error(f"state {target} is not below States: {n}", targets[0])
            label = next(
                (c for c in edge.children if isinstance(c, lark.Tree) and c.data == "label"), None
            )
            if label is not None:
                mask = reader.label(label.children[1], codes)
                if guard is not None:
                    raise reader.error("a state label and edge labels together", label.children[0])
            elif guard is not None:
                mask = guard
            else:
                mask = codes == i
            edges[q].append((mask, target))
    # Spot's alive convention: accept where a run over !alive steps is
    # accepting; the word's own steps are the alive ones.
    kept = list(range(n_props))
    alive_bit = 0
    if ALIVE in names and (alphabet is None or ALIVE not in alphabet.names):
        bit = names.index(ALIVE)
        if condition is not None and not _is_single_inf(condition):
            raise reader.error(
                "the 'alive' convention is read for Büchi automata (Acceptance: 1 Inf(0)) only",
                reader.seen["Acceptance:"],
            )
        dead = (codes >> bit & 1) == 0
        accepting = _buchi_nonempty(edges, accepting, dead)
        kept.remove(bit)
        alive_bit = 1 << bit

    # The valuation of each symbol of the alphabet, as a code over the file's propositions.
    if alphabet is None:
        if not kept:
            raise reader.error(
                "an automaton over no propositions: give the alphabet to read it over",
                reader.seen.get("AP:") or version,
            )
        if len(kept) > MAX_PROPOSITIONS and reader.kind == "propositions":
            raise reader.error(
                f"{len(kept)} propositions: a propositions alphabet holds at most "
                f"{MAX_PROPOSITIONS}",
                reader.seen["AP:"],
            )
        if reader.kind == "events":
            alphabet = Alphabet.events([names[i] for i in kept])
        else:
            alphabet = Alphabet.propositions([names[i] for i in kept])
    missing = [names[i] for i in kept if names[i] not in alphabet.names]
    if missing:
        raise AlphabetError(
            f"{filename}: proposition {missing[0]!r} of the automaton is not in the alphabet "
            f"{list(alphabet.names)}"
        )
    symbol_code = np.full(len(alphabet), alive_bit, dtype=np.int64)
    for s in range(len(alphabet)):
        true = alphabet.propositions_of(s)
        symbol_code[s] |= sum(1 << i for i in kept if names[i] in true)
    return _determinise(alphabet, edges, accepting, start, symbol_code)


def _is_single_inf(condition: Any) -> bool:
    node = condition
    while isinstance(node, lark.Tree) and node.data in ("acc_or", "acc_conj"):
        parts = [c for c in node.children if isinstance(c, lark.Tree)]
        if len(parts) != 1:
            return False
        node = parts[0]
    if node.data == "acc_const":
        return True
    return str(node.children[0]) == "Inf" and not any(
        isinstance(c, lark.Token) and c.type == "BANG" for c in node.children
    )


def _determinise(
    alphabet: Alphabet,
    edges: list[list[tuple[BoolArray, int]]],
    accepting: list[bool],
    start: Sequence[int],
    symbol_code: npt.NDArray[np.int64],
) -> DFA:
    """The subset construction over the alphabet's symbols (the empty set: a rejecting sink)."""
    k = len(alphabet)
    # Per state and symbol, the targets.
    step = [
        [frozenset(t for mask, t in out if mask[symbol_code[a]]) for a in range(k)] for out in edges
    ]
    limit = max_states()
    first = frozenset(start)
    number = {first: 0}
    order = [first]
    delta: list[list[int]] = []
    i = 0
    while i < len(order):
        subset = order[i]
        row = []
        for a in range(k):
            nxt = frozenset().union(*(step[q][a] for q in subset)) if subset else frozenset()
            if nxt not in number:
                if len(order) >= limit:
                    raise StateLimitError(limit)
                number[nxt] = len(order)
                order.append(nxt)
            row.append(number[nxt])
        delta.append(row)
        i += 1
    final = [j for j, subset in enumerate(order) if any(accepting[q] for q in subset)]
    return DFA(alphabet=alphabet, delta=delta, initial=0, accepting=final).minimize()


def load_hoa(path: str | Path, *, alphabet: Alphabet | None = None) -> DFA:
    """:func:`parse_hoa` of a file.

    Raises
    ------
    SpecFileError
        If the file cannot be read (missing, too large, not UTF-8).
    """
    filename = str(path)
    text = read_located(path, what="HOA file", filename=filename)
    return parse_hoa(text, alphabet=alphabet, filename=filename)


def hoa_text(dfa: DFA, *, name: str | None = None) -> str:
    """The HOA text of a DFA, as Spot writes a finite automaton.

    The propositions of a propositions alphabet are the ``AP:``, in order;
    over events each event is a proposition, a symbol is the valuation in
    which only its event holds, and the header ``nmrl-alphabet: events``
    (which other tools ignore) tells :func:`parse_hoa` to read the file over
    those events again. States from which no word is accepted are
    left out (a valuation with no edge rejects), as Spot leaves them out;
    the initial state is always kept. :func:`parse_hoa` reads the text back
    into the same DFA (over events, given the alphabet).

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> ab = Alphabet.events("ab")
    >>> dfa = DFA(alphabet=ab, delta=[[1, 2], [1, 1], [2, 2]], accepting=[1])
    >>> text = hoa_text(dfa, name="a first")
    >>> print(text[text.index("--BODY--"):], end="")
    --BODY--
    State: 0
    [0&!1] 1
    State: 1 {0}
    [0&!1 | !0&1] 1
    --END--
    >>> parse_hoa(text) == dfa
    True
    """
    dfa = dfa.minimize()
    delta = np.asarray(dfa.delta)
    n, k = delta.shape
    accepting = np.asarray(dfa.accepting)
    alive = dfa.live_states()
    alive[dfa.initial] = True
    kept = [q for q in range(n) if alive[q]]
    # Numbered from the initial state in the DFA's order.
    kept.sort(key=lambda q: (q != dfa.initial, q))
    index = {q: i for i, q in enumerate(kept)}
    names = dfa.alphabet.names
    events = dfa.alphabet.kind == "events"
    props = [str(i) for i in range(len(names))]
    complete = len(kept) == n
    lines = ["HOA: v1"]
    if name is not None:
        lines.append(f"name: {_quote(name)}")
    lines += [
        f"States: {len(kept)}",
        "Start: 0",
        f"AP: {len(names)} " + " ".join(_quote(p) for p in names),
        *(["nmrl-alphabet: events"] if events else []),
        "acc-name: Buchi",
        "Acceptance: 1 Inf(0)",
        "properties: trans-labels explicit-labels state-acc "
        + ("complete " if complete and not events else "")
        + "deterministic",
        "--BODY--",
    ]
    for q in kept:
        lines.append(f"State: {index[q]}" + (" {0}" if accepting[q] else ""))
        targets: dict[int, list[int]] = {}
        for a in range(k):
            t = int(delta[q, a])
            if alive[t]:
                targets.setdefault(t, []).append(a)
        for t, symbols in targets.items():
            if events:
                label = " | ".join(
                    "&".join(p if j == a else f"!{p}" for j, p in enumerate(props)) for a in symbols
                )
            else:
                mask = np.zeros(k, dtype=bool)
                mask[symbols] = True
                label = " | ".join("&".join(cube) or "t" for cube in cubes(mask, tuple(props)))
            lines.append(f"[{label}] {index[t]}")
    lines.append("--END--")
    return "\n".join(lines) + "\n"
