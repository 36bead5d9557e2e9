"""Reward machines as the reward-machine benchmarks write them (their ``t*.txt`` task files).

The format::

    0 # initial state
    [2] # terminal states
    (0,0,'!f&!n',ConstantRewardFunction(0))
    (0,1,'f&!n',ConstantRewardFunction(0))
    (1,1,'!g&!n',ConstantRewardFunction(0))
    (1,2,'g&!n',ConstantRewardFunction(1))

The initial state, the list of terminal states, then one edge per line: from,
to, a propositional formula over the world's propositions (``!``, ``&``,
``|``, ``True``, ``False``, parentheses) and the constant reward paid on the
edge. A symbol that no edge of a state matches leads to a terminal state and
pays 0. ``#`` starts a comment. The file is read with a lark grammar
(``grammars/reward_machine.lark``); errors give the file, line and column.

Over an *events* alphabet a formula's names are events, and an event holds
exactly when it is the step's event; the event named by ``nothing`` (the
step on which no proposition holds, such as Office's empty cell) cannot be
named in a formula, and holds where every name is false.

Examples
--------
>>> from nmrl.automata import Alphabet
>>> office = Alphabet.events(["a", "e", "f", "g", "n", "nothing"])
>>> text = '''0 # initial state
... [2] # terminal state
... (0,0,'!f&!n',ConstantRewardFunction(0))
... (0,1,'f&!n',ConstantRewardFunction(0))
... (1,1,'!g&!n',ConstantRewardFunction(0))
... (1,2,'g&!n',ConstantRewardFunction(1))'''
>>> rm = parse_machine(text, alphabet=office, nothing="nothing")
>>> rm.rewards(["nothing", "f", "a", "g", "a"]), rm.rewards(["f", "n", "g"])
((0.0, 0.0, 0.0, 1.0), (0.0, 0.0))
>>> print(machine_text(rm.minimize(), nothing="nothing"), end="")
0 # initial state
[2] # terminal states
(0,0,'!f&!n',ConstantRewardFunction(0))
(0,1,'f',ConstantRewardFunction(0))
(1,1,'!g&!n',ConstantRewardFunction(0))
(1,2,'g',ConstantRewardFunction(1))
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import lark
import numpy as np
import numpy.typing as npt

from nmrl._resources import lalr_parser
from nmrl.automata.alphabet import MAX_PROPOSITIONS, Alphabet
from nmrl.automata.machine import RewardMachine, value_name
from nmrl.errors import AlphabetError, SpecFileError, SpecSemanticError
from nmrl.spec._edges import guard_text, place_edge
from nmrl.spec.nmr_machine import is_nmr_machine_text, parse_nmr_machine
from nmrl.spec.parser import syntax_error
from nmrl.spec.specfile import read_located, resolve_spec

__all__ = [
    "check_machine_syntax",
    "is_machine_text",
    "load_machine",
    "machine_path",
    "machine_text",
    "names_machine",
    "parse_machine",
    "read_over",
]

BoolArray = npt.NDArray[np.bool_]

_REWARD_FUNCTION = "ConstantRewardFunction"
_CONSTANTS = ("True", "False")


@cache
def _parser() -> lark.Lark:
    return lalr_parser("reward_machine", start="start")


def _atoms(node: Any) -> list[lark.Token]:
    """The name tokens of a formula, in order."""
    if isinstance(node, lark.Token):
        return [node] if node.type == "NAME" else []
    return [t for child in node.children for t in _atoms(child)]


class _Reader:
    def __init__(self, text: str, filename: str, alphabet: Alphabet, nothing: str | None) -> None:
        self.text = text
        self.filename = filename
        self.alphabet = alphabet
        self.nothing = nothing

    def error(self, message: str, token: lark.Token) -> SpecSemanticError:
        return SpecSemanticError(
            message,
            source=self.text,
            filename=self.filename,
            line=token.line,
            column=token.column,
        )

    def holds(self, node: Any) -> BoolArray:
        """The symbols on which a formula holds."""
        k = len(self.alphabet)
        if isinstance(node, lark.Token):  # a name
            if node.value == "True":
                return np.ones(k, dtype=bool)
            if node.value == "False":
                return np.zeros(k, dtype=bool)
            if node.value not in self.alphabet.names or node.value == self.nothing:
                names = [n for n in self.alphabet.names if n != self.nothing]
                raise self.error(
                    f"unknown proposition {node.value!r}; the alphabet has {' '.join(names)}", node
                )
            return self.alphabet.holds(node.value)
        kind = node.data
        parts = [c for c in node.children if not (isinstance(c, lark.Token) and c.type != "NAME")]
        if kind == "f_name":
            return self.holds(node.children[0])
        if kind == "f_group":
            return self.holds(parts[0])
        if kind == "f_not":
            return ~self.holds(parts[0])
        left, right = (self.holds(p) for p in parts)
        return left & right if kind == "f_and" else left | right


def _alphabet_of(tree: Any, text: str, filename: str) -> Alphabet:
    """The propositions a file's formulas name, sorted."""
    names: dict[str, lark.Token] = {}
    for edge in tree.children[2:]:
        for token in _atoms(edge.children[6]):
            if token.value not in _CONSTANTS:
                names.setdefault(token.value, token)
    if len(names) > MAX_PROPOSITIONS:
        token = list(names.values())[MAX_PROPOSITIONS]
        raise SpecSemanticError(
            f"the formulas name {len(names)} propositions; at most {MAX_PROPOSITIONS} are "
            f"supported (pass an events alphabet if at most one holds at a time)",
            source=text,
            filename=filename,
            line=token.line,
            column=token.column,
        )
    if not names:
        raise SpecSemanticError(
            "the formulas name no proposition: pass the alphabet the machine reads",
            source=text,
            filename=filename,
            line=1,
            column=1,
        )
    return Alphabet.propositions(sorted(names))


