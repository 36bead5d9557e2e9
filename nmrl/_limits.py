"""The limit on the states of the automata that constructions build.

A subset construction can build exponentially many states: the minimal DFA
of ``F (a & X^30 b)`` has about 2^30. Every construction of
:mod:`nmrl.automata` (products, subset constructions, the compilers' own)
stops with :class:`~nmrl.errors.StateLimitError` as soon as the automaton it
builds passes the limit, before minimisation, rather than run the machine
out of memory. The limit holds for the current thread or task (a
:class:`contextvars.ContextVar`); :func:`state_limit` sets it for a block.

Examples
--------
>>> from nmrl.automata import Alphabet, DFA, max_states, state_limit, star
>>> max_states() == DEFAULT_MAX_STATES
True
>>> ab = Alphabet.events(["a", "b"])
>>> ends_ab = DFA(alphabet=ab, delta=[[1, 0], [1, 2], [1, 0]], accepting=[2])
>>> with state_limit(2):
...     star(ends_ab)
Traceback (most recent call last):
    ...
nmrl.errors.StateLimitError: an automaton under construction passed the limit of 2 states
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from nmrl.errors import AutomatonError

__all__ = ["DEFAULT_MAX_STATES", "max_states", "state_limit"]

#: The limit unless :func:`state_limit` sets another: 2^22 = 4,194,304 states.
DEFAULT_MAX_STATES = 1 << 22

_MAX_STATES: ContextVar[int] = ContextVar("nmrl_max_states", default=DEFAULT_MAX_STATES)


def max_states() -> int:
    """The most states an automaton under construction may have here.

    Examples
    --------
    >>> with state_limit(1000):
    ...     max_states()
    1000
    """
    return _MAX_STATES.get()


@contextmanager
def state_limit(limit: int | None) -> Iterator[int]:
    """Set the state limit for the ``with`` block; ``None`` keeps the current one.

    Parameters
    ----------
    limit : int or None
        The most states an automaton under construction may have, at least 1.

    Yields
    ------
    int
        The limit in force in the block.

    Raises
    ------
    AutomatonError
        If ``limit`` is not a positive integer.

    Examples
    --------
    >>> with state_limit(10**7) as limit:
    ...     limit == max_states()
    True
    """
    if limit is None:
        yield _MAX_STATES.get()
        return
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise AutomatonError(f"the state limit must be a positive integer, not {limit!r}")
    token = _MAX_STATES.set(limit)
    try:
        yield limit
    finally:
        _MAX_STATES.reset(token)
