"""One numbering of discrete observations, and of their products with automaton states.

A discrete observation (``Discrete``, ``MultiDiscrete``, or a ``Tuple`` of
them) is numbered in mixed radix, the first component most significant; the
product of observation ``s`` with joint automaton state ``q`` of ``n_q``
states is ``s * n_q + q``. The agents' tables, the product observation, the
solver's product MDP and a greedy policy's actions all number states so.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces

from nmrl.errors import NmrlError

__all__ = ["ObservationIndex"]


class ObservationIndex:
    """Observation → its index, in mixed radix over the space's components.

    Parameters
    ----------
    space : gymnasium.spaces.Space
        ``Discrete`` (starting at 0), ``MultiDiscrete``, or a ``Tuple`` of them.

    Raises
    ------
    NmrlError
        For any other space.

    Examples
    --------
    >>> index = ObservationIndex(spaces.MultiDiscrete([5, 5, 2]))
    >>> index.n, index([1, 2, 1]), index.product([1, 2, 1], 3, n_q=4)
    (50, 15, 63)
    """

    def __init__(self, space: spaces.Space[Any]) -> None:
        self.radix = self._radix(space)
        self.n = int(np.prod(self.radix, dtype=np.int64)) if self.radix else 1

    @classmethod
    def _radix(cls, space: spaces.Space[Any]) -> list[int]:
        if isinstance(space, spaces.Discrete):
            if int(space.start) != 0:
                raise NmrlError("tabular agents need Discrete spaces that start at 0")
            return [int(space.n)]
        if isinstance(space, spaces.MultiDiscrete):
            return [int(n) for n in np.asarray(space.nvec).ravel()]
        if isinstance(space, spaces.Tuple):
            return [r for sub in space.spaces for r in cls._radix(sub)]
        raise NmrlError(
            f"tabular agents need a discrete observation space (Discrete, MultiDiscrete "
            f"or a Tuple of them), not {space}"
        )

    def __call__(self, observation: Any) -> int:
        index = 0
        for digit, radix in zip(_digits(observation), self.radix, strict=True):
            index = index * radix + digit
        return index

    def product(self, observation: Any, q: int, *, n_q: int) -> int:
        """The index of ``observation`` with automaton state ``q`` of ``n_q``."""
        return self(observation) * n_q + q


def _digits(observation: Any) -> list[int]:
    if isinstance(observation, tuple):
        return [d for part in observation for d in _digits(part)]
    return [int(v) for v in np.asarray(observation).ravel()]
