"""Tabular Q-learning and R-max, with a compiled fast path for the built-in environments."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from nmrl.agents import _kernels as K
from nmrl.automata import DFA
from nmrl.envs.tabular import TabularModel
from nmrl.envs.wrappers import NMRReward, ProductObservation, find_wrapper
from nmrl.errors import NmrlError
from nmrl.solve import GreedyPolicy, joint_automaton

__all__ = ["QLearning", "RMax", "TabularAgent"]

log = logging.getLogger(__name__)


class _Indexer:
    """Observation → index for Discrete, MultiDiscrete and tuples of them (mixed radix)."""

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
        digits = _digits(observation)
        index = 0
        for digit, radix in zip(digits, self.radix, strict=True):
            index = index * radix + digit
        return index


def _digits(observation: Any) -> list[int]:
    if isinstance(observation, tuple):
        return [d for part in observation for d in _digits(part)]
    return [int(v) for v in np.asarray(observation).ravel()]


@dataclass
class _Fast:
    """What the compiled path needs: the model and the reward DFAs as one joint automaton."""

    model: TabularModel
    dfas: tuple[DFA, ...]
    observe_automata: bool
    cumulative: npt.NDArray[np.float64]
    single: npt.NDArray[np.int64]
    reward_delta: npt.NDArray[np.int64]
    reward_paid: npt.NDArray[np.float64]
    reward_initial: int
    view_delta: npt.NDArray[np.int64]
    view_initial: int
    initial: int
    spec_names: tuple[str, ...]
    fired: list[frozenset[str]]


def _fired(dfas: tuple[DFA, ...], names: tuple[str, ...]) -> list[frozenset[str]]:
    """For each joint state (as in :func:`nmrl.solve.joint_automaton`), the rewards it pays."""
    fired: list[frozenset[str]] = [frozenset()]
    for dfa, name in zip(dfas, names, strict=True):
        fired = [
            f | ({name} if dfa.accepting[q] else set()) for f in fired for q in range(dfa.n_states)
        ]
    return fired


def _fast_structure(env: gym.Env[Any, Any]) -> _Fast | None:
    """The fast path's view of ``env``, or None if it is not a built-in task."""
    chain: list[Any] = []
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if not isinstance(current, (gym.wrappers.OrderEnforcing, gym.wrappers.PassiveEnvChecker)):
            chain.append(current)
        current = current.env
    world = current
    if not hasattr(world, "tabular_model") or getattr(world, "new_layout_each_episode", False):
        return None
    product = None
    if chain and isinstance(chain[0], ProductObservation):
        product = chain.pop(0)
    nmr = chain.pop(0) if chain and isinstance(chain[0], NMRReward) else None
    if chain:
        return None
    if product is not None and (nmr is None or product.reward_spec != nmr.reward_spec):
        return None
    try:
        model = world.tabular_model()
    except NmrlError:
        return None
    initial = np.flatnonzero(model.initial)
    if initial.size != 1:
        return None
    dfas: tuple[DFA, ...] = nmr.automata if nmr is not None else ()
    values = [r.value for r in nmr.nmr_spec.rewards.values()] if nmr is not None else []
    names = tuple(nmr.nmr_spec.rewards) if nmr is not None else ()
    reward_delta, reward_paid, reward_initial = joint_automaton(dfas, values, len(model.alphabet))
    if product is not None:
        view_delta, view_initial = reward_delta, reward_initial
    else:
        view_delta, view_initial = np.zeros((1, len(model.alphabet)), dtype=np.int64), 0
    possible = model.probabilities > 0
    single = np.where(possible.sum(axis=2) == 1, possible.argmax(axis=2), -1)
    return _Fast(
        model=model,
        dfas=dfas,
        observe_automata=product is not None,
        cumulative=np.cumsum(model.probabilities, axis=2),
        single=single.astype(np.int64),
        reward_delta=reward_delta,
        reward_paid=reward_paid,
        reward_initial=reward_initial,
        view_delta=view_delta,
        view_initial=view_initial,
        initial=int(initial[0]),
        spec_names=names,
        fired=_fired(dfas, names),
    )


_NO_MASK = np.zeros(0, dtype=np.int64)
_NO_LOG = np.zeros((0, 7), dtype=np.int64)
_NO_LOG_REWARDS = np.zeros(0)


