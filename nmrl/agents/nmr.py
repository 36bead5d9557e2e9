"""Agents that learn the reward automata while they learn the policy (Algorithm 2: L*)."""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from nmrl.agents import _kernels as K
from nmrl.agents.tabular import QLearning, RMax, TabularAgent, _Indexer
from nmrl.automata import DFA, Alphabet
from nmrl.envs.wrappers import NMRReward, ProductObservation
from nmrl.errors import NmrlError
from nmrl.learn import EquivalenceQuery, LStar, MembershipQuery, TraceStore
from nmrl.solve import GreedyPolicy

__all__ = ["AGENTS", "LStarAgent", "make"]

log = logging.getLogger(__name__)

RL = Literal["qlearning", "rmax"]


class _Table:
    """A Q-learning table or an R-max model over a view of ``n`` states."""

    def __init__(self, rl: RL, n: int, n_actions: int, gamma: float, options: dict[str, Any]):
        self.rl = rl
        self.gamma = gamma
        if rl == "qlearning":
            self.alpha = float(options.get("alpha", 0.1))
            self.q = np.full((n, n_actions), float(options.get("initial_value", 0.0)))
        else:
            self.known = int(options.get("known_threshold", 10))
            self.v_max = float(options["v_max"])
            self.horizon = int(options.get("horizon", 0))
            self.replan_interval = int(options.get("replan_interval", 10_000))
            width = int(options.get("width", 4))
            self.q = np.full((n, n_actions), self.v_max)
            self.successors = np.full((n, n_actions, width), -1, dtype=np.int64)
            self.counts = np.zeros((n, n_actions, width), dtype=np.int64)
            self.visits = np.zeros((n, n_actions), dtype=np.int64)
            self.reward_sums = np.zeros((n, n_actions))
            self.ends = np.zeros(n, dtype=bool)
            self.visited = np.zeros(n, dtype=np.int64)
            self.schedule = np.zeros(4, dtype=np.int64)

    def update(self, x: int, a: int, reward: float, x2: int, terminated: bool) -> None:
        if self.rl == "qlearning":
            K.q_update(self.q, x, a, reward, x2, terminated, self.alpha, self.gamma)
            return
        while True:
            count = K.rmax_record(
                self.successors, self.counts, self.visits, self.reward_sums, self.ends,
                self.visited, self.schedule, x, a, reward, x2, terminated,
            )  # fmt: skip
            if count >= 0:
                break
            self.successors = np.concatenate(
                [self.successors, np.full_like(self.successors, -1)], axis=2
            )
            self.counts = np.concatenate([self.counts, np.zeros_like(self.counts)], axis=2)
        args: tuple[Any, ...] = (
            self.q, count, self.schedule, self.successors, self.counts, self.visits,
            self.reward_sums, self.ends, self.visited, self.known, self.v_max, self.gamma,
            self.horizon, 1000, 1e-9 * max(1.0, self.v_max), self.replan_interval,
        )  # fmt: skip
        K.rmax_after_step(*args)

    def plan(self) -> None:
        """Plan now (R-max after a replay); nothing for Q-learning."""
        if self.rl == "rmax":
            K.rmax_plan(
                self.q, self.successors, self.counts, self.visits, self.reward_sums, self.ends,
                self.visited, int(self.schedule[3]), self.known, self.v_max, self.gamma,
                self.horizon, 1000, 1e-9 * max(1.0, self.v_max),
            )  # fmt: skip
            self.schedule[:2] = 0


@dataclass
class _Episode:
    """One stored episode: what replay needs to rebuild the table on new automata."""

    states: list[int] = field(default_factory=list)
    actions: list[int] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    labels: list[int] = field(default_factory=list)
    terminated: bool = False


def _reward_names(env: gym.Env[Any, Any]) -> tuple[str, ...]:
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, NMRReward):
            return tuple(current.nmr_spec.rewards)
        current = current.env
    raise NmrlError("give the reward types (rewards=...) or an env with an NMRReward wrapper")


def _label_alphabet(env: gym.Env[Any, Any]) -> Alphabet:
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, NMRReward):
            return current.nmr_spec.alphabet
        current = current.env
    alphabet = getattr(current, "alphabet", None)
    if not isinstance(alphabet, Alphabet):
        raise NmrlError("give the label alphabet (alphabet=...) for this environment")
    return alphabet


