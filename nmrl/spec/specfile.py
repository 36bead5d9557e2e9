"""Spec files: one alphabet and several named rewards, each compiled to a DFA."""

from __future__ import annotations

import gc
import json
import warnings
from collections.abc import Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from nmrl._files import InputError, read_input
from nmrl._resources import data_dir
from nmrl.automata import DFA, Alphabet, Symbol
from nmrl.errors import (
    AlphabetError,
    NmrlTypeError,
    SpecError,
    SpecFileError,
    SpecSemanticError,
    SpecWarning,
)
from nmrl.spec import ast
from nmrl.spec.compile import Compilers, compile_body
from nmrl.spec.parser import parse_spec_tree
from nmrl.spec.semantics import in_language

__all__ = ["Reward", "Spec", "builtin_specs", "load_spec", "parse_spec", "resolve_spec"]


@dataclass(frozen=True)
class Reward:
    """One reward of a spec: paid ``value`` at step t iff σ1…σt is in ``dfa``'s language.

    Attributes
    ----------
    name : str
        The reward's name, unique in its spec.
    value : float
        The amount paid.
    language : {"regex", "ltlf", "ppltl"}
        The language the body is written in.
    body : nmrl.spec.ast.Node
        The parsed body.
    dfa : DFA
        The minimal canonical DFA; it never accepts the empty word.
    """

    name: str
    value: float
    language: ast.Language
    body: ast.Node = field(repr=False)
    dfa: DFA = field(repr=False)

    def paid(self, trace: Sequence[Symbol | Iterable[str]]) -> bool:
        """Whether the reward is paid at the last step of ``trace``."""
        return len(trace) > 0 and self.dfa.accepts(trace)

    def paid_steps(self, trace: Sequence[Symbol | Iterable[str]]) -> list[int]:
        """The steps t ≥ 1 of ``trace`` at which the reward is paid (by the DFA)."""
        states = self.dfa.trace(trace)
        return [t for t in range(1, len(states)) if self.dfa.accepting[states[t]]]

    def holds_by_definition(self, trace: Sequence[Symbol | Iterable[str]]) -> bool:
        """Whether the reward is paid at the last step, decided from the semantics alone."""
        alphabet = self.dfa.alphabet
        word = [alphabet.propositions_of(alphabet.index(s)) for s in trace]
        return len(word) > 0 and in_language(self.body, self.language, word)


@dataclass(frozen=True)
class Spec:
    """A parsed and compiled spec file.

    Attributes
    ----------
    alphabet : Alphabet
        The declared alphabet.
    rewards : Mapping[str, Reward]
        The rewards, in declaration order.
    source : str
        The spec text.
    filename : str
        Where the text came from (``"<string>"`` if parsed from a string).

    Examples
    --------
    >>> spec = parse_spec('''
    ... alphabet events { a1 a2 a3 a4 }
    ... reward four_then_three = 1.0 regex { any* a1{4} a3 }
    ... ''')
    >>> spec.rewards["four_then_three"].dfa.accepts(("a1", "a1", "a1", "a1", "a3"))
    True
    >>> spec.paid(("a1", "a1", "a1", "a1", "a3", "a2"))
    [(5, 'four_then_three', 1.0)]
    """

    alphabet: Alphabet
    rewards: Mapping[str, Reward]
    source: str = field(repr=False)
    filename: str = "<string>"

    def paid(self, trace: Sequence[Symbol | Iterable[str]]) -> list[tuple[int, str, float]]:
        """Every (step, reward name, value) paid along ``trace``, by step then declaration."""
        out: list[tuple[int, str, float]] = []
        per_reward = {name: set(r.paid_steps(trace)) for name, r in self.rewards.items()}
        for t in range(1, len(trace) + 1):
            for name, reward in self.rewards.items():
                if t in per_reward[name]:
                    out.append((t, name, reward.value))
        return out

    def to_json(self) -> dict[str, Any]:
        """The JSON form: the alphabet and each reward with its DFA."""
        rewards = []
        for reward in self.rewards.values():
            dfa = reward.dfa.to_json()
            del dfa["alphabet"]
            rewards.append(
                {
                    "name": reward.name,
                    "value": reward.value,
                    "language": reward.language,
                    "dfa": dfa,
                }
            )
        return {"alphabet": self.alphabet.to_json(), "rewards": rewards}

    def preimage(self, alphabet: Alphabet, image: Sequence[int]) -> Spec:
        """The same rewards read through a letter-to-letter map from a finer alphabet.

        Symbol ``i`` of ``alphabet`` stands for symbol ``image[i]`` of this
        spec's (see :meth:`nmrl.automata.DFA.preimage`): the rewards are paid
        on a word iff they are on its image. Source and file stay this
        spec's.

        Examples
        --------
        >>> spec = parse_spec("alphabet events { a b } reward r = 1 regex { a b }")
        >>> fine = spec.preimage(Alphabet.events(["a1", "a2", "b1"]), [0, 0, 1])
        >>> fine.paid(("a2", "b1")), fine.alphabet.names
        ([(2, 'r', 1.0)], ('a1', 'a2', 'b1'))
        """
        rewards = {
            name: replace(reward, dfa=reward.dfa.preimage(alphabet, image))
            for name, reward in self.rewards.items()
        }
        return replace(self, alphabet=alphabet, rewards=MappingProxyType(rewards))

    def to_json_text(self) -> str:
        """:meth:`to_json` as indented JSON text."""
        return json.dumps(self.to_json(), indent=2)


