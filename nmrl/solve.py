"""Exact values on the product of a tabular model with reward DFAs.

A non-Markovian reward becomes Markovian on the product of the environment's
states with the states of its reward DFAs. On that product, value iteration
gives the optimal value of a task, and policy evaluation the exact value of
any policy, including one that acts on the states of automata it learned
(the product then also carries those automata). Both are exact: no sampling,
the noise-free yardstick the experiments use.

Episodes end in a terminal state or after ``model.horizon`` steps; values are
the expected discounted return over the episode. With no horizon, values are
those of the infinite discounted problem (``gamma < 1``).

Examples
--------
>>> import gymnasium as gym
>>> import nmrl
>>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
>>> round(optimal_value(env), 4)  # a3 a3 a2 repeated: paid at steps 3, 6, ..., 18
5.4609
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl.automata import DFA
from nmrl.envs.tabular import TabularModel
from nmrl.errors import NmrlError

__all__ = [
    "GreedyPolicy",
    "ProductMDP",
    "joint_automaton",
    "optimal_value",
    "policy_value",
    "product",
    "value_iteration",
]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ProductMDP:
    """A tabular model times some DFAs: state ``x = s * n_q + q``.

    ``q`` numbers the DFAs' joint state in mixed radix (the first DFA most
    significant). Rewards are the model's own plus, for each DFA, its value
    when the step enters an accepting state.
    """

    successors: IntArray  # (N, A, B)
    probabilities: FloatArray  # (N, A, B)
    rewards: FloatArray  # (N, A, B)
    terminal: npt.NDArray[np.bool_]  # (N,)
    initial: FloatArray  # (N,)
    horizon: int | None
    n_q: int
    sizes: tuple[int, ...] = field(default=())

    @property
    def n_states(self) -> int:
        """The number of product states."""
        return int(self.successors.shape[0])


def joint_automaton(
    dfas: Sequence[DFA], values: Sequence[float], n_symbols: int
) -> tuple[IntArray, FloatArray, int]:
    """Several DFAs over one alphabet run side by side, as one automaton.

    The joint state numbers the DFAs' states in mixed radix, the first DFA
    most significant. Returns the joint transition table, the reward paid on
    entering each joint state (``values[i]`` for each DFA that accepts), and
    the joint initial state. With no DFAs: one state that pays nothing.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> ab = Alphabet.events("ab")
    >>> ends_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])
    >>> delta, paid, initial = joint_automaton([ends_a, ends_a], [1.0, 2.0], 2)
    >>> delta.tolist(), paid.tolist(), initial
    ([[3, 0], [3, 0], [3, 0], [3, 0]], [0.0, 2.0, 1.0, 3.0], 0)
    """
    delta = np.zeros((1, n_symbols), dtype=np.int64)
    paid = np.zeros(1)
    initial = 0
    for dfa, value in zip(dfas, values, strict=True):
        n = dfa.n_states
        delta = (delta[:, None, :] * n + dfa.delta[None, :, :]).reshape(-1, n_symbols)
        paid = (paid[:, None] + value * dfa.accepting[None, :]).reshape(-1)
        initial = initial * n + dfa.initial
    return delta, paid, initial


def product(
    model: TabularModel, dfas: Sequence[DFA], values: Sequence[float] | None = None
) -> ProductMDP:
    """The product of ``model`` with ``dfas`` (each paid ``values[i]`` on acceptance).

    Raises
    ------
    NmrlError
        If a DFA's alphabet is not the model's.
    """
    values = [0.0] * len(dfas) if values is None else list(values)
    if len(values) != len(dfas):
        raise NmrlError(f"{len(dfas)} DFAs but {len(values)} values")
    for dfa in dfas:
        if dfa.alphabet != model.alphabet:
            raise NmrlError(
                f"a reward DFA is over {dfa.alphabet!r}, the model's labels over {model.alphabet!r}"
            )
    sizes = tuple(d.n_states for d in dfas)
    next_q, paid, initial_q = joint_automaton(dfas, values, len(model.alphabet))
    n_q = int(next_q.shape[0])
    s = model.successors  # (S, A, B)
    q_next = next_q[:, model.labels]  # (Q, S, A, B)
    x_next = s[None] * n_q + q_next  # (Q, S, A, B)
    successors = np.ascontiguousarray(np.moveaxis(x_next, 0, 1)).reshape(-1, *s.shape[1:])
    rewards = model.rewards[:, None] + paid[np.moveaxis(q_next, 0, 1)]
    probabilities = np.repeat(model.probabilities[:, None], n_q, axis=1)
    initial = np.zeros(model.n_states * n_q)
    initial[np.arange(model.n_states) * n_q + initial_q] = model.initial
    return ProductMDP(
        successors=successors,
        probabilities=probabilities.reshape(successors.shape),
        rewards=rewards.reshape(successors.shape),
        terminal=np.repeat(model.terminal, n_q),
        initial=initial,
        horizon=model.horizon,
        n_q=n_q,
        sizes=sizes,
    )


def _backup(mdp: ProductMDP, values: FloatArray, gamma: float) -> FloatArray:
    q: FloatArray = (mdp.probabilities * (mdp.rewards + gamma * values[mdp.successors])).sum(axis=2)
    q[mdp.terminal] = 0.0
    return q


def value_iteration(
    mdp: ProductMDP, gamma: float, *, tolerance: float = 1e-10, max_iterations: int = 1_000_000
) -> tuple[FloatArray, FloatArray]:
    """Optimal state values and action values at the start of an episode.

    With a horizon H, H backward steps of dynamic programming (the optimal
    policy may then depend on the time left; the values are those of the
    best such policy). Without one, value iteration to ``tolerance``.

    Returns
    -------
    values : array, shape (N,)
    action_values : array, shape (N, A)
    """
    if not 0.0 <= gamma <= 1.0:
        raise NmrlError(f"gamma must be in [0, 1], not {gamma}")
    values = np.zeros(mdp.n_states)
    if mdp.horizon is not None:
        q = np.zeros(mdp.successors.shape[:2])
        for _ in range(mdp.horizon):
            q = _backup(mdp, values, gamma)
            values = q.max(axis=1)
        return values, q
    if gamma >= 1.0:
        raise NmrlError("without a horizon, gamma must be below 1")
    for _ in range(max_iterations):
        q = _backup(mdp, values, gamma)
        new = q.max(axis=1)
        if np.max(np.abs(new - values)) < tolerance:
            return new, q
        values = new
    raise NmrlError(f"value iteration did not converge in {max_iterations} iterations")


@dataclass(frozen=True, eq=False)
class GreedyPolicy:
    """A deterministic policy on an agent's view: the model state times its automata.

    ``actions[s * n_q + q]`` is the action in model state ``s`` when the
    agent's automata are in joint state ``q`` (mixed radix, as in
    :class:`ProductMDP`). With no automata (a vanilla agent), ``n_q = 1``.
    """

    actions: IntArray
    automata: tuple[DFA, ...] = ()

    @property
    def n_q(self) -> int:
        """The number of joint states of the agent's automata."""
        return int(np.prod([d.n_states for d in self.automata], dtype=np.int64))


