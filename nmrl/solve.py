"""Exact values on the product of a tabular model with reward DFAs.

A non-Markovian reward becomes Markovian on the product of the environment's
states with the states of its reward DFAs. On that product, value iteration
gives the optimal value of a task, and policy evaluation the exact value of
any policy, including one that acts on the states of automata it learned
(the product then also carries those automata). Both are exact: no sampling,
the noise-free yardstick the experiments use.

Episodes end in a terminal state or after the step limit (the environment's
``TimeLimit``, see :func:`nmrl.envs.horizon_of`); values are the expected
discounted return over the episode. With no horizon, values are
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
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit
from nmrl.automata import DFA, Alphabet, JointAutomaton
from nmrl.automata.joint import reached
from nmrl.envs.contract import TabularEnv, discount_of, horizon_of
from nmrl.envs.tabular import TabularModel
from nmrl.envs.wrappers import NMRReward, find_wrapper
from nmrl.errors import NmrlError

__all__ = [
    "Evaluation",
    "Evaluator",
    "GreedyPolicy",
    "ProductMDP",
    "normalised_value",
    "optimal_value",
    "policy_value",
    "product",
    "random_value",
    "value_iteration",
]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ProductMDP:
    """A tabular model times some DFAs: state ``x = s * n_q + q``.

    ``q`` is the DFAs' joint state (:class:`~nmrl.automata.JointAutomaton`:
    the tuples some word reaches). Rewards are the model's own plus, for each DFA, its value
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