class TabularAgent:
    """What Q-learning and R-max share: tables over a discrete view, ε-greedy, two paths.

    On a built-in environment (``nmrl/NonMarkovianBandit-v0``,
    ``nmrl/RobotWorld-v0``, with an :class:`~nmrl.envs.NMRReward` wrapper and
    optionally a flattened or tuple :class:`~nmrl.envs.ProductObservation`
    above it) learning runs compiled on the environment's tabular model, with
    the environment's own random generator, so it gives exactly the steps the
    environment would; elsewhere it runs through ``env.step``. ``compiled``
    forces one or the other.

    The agent is *vanilla* when it sees the environment's state alone and an
    *oracle* when the product observation shows it the reward DFAs' states.
    Creating an agent resets the environment with the agent's seed; the
    environment then belongs to the agent (after compiled learning its own
    state is not the agent's).
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        seed: int = 0,
        gamma: float | None = None,
        epsilon_start: float = 0.9,
        epsilon_end: float = 0.1,
        epsilon_decay: float = 1e-6,
        compiled: bool | None = None,
    ) -> None:
        if not isinstance(env.action_space, spaces.Discrete):
            raise NmrlError(f"tabular agents need a Discrete action space, not {env.action_space}")
        self.env = env
        self.seed = seed
        discount = getattr(env.unwrapped, "default_discount", 0.99)
        self.gamma = float(discount if gamma is None else gamma)
        self.epsilon = (epsilon_start, epsilon_end, epsilon_decay)
        self.indexer = _Indexer(env.observation_space)
        self.n_actions = int(env.action_space.n)
        self.rng = np.random.default_rng(seed)
        self.steps = 0
        self.episodes = 0
        # The first reset seeds the environment (and draws a Robot World layout).
        self._observation: Any = env.reset(seed=seed)[0]
        self.fast = _fast_structure(env) if compiled is not False else None
        if compiled and self.fast is None:
            raise NmrlError("compiled=True needs a built-in environment with its reward spec")
        self._episode = np.zeros(5, dtype=np.int64)
        if self.fast is not None:
            f = self.fast
            self._episode[:] = (f.initial, 0, f.reward_initial, f.view_initial, 0)

    @property
    def compiled(self) -> bool:
        """Whether learning runs on the compiled fast path."""
        return self.fast is not None

    def epsilon_now(self) -> float:
        """The current exploration rate."""
        return float(K.epsilon_at(self.steps, *self.epsilon))

    def learn(self, total_steps: int) -> TabularAgent:
        """Run ``total_steps`` more environment steps of learning."""
        if total_steps < 0:
            raise NmrlError(f"total_steps must be >= 0, not {total_steps}")
        if self.fast is not None:
            self._learn_fast(total_steps)
        else:
            self._learn_python(total_steps)
        return self

    def _step_env(self, action: int) -> tuple[int, float, bool, bool]:
        """One real step: (next index, reward, terminated, truncated); resets at the end."""
        observation, reward, terminated, truncated, _ = self.env.step(action)
        x2 = self.indexer(observation)
        self.steps += 1
        if terminated or truncated:
            self.episodes += 1
            self._observation, _ = self.env.reset()
        else:
            self._observation = observation
        return x2, float(reward), bool(terminated), bool(truncated)

    def _learn_python(self, total_steps: int) -> None:
        raise NotImplementedError

    def _learn_fast(self, total_steps: int) -> None:
        raise NotImplementedError

    def action_values(self) -> npt.NDArray[np.float64]:
        """The table of action values the greedy policy reads, shape (views, actions)."""
        raise NotImplementedError

    def greedy_policy(self) -> GreedyPolicy:
        """The greedy policy of the current table, for :func:`nmrl.solve.policy_value`.

        Its automata are the reward DFAs for an oracle, none for a vanilla agent.
        """
        actions = np.argmax(self.action_values(), axis=1).astype(np.int64)
        automata = self.fast.dfas if self.fast is not None and self.fast.observe_automata else ()
        if self.fast is None:
            product = find_wrapper(self.env, ProductObservation)
            automata = product.automata if product is not None else ()
        return GreedyPolicy(actions, tuple(automata))

    def _model_args(self) -> tuple[Any, ...]:
        assert self.fast is not None
        f = self.fast
        m = f.model
        return (
            m.successors,
            f.cumulative,
            f.single,
            m.rewards,
            m.labels,
            m.terminal,
            f.initial,
            m.horizon or 0,
            f.reward_delta,
            f.reward_paid,
            f.reward_initial,
            f.view_delta,
            f.view_initial,
            _NO_MASK,
            _NO_MASK,
            _NO_MASK,
            _NO_MASK,
            _NO_LOG,
            _NO_LOG_REWARDS,
        )


def widen(
    successors: npt.NDArray[np.int64], counts: npt.NDArray[np.int64]
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """An R-max model with room for twice as many distinct successors per pair."""
    log.debug("R-max model widened to %d successors per pair", 2 * successors.shape[2])
    return (
        np.concatenate([successors, np.full_like(successors, -1)], axis=2),
        np.concatenate([counts, np.zeros_like(counts)], axis=2),
    )


def optimistic_value(env: gym.Env[Any, Any], gamma: float) -> float:
    """The most an episode can pay: the largest reward per step times the horizon.

    The reward per step is the sum of the spec's reward values (at least 1);
    without a step limit the horizon is 1/(1 - gamma).
    """
    nmr = find_wrapper(env, NMRReward)
    per_step = 1.0
    if nmr is not None:
        per_step = max(1.0, sum(r.value for r in nmr.nmr_spec.rewards.values()))
    horizon = getattr(env.unwrapped, "horizon", None)
    return per_step * (horizon if horizon else 1.0 / max(1e-9, 1.0 - gamma))


class QLearning(TabularAgent):
    """Tabular Q-learning with ε-greedy exploration annealed linearly.

    Parameters
    ----------
    env : gymnasium.Env
        A discrete environment (see :class:`TabularAgent`).
    seed : int
        Seeds the agent's generator and the environment's first reset.
    alpha : float
        The learning rate (0.1 in the paper).
    gamma : float, optional
        The discount; by default the environment's (``default_discount``), else 0.99.
    epsilon_start, epsilon_end, epsilon_decay : float
        ε falls by ``epsilon_decay`` per step from ``epsilon_start`` to
        ``epsilon_end`` (0.9 to 0.1 at 1e-6, as in the paper).
    bootstrap_truncated : bool
        Bootstrap from the next state when an episode is truncated by the step
        limit (the gymnasium convention; the state does not show the time, so
        treating the limit as terminal makes the targets inconsistent).
    initial_value : float
        The initial action values (0 in the paper). An optimistic value, such
        as the largest return, makes the agent try what it has not tried:
        with 0, oracle Q-learning on the bandit's reward 2 settles on a cycle
        that pays every 7 steps instead of every 5.
    compiled : bool, optional
        Force the fast path (True) or the Python path (False).

    References
    ----------
    C. J. C. H. Watkins and P. Dayan, "Q-learning", Machine Learning 8, 1992.
    Gaon & Brafman (2020), section 5.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> from nmrl.envs import ProductObservation
    >>> env = ProductObservation(
    ...     gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3"), flatten=True
    ... )
    >>> agent = QLearning(env, seed=0, epsilon_decay=1e-4).learn(20_000)
    >>> agent.compiled
    True
    >>> round(nmrl.solve.policy_value(env, agent.greedy_policy()), 4)
    5.4609
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        alpha: float = 0.1,
        bootstrap_truncated: bool = True,
        initial_value: float = 0.0,
        **kwargs: Any,
    ) -> None:
        super().__init__(env, **kwargs)
        self.alpha = alpha
        self.bootstrap_truncated = bootstrap_truncated
        self.q = np.full((self.indexer.n, self.n_actions), float(initial_value))

    def action_values(self) -> npt.NDArray[np.float64]:
        return self.q

    def _learn_python(self, total_steps: int) -> None:
        start, end, decay = self.epsilon
        for _ in range(total_steps):
            x = self.indexer(self._observation)
            a = K.choose(self.q, x, K.epsilon_at(self.steps, start, end, decay), self.rng)
            x2, reward, terminated, truncated = self._step_env(a)
            stop = terminated or (truncated and not self.bootstrap_truncated)
            K.q_update(self.q, x, a, reward, x2, stop, self.alpha, self.gamma)

    def _learn_fast(self, total_steps: int) -> None:
        assert self.fast is not None
        args: tuple[Any, ...] = (
            self.q,
            total_steps,
            -1,
            False,
            self.steps,
            self._episode,
            *self._model_args(),
            self.alpha,
            self.gamma,
            self.bootstrap_truncated,
            *self.epsilon,
            self.env.unwrapped.np_random,
            self.rng,
        )
        self.steps += K.qlearning_run(*args)
        self.episodes = int(self._episode[4])