def _tree(text: str, filename: str) -> Any:
    parser = _parser()
    try:
        return parser.parse(text)
    except lark.exceptions.UnexpectedInput as exc:
        raise syntax_error(exc, parser, "reward_machine", text, filename) from None


def check_machine_syntax(text: str, *, filename: str = "<string>") -> None:
    """Check that ``text`` is in the task-file format, before the alphabet it reads is known.

    What its formulas mean (their names, edges that clash) is checked by
    :func:`parse_machine`, over the environment's labels.

    Raises
    ------
    SpecSyntaxError
        If it is not, with the file, line and column.

    Examples
    --------
    >>> check_machine_syntax("0 [] (0,0,'a',ConstantRewardFunction(1))")
    >>> check_machine_syntax("0 [] (0,0,'a',ConstantRewardFunction(1)")
    Traceback (most recent call last):
        ...
    nmrl.errors.SpecSyntaxError: <string>:1:40: error: unexpected end of text; expected ')'...
    """
    if is_nmr_machine_text(text):
        parse_nmr_machine(text, filename=filename)  # its own alphabet: checked in full
        return
    _tree(text, filename)


def parse_machine(
    text: str,
    *,
    alphabet: Alphabet | None = None,
    nothing: str | None = None,
    filename: str = "<string>",
) -> RewardMachine:
    """Read a reward machine from the text of a task file.

    Parameters
    ----------
    text : str
    alphabet : Alphabet, optional
        The symbols the machine reads (the environment's labels). By default
        the propositions that the formulas name, sorted.
    nothing : str, optional
        The event of an events ``alphabet`` on which no proposition holds.
    filename : str
        For error messages.

    Returns
    -------
    RewardMachine
        States numbered as in the file (sorted), with one more terminal
        state if some symbol has no edge; reward types by value
        (:meth:`RewardMachine.from_rewards`).

    Raises
    ------
    SpecSyntaxError
        If the text is not in the format.
    SpecSemanticError
        If a formula names an unknown proposition, the reward is not a
        constant, or two edges of one state match one symbol and disagree.

    Examples
    --------
    >>> rm = parse_machine("0 [] (0,0,'a|b',ConstantRewardFunction(1))")
    >>> rm.alphabet.names, rm.rewards([{"a"}, {"b"}, set(), {"a"}])
    (('a', 'b'), (1.0, 1.0, 0.0))
    >>> parse_machine("0 [] (0,0,'c',ConstantRewardFunction(1))", alphabet=rm.alphabet)
    Traceback (most recent call last):
        ...
    nmrl.errors.SpecSemanticError: <string>:1:12: error: unknown proposition 'c'; ...
    """
    if nothing is not None and (
        alphabet is None or alphabet.kind != "events" or nothing not in alphabet.names
    ):
        raise AlphabetError(f"nothing={nothing!r} must be an event of the events alphabet given")
    if is_nmr_machine_text(text):
        machine = parse_nmr_machine(text, filename=filename)
        return machine if alphabet is None else read_over(machine, alphabet, filename)
    tree = _tree(text, filename)
    if alphabet is None:
        alphabet = _alphabet_of(tree, text, filename)
    reader = _Reader(text, filename, alphabet, nothing)
    initial_token, terminals, *edges = tree.children
    terminal_tokens = [
        t for t in terminals.children if isinstance(t, lark.Token) and t.type == "INT"
    ]
    ids = {int(initial_token), *(int(t) for t in terminal_tokens)}
    parsed = []
    for edge in edges:
        _, source, _, target, _, _, formula, _, _, function, _, number, _, _ = edge.children
        if function.value != _REWARD_FUNCTION:
            raise reader.error(
                f"only {_REWARD_FUNCTION}(value) rewards are supported, not {function.value}",
                function,
            )
        value = float(number)
        if not np.isfinite(value):
            raise reader.error(f"the reward {number.value} is not a finite number", number)
        ids.update((int(source), int(target)))
        parsed.append((source, int(target), reader.holds(formula), value))
    number_of = {state: i for i, state in enumerate(sorted(ids))}
    n, k = len(number_of), len(alphabet)
    terminal = np.zeros(n + 1, dtype=bool)
    terminal[[number_of[int(t)] for t in terminal_tokens]] = True
    terminal[n] = True  # where unmatched symbols lead
    delta = np.full((n + 1, k), n, dtype=np.int64)
    rewards = np.zeros((n + 1, k))
    owner = np.full((n + 1, k), -1, dtype=np.int64)
    for index, (source, target, mask, value) in enumerate(parsed):
        u, v = number_of[int(source)], number_of[target]
        clash = place_edge(delta, rewards, owner, u, v, mask, value, index)
        if clash is not None:
            other, symbol = parsed[clash[0]][0], alphabet.display(clash[1])
            raise reader.error(
                f"this edge and the one on line {other.line} both leave state {source.value} "
                f"on {symbol}, to different states or with different rewards",
                source,
            )
    if not (delta[:n] == n).any():
        delta, rewards, terminal = delta[:n], rewards[:n], terminal[:n]
    return RewardMachine.from_rewards(
        alphabet,
        delta=delta,
        rewards=rewards,
        terminal=terminal,
        initial=number_of[int(initial_token)],
    )


