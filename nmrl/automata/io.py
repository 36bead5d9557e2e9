"""Reading and writing DFAs: JSON, Graphviz DOT and networkx.

The JSON form of one DFA has the keys ``alphabet``, ``states``, ``initial``,
``accepting`` and ``delta`` (``delta[q][i]`` is the successor of ``q`` on the
``i``-th symbol). The DOT form draws one edge per pair of states, labelled with
the symbols that take it, and reads back with :func:`dfa_from_dot`.

Examples
--------
>>> from nmrl.automata import Alphabet, DFA
>>> ab = Alphabet.events(["a b", 'say "hi"'])
>>> dfa = DFA(alphabet=ab, delta=[[1, 0], [1, 1]], accepting=[1])
>>> dfa_from_dot(dfa_to_dot(dfa), alphabet=ab) == dfa
True
>>> dfa_from_json(dfa_to_json(dfa)) == dfa
True
"""

from __future__ import annotations

import itertools
from functools import cache
from typing import Any

import numpy as np

from nmrl._files import parse_json
from nmrl._limits import max_states
from nmrl.automata.alphabet import Alphabet
from nmrl.automata.dfa import DFA
from nmrl.errors import AutomatonError, FormatError, shorten

__all__ = ["dfa_from_dot", "dfa_from_json", "dfa_to_dot", "dfa_to_json", "dfa_to_networkx"]

_JSON_KEYS = ("alphabet", "states", "initial", "accepting", "delta")


def dfa_to_json(dfa: DFA) -> dict[str, Any]:
    """The JSON-ready dict of a DFA."""
    return {
        "alphabet": dfa.alphabet.to_json(),
        "states": dfa.n_states,
        "initial": dfa.initial,
        "accepting": list(dfa.accepting_states),
        "delta": dfa.delta.tolist(),
    }