def product(
    model: TabularModel,
    dfas: Sequence[DFA],
    values: Sequence[float] | None = None,
    *,
    horizon: int | None = None,
    ending: int | None = None,
) -> ProductMDP:
    """The product of ``model`` with ``dfas`` (each paid ``values[i]`` on acceptance).

    ``horizon`` is the step limit of its episodes (None: none). With
    ``ending`` (the index of the DFA whose firing ends the episode, a reward
    machine's :data:`~nmrl.automata.joint.END`) the states it fires in are
    terminal.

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
    joint = JointAutomaton(model.alphabet, dfas, values, ending=ending)
    sizes = joint.sizes
    next_q, paid, initial_q = joint.delta, joint.paid, joint.initial
    n_q = joint.n_states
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
        terminal=(model.terminal[:, None] | joint.terminal[None, :]).reshape(-1),
        initial=initial,
        horizon=horizon,
        n_q=n_q,
        sizes=sizes,
    )


def _with_view(mdp: ProductMDP, model: TabularModel, view: JointAutomaton) -> ProductMDP:
    """``mdp`` (a product of ``model``) with a policy's view run beside it, its least
    significant part: state ``x * n_view + w``; ``n_q`` counts the true and view parts."""
    n_view = view.n_states
    labels = np.repeat(model.labels, mdp.n_q, axis=0)  # (N, A, B), N = S * n_q
    w_next = view.delta[:, labels]  # (n_view, N, A, B)
    successors = (mdp.successors[None] * n_view + w_next).transpose(1, 0, 2, 3)
    shape = (mdp.n_states * n_view, *mdp.successors.shape[1:])
    initial = np.zeros(shape[0])
    initial[np.arange(mdp.n_states) * n_view + view.initial] = mdp.initial
    return ProductMDP(
        successors=np.ascontiguousarray(successors).reshape(shape),
        probabilities=np.repeat(mdp.probabilities, n_view, axis=0),
        rewards=np.repeat(mdp.rewards, n_view, axis=0),
        terminal=np.repeat(mdp.terminal, n_view),
        initial=initial,
        horizon=mdp.horizon,
        n_q=mdp.n_q * n_view,
        sizes=(*mdp.sizes, *view.sizes),
    )


def _reachable(mdp: ProductMDP) -> tuple[ProductMDP, IntArray]:
    """The part of ``mdp`` that some policy reaches from its initial states, and
    each of its states' index in ``mdp``.

    Its states are renumbered (so ``x = s * n_q + q`` no longer holds: only
    what does not read the numbering runs on it). A successor outside it (of
    a terminal state, or of probability 0) becomes state 0; nothing reads it.
    Every value, policy's or optimal, of a state in it is the same as in
    ``mdp``: its successors are all in it.
    """
    n = mdp.n_states
    possible = mdp.probabilities > 0
    seen = mdp.initial > 0
    frontier = seen.copy()
    while frontier.any():
        live = frontier & ~mdp.terminal
        reached = np.zeros(n, dtype=bool)
        reached[mdp.successors[live][possible[live]]] = True
        frontier = reached & ~seen
        seen |= reached
    index = np.flatnonzero(seen)
    local = np.zeros(n, dtype=np.int64)
    local[index] = np.arange(index.size)
    part = ProductMDP(
        successors=local[mdp.successors[index]],
        probabilities=mdp.probabilities[index],
        rewards=mdp.rewards[index],
        terminal=mdp.terminal[index],
        initial=mdp.initial[index],
        horizon=mdp.horizon,
        n_q=mdp.n_q,
        sizes=mdp.sizes,
    )
    return part, index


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
    best such policy), or fewer once a step leaves the values exactly as
    they were. Without one, value iteration to ``tolerance``.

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
            new = q.max(axis=1)
            if np.array_equal(new, values):
                break  # a fixed point: every later step gives these same values
            values = new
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


@dataclass(frozen=True)
class RewardPerStep:
    """A policy's expected reward per step: ``per_episode``, the expectation over
    episodes of each one's reward over its length; ``overall``, the expected
    reward over the expected length."""

    per_episode: float
    overall: float


def _per_step(mdp: ProductMDP, actions: IntArray, epsilon: float) -> RewardPerStep:
    """:meth:`Evaluator.reward_per_step` on ``mdp``, the greedy action of each state given."""
    if mdp.horizon is None:
        raise NmrlError("the reward per step needs a step limit")
    if not 0.0 <= epsilon <= 1.0:
        raise NmrlError(f"epsilon must be in [0, 1], not {epsilon}")
    n, n_actions = mdp.successors.shape[:2]
    policy = np.full((n, n_actions), epsilon / n_actions)
    policy[np.arange(n), actions] += 1.0 - epsilon
    step = policy[:, :, None] * mdp.probabilities  # (N, A, B)
    successors = mdp.successors.ravel()
    ending = mdp.terminal[mdp.successors].ravel()
    mass = mdp.initial.astype(np.float64)
    paid = np.zeros(n)  # the reward collected so far, weighted by the mass
    per_episode = reward = length = 0.0
    for t in range(1, mdp.horizon + 1):
        flow = (mass[:, None, None] * step).ravel()
        gained = (paid[:, None, None] * step + mass[:, None, None] * step * mdp.rewards).ravel()
        ends = ending if t < mdp.horizon else np.ones_like(ending)
        per_episode += float(gained[ends].sum()) / t
        reward += float(gained[ends].sum())
        length += float(flow[ends].sum()) * t
        going = ~ends
        mass = np.bincount(successors[going], weights=flow[going], minlength=n).astype(float)
        paid = np.bincount(successors[going], weights=gained[going], minlength=n).astype(float)
        if not mass.any():
            break
    return RewardPerStep(per_episode, reward / length if length else 0.0)


@dataclass(frozen=True)
class Evaluation:
    """A policy's exact value and its expected payments per episode (one entry per
    reward type, in the spec's order; NaN without a horizon)."""

    value: float
    payments: FloatArray


@dataclass(frozen=True, eq=False)
class GreedyPolicy:
    """A deterministic policy on an agent's view: the model state times its automata.

    ``actions[s * n_q + q]`` is the action in model state ``s`` when the
    agent's automata are in joint state ``q`` (as in :class:`ProductMDP`).
    With no automata (a vanilla agent), ``n_q = 1``.
    """

    actions: IntArray
    automata: tuple[DFA, ...] = ()
    ending: int | None = None  # which automaton ends the episode, if one does
    reachable: bool = True  # the view's joint states: the reached tuples, or all of them
    joint: JointAutomaton | None = None  # the automata's joint automaton, if already made

    @property
    def n_q(self) -> int:
        """The number of joint states of the agent's automata."""
        return self._joint.n_states if self.automata else 1

    @cached_property
    def _joint(self) -> JointAutomaton:
        if self.joint is not None:
            return self.joint
        alphabet = self.automata[0].alphabet
        return JointAutomaton(alphabet, self.automata, ending=self.ending, reachable=self.reachable)

    def view(self, alphabet: Alphabet) -> JointAutomaton:
        """The agent's automata as one joint automaton (its view's numbering)."""
        if self.automata and alphabet == self.automata[0].alphabet:
            return self._joint  # made once: each evaluation reads it
        return JointAutomaton(alphabet, self.automata, ending=self.ending, reachable=self.reachable)