def read_over(machine: RewardMachine, alphabet: Alphabet, filename: str) -> RewardMachine:
    """``machine`` read over ``alphabet``, which must have the same names (in any order).

    Raises
    ------
    AlphabetError
        If the names differ.

    Examples
    --------
    >>> text = "alphabet events { a b } reward r = 1 machine { initial 0  0 -> 0 : a / r }"
    >>> rm = parse_machine(text)
    >>> over = read_over(rm, Alphabet.events("ba"), "<string>")
    >>> over.alphabet.names, over.rewards("aab")
    (('b', 'a'), (1.0, 1.0, 0.0))
    """
    if alphabet == machine.alphabet:
        return machine
    own = machine.alphabet
    if alphabet.kind != own.kind or set(alphabet.names) != set(own.names):
        raise AlphabetError(
            f"the reward machine {filename} is over {own.describe()}, but the "
            f"environment's labels are {alphabet.describe()}"
        )
    image = [own.index(alphabet.propositions_of(i)) for i in range(len(alphabet))]
    return machine.preimage(alphabet, image)


def is_machine_text(text: str) -> bool:
    """Whether ``text`` is a reward machine's text, not a spec's or a name.

    A task file starts with its initial state, a number, and holds its list
    of terminal states and its edges; a spec file starts with ``alphabet``
    (comments aside, in both), and so does a machine in nmrl's syntax, whose
    rewards are followed by ``machine {`` (:mod:`nmrl.spec.nmr_machine`).

    Examples
    --------
    >>> from nmrl._resources import data_dir
    >>> is_machine_text((data_dir("specs") / "office" / "t1.txt").read_text())
    True
    >>> is_machine_text("office/t1"), is_machine_text("alphabet events { a }")
    (False, False)
    >>> is_machine_text("alphabet events { a } machine { initial 0 }")
    True
    """
    if is_nmr_machine_text(text):
        return True
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            return line[0].isdigit() and "[" in text and "(" in text
    return False