def parse_spec(
    text: str, *, filename: str = "<string>", max_states: int | None = None, syntax: str = "nmrl"
) -> Spec:
    """Parse, check and compile a spec text.

    Parameters
    ----------
    text : str
    filename : str, optional
        Where the text came from, for error messages.
    max_states : int, optional
        The state limit of every automaton built while compiling (by default
        the one in force, :func:`nmrl.automata.max_states`).
    syntax : {"nmrl", "spot"}
        The syntax of the LTLf bodies (:func:`nmrl.spec.parse_body`); regular
        expressions and PPLTL are always nmrl's.

    Raises
    ------
    SpecSyntaxError
        If the text does not follow the grammar.
    SpecSemanticError
        If it uses an undeclared atom, repeats a reward name, declares an empty
        alphabet or no reward, or gives a non-finite value.
    SpecLimitError
        If compiling a reward builds an automaton past the state limit.

    Warns
    -----
    SpecWarning
        For a reward whose language is empty: it can never be paid.
    """
    # The parse and the compilers make many small objects that all live on;
    # the cyclic garbage collector's passes over them made a file of many
    # rewards take quadratic time. They are paused for the call.
    with _collector_paused():
        return _parse_spec(text, filename, max_states, syntax)


@contextmanager
def _collector_paused() -> Iterator[None]:
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _parse_spec(text: str, filename: str, max_states: int | None, syntax: str) -> Spec:
    from nmrl.spec.nmr_machine import machine_keyword_at

    found = machine_keyword_at(text)
    if found is not None:
        raise SpecSemanticError(
            "this is a reward machine, not a spec of reward DFAs: read it with "
            "nmrl.spec.load_machine or parse_machine, or give it to an environment as its "
            "reward_spec",
            source=text,
            filename=filename,
            line=found[0],
            column=found[1],
        )
    parsed = parse_spec_tree(text, filename=filename, syntax=syntax)

    def error(message: str, pos: ast.Position) -> SpecSemanticError:
        return SpecSemanticError(
            message, source=text, filename=filename, line=pos.line, column=pos.column
        )

    if not parsed.alphabet_names:
        raise error("the alphabet declares no symbols", parsed.alphabet_pos)
    seen_names: dict[str, ast.Position] = {}
    for name, pos in zip(parsed.alphabet_names, parsed.name_positions, strict=True):
        if name in seen_names:
            first = seen_names[name]
            raise error(
                f"{name!r} is declared twice in the alphabet (first at line {first.line}, "
                f"column {first.column})",
                pos,
            )
        seen_names[name] = pos
    try:
        alphabet = Alphabet(kind=parsed.alphabet_kind, names=parsed.alphabet_names)  # type: ignore[arg-type]
    except AlphabetError as exc:
        raise error(str(exc), parsed.alphabet_pos) from None
    if not parsed.rewards:
        lines = text.splitlines() or [""]
        raise error("the spec declares no reward", ast.Position(len(lines), len(lines[-1]) + 1))
    rewards: dict[str, Reward] = {}
    positions: dict[str, ast.Position] = {}
    # Sub-expressions, and bodies, written the same way (positions aside) compile once.
    compilers = Compilers(alphabet)
    for declared in parsed.rewards:
        if declared.name in rewards:
            first = positions[declared.name]
            raise error(
                f"reward {declared.name!r} is declared twice (first at line {first.line})",
                declared.name_pos,
            )
        positions[declared.name] = declared.name_pos
        try:
            dfa = compile_body(
                declared.body,
                declared.language,
                alphabet,
                max_states=max_states,
                compilers=compilers,
            )
        except SpecError as exc:
            raise exc.located(text, filename) from None
        if not dfa.accepting.any():
            warnings.warn(
                SpecWarning(
                    f"reward {declared.name!r} can never be paid: its language is empty",
                    source=text,
                    filename=filename,
                    line=declared.body_pos.line,
                    column=declared.body_pos.column,
                ),
                stacklevel=2,
            )
        rewards[declared.name] = Reward(
            declared.name, declared.value, declared.language, declared.body, dfa
        )
    return Spec(alphabet, MappingProxyType(rewards), text, filename)