def _evaluate(mdp: ProductMDP, weights: FloatArray, gamma: float) -> FloatArray:
    """The values of the policy taking action ``a`` in ``x`` with probability ``weights[x, a]``."""
    expected = (mdp.probabilities * mdp.rewards).sum(axis=2)
    immediate: FloatArray = (weights * expected).sum(axis=1)
    immediate[mdp.terminal] = 0.0
    # Transition weights per (state, action, outcome): the policy's times the model's.
    flow = weights[:, :, None] * mdp.probabilities
    values: FloatArray = np.zeros(mdp.n_states)
    iteration = 0
    while True:
        new: FloatArray = immediate + gamma * (flow * values[mdp.successors]).sum(axis=(1, 2))
        new[mdp.terminal] = 0.0
        iteration += 1
        if mdp.horizon is not None:
            values = new
            if iteration >= mdp.horizon:
                return values
        else:
            if np.max(np.abs(new - values)) < 1e-10:
                return new
            values = new


def _reached(delta: IntArray, initial: int) -> tuple[IntArray, IntArray]:
    """The states of an automaton that some word reaches from ``initial`` (it
    first), and its transition table on them, renumbered in that order."""
    kept = reached(delta, initial)
    renumber = np.zeros(delta.shape[0], dtype=np.int64)
    renumber[kept] = np.arange(kept.size)
    return kept, np.ascontiguousarray(renumber[delta[kept]])


@jit
def _forward(
    successors: IntArray,
    probabilities: FloatArray,
    rewards: FloatArray,
    labels: IntArray,
    terminal: npt.NDArray[np.bool_],
    initial: FloatArray,
    horizon: int,
    true_terminal: npt.NDArray[np.bool_],
    true_delta: IntArray,
    true_paid: FloatArray,
    true_fired: IntArray,
    true_initial: int,
    view_delta: IntArray,
    view_initial: int,
    actions: IntArray,
    gamma: float,
    payments: FloatArray,
) -> float:  # pragma: no cover - compiled
    """A deterministic policy's value over a horizon, by pushing the state
    distribution forward: only states the policy reaches are ever touched.

    A state is (model state, true joint DFA state, the policy's view state).
    ``payments[i]`` gets the expected number of steps (undiscounted) at which
    the ``i``-th reward type is paid.
    """
    n_true, n_view = true_delta.shape[0], view_delta.shape[0]
    n = successors.shape[0] * n_true * n_view
    mass = np.zeros(n)
    mass_next = np.zeros(n)
    active = np.empty(n, dtype=np.int64)
    active_next = np.empty(n, dtype=np.int64)
    n_active = 0
    for s in range(successors.shape[0]):
        if initial[s] > 0.0:
            x = (s * n_true + true_initial) * n_view + view_initial
            mass[x] = initial[s]
            active[n_active] = x
            n_active += 1
    total = 0.0
    discount = 1.0
    for _ in range(horizon):
        n_next = 0
        for i in range(n_active):
            x = active[i]
            m = mass[x]
            mass[x] = 0.0
            v = x % n_view
            rest = x // n_view
            q = rest % n_true
            s = rest // n_true
            if terminal[s] or true_terminal[q]:
                continue
            a = actions[s * n_view + v]
            for j in range(successors.shape[2]):
                p = probabilities[s, a, j]
                if p == 0.0:
                    continue
                label = labels[s, a, j]
                q2 = true_delta[q, label]
                total += discount * m * p * (rewards[s, a, j] + true_paid[q2])
                bits = true_fired[q2]
                i = 0
                while bits != 0:
                    if bits & 1:
                        payments[i] += m * p
                    bits >>= 1
                    i += 1
                x2 = (successors[s, a, j] * n_true + q2) * n_view + view_delta[v, label]
                if mass_next[x2] == 0.0:
                    active_next[n_next] = x2
                    n_next += 1
                mass_next[x2] += m * p
        mass, mass_next = mass_next, mass
        active, active_next = active_next, active
        n_active = n_next
        discount *= gamma
        if n_active == 0:
            break  # every episode ended
    return total