def machine_path(name: str | Path) -> Path | None:
    """The reward machine file ``name`` gives, or None if it names none.

    A machine file is a task file (a path ending in ``.txt``, or a shipped
    one's name such as ``"office/t1"``) or a ``.nmr`` file whose text is a
    machine in nmrl's syntax.

    Raises
    ------
    SpecFileError
        If ``name`` ends in ``.txt`` and no such file exists.

    Examples
    --------
    >>> machine_path("office/t1").name, machine_path("bandit/reward1")
    ('t1.txt', None)
    """
    path = Path(name)
    if path.suffix == ".txt" or not path.exists():
        try:
            return resolve_spec(path, suffix=".txt")
        except SpecFileError:
            if path.suffix == ".txt":
                raise
    try:
        found = resolve_spec(path, suffix=".nmr")
        if not found.is_file():  # a folder, a pipe, a device: not read here
            return None
        with found.open("rb") as file:  # the head says it: alphabet, rewards, machine
            head = file.read(1 << 16).decode("utf-8", errors="replace")
    except (SpecFileError, OSError):
        return None
    return found if is_nmr_machine_text(head) else None


def names_machine(name: str | Path) -> bool:
    """Whether ``name`` names a reward machine's file (:func:`machine_path`), not a spec.

    Examples
    --------
    >>> names_machine("office/t1"), names_machine("my/t1.txt"), names_machine("bandit/reward1")
    (True, True, False)
    """
    if Path(name).suffix == ".txt":
        return True
    return machine_path(name) is not None


def load_machine(
    path: str | Path, *, alphabet: Alphabet | None = None, nothing: str | None = None
) -> RewardMachine:
    """Read a reward machine from its file (:func:`machine_path`): a path, or a shipped one's name.

    The shipped machines are the benchmarks' tasks: ``office/t1`` to
    ``office/t4``, ``craft/t1`` to ``craft/t10``, ``water/t1`` to
    ``water/t10``. See :func:`parse_machine` for the options.

    Raises
    ------
    SpecFileError
        If the file is missing, unreadable or not UTF-8.
    SpecSyntaxError, SpecSemanticError
        As for :func:`parse_machine`.

    Examples
    --------
    >>> load_machine("water/t1").alphabet.names
    ('a', 'b')
    """
    filename = str(path)
    found = machine_path(path) or resolve_spec(path, suffix=".txt")
    text = read_located(found, what="reward machine file", filename=filename)
    return parse_machine(text, alphabet=alphabet, nothing=nothing, filename=filename)


def machine_text(machine: RewardMachine, *, nothing: str | None = None) -> str:
    """The task-file text of a machine, which :func:`parse_machine` reads back.

    Each state's symbols are grouped by the edge they take (target and
    reward), one line per group, in the order of their first symbol; edges
    into a terminal state that pay nothing are left out, as the format
    allows. Over a propositions alphabet a formula is a disjunction of
    conjunctions of literals; over an events alphabet, a disjunction of
    events or a conjunction of negated ones, whichever is shorter (never
    naming ``nothing``).

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> pq = Alphabet.propositions(["p", "q"])
    >>> rm = RewardMachine.from_rewards(pq, delta=[[0, 0, 0, 0]], rewards=[[0, 2, 2, 0]])
    >>> print(machine_text(rm), end="")
    0 # initial state
    [] # terminal states
    (0,0,'!p&!q|p&q',ConstantRewardFunction(0))
    (0,0,'p&!q|!p&q',ConstantRewardFunction(2))
    """
    if nothing is not None and (
        machine.alphabet.kind != "events" or nothing not in machine.alphabet.names
    ):
        raise AlphabetError(f"nothing={nothing!r} must be an event of the machine's alphabet")
    paid = machine.paid
    lines = [
        f"{machine.initial} # initial state",
        f"[{', '.join(str(int(u)) for u in np.flatnonzero(machine.terminal))}] # terminal states",
    ]
    for u in range(machine.n_states):
        if machine.terminal[u]:
            continue
        groups: dict[tuple[int, float], list[int]] = {}
        for i in range(len(machine.alphabet)):
            groups.setdefault((int(machine.delta[u, i]), float(paid[u, i])), []).append(i)
        for (v, value), symbols in groups.items():
            if machine.terminal[v] and value == 0:
                continue
            mask = np.zeros(len(machine.alphabet), dtype=bool)
            mask[symbols] = True
            formula = guard_text(machine.alphabet, mask, nothing=nothing, true="True", spaced=False)
            lines.append(f"({u},{v},'{formula}',{_REWARD_FUNCTION}({value_name(value)}))")
    return "\n".join(lines) + "\n"