def builtin_specs(suffix: str = ".nmr") -> list[str]:
    """The names of the specs shipped with nmrl (``"bandit/reward1"``...).

    ``suffix=".txt"`` lists the shipped reward machines instead (the
    benchmarks' task files, ``"office/t1"``...).

    Examples
    --------
    >>> "bandit/reward1" in builtin_specs()
    True
    >>> builtin_specs(".txt")[:2]
    ['craft/t1', 'craft/t10']
    """
    root = data_dir("specs")
    return sorted(p.relative_to(root).with_suffix("").as_posix() for p in root.rglob(f"*{suffix}"))


def resolve_spec(name_or_path: str | Path, *, suffix: str = ".nmr") -> Path:
    """The file of a spec given by path, or by the name of a shipped spec.

    A path that exists is used as it is; otherwise ``bandit/reward1`` (with or
    without the ``suffix``, with or without a leading ``specs/``) names a
    shipped spec.

    Raises
    ------
    SpecFileError
        If neither exists.
    """
    if not isinstance(name_or_path, str | Path):
        raise NmrlTypeError(
            f"a spec is named by a str or a Path, not {type(name_or_path).__name__}"
        )
    if str(name_or_path) == "":
        raise SpecFileError("the spec's name is empty", filename="''")
    path = Path(name_or_path)
    if path.exists():
        return path
    name = path.as_posix().removeprefix("specs/")
    candidate = data_dir("specs") / name
    for option in (candidate, candidate.with_name(candidate.name + suffix)):
        if option.is_file():
            return option
    raise SpecFileError(
        f"no such spec file or shipped spec (shipped: {', '.join(builtin_specs(suffix))})",
        filename=str(name_or_path),
    )


def load_spec(
    name_or_path: str | Path, *, max_states: int | None = None, syntax: str = "nmrl"
) -> Spec:
    """Read, parse, check and compile a spec file (a path or a shipped spec's name).

    Parameters
    ----------
    name_or_path : str or Path
    max_states, syntax : optional
        As for :func:`parse_spec`.

    Raises
    ------
    SpecFileError
        If the file is missing, unreadable, or not UTF-8.
    SpecSyntaxError, SpecSemanticError, SpecLimitError
        As for :func:`parse_spec`.

    Examples
    --------
    >>> spec = load_spec("bandit/reward1")
    >>> spec.rewards["four_then_three"].dfa.n_states
    6
    """
    filename = str(name_or_path)
    text = read_located(resolve_spec(name_or_path), what="spec file", filename=filename)
    return parse_spec(text, filename=filename, max_states=max_states, syntax=syntax)


def read_located(path: str | Path, *, what: str, filename: str) -> str:
    """The text of a user's file, or a :class:`SpecFileError` naming ``filename``
    (and the line and column of a byte that is not UTF-8).

    Raises
    ------
    SpecFileError
        If the file is missing, unreadable, too large or not UTF-8.
    """
    try:
        return read_input(path, what=what)
    except InputError as exc:
        raise SpecFileError(
            exc.message, source=exc.text, filename=filename, line=exc.line, column=exc.column
        ) from None