class Evaluator:
    """Exact values of policies on one environment's task.

    The task's tabular model, its optimal value and the value of random play
    are computed once; each :meth:`value` is then one exact policy
    evaluation (with a horizon, by pushing the state distribution forward
    through the states the policy reaches, compiled).

    Parameters
    ----------
    env : gymnasium.Env
        A built-in environment with its reward spec (``reward_spec=`` in
        ``gym.make``, or an :class:`~nmrl.envs.NMRReward` wrapper).
    gamma : float, optional
        The discount; by default the environment's (the paper's).

    Attributes
    ----------
    optimal : float
        The optimal value (:func:`optimal_value`).
    random : float
        The value of the uniformly random policy (:func:`random_value`).

    Examples
    --------
    >>> import gymnasium as gym
    >>> from nmrl.agents import make
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> evaluator = Evaluator(env)
    >>> round(evaluator.optimal, 4), round(evaluator.random, 4)  # a3 a3 a2 by chance: 1/64
    (5.4609, 0.2534)
    >>> policy = make("qlearning+oracle", env).greedy_policy()  # untrained: arm 1 forever
    >>> evaluator.value(policy), round(evaluator.normalised(policy), 4)
    (0.0, -0.0487)
    """

    def __init__(self, env: Any, *, gamma: float | None = None) -> None:
        nmr = find_wrapper(env, NMRReward)
        if nmr is None:
            raise NmrlError("the environment has no NMRReward wrapper (give it reward_spec=)")
        unwrapped = env.unwrapped
        if not isinstance(unwrapped, TabularEnv):
            raise NmrlError(f"{type(unwrapped).__name__} has no tabular model")
        self.model: TabularModel = unwrapped.tabular_model()
        self.horizon = horizon_of(env)
        self.dfas = list(nmr.joint.dfas)
        self.values = list(nmr.joint.values)
        #: Which DFA ends the episode (a reward machine's terminal states), if one does.
        self.ending = nmr.joint.ending
        self.gamma = discount_of(env, gamma)
        self.mdp = product(
            self.model, self.dfas, self.values, horizon=self.horizon, ending=self.ending
        )
        #: The largest reward value of the task (the unit of :meth:`regret`).
        self.unit = max((abs(v) for v in self.values), default=0.0) or 1.0
        self._optimal_payments: FloatArray | None = None
        self._optimal_per_step: dict[tuple[float, int | None], RewardPerStep] = {}
        self._optimal_actions: IntArray | None = None
        # The true reward DFAs as one automaton, for every evaluation.
        self._true = JointAutomaton(self.model.alphabet, self.dfas, self.values, ending=self.ending)
        # The states some policy reaches: all that the optimum and random play read.
        self._part, self._index = _reachable(self.mdp)
        part = self._part
        state_values, self._part_q = value_iteration(part, self.gamma)
        self.optimal = float(part.initial @ state_values)
        n_actions = part.successors.shape[1]
        uniform = np.full((part.n_states, n_actions), 1.0 / n_actions)
        self.random = float(part.initial @ _evaluate(part, uniform, self.gamma))

    def value(self, policy: GreedyPolicy) -> float:
        """The exact expected discounted return of ``policy`` (see :func:`policy_value`)."""
        return self.evaluate(policy).value

    def evaluate(self, policy: GreedyPolicy) -> Evaluation:
        """``policy``'s exact value and, with a horizon, its expected payments.

        Examples
        --------
        >>> import gymnasium as gym
        >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
        >>> evaluator = Evaluator(env)
        >>> evaluator.evaluate(GreedyPolicy(np.array([2]))).payments.tolist()  # a3 forever
        [0.0]
        >>> evaluator.optimal_payments.tolist()  # a3 a3 a2: paid at steps 3, 6, ..., 18
        [6.0]
        """
        self._check(policy)
        model = self.model
        n_view = policy.n_q
        true = self._true
        view = policy.view(model.alphabet)
        actions = policy.actions.astype(np.int64)
        payments = np.zeros(len(self.dfas))
        if self.horizon is not None:
            m = model
            # The automata's states that some word reaches, renumbered: the
            # forward pass's arrays are model states times those.
            t_order, t_delta = _reached(true.delta, true.initial)
            v_order, v_delta = _reached(view.delta, view.initial)
            by_view = actions.reshape(m.n_states, n_view)[:, v_order].ravel()
            args: tuple[Any, ...] = (
                m.successors, m.probabilities, m.rewards, m.labels, m.terminal, m.initial,
                self.horizon, true.terminal[t_order], t_delta, true.paid[t_order],
                true.fired[t_order], 0, v_delta, 0, np.ascontiguousarray(by_view), self.gamma,
                payments,
            )  # fmt: skip
            return Evaluation(float(_forward(*args)), payments)
        mdp = _with_view(self.mdp, model, view)
        y = np.arange(mdp.n_states)
        weights = np.zeros(mdp.successors.shape[:2])
        weights[y, actions[(y // mdp.n_q) * n_view + y % n_view]] = 1.0
        payments[:] = np.nan  # no horizon: an episode may never end
        return Evaluation(float(mdp.initial @ _evaluate(mdp, weights, self.gamma)), payments)

    @property
    def optimal_payments(self) -> FloatArray:
        """The expected payments per episode, per reward type, of an optimal policy.

        The policy is the one backward induction gives (with a horizon it
        may depend on the time left), ties going to the lowest action. Other
        optimal policies may be paid otherwise. NaN without a horizon.
        """
        if self._optimal_payments is None:
            self._optimal_payments = self._pay_optimally()
        return self._optimal_payments

    def _pay_optimally(self) -> FloatArray:
        mdp, horizon = self._part, self.horizon
        payments = np.zeros(len(self.dfas))
        if horizon is None:
            payments[:] = np.nan
            return payments
        n = mdp.n_states
        # The optimal actions by the steps left; once a backup leaves the values
        # as they were, every earlier time has the same ones.
        by_left: list[IntArray] = []
        values = np.zeros(n)
        for _ in range(horizon):
            q = _backup(mdp, values, self.gamma)
            by_left.append(q.argmax(axis=1))
            new = q.max(axis=1)
            if np.array_equal(new, values):
                break
            values = new
        fired = self._true.fired
        rows = np.arange(n)
        mass = mdp.initial.copy()
        total, discount = 0.0, 1.0
        for t in range(horizon):
            a = by_left[min(horizon - t, len(by_left)) - 1]
            flow = mass[:, None] * mdp.probabilities[rows, a]
            flow[mdp.terminal] = 0.0
            successors = mdp.successors[rows, a]
            total += discount * float((flow * mdp.rewards[rows, a]).sum())
            bits = fired[self._index[successors] % mdp.n_q]
            for i in range(len(self.dfas)):
                payments[i] += float(flow[(bits >> i) & 1 == 1].sum())
            mass = np.asarray(
                np.bincount(successors.ravel(), weights=flow.ravel(), minlength=n), dtype=np.float64
            )
            discount *= self.gamma
            if not mass.any():
                break  # every episode ended
        if not np.isclose(total, self.optimal, rtol=1e-9, atol=1e-9):  # pragma: no cover
            raise NmrlError(f"the optimal policy's value {total} is not the optimum {self.optimal}")
        return payments

    def regret(self, value: float) -> float:
        """How far a value (of :meth:`value`) falls short of the optimum, in units of
        the task's largest reward (Robot World's 10: a regret of 1 is one payment)."""
        return (self.optimal - value) / self.unit

    def returns(
        self,
        policy: GreedyPolicy,
        episodes: int,
        *,
        seed: int | np.random.Generator | None = None,
        max_steps: int = 100_000,
    ) -> FloatArray:
        """Discounted returns of ``episodes`` sampled episodes of ``policy``.

        The paper's evaluation ("the average discounted reward over 20
        episodes"); :meth:`value` is its exact expectation. Episodes are drawn
        from the task's model, so they need no environment. Without a horizon
        an episode stops at a terminal state or after ``max_steps`` steps.

        Examples
        --------
        >>> import gymnasium as gym
        >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
        >>> evaluator = Evaluator(env)
        >>> policy = GreedyPolicy(np.array([2]))  # a3 forever: never a2, never paid
        >>> evaluator.returns(policy, 3, seed=0).tolist()
        [0.0, 0.0, 0.0]
        """
        self._check(policy)
        model = self.model
        rng = np.random.default_rng(seed)
        true_delta, true_paid, true_initial = self._true.delta, self._true.paid, self._true.initial
        true_terminal = self._true.terminal
        view = policy.view(model.alphabet)
        view_delta, view_initial = view.delta, view.initial
        n_view = policy.n_q
        horizon = self.horizon if self.horizon is not None else max_steps
        cumulative = np.cumsum(model.probabilities, axis=2)
        out = np.zeros(episodes)
        for e in range(episodes):
            s = int(rng.choice(model.n_states, p=model.initial))
            q, v = true_initial, view_initial
            discount = 1.0
            for _ in range(horizon):
                if model.terminal[s] or true_terminal[q]:
                    break
                a = int(policy.actions[s * n_view + v])
                row = cumulative[s, a]
                j = min(int(np.searchsorted(row, rng.random() * row[-1], side="right")),
                        len(row) - 1)  # fmt: skip
                label = int(model.labels[s, a, j])
                q = int(true_delta[q, label])
                out[e] += discount * (float(model.rewards[s, a, j]) + float(true_paid[q]))
                v = int(view_delta[v, label])
                s = int(model.successors[s, a, j])
                discount *= self.gamma
        return out

    def _check(self, policy: GreedyPolicy) -> None:
        expected = self.model.n_states * policy.n_q
        if policy.actions.shape != (expected,):
            raise NmrlError(
                f"the policy has {policy.actions.shape[0]} entries, its view has {expected} states"
            )

    def reward_per_step(self, policy: GreedyPolicy, epsilon: float = 0.0) -> RewardPerStep:
        """The expected reward per step of ``policy`` played ε-greedily, exactly.

        Each step takes a uniformly random action with probability
        ``epsilon``, else the policy's. An episode ends at a terminal state
        (the environment's, or a reward machine's) or at the step limit. The
        reward-machine benchmarks' metric is a run's episodes' reward divided
        by their length, normalised by the optimal policy's, played with
        ε = 0.1 (:meth:`optimal_reward_per_step`); this gives its expectation
        over episodes, and the ratio of the expected reward to the expected
        length, computed by pushing the distribution of states forward step by
        step.

        Raises
        ------
        NmrlError
            Without a step limit, or if ``epsilon`` is not in [0, 1].

        Examples
        --------
        >>> import gymnasium as gym
        >>> env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
        >>> optimum = Evaluator(env).optimal_reward_per_step()
        >>> round(optimum.per_episode, 5), round(optimum.overall, 5)
        (0.05253, 0.05486)
        """
        self._check(policy)
        mdp = _with_view(self.mdp, self.model, policy.view(self.model.alphabet))
        y = np.arange(mdp.n_states)
        actions = policy.actions[(y // mdp.n_q) * policy.n_q + y % policy.n_q]
        return _per_step(mdp, actions, epsilon)

    def optimal_policy(self) -> GreedyPolicy:
        """An optimal stationary policy on the product with the true automata.

        The greedy policy of value iteration's action values at the start of
        an episode (ties to the lowest action), taken at every step: optimal
        without a horizon, and with one as long as episodes end well before
        it (as on the grid worlds).
        """
        if self._optimal_actions is None:
            actions = np.zeros(self.mdp.n_states, dtype=np.int64)  # where no policy goes: 0
            actions[self._index] = self._part_q.argmax(axis=1)
            self._optimal_actions = actions
        return GreedyPolicy(self._optimal_actions, tuple(self.dfas), self.ending)

    def optimal_reward_per_step(
        self, epsilon: float = 0.1, *, task: int | None = None
    ) -> RewardPerStep:
        """:meth:`reward_per_step` of :meth:`optimal_policy`, with ε = 0.1 by default
        (the reward-machine benchmarks' normalisation); with ``task``, over the
        episodes of that task of a multi-task world (which start in
        ``model.cycle[task]``).

        Examples
        --------
        >>> import gymnasium as gym
        >>> tasks = gym.make("nmrl/OfficeWorld-v0", reward_spec=["office/t1", "office/t3"])
        >>> single = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t3")
        >>> by_task = Evaluator(tasks).optimal_reward_per_step(task=1).per_episode
        >>> by_task == Evaluator(single).optimal_reward_per_step().per_episode
        True
        """
        key = (epsilon, task)
        if key not in self._optimal_per_step:
            part = self._part
            actions = self.optimal_policy().actions[self._index]
            if task is not None:
                cycle = self.model.cycle
                if not 0 <= task < cycle.size:
                    raise NmrlError(f"task {task} is not one of the world's {cycle.size} tasks")
                start = int(cycle[task]) * self.mdp.n_q + self._true.initial
                mass = np.zeros(part.n_states)
                mass[np.searchsorted(self._index, start)] = 1.0
                # Only what this task's episodes reach: its own part of the machine.
                part, index = _reachable(replace(part, initial=mass))
                actions = actions[index]
            self._optimal_per_step[key] = _per_step(part, actions, epsilon)
        return self._optimal_per_step[key]

    def normalised(self, policy: GreedyPolicy) -> float:
        """``policy``'s value on the scale where random play is 0 and the optimum 1
        (see :func:`normalised_value`)."""
        return self.rescale(self.value(policy))

    def rescale(self, value: float) -> float:
        """A value (of :meth:`value`) on the scale where random play is 0 and the optimum 1.

        Raises
        ------
        NmrlError
            If random play is optimal on this task (the scale is undefined).
        """
        if self.optimal - self.random <= 0.0:
            raise NmrlError("random play is optimal on this task: there is nothing to normalise")
        return (value - self.random) / (self.optimal - self.random)


def optimal_value(env: Any, *, gamma: float | None = None) -> float:
    """The optimal expected discounted return of an episode of ``env``'s task.

    ``env`` is a built-in environment with its reward spec (``reward_spec=``
    in ``gym.make``, or an :class:`~nmrl.envs.NMRReward` wrapper). ``gamma``
    defaults to the paper's discount for that environment. To evaluate many
    policies on one task, make one :class:`Evaluator`.
    """
    return Evaluator(env, gamma=gamma).optimal


def policy_value(env: Any, policy: GreedyPolicy, *, gamma: float | None = None) -> float:
    """The exact expected discounted return of ``policy`` on ``env``'s task.

    The true reward DFAs (for the rewards) and the policy's own automata (for
    its view) run side by side with the model.
    """
    return Evaluator(env, gamma=gamma).value(policy)


def random_value(env: Any, *, gamma: float | None = None) -> float:
    """The exact expected discounted return of the uniformly random policy.

    The zero of :func:`normalised_value`.

    Examples
    --------
    >>> import gymnasium as gym
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> round(random_value(env), 4)  # a3 a3 a2 by chance: 1/64 per step from step 3
    0.2534
    """
    return Evaluator(env, gamma=gamma).random


def normalised_value(env: Any, policy: GreedyPolicy, *, gamma: float | None = None) -> float:
    """``policy``'s exact value on the scale where random play is 0 and the optimum 1.

    That is (V − V_random) / (V* − V_random), with the values of
    :func:`policy_value`, :func:`random_value` and :func:`optimal_value`. It
    is defined whatever the sign of the returns (Robot World's can be
    negative), and at least as strict as V / V* when every return is
    nonnegative.

    Examples
    --------
    >>> import gymnasium as gym
    >>> from nmrl.agents import make
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> policy = make("qlearning+oracle", env).greedy_policy()  # untrained: arm 1 forever
    >>> round(normalised_value(env, policy), 4)  # (0 - 0.2534) / (5.4609 - 0.2534)
    -0.0487
    """
    return Evaluator(env, gamma=gamma).normalised(policy)