class LStarAgent:
    """Q-learning or R-max on the product with automata that L* learns as it goes.

    Algorithm 2 of Gaon & Brafman (2020). One L* learner per reward type is
    driven by the agent: its membership queries are answered from the trace
    store when it can, otherwise by acting the query word out in the
    environment (choosing, at each step, the action that emits the next label)
    for up to ``attempts`` episodes, after which the word is answered
    negative, as in the paper; when the trace deviates, the episode goes on
    with the exploration policy. Equivalence queries are answered by the first
    stored word the hypothesis gets wrong, and otherwise by the first such word
    in a later episode. The RL algorithm learns all the while on the product
    of the environment's states with the current hypotheses; when a hypothesis
    changes, the table is rebuilt and every stored episode replayed through the
    new automata (section 4: Q-learning reinitialises and replays; R-max
    rebuilds its counts from the same transitions).

    The agent is told which reward types fired at each step (``info["nmr"]``)
    and nothing else about the rewards.

    Parameters
    ----------
    env : gymnasium.Env
        A discrete environment that emits ``info["label"]`` and ``info["nmr"]``.
    rl : {"qlearning", "rmax"}
        The RL algorithm.
    seed : int
        Seeds the agent and the environment's first reset.
    attempts : int
        Episodes spent trying to act out one membership query.
    schedule : {"prioritised", "interleaved"}
        With several reward types: serve the first learner's queries first, or
        take turns.
    rewards : sequence of str, optional
        The reward types (by default, those of the env's NMRReward spec).
    alphabet : Alphabet, optional
        The labels (by default, the spec's).
    replay_episodes : int
        How many recent episodes are kept for replay.
    gamma, epsilon_start, epsilon_end, epsilon_decay
        As for :class:`~nmrl.agents.QLearning`.
    **options
        For Q-learning ``alpha``, ``initial_value``; for R-max
        ``known_threshold``, ``v_max``, ``replan_interval``.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> agent = LStarAgent(env, seed=0, epsilon_decay=1e-4).learn(30_000)
    >>> spec = env.get_wrapper_attr("nmr_spec")
    >>> agent.automata[0].equivalent(spec.rewards["three_three_two"].dfa)
    True
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        rl: RL = "qlearning",
        seed: int = 0,
        attempts: int = 5,
        schedule: Literal["prioritised", "interleaved"] = "prioritised",
        rewards: Sequence[str] | None = None,
        alphabet: Alphabet | None = None,
        replay_episodes: int = 100_000,
        gamma: float | None = None,
        epsilon_start: float = 0.9,
        epsilon_end: float = 0.1,
        epsilon_decay: float = 1e-6,
        **options: Any,
    ) -> None:
        if rl not in ("qlearning", "rmax"):
            raise NmrlError(f"rl must be 'qlearning' or 'rmax', not {rl!r}")
        if schedule not in ("prioritised", "interleaved"):
            raise NmrlError(f"schedule must be 'prioritised' or 'interleaved', not {schedule!r}")
        if attempts < 1:
            raise NmrlError(f"attempts must be at least 1, not {attempts}")
        if not isinstance(env.action_space, spaces.Discrete):
            raise NmrlError(f"the agent needs a Discrete action space, not {env.action_space}")
        self.env = env
        self.rl = rl
        self.seed = seed
        self.attempts = attempts
        self.schedule = schedule
        self.rewards = tuple(rewards) if rewards is not None else _reward_names(env)
        self.alphabet = alphabet if alphabet is not None else _label_alphabet(env)
        self.gamma = float(
            getattr(env.unwrapped, "default_discount", 0.99) if gamma is None else gamma
        )
        self.epsilon = (epsilon_start, epsilon_end, epsilon_decay)
        self.indexer = _Indexer(env.observation_space)
        self.n_actions = int(env.action_space.n)
        self.rng = np.random.default_rng(seed)
        self.store = TraceStore(self.alphabet, self.rewards)
        self.learners = {r: LStar(self.alphabet, store=self.store, reward=r) for r in self.rewards}
        self._action_for: Callable[[str], int | None] = getattr(
            env.unwrapped, "action_for_label", lambda label: None
        )
        self._options = dict(options)
        if rl == "rmax":
            horizon = getattr(env.unwrapped, "horizon", None) or 0
            self._options.setdefault("horizon", horizon)
            if "v_max" not in self._options:
                span = horizon or 1.0 / max(1e-9, 1.0 - self.gamma)
                values = _reward_values(env)
                self._options["v_max"] = max(1.0, values) * span
        self._episodes: deque[_Episode] = deque(maxlen=replay_episodes)
        self._tried: dict[tuple[int, ...], int] = {}
        self._store_checked: dict[str, DFA] = {}
        self._turn = 0
        self.steps = 0
        self.episodes = 0
        self.hypothesis_changes = 0
        self._observation = env.reset(seed=seed)[0]
        self._automata = tuple(learner.hypothesis() for learner in self.learners.values())
        self._build()

    # -- the product with the hypotheses ---------------------------------------

    @property
    def automata(self) -> tuple[DFA, ...]:
        """The current hypotheses, one per reward type (in ``rewards`` order)."""
        return self._automata

    def _build(self) -> None:
        """A fresh table on the product with the current automata, then replay."""
        self._sizes = [d.n_states for d in self._automata]
        self._n_q = int(np.prod(self._sizes, dtype=np.int64))
        self._delta = [d.delta.tolist() for d in self._automata]
        self.table = _Table(
            self.rl, self.indexer.n * self._n_q, self.n_actions, self.gamma, self._options
        )
        for episode in self._episodes:
            q = [d.initial for d in self._automata]
            x = episode.states[0] * self._n_q + self._joint(q)
            for t, a in enumerate(episode.actions):
                q = [delta[qi][episode.labels[t]] for delta, qi in zip(self._delta, q, strict=True)]
                x2 = episode.states[t + 1] * self._n_q + self._joint(q)
                last = t == len(episode.actions) - 1
                self.table.update(x, a, episode.rewards[t], x2, last and episode.terminated)
                x = x2
        self.table.plan()

    def _joint(self, states: list[int]) -> int:
        index = 0
        for state, size in zip(states, self._sizes, strict=True):
            index = index * size + state
        return index

    # -- the learners ----------------------------------------------------------

    def _pump(self, episode_word: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        """Answer what can be answered now; rebuild if a hypothesis changed."""
        for reward, learner in self.learners.items():
            while True:
                query = learner.next_query()
                if query is None:
                    break
                if isinstance(query, MembershipQuery):
                    word = tuple(self.alphabet.encode(query.word).tolist())
                    if not word:  # never paid before the first step
                        learner.answer(query, False)
                        continue
                    if self._tried.get(word, 0) >= self.attempts:
                        learner.answer(query, False)
                        continue
                    break
                cex = self._counterexample(reward, query, episode_word, paid)
                if cex is None:
                    break
                learner.answer(query, self.alphabet.decode(cex))
        current = tuple(learner.hypothesis() for learner in self.learners.values())
        if any(a is not b for a, b in zip(current, self._automata, strict=True)):
            self._automata = current
            self.hypothesis_changes += 1
            log.info("new hypotheses: %s states", [d.n_states for d in current])
            self._build()

    def _counterexample(
        self,
        reward: str,
        query: EquivalenceQuery,
        episode_word: tuple[int, ...],
        paid: list[frozenset[str]],
    ) -> tuple[int, ...] | None:
        """A word ``query.hypothesis`` gets wrong: first from the whole store (once
        per hypothesis), then from each new episode."""
        dfa = query.hypothesis
        if dfa is not self._store_checked.get(reward):
            self._store_checked[reward] = dfa
            wrong = self.store.sample(reward).inconsistency(dfa)
            if wrong is not None:
                return tuple(self.alphabet.encode(wrong).tolist())
            return None
        state = dfa.initial
        accepting, delta = dfa.accepting, dfa.delta
        for t, symbol in enumerate(episode_word):
            state = int(delta[state, symbol])
            if bool(accepting[state]) != (reward in paid[t]):
                return episode_word[: t + 1]
        return None

    def _target(self) -> tuple[int, ...] | None:
        """The membership query word to act out in the next episode, if any."""
        waiting = []
        for learner in self.learners.values():
            query = learner.next_query()
            if isinstance(query, MembershipQuery):
                waiting.append(tuple(self.alphabet.encode(query.word).tolist()))
        if not waiting:
            return None
        if self.schedule == "interleaved":
            self._turn += 1
            return waiting[self._turn % len(waiting)]
        return waiting[0]

    # -- learning --------------------------------------------------------------

    def learn(self, total_steps: int) -> LStarAgent:
        """Run at least ``total_steps`` more environment steps (whole episodes)."""
        if total_steps < 0:
            raise NmrlError(f"total_steps must be >= 0, not {total_steps}")
        end = self.steps + total_steps
        while self.steps < end:
            self._episode()
        return self

    def _episode(self) -> None:
        target = self._target()
        following = target is not None
        episode = _Episode(states=[self.indexer(self._observation)])
        q = [d.initial for d in self._automata]
        x = episode.states[0] * self._n_q + self._joint(q)
        labels: list[int] = []
        paid: list[frozenset[str]] = []
        start, stop, decay = self.epsilon
        while True:
            action = None
            if following and target is not None and len(labels) < len(target):
                action = self._action_for(self.alphabet.names[target[len(labels)]])
                if action is None:
                    following = False
            if action is None:
                epsilon = K.epsilon_at(self.steps, start, stop, decay)
                action = K.choose(self.table.q, x, epsilon, self.rng)
            observation, reward, terminated, truncated, info = self.env.step(action)
            self.steps += 1
            label = self.alphabet.index(info["label"])
            labels.append(label)
            paid.append(frozenset(info.get("nmr", ())))
            if following and target is not None and labels[-1] != target[len(labels) - 1]:
                following = False
            if following and target is not None and len(labels) == len(target):
                following = False
            q = [delta[qi][label] for delta, qi in zip(self._delta, q, strict=True)]
            s2 = self.indexer(observation)
            x2 = s2 * self._n_q + self._joint(q)
            self.table.update(x, action, float(reward), x2, bool(terminated))
            episode.states.append(s2)
            episode.actions.append(action)
            episode.rewards.append(float(reward))
            episode.labels.append(label)
            x = x2
            if terminated or truncated:
                episode.terminated = bool(terminated)
                break
        self.episodes += 1
        self._episodes.append(episode)
        self._observation = self.env.reset()[0]
        self.store.add_indices(labels, paid)
        if target is not None and tuple(labels[: len(target)]) != target:
            self._tried[target] = self._tried.get(target, 0) + 1
        self._pump(tuple(labels), paid)

    def greedy_policy(self) -> GreedyPolicy:
        """The greedy policy on the product with the current hypotheses."""
        return GreedyPolicy(np.argmax(self.table.q, axis=1).astype(np.int64), self._automata)


def _reward_values(env: gym.Env[Any, Any]) -> float:
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, NMRReward):
            return float(sum(r.value for r in current.nmr_spec.rewards.values()))
        current = current.env
    return 1.0


def make(name: str, env: gym.Env[Any, Any], *, seed: int = 0, **options: Any) -> Any:
    """An agent by name: ``qlearning``, ``rmax``, ``qlearning+oracle``, ``rmax+oracle``,
    ``qlearning+lstar``, ``rmax+lstar``.

    The vanilla agents see the environment's state, the oracle agents the
    product with the true reward DFAs, the L* agents the product with the
    automata they learn.
    """
    if name not in AGENTS:
        raise NmrlError(f"no agent {name!r}; the agents are {', '.join(AGENTS)}")
    rl, _, automata = name.partition("+")
    cls: type[TabularAgent] = QLearning if rl == "qlearning" else RMax
    if automata == "":
        return cls(env, seed=seed, **options)
    if automata == "oracle":
        return cls(ProductObservation(env, flatten=True), seed=seed, **options)
    return LStarAgent(env, rl=rl, seed=seed, **options)  # type: ignore[arg-type]


#: The agents :func:`make` knows.
AGENTS = (
    "qlearning",
    "rmax",
    "qlearning+oracle",
    "rmax+oracle",
    "qlearning+lstar",
    "rmax+lstar",
)
