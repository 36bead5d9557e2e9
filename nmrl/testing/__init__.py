"""Hypothesis strategies for nmrl's objects, for testing nmrl and your own learners.

The strategies follow hypothesis's API style: the "what" argument is
positional, everything else keyword-only; sizes are ``min_size`` / ``max_size``
(``min_states`` / ``max_states`` for automata); bad arguments raise
:class:`hypothesis.errors.InvalidArgument`.

Examples
--------
>>> from hypothesis import given
>>> from nmrl.testing import alphabets, dfas
>>> @given(dfas(max_states=5))
... def test_minimise_is_idempotent(dfa):
...     assert dfa.minimize().minimize() == dfa.minimize()
>>> test_minimise_is_idempotent()
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import Any

import numpy as np
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

from nmrl.automata import DFA, Alphabet, RewardMachine, Symbol
from nmrl.spec import ast
from nmrl.spec.parser import KEYWORDS

__all__ = [
    "alphabets",
    "bodies",
    "dfas",
    "from_spec_grammar",
    "ltlf_formulas",
    "names",
    "ppltl_formulas",
    "propositional_formulas",
    "regexes",
    "reward_machines",
    "spec_texts",
    "words",
]


def _check_size(min_value: int, max_value: int | None, what: str, lowest: int = 0) -> None:
    if not isinstance(min_value, int) or min_value < lowest:
        raise InvalidArgument(f"min_{what}={min_value!r} must be an integer >= {lowest}")
    if max_value is not None:
        if not isinstance(max_value, int):
            raise InvalidArgument(f"max_{what}={max_value!r} must be an integer")
        if max_value < min_value:
            raise InvalidArgument(f"min_{what}={min_value} is larger than max_{what}={max_value}")


def names() -> st.SearchStrategy[str]:
    """Identifiers of the spec language (never a keyword).

    Examples
    --------
    >>> from hypothesis import find
    >>> from nmrl.spec import KEYWORDS
    >>> find(names(), lambda name: len(name) > 1) not in KEYWORDS
    True
    """
    return st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_]{0,6}\Z").filter(lambda s: s not in KEYWORDS)


def alphabets(
    *,
    kinds: Sequence[str] = ("events", "propositions"),
    min_size: int = 1,
    max_size: int = 4,
) -> st.SearchStrategy[Alphabet]:
    """Alphabets of events or propositions.

    Parameters
    ----------
    kinds : sequence of {"events", "propositions"}
        Which kinds to draw.
    min_size, max_size : int
        Bounds on the number of declared names (events or propositions). A
        propositions alphabet has ``2**size`` symbols, so keep ``max_size``
        small for it.
    """
    _check_size(min_size, max_size, "size", lowest=1)
    kinds = tuple(kinds)
    if not kinds or any(k not in ("events", "propositions") for k in kinds):
        raise InvalidArgument(f"kinds={kinds!r} must name 'events' and/or 'propositions'")
    return st.builds(
        lambda kind, ns: Alphabet(kind=kind, names=ns),  # type: ignore[arg-type]
        st.sampled_from(kinds),
        st.lists(names(), min_size=min_size, max_size=max_size, unique=True),
    )


def words(
    alphabet: Alphabet, *, min_size: int = 0, max_size: int | None = 12
) -> st.SearchStrategy[tuple[Symbol, ...]]:
    """Words (tuples of symbols) over ``alphabet``."""
    if not isinstance(alphabet, Alphabet):
        raise InvalidArgument(f"alphabet={alphabet!r} must be an Alphabet")
    _check_size(min_size, max_size, "size")
    return st.lists(st.sampled_from(alphabet.symbols), min_size=min_size, max_size=max_size).map(
        tuple
    )


def _alphabet_strategy(
    alphabet: Alphabet | st.SearchStrategy[Alphabet] | None,
    default: st.SearchStrategy[Alphabet],
) -> st.SearchStrategy[Alphabet]:
    """Where a strategy draws its alphabet: the one given, the strategy given, or ``default``."""
    if alphabet is None:
        return default
    if isinstance(alphabet, Alphabet):
        return st.just(alphabet)
    if isinstance(alphabet, st.SearchStrategy):
        return alphabet
    raise InvalidArgument(f"alphabet={alphabet!r} must be an Alphabet or a strategy")


def dfas(
    alphabet: Alphabet | st.SearchStrategy[Alphabet] | None = None,
    *,
    min_states: int = 1,
    max_states: int = 8,
    minimal: bool = False,
) -> st.SearchStrategy[DFA]:
    """Complete DFAs with random tables.

    Parameters
    ----------
    alphabet : Alphabet or strategy of alphabets, optional
        The alphabet, or where to draw it from (default: small event alphabets).
    min_states, max_states : int
        Bounds on the number of states of the drawn table.
    minimal : bool
        Return the minimised DFA (which may have fewer states than drawn).
    """
    _check_size(min_states, max_states, "states", lowest=1)
    alphabet_strategy = _alphabet_strategy(alphabet, alphabets(kinds=("events",), max_size=3))

    @st.composite
    def draw_dfa(draw: Any) -> DFA:
        ab = draw(alphabet_strategy)
        n = draw(st.integers(min_states, max_states))
        cells = draw(st.lists(st.integers(0, n - 1), min_size=n * len(ab), max_size=n * len(ab)))
        accepting = draw(st.lists(st.booleans(), min_size=n, max_size=n))
        initial = draw(st.integers(0, n - 1))
        dfa = DFA(
            alphabet=ab,
            delta=np.array(cells, dtype=np.int64).reshape(n, len(ab)),
            initial=initial,
            accepting=np.array(accepting, dtype=bool),
        )
        return dfa.minimize() if minimal else dfa

    return draw_dfa()


def reward_machines(
    alphabet: Alphabet | st.SearchStrategy[Alphabet] | None = None,
    *,
    min_states: int = 1,
    max_states: int = 5,
    max_types: int = 2,
    values: Sequence[float] = (-1.0, 0.5, 1.0, 2.0),
    terminal: bool = True,
) -> st.SearchStrategy[RewardMachine]:
    """Reward machines with random tables, reward types and terminal states.

    Parameters
    ----------
    alphabet : Alphabet or strategy of alphabets, optional
        The alphabet, or where to draw it from (default: two or three events).
    min_states, max_states : int
        Bounds on the number of states of the drawn table.
    max_types : int
        At most this many reward types (0 to 30; a transition fires any subset).
    values : sequence of float
        What a reward type may be worth.
    terminal : bool
        Whether states may be terminal.

    Examples
    --------
    >>> from hypothesis import given
    >>> @given(reward_machines())
    ... def test_minimise_is_idempotent(machine):
    ...     assert machine.minimize().minimize() == machine.minimize()
    >>> test_minimise_is_idempotent()
    """
    _check_size(min_states, max_states, "states", lowest=1)
    if not isinstance(max_types, int) or not 0 <= max_types <= 30:
        raise InvalidArgument(f"max_types={max_types!r} must be an integer in 0..30")
    worth = [float(v) for v in values]
    if max_types and not worth:
        raise InvalidArgument("values must not be empty")
    alphabet_strategy = _alphabet_strategy(
        alphabet, st.sampled_from([Alphabet.events("ab"), Alphabet.events("abc")])
    )

    @st.composite
    def draw_machine(draw: Any) -> RewardMachine:
        ab = draw(alphabet_strategy)
        n, k = draw(st.integers(min_states, max_states)), len(ab)
        types = draw(st.integers(0, max_types))
        cells = draw(st.lists(st.integers(0, n - 1), min_size=n * k, max_size=n * k))
        fired = draw(st.lists(st.integers(0, (1 << types) - 1), min_size=n * k, max_size=n * k))
        ends = draw(st.lists(st.booleans(), min_size=n, max_size=n)) if terminal else [False] * n
        return RewardMachine(
            alphabet=ab,
            delta=np.array(cells, dtype=np.int64).reshape(n, k),
            fired=np.array(fired, dtype=np.int64).reshape(n, k),
            values=draw(st.lists(st.sampled_from(worth), min_size=types, max_size=types)),
            terminal=np.array(ends, dtype=bool),
            initial=draw(st.integers(0, n - 1)),
        )

    return draw_machine()


def _atom_strategy(atoms: Sequence[str]) -> st.SearchStrategy[ast.Node]:
    atoms = tuple(atoms)
    if not atoms or not all(isinstance(a, str) and a for a in atoms):
        raise InvalidArgument(f"atoms={atoms!r} must be a non-empty sequence of names")
    return st.sampled_from(atoms).map(ast.Atom)


def _binary(kinds: Sequence[type[ast.Node]], inner: st.SearchStrategy[ast.Node]) -> Any:
    return st.builds(
        lambda kind, left, right: kind(left, right), st.sampled_from(kinds), inner, inner
    )


def _unary(kinds: Sequence[type[ast.Node]], inner: st.SearchStrategy[ast.Node]) -> Any:
    return st.builds(lambda kind, arg: kind(arg), st.sampled_from(kinds), inner)


_CONNECTIVES = (ast.And, ast.Or, ast.Implies, ast.Equiv)


def propositional_formulas(
    atoms: Sequence[str], *, max_leaves: int = 6
) -> st.SearchStrategy[ast.Node]:
    """Propositional formulas over ``atoms`` (for ``[φ]`` regex steps)."""
    _check_size(1, max_leaves, "leaves", lowest=1)
    base = _atom_strategy(atoms) | st.builds(ast.Truth, st.booleans())
    return st.recursive(
        base,
        lambda inner: _unary([ast.Not], inner) | _binary([ast.And, ast.Or], inner),
        max_leaves=max_leaves,
    )


def regexes(atoms: Sequence[str], *, max_leaves: int = 8) -> st.SearchStrategy[ast.Node]:
    """Extended regular expressions over ``atoms`` (small repetition bounds)."""
    _check_size(1, max_leaves, "leaves", lowest=1)
    step = st.one_of(
        _atom_strategy(atoms).map(ast.Step),
        st.just(ast.Step(ast.Truth(True))),
        propositional_formulas(atoms, max_leaves=3).map(ast.Step),
    )
    base = step | st.sampled_from([ast.Epsilon(), ast.Empty()])

    def extend(inner: st.SearchStrategy[ast.Node]) -> Any:
        bounds = st.tuples(st.integers(0, 2), st.one_of(st.none(), st.integers(0, 2))).map(
            lambda b: (b[0], None if b[1] is None else b[0] + b[1])
        )
        return st.one_of(
            _binary([ast.Concat, ast.Union_, ast.Intersection], inner),
            st.builds(ast.Complement, inner),
            st.builds(lambda r, b: ast.Repeat(r, b[0], b[1]), inner, bounds),
        )

    return st.recursive(base, extend, max_leaves=max_leaves)


def ltlf_formulas(atoms: Sequence[str], *, max_leaves: int = 8) -> st.SearchStrategy[ast.Node]:
    """LTLf formulas over ``atoms``."""
    _check_size(1, max_leaves, "leaves", lowest=1)
    base = _atom_strategy(atoms) | st.builds(ast.Truth, st.booleans()) | st.just(ast.Last())
    unary = [ast.Not, ast.Next, ast.WeakNext, ast.Eventually, ast.Always]
    binary = [*_CONNECTIVES, ast.Until, ast.Release, ast.WeakUntil]
    return st.recursive(
        base, lambda inner: _unary(unary, inner) | _binary(binary, inner), max_leaves=max_leaves
    )


def ppltl_formulas(atoms: Sequence[str], *, max_leaves: int = 8) -> st.SearchStrategy[ast.Node]:
    """Pure-past LTL formulas over ``atoms``."""
    _check_size(1, max_leaves, "leaves", lowest=1)
    base = _atom_strategy(atoms) | st.builds(ast.Truth, st.booleans()) | st.just(ast.First())
    unary = [ast.Not, ast.Yesterday, ast.WeakYesterday, ast.Once, ast.Historically]
    binary = [*_CONNECTIVES, ast.Since]
    return st.recursive(
        base, lambda inner: _unary(unary, inner) | _binary(binary, inner), max_leaves=max_leaves
    )


def bodies(
    language: ast.Language, atoms: Sequence[str], *, max_leaves: int = 8
) -> st.SearchStrategy[ast.Node]:
    """Bodies of ``language``: :func:`regexes`, :func:`ltlf_formulas` or :func:`ppltl_formulas`."""
    if language == "regex":
        return regexes(atoms, max_leaves=max_leaves)
    if language == "ltlf":
        return ltlf_formulas(atoms, max_leaves=max_leaves)
    if language == "ppltl":
        return ppltl_formulas(atoms, max_leaves=max_leaves)
    raise InvalidArgument(f"language={language!r} must be one of {ast.LANGUAGES}")


def spec_texts(
    alphabet: Alphabet | None = None,
    *,
    languages: Sequence[ast.Language] = ast.LANGUAGES,
    min_rewards: int = 1,
    max_rewards: int = 3,
    max_leaves: int = 6,
) -> st.SearchStrategy[str]:
    """Valid spec texts: an alphabet declaration and rewards with drawn bodies.

    Parameters
    ----------
    alphabet : Alphabet, optional
        The alphabet to declare (default: drawn, small).
    languages : sequence of str
        The body languages to draw from.
    min_rewards, max_rewards : int
        Bounds on the number of reward declarations.
    max_leaves : int
        Bound on the size of each body.
    """
    _check_size(min_rewards, max_rewards, "rewards", lowest=1)
    languages = tuple(languages)
    if not languages or any(lang not in ast.LANGUAGES for lang in languages):
        raise InvalidArgument(f"languages={languages!r} must be drawn from {ast.LANGUAGES}")
    alphabet_strategy = st.just(alphabet) if alphabet is not None else alphabets(max_size=3)

    @st.composite
    def draw_text(draw: Any) -> str:
        ab = draw(alphabet_strategy)
        count = draw(st.integers(min_rewards, max_rewards))
        reward_names = draw(st.lists(names(), min_size=count, max_size=count, unique=True))
        lines = [f"alphabet {ab.kind} {{ {' '.join(ab.names)} }}"]
        for name in reward_names:
            language = draw(st.sampled_from(languages))
            body = draw(bodies(language, ab.names, max_leaves=max_leaves))
            value = draw(st.floats(-100, 100, allow_nan=False, width=32))
            lines.append(
                f"reward {name} = {value!r} {language} {{ {ast.to_text(body, language)} }}"
            )
        return "\n".join(lines) + "\n"

    return draw_text()


@cache
def _spec_grammar() -> Any:
    from nmrl.spec.parser import _parser

    return _parser("spec")


def from_spec_grammar() -> st.SearchStrategy[str]:
    """Texts generated from the spec grammar itself (``hypothesis.extra.lark``).

    Most are not meaningful specs (undeclared atoms, keywords run together):
    use them to test that parsing fails only with nmrl's own errors.
    """
    from hypothesis.extra.lark import from_lark

    return from_lark(_spec_grammar(), start="start")
