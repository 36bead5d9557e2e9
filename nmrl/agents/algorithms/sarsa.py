"""Expected SARSA (van Seijen et al., 2009): on-policy, with the ε-greedy policy's expectation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit
from nmrl.agents import _kernels as K
from nmrl.agents._kernels import greedy
from nmrl.agents.algorithms.qlearning import QLearningAlgorithm, QLearningOptions, QTables
from nmrl.agents.options import Options

IntArray = npt.NDArray[np.int64]

__all__ = ["ExpectedSarsaAlgorithm", "ExpectedSarsaOptions"]


@dataclass(frozen=True)
class ExpectedSarsaOptions(QLearningOptions):
    """Expected SARSA's options: those of Q-learning (``alpha``,
    ``initial_value``, ``bootstrap_truncated``)."""


@inline_jit
def expected_sarsa_update(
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
    """``Q(x, a) += α (r + γ E_π Q(x2, ·) − Q(x, a))``, π ε-greedy at the next step's ε."""
    q = tables.q
    target = reward
    if not (terminated or (truncated and not tables.bootstrap_truncated)):
        row = q[x2]
        expected = (1.0 - epsilon) * row[greedy(row)] + epsilon * row.mean()
        target += tables.gamma * expected
    q[x, a] += tables.alpha * (target - q[x, a])
    return 0


@jit
def expected_sarsa_run(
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
        expected_sarsa_update, tables, control, episode, model, reward, view, follow, log,
        exploration, env_rng, agent_rng,
    )  # fmt: skip


@jit
def expected_sarsa_replay(
    tables: Any, log: K.Log, view: K.Automaton, counterfactual: bool, epsilon: float
) -> int:
    """Replay logged steps (:func:`nmrl.agents._kernels.replay`) with this update."""
    return K.replay(expected_sarsa_update, tables, log, view, counterfactual, epsilon)


class ExpectedSarsaAlgorithm(QLearningAlgorithm):
    """Expected SARSA: the target is the value of the ε-greedy policy the agent follows.

    It learns the values of the exploring policy rather than of the greedy
    one, so it is safer than Q-learning where exploration is costly, and its
    targets have less variance than SARSA's (no sampled next action). Its
    tables are Q-learning's; only the update differs.

    References
    ----------
    H. van Seijen, H. van Hasselt, S. Whiteson and M. Wiering, "A theoretical
    and empirical analysis of Expected Sarsa", IEEE ADPRL, 2009.
    """

    name = "sarsa"
    Options: type[Options] = ExpectedSarsaOptions
    update = staticmethod(expected_sarsa_update)
    run = staticmethod(expected_sarsa_run)
    replay = staticmethod(expected_sarsa_replay)