def _int(value: object, where: str, below: int | None = None) -> int:
    """An integer in ``[0, below)`` (or ``[1, max_states()]`` when ``below`` is None)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise FormatError(f"expected an integer, got {_short(value)}", where=where)
    if below is None:
        if not 1 <= value <= max_states():
            raise FormatError(
                f"expected 1 to {max_states():,} states (the state limit), got {_short(value)}",
                where=where,
            )
    elif not 0 <= value < below:
        raise FormatError(
            f"expected a state from 0 to {below - 1}, got {_short(value)}", where=where
        )
    return value


def _short(value: object) -> str:
    return shorten(repr(value), 40)


def dfa_from_json(data: str | dict[str, Any]) -> DFA:
    """Rebuild a DFA from its JSON dict or JSON text.

    Raises
    ------
    FormatError
        If the text is not JSON, a key is missing or has the wrong type, or the
        tables are inconsistent; the message names the key.
    """
    if isinstance(data, str):
        data = parse_json(data, where="<string>")
    if not isinstance(data, dict):
        raise FormatError("a DFA is a JSON object")
    missing = [key for key in _JSON_KEYS if key not in data]
    if missing:
        raise FormatError(f"missing key(s) {', '.join(missing)}")
    alphabet = Alphabet.from_json(data["alphabet"])
    states = _int(data["states"], "states")
    initial = _int(data["initial"], "initial", states)
    accepting_raw = data["accepting"]
    if not isinstance(accepting_raw, list):
        raise FormatError("expected a list of states", where="accepting")
    accepting = [_int(q, f"accepting[{i}]", states) for i, q in enumerate(accepting_raw)]
    delta_raw = data["delta"]
    if not isinstance(delta_raw, list) or len(delta_raw) != states:
        raise FormatError(f"expected a list of {states} rows", where="delta")
    for q, row in enumerate(delta_raw):
        if not isinstance(row, list) or len(row) != len(alphabet):
            raise FormatError(f"expected a row of {len(alphabet)} states", where=f"delta[{q}]")
        for i, target in enumerate(row):
            _int(target, f"delta[{q}][{i}]", states)
    try:
        return DFA(
            alphabet=alphabet,
            delta=np.array(delta_raw, dtype=np.int64).reshape(states, len(alphabet)),
            initial=initial,
            accepting=accepting,
        )
    except AutomatonError as exc:
        raise FormatError(str(exc)) from None


# -- DOT -------------------------------------------------------------------

_LABEL_SPECIALS = "\\,{}"


def _escape_name(name: str) -> str:
    escaped = "".join("\\" + ch if ch in _LABEL_SPECIALS else ch for ch in name)
    # A leading space is escaped so that the optional space after a separating
    # comma can be skipped when reading.
    return "\\" + escaped if escaped.startswith(" ") else escaped


def _symbol_label(alphabet: Alphabet, i: int) -> str:
    if alphabet.kind == "events":
        return _escape_name(alphabet.names[i])
    props = alphabet.propositions_of(i)
    return "{" + ",".join(_escape_name(p) for p in alphabet.names if p in props) + "}"


def _dot_quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _dot_unquote(token: str) -> str:
    body = token[1:-1]
    out = []
    i = 0
    while i < len(body):
        ch = body[i]
        if ch == "\\" and i + 1 < len(body):
            nxt = body[i + 1]
            if nxt == "\n":  # a line continuation
                i += 2
                continue
            out.append({"\\": "\\", '"': '"', "n": "\n"}.get(nxt, "\\" + nxt))
            i += 2
        else:
            out.append(ch)
            i += 1
    return "".join(out)


def dfa_to_dot(dfa: DFA, *, name: str = "dfa") -> str:
    """Graphviz DOT text: one edge per pair of states, labelled by its symbols.

    Accepting states are double circles; an invisible node points at the
    initial state. Symbol names are quoted and escaped, whatever they contain.
    Edge labels list symbols separated by ``", "``; within a name, ``\\``,
    ``,``, ``{`` and ``}`` are escaped with a backslash.
    """
    alphabet = dfa.alphabet
    lines = [
        f"digraph {_dot_quote(name)} {{",
        "  rankdir=LR;",
        "  node [shape=circle];",
        '  __start [shape=point, label=""];',
        f"  __start -> {dfa.initial};",
    ]
    for q in range(dfa.n_states):
        shape = "doublecircle" if dfa.accepting[q] else "circle"
        lines.append(f"  {q} [shape={shape}];")
    delta = dfa.delta
    for q in range(dfa.n_states):
        targets: dict[int, list[int]] = {}
        for i, target in enumerate(delta[q].tolist()):
            targets.setdefault(target, []).append(i)
        for target, symbols in targets.items():
            label = ", ".join(_symbol_label(alphabet, i) for i in symbols)
            lines.append(f"  {q} -> {target} [label={_dot_quote(label)}];")
    lines.append("}")
    return "\n".join(lines) + "\n"


@cache
def _dot_parser() -> Any:
    from nmrl._resources import lalr_parser

    return lalr_parser("dot")


def _split_label(label: str, where: str) -> list[str]:
    """Split an edge label into symbol labels, undoing the name escapes."""
    parts: list[str] = []
    current: list[str] = []
    depth = 0
    i = 0
    while i < len(label):
        ch = label[i]
        if ch == "\\" and i + 1 < len(label):
            current.append("\\" + label[i + 1])
            i += 2
            continue
        if ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append("".join(current))
            current = []
            if label.startswith(" ", i + 1):
                i += 1
        else:
            current.append(ch)
        i += 1
    parts.append("".join(current))
    if depth != 0:
        raise FormatError(f"unbalanced braces in label {label!r}", where=where)
    return parts


def dfa_from_dot(text: str, *, alphabet: Alphabet) -> DFA:
    """Read a DFA from DOT text as written by :func:`dfa_to_dot`.

    States are the nodes named by integers ``0 .. n-1``; ``doublecircle``
    nodes accept; the edge from ``__start`` marks the initial state.

    Raises
    ------
    FormatError
        If the text is not DOT, a label names an unknown symbol, or some state
        lacks a transition (or has two) on some symbol.
    """
    import lark

    try:
        tree = _dot_parser().parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise FormatError(
            "not DOT text", where=f"line {getattr(exc, 'line', '?')}, column {exc.column}"
        ) from None
    labels = {_symbol_label(alphabet, i): i for i in range(len(alphabet))}

    def value(node: Any) -> str:
        token = node.children[0]
        return _dot_unquote(str(token)) if node.data == "quoted" else str(token)

    def attrs(node: Any | None) -> dict[str, str]:
        out: dict[str, str] = {}
        if node is None:
            return out
        for attr in node.children:
            if attr is not None:
                out[value(attr.children[0])] = value(attr.children[1])
        return out

    shapes: dict[str, str] = {}
    default_shape = "ellipse"
    edges: list[tuple[str, str, dict[str, str]]] = []
    for stmt in tree.children:
        if not isinstance(stmt, lark.Tree):
            continue
        if stmt.data == "node_stmt":
            node_name = value(stmt.children[0])
            shape = attrs(stmt.children[1] if len(stmt.children) > 1 else None).get("shape")
            if shape is not None:
                shapes[node_name] = shape
            else:
                shapes.setdefault(node_name, "")
        elif stmt.data == "attr_stmt":
            if str(stmt.children[0]).lower() == "node":
                default_shape = attrs(stmt.children[1]).get("shape", default_shape)
        elif stmt.data == "edge_stmt":
            ids = [c for c in stmt.children if isinstance(c, lark.Tree) and c.data != "attr_list"]
            attr_node = stmt.children[-1]
            edge_attrs = (
                attrs(attr_node)
                if isinstance(attr_node, lark.Tree) and attr_node.data == "attr_list"
                else {}
            )
            names = [value(c) for c in ids]
            for source, target in itertools.pairwise(names):
                edges.append((source, target, edge_attrs))
    initial = [t for s, t, _ in edges if s == "__start"]
    if len(initial) != 1:
        raise FormatError("expected exactly one edge from __start to the initial state")
    state_names = {n for n in shapes if n != "__start"}
    state_names |= {s for s, _, _ in edges if s != "__start"}
    state_names |= {t for _, t, _ in edges}
    try:
        numbers = sorted(int(n) for n in state_names)
    except ValueError:
        raise FormatError("states must be named by integers") from None
    n = len(numbers)
    if numbers != list(range(n)):
        raise FormatError(f"states must be numbered 0..{n - 1}")
    delta = np.full((n, len(alphabet)), -1, dtype=np.int64)
    for source, target, edge_attrs in edges:
        if source == "__start":
            continue
        where = f"edge {source} -> {target}"
        label = edge_attrs.get("label", "")
        for part in _split_label(label, where):
            i = labels.get(part)
            if i is None:
                raise FormatError(f"{part!r} is not a symbol of the alphabet", where=where)
            q = int(source)
            if delta[q, i] >= 0:
                raise FormatError(f"state {q} has two transitions on {part!r}", where=where)
            delta[q, i] = int(target)
    missing = np.argwhere(delta < 0)
    if missing.size:
        q, i = missing[0].tolist()
        raise FormatError(f"state {q} has no transition on {alphabet.display(i)!r}")
    accepting = [q for q in range(n) if (shapes.get(str(q)) or default_shape) == "doublecircle"]
    return DFA(alphabet=alphabet, delta=delta, initial=int(initial[0]), accepting=accepting)


def dfa_to_networkx(dfa: DFA) -> Any:
    """A ``networkx.MultiDiGraph`` of the DFA.

    Nodes are states with boolean attributes ``initial`` and ``accepting``;
    there is one edge per (state, symbol), keyed by the symbol index, with
    attributes ``symbol`` (the symbol) and ``label`` (its display name). The
    graph attribute ``alphabet`` holds the alphabet.

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> g = DFA.symbols(Alphabet.events("ab"), [True, False]).to_networkx()
    >>> g.number_of_nodes(), g.number_of_edges(), g.nodes[1]["accepting"]
    (3, 6, True)
    """
    import networkx as nx

    graph = nx.MultiDiGraph(alphabet=dfa.alphabet)
    for q in range(dfa.n_states):
        graph.add_node(q, initial=q == dfa.initial, accepting=bool(dfa.accepting[q]))
    for q, row in enumerate(dfa.delta.tolist()):
        for i, target in enumerate(row):
            graph.add_edge(q, target, key=i, symbol=dfa.alphabet[i], label=dfa.alphabet.display(i))
    return graph