class RMax(TabularAgent):
    """R-max with ε-greedy exploration, planning by value iteration on the known model.

    A pair (view, action) is *known* once it was tried ``known_threshold``
    times; unknown pairs are worth ``v_max``, the most an episode can pay, so
    the greedy policy seeks them out. The model is the empirical one of the
    known pairs. In an environment with a step limit (``env.unwrapped.horizon``)
    a plan is the finite-horizon dynamic program over that many steps;
    otherwise value iteration, warm-started, to convergence. Replanning is
    batched: a plan is made once ``replan_interval`` steps have passed since
    the last one and some pair has become known since. As in the paper's
    experiments, actions are ε-greedy with respect to the planned values.

    Parameters
    ----------
    env : gymnasium.Env
        A discrete environment (see :class:`TabularAgent`).
    known_threshold : int
        Visits after which a pair is known (K).
    v_max : float, optional
        The optimistic value; by default the largest reward per step (the sum
        of the spec's reward values, at least 1) times the horizon (or 1/(1-γ)).
    replan_interval : int
        Steps between plans, at the least.
    max_sweeps : int, optional
        Sweeps of value iteration per plan without a horizon (1000).
    seed, gamma, epsilon_start, epsilon_end, epsilon_decay, compiled
        As for :class:`QLearning`.

    References
    ----------
    R. I. Brafman and M. Tennenholtz, "R-max — a general polynomial time
    algorithm for near-optimal reinforcement learning", JMLR 3, 2002.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> from nmrl.envs import ProductObservation
    >>> env = ProductObservation(
    ...     gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3"), flatten=True
    ... )
    >>> agent = RMax(env, seed=0, epsilon_decay=1e-3, replan_interval=500).learn(5_000)
    >>> round(nmrl.solve.policy_value(env, agent.greedy_policy()), 4)
    5.4609
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        known_threshold: int = 10,
        v_max: float | None = None,
        replan_interval: int = 10_000,
        max_sweeps: int | None = None,
        **kwargs: Any,
    ) -> None:
        super().__init__(env, **kwargs)
        if known_threshold < 1:
            raise NmrlError(f"known_threshold must be at least 1, not {known_threshold}")
        horizon = getattr(env.unwrapped, "horizon", None)
        if v_max is None:
            v_max = optimistic_value(env, self.gamma)
        self.known_threshold = known_threshold
        self.v_max = float(v_max)
        self.replan_interval = replan_interval
        self.planning_horizon = int(horizon or 0)
        self.max_sweeps = int(max_sweeps or 1000)
        self.tolerance = 1e-9 * max(1.0, self.v_max)
        n = self.indexer.n
        width = self.fast.model.successors.shape[2] if self.fast is not None else 4
        self.q = np.full((n, self.n_actions), self.v_max)
        self.successors = np.full((n, self.n_actions, width), -1, dtype=np.int64)
        self.counts = np.zeros((n, self.n_actions, width), dtype=np.int64)
        self.visits = np.zeros((n, self.n_actions), dtype=np.int64)
        self.reward_sums = np.zeros((n, self.n_actions))
        self.ends = np.zeros(n, dtype=bool)
        self.visited = np.zeros(n, dtype=np.int64)
        self._schedule = np.zeros(4, dtype=np.int64)

    @property
    def plans(self) -> int:
        """How many times value iteration has run."""
        return int(self._schedule[2])

    def action_values(self) -> npt.NDArray[np.float64]:
        return self.q

    def _plan_args(self) -> tuple[Any, ...]:
        return (
            self.known_threshold,
            self.v_max,
            self.gamma,
            self.planning_horizon,
            self.max_sweeps,
            self.tolerance,
        )

    def _grow(self) -> None:
        self.successors, self.counts = widen(self.successors, self.counts)

    def _learn_python(self, total_steps: int) -> None:
        start, end, decay = self.epsilon
        for _ in range(total_steps):
            x = self.indexer(self._observation)
            a = K.choose(self.q, x, K.epsilon_at(self.steps, start, end, decay), self.rng)
            x2, reward, terminated, _ = self._step_env(a)
            while True:
                count = K.rmax_record(
                    self.successors, self.counts, self.visits, self.reward_sums, self.ends,
                    self.visited, self._schedule, x, a, reward, x2, terminated,
                )  # fmt: skip
                if count >= 0:
                    break
                self._grow()
            args: tuple[Any, ...] = (
                self.q, count, self._schedule, self.successors, self.counts, self.visits,
                self.reward_sums, self.ends, self.visited, *self._plan_args(),
                self.replan_interval,
            )  # fmt: skip
            K.rmax_after_step(*args)

    def _learn_fast(self, total_steps: int) -> None:
        assert self.fast is not None
        args: tuple[Any, ...] = (
            self.q,
            total_steps,
            -1,
            False,
            self.steps,
            self._episode,
            self._schedule,
            *self._model_args(),
            self.successors,
            self.counts,
            self.visits,
            self.reward_sums,
            self.ends,
            self.visited,
            *self._plan_args(),
            self.replan_interval,
            *self.epsilon,
            self.env.unwrapped.np_random,
            self.rng,
        )
        steps = K.rmax_run(*args)
        if steps < 0:
            raise NmrlError("R-max met more successors than the model has outcomes")
        self.steps += steps
        self.episodes = int(self._episode[4])