def _evaluate(mdp: ProductMDP, actions: IntArray, gamma: float) -> FloatArray:
    rows = np.arange(mdp.n_states)
    successors = mdp.successors[rows, actions]
    probabilities = mdp.probabilities[rows, actions]
    rewards = mdp.rewards[rows, actions]
    immediate = (probabilities * rewards).sum(axis=1)
    immediate[mdp.terminal] = 0.0
    values: FloatArray = np.zeros(mdp.n_states)
    steps = mdp.horizon if mdp.horizon is not None else None
    iteration = 0
    while True:
        new: FloatArray = immediate + gamma * (probabilities * values[successors]).sum(axis=1)
        new[mdp.terminal] = 0.0
        iteration += 1
        if steps is not None:
            values = new
            if iteration >= steps:
                return values
        else:
            if np.max(np.abs(new - values)) < 1e-10:
                return new
            values = new


def _task(env: Any) -> tuple[TabularModel, list[DFA], list[float], float]:
    try:
        spec = env.get_wrapper_attr("nmr_spec")
    except AttributeError:
        raise NmrlError("the environment has no NMRReward wrapper (give it reward_spec=)") from None
    unwrapped = env.unwrapped
    if not hasattr(unwrapped, "tabular_model"):
        raise NmrlError(f"{type(unwrapped).__name__} has no tabular model")
    rewards = list(spec.rewards.values())
    return (
        unwrapped.tabular_model(),
        [r.dfa for r in rewards],
        [r.value for r in rewards],
        float(getattr(unwrapped, "default_discount", 1.0)),
    )


def optimal_value(env: Any, *, gamma: float | None = None) -> float:
    """The optimal expected discounted return of an episode of ``env``'s task.

    ``env`` is a built-in environment with its reward spec (``reward_spec=``
    in ``gym.make``, or an :class:`~nmrl.envs.NMRReward` wrapper). ``gamma``
    defaults to the paper's discount for that environment.
    """
    model, dfas, values, discount = _task(env)
    mdp = product(model, dfas, values)
    state_values, _ = value_iteration(mdp, discount if gamma is None else gamma)
    return float(mdp.initial @ state_values)


def policy_value(env: Any, policy: GreedyPolicy, *, gamma: float | None = None) -> float:
    """The exact expected discounted return of ``policy`` on ``env``'s task.

    The product runs the true reward DFAs (for the rewards) and the policy's
    own automata (for its view) side by side.
    """
    model, dfas, values, discount = _task(env)
    agent = list(policy.automata)
    mdp = product(model, [*dfas, *agent], [*values, *([0.0] * len(agent))])
    n_agent = policy.n_q
    if policy.actions.shape != (model.n_states * n_agent,):
        raise NmrlError(
            f"the policy has {policy.actions.shape[0]} entries, its view has "
            f"{model.n_states * n_agent} states"
        )
    x = np.arange(mdp.n_states)
    s, q = np.divmod(x, mdp.n_q)
    actions = policy.actions[s * n_agent + q % n_agent]
    state_values = _evaluate(mdp, actions, discount if gamma is None else gamma)
    return float(mdp.initial @ state_values)
