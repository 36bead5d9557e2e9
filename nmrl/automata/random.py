"""Random DFAs, seeded."""

from __future__ import annotations

import numpy as np

from nmrl.automata.alphabet import Alphabet
from nmrl.automata.dfa import DFA

__all__ = ["Seed", "random_dfa"]

#: What every stochastic function of nmrl accepts as its seed.
Seed = int | np.random.Generator | None


def random_dfa(
    alphabet: Alphabet,
    n_states: int,
    *,
    seed: Seed = None,
    accepting_probability: float = 0.5,
    minimal: bool = False,
) -> DFA:
    """A DFA with uniformly random transitions and accepting states.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols.
    n_states : int
        The number of states (at least 1).
    seed : int, numpy.random.Generator or None
        The source of randomness; the same seed gives the same DFA.
    accepting_probability : float
        The probability that a state accepts.
    minimal : bool
        If true, return the minimised DFA (which may have fewer states).

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> random_dfa(ab, 5, seed=1) == random_dfa(ab, 5, seed=1)
    True
    >>> random_dfa(ab, 5, seed=1).n_states
    5
    """
    if n_states < 1:
        raise ValueError(f"n_states must be at least 1, not {n_states}")
    if not 0.0 <= accepting_probability <= 1.0:
        raise ValueError(f"accepting_probability must be in [0, 1], not {accepting_probability}")
    rng = np.random.default_rng(seed)
    delta = rng.integers(0, n_states, size=(n_states, len(alphabet)))
    accepting = rng.random(n_states) < accepting_probability
    dfa = DFA(alphabet=alphabet, delta=delta, initial=0, accepting=accepting)
    return dfa.minimize() if minimal else dfa
