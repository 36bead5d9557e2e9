"""Tabular RL algorithms, each one module: what a new one implements.

An algorithm keeps its tables over the agent's view (environment state times
automaton state) and learns from one step at a time through a compiled
``update``, which the agent's loop calls on both of its paths (see
:mod:`nmrl.agents._kernels`). :class:`RLAlgorithm` is the protocol;
:data:`ALGORITHMS` names the algorithms that agent names may use.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from nmrl.agents.options import Options

__all__ = ["ALGORITHMS", "Context", "RLAlgorithm"]


@dataclass(frozen=True)
class Context:
    """What an algorithm's tables are made for.

    Attributes
    ----------
    n_views : int
        The number of views: environment states times automaton states.
    n_actions : int
    gamma : float
        The discount.
    horizon : int
        The environment's step limit (0: none).
    v_max : float
        The most an episode can pay (an optimistic value).
    width : int
        Room for this many distinct successors of a (view, action) pair at
        first (an algorithm with a model may grow it).
    """

    n_views: int
    n_actions: int
    gamma: float
    horizon: int
    v_max: float
    width: int


class RLAlgorithm(Protocol):
    """A tabular RL algorithm, as an agent composes it.

    Attributes
    ----------
    name : str
        Its name in agent names (``"qlearning"`` in ``"qlearning+edsm"``).
    Options : type
        Its options (a dataclass derived from :class:`~nmrl.agents.options.Options`).
    update : compiled function
        ``update(tables, x, a, reward, x2, terminated, truncated, epsilon,
        online) -> int``: learn from the step from view ``x`` by action ``a``
        to view ``x2``; ``epsilon`` is the exploration rate of the next step;
        ``online`` is False when stored steps are replayed. A negative result
        means the tables need more room: nothing was changed, and the caller
        calls :meth:`grow` and tries again.
    run, replay : compiled functions
        The agents' loop and replay with ``update`` in them
        (:func:`nmrl.agents._kernels.run` and ``replay``, inlined): two
        three-line functions in the algorithm's module.
    learn_from_greedy : bool
        Whether it should learn from the greedy episodes an automaton source
        runs before its probes (by default).
    may_skip_greedy : bool
        Whether it may skip learning from them at all.
    """

    name: str
    Options: type[Options]
    update: Callable[..., int]
    run: Callable[..., int]
    replay: Callable[..., int]
    learn_from_greedy: bool
    may_skip_greedy: bool

    def __init__(self, options: Any, context: Context) -> None: ...

    @property
    def tables(self) -> Any:
        """The named tuple of arrays that ``update`` reads and writes (``q`` among them)."""
        ...

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """The action values the policy is greedy in, shape (views, actions)."""
        ...

    def grow(self) -> None:
        """Make more room in the tables (after ``update`` asked for it)."""
        ...

    def after_replay(self) -> None:
        """Called once stored steps were replayed into fresh tables."""
        ...


def _registry() -> dict[str, type[RLAlgorithm]]:
    from nmrl.agents.algorithms.qlearning import QLearningAlgorithm
    from nmrl.agents.algorithms.rmax import RMaxAlgorithm
    from nmrl.agents.algorithms.sarsa import ExpectedSarsaAlgorithm

    algorithms: tuple[type[RLAlgorithm], ...] = (
        QLearningAlgorithm,
        RMaxAlgorithm,
        ExpectedSarsaAlgorithm,
    )
    return {cls.name: cls for cls in algorithms}


#: The algorithms by name.
ALGORITHMS: dict[str, type[RLAlgorithm]] = _registry()
