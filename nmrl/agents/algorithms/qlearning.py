"""Tabular Q-learning (Watkins & Dayan, 1992)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit
from nmrl.agents import _kernels as K
from nmrl.agents.algorithms import Context
from nmrl.agents.options import Options

IntArray = npt.NDArray[np.int64]

__all__ = ["QLearningAlgorithm", "QLearningOptions"]


@dataclass(frozen=True)
class QLearningOptions(Options):
    """Q-learning's options.

    Attributes
    ----------
    alpha : float
        The learning rate (0.1 in the paper).
    initial_value : float
        The initial action values (0 in the paper; an optimistic value makes
        the agent try what it has not tried, see ``docs/agents.md``).
    bootstrap_truncated : bool
        Bootstrap from the next state when the step limit truncates an episode.
    """

    alpha: float = 0.1
    initial_value: float = 0.0
    bootstrap_truncated: bool = True

    def validate(self) -> None:
        self.require(0.0 < self.alpha <= 1.0, "alpha", "must be in (0, 1]")


class QTables(NamedTuple):
    q: npt.NDArray[np.float64]
    alpha: float
    gamma: float
    bootstrap_truncated: bool


@inline_jit
def q_update(
    tables: QTables,
    x: int,
    a: int,
    reward: float,
    x2: int,
    terminated: bool,
    truncated: bool,
    epsilon: float,
    online: bool,
) -> int:
    """One Q-learning update; no bootstrap from a terminal state."""
    q = tables.q
    target = reward
    if not (terminated or (truncated and not tables.bootstrap_truncated)):
        row = q[x2]
        target += tables.gamma * row[K.greedy(row)]  # its max; a loop is faster compiled
    q[x, a] += tables.alpha * (target - q[x, a])
    return 0


@jit
def q_run(
    tables: Any,
    control: K.Control,
    episode: IntArray,
    model: K.Model,
    reward: K.Automaton,
    view: K.Automaton,
    follow: K.Follow,
    log: K.Log,
    exploration: K.Exploration,
    env_rng: np.random.Generator,
    agent_rng: np.random.Generator,
) -> int:
    """The agents' loop (:func:`nmrl.agents._kernels.run`) with this update."""
    return K.run(
        q_update, tables, control, episode, model, reward, view, follow, log, exploration,
        env_rng, agent_rng,
    )  # fmt: skip


@jit
def q_replay(
    tables: Any, log: K.Log, view: K.Automaton, counterfactual: bool, epsilon: float
) -> int:
    """Replay logged steps (:func:`nmrl.agents._kernels.replay`) with this update."""
    return K.replay(q_update, tables, log, view, counterfactual, epsilon)


class QLearningAlgorithm:
    """Q-learning: ``Q(x, a) += α (r + γ max Q(x2, ·) − Q(x, a))``.

    References
    ----------
    C. J. C. H. Watkins and P. Dayan, "Q-learning", Machine Learning 8, 1992.
    """

    name = "qlearning"
    Options: type[Options] = QLearningOptions
    update = staticmethod(q_update)
    run = staticmethod(q_run)
    replay = staticmethod(q_replay)
    # With values below the true ones, the actions a greedy policy takes gain
    # value, and those of a policy chosen under wrong automata stay ahead.
    learn_from_greedy = False
    may_skip_greedy = True

    def __init__(self, options: QLearningOptions, context: Context) -> None:
        q = np.full((context.n_views, context.n_actions), options.initial_value)
        self._tables = QTables(q, options.alpha, context.gamma, options.bootstrap_truncated)

    @property
    def tables(self) -> QTables:
        return self._tables

    @property
    def q(self) -> npt.NDArray[np.float64]:
        return self._tables.q

    def grow(self) -> None:
        raise AssertionError(f"{self.name}'s tables never need more room")

    def after_replay(self) -> None:
        pass
