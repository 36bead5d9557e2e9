"""Agents that learn the reward automata while they learn the policy (Algorithms 1 and 2)."""

from __future__ import annotations

import logging
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from nmrl.agents import _kernels as K
from nmrl.agents.tabular import (
    QLearning,
    RMax,
    TabularAgent,
    _fast_structure,
    _Indexer,
    optimistic_value,
    widen,
)
from nmrl.automata import DFA, Alphabet
from nmrl.envs.wrappers import NMRReward, ProductObservation, find_wrapper
from nmrl.errors import LearningError, NmrlError
from nmrl.learn import EquivalenceQuery, LStar, MembershipQuery, Sample, TraceStore, edsm
from nmrl.learn.coverage import TransitionTests
from nmrl.solve import GreedyPolicy, joint_automaton
from nmrl.spec import Spec

__all__ = ["AGENTS", "AutomatonAgent", "EDSMAgent", "LStarAgent", "make"]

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
            self.grow()
        args: tuple[Any, ...] = (
            self.q, count, self.schedule, self.successors, self.counts, self.visits,
            self.reward_sums, self.ends, self.visited, self.known, self.v_max, self.gamma,
            self.horizon, 1000, 1e-9 * max(1.0, self.v_max), self.replan_interval,
        )  # fmt: skip
        K.rmax_after_step(*args)

    def replay(
        self,
        log: npt.NDArray[np.int64],
        rewards: npt.NDArray[np.float64],
        view_delta: npt.NDArray[np.int64],
        view_initial: int,
    ) -> bool:
        """Replay logged steps through a view automaton (compiled).

        Returns False if an R-max pair met more distinct successors than the
        model has room for: the caller starts again with a wider model.
        """
        if self.rl == "qlearning":
            K.replay(
                self.q, log, rewards, view_delta, view_initial, self.alpha, self.gamma, True,
                *_NO_MODEL, False,
            )  # fmt: skip
            return True
        args: tuple[Any, ...] = (
            self.q, log, rewards, view_delta, view_initial, 0.0, self.gamma, True,
            self.successors, self.counts, self.visits, self.reward_sums, self.ends,
            self.visited, self.schedule, True,
        )  # fmt: skip
        return bool(K.replay(*args) == 0)

    def grow(self) -> None:
        """Room for twice as many distinct successors per pair."""
        self.successors, self.counts = widen(self.successors, self.counts)

    def plan(self) -> None:
        """Plan now (R-max after a replay); nothing for Q-learning."""
        if self.rl == "rmax":
            K.rmax_plan(
                self.q, self.successors, self.counts, self.visits, self.reward_sums, self.ends,
                self.visited, int(self.schedule[3]), self.known, self.v_max, self.gamma,
                self.horizon, 1000, 1e-9 * max(1.0, self.v_max),
            )  # fmt: skip
            self.schedule[:2] = 0


_NO_MASK = np.zeros(0, dtype=np.int64)
#: The most steps one compiled segment runs (its log is 64 bytes a step).
_SEGMENT_STEPS = 250_000

_NO_MODEL = (
    np.zeros((0, 0, 0), dtype=np.int64),
    np.zeros((0, 0, 0), dtype=np.int64),
    np.zeros((0, 0), dtype=np.int64),
    np.zeros((0, 0)),
    np.zeros(0, dtype=bool),
    np.zeros(0, dtype=np.int64),
    np.zeros(4, dtype=np.int64),
)


@dataclass
class _Chunk:
    """Stored steps for replay: rows as :func:`nmrl.agents._kernels.qlearning_run` logs them."""

    log: npt.NDArray[np.int64]
    rewards: npt.NDArray[np.float64]
    episodes: int


def _spec_of(env: gym.Env[Any, Any]) -> Spec | None:
    nmr = find_wrapper(env, NMRReward)
    return nmr.nmr_spec if nmr is not None else None


def _reward_names(env: gym.Env[Any, Any]) -> tuple[str, ...]:
    spec = _spec_of(env)
    if spec is None:
        raise NmrlError("give the reward types (rewards=...) or an env with an NMRReward wrapper")
    return tuple(spec.rewards)


def _label_alphabet(env: gym.Env[Any, Any]) -> Alphabet:
    spec = _spec_of(env)
    alphabet = spec.alphabet if spec is not None else getattr(env.unwrapped, "alphabet", None)
    if not isinstance(alphabet, Alphabet):
        raise NmrlError("give the label alphabet (alphabet=...) for this environment")
    return alphabet


class AutomatonAgent:
    """What the agents that learn reward automata share.

    The RL algorithm (Q-learning or R-max) learns on the product of the
    environment's states with the current automata, one per reward type.
    Every episode is stored: its labels and paid reward types in a
    :class:`~nmrl.learn.TraceStore`, its transitions for replay. When an
    automaton changes, the table is rebuilt and every stored episode replayed
    through the new automata (Gaon & Brafman, section 4: Q-learning
    reinitialises and replays the traces; R-max rebuilds its counts from the
    same transitions, with the automata's δ). Subclasses decide when the
    automata change and what an episode tries to act out.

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
    rewards : sequence of str, optional
        The reward types (by default, those of the env's NMRReward spec).
    alphabet : Alphabet, optional
        The labels (by default, the spec's).
    replay_episodes : int
        How many recent episodes are kept for replay.
    gamma, epsilon_start, epsilon_end, epsilon_decay
        As for :class:`~nmrl.agents.QLearning`.
    store : TraceStore, optional
        Start from (and add to) this trace store.
    compiled : bool, optional
        Force the compiled path between learner calls (True) or the Python
        path (False); by default compiled on the built-in environments.
    **options
        For Q-learning ``alpha``, ``initial_value``; for R-max
        ``known_threshold``, ``v_max``, ``replan_interval``.

    Attributes
    ----------
    mismatch : bool
        Whether some step since the automata last changed (or since an
        :class:`EDSMAgent` last learned) was paid otherwise than they predict.
    mismatch_step : int or None
        The earliest step of an episode (1-based) at which that happened.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        rl: RL = "qlearning",
        seed: int = 0,
        rewards: Sequence[str] | None = None,
        alphabet: Alphabet | None = None,
        replay_episodes: int = 100_000,
        gamma: float | None = None,
        epsilon_start: float = 0.9,
        epsilon_end: float = 0.1,
        epsilon_decay: float = 1e-6,
        store: TraceStore | None = None,
        compiled: bool | None = None,
        **options: Any,
    ) -> None:
        if rl not in ("qlearning", "rmax"):
            raise NmrlError(f"rl must be 'qlearning' or 'rmax', not {rl!r}")
        if not isinstance(env.action_space, spaces.Discrete):
            raise NmrlError(f"the agent needs a Discrete action space, not {env.action_space}")
        self.env = env
        self.rl = rl
        self.seed = seed
        self.rewards = tuple(rewards) if rewards is not None else _reward_names(env)
        self.alphabet = alphabet if alphabet is not None else _label_alphabet(env)
        self.gamma = float(
            getattr(env.unwrapped, "default_discount", 0.99) if gamma is None else gamma
        )
        self.epsilon = (epsilon_start, epsilon_end, epsilon_decay)
        self.indexer = _Indexer(env.observation_space)
        self.n_actions = int(env.action_space.n)
        self.rng = np.random.default_rng(seed)
        self.store = store if store is not None else TraceStore(self.alphabet, self.rewards)
        self._action_for: Callable[[str], int | None] = getattr(
            env.unwrapped, "action_for_label", lambda label: None
        )
        self._options = dict(options)
        # The action that emits each label (-1: none), for acting out words.
        self._label_actions = np.array(
            [-1 if (a := self._action_for(name)) is None else a for name in self.alphabet.names],
            dtype=np.int64,
        )
        if rl == "rmax":
            horizon = getattr(env.unwrapped, "horizon", None) or 0
            self._options.setdefault("horizon", horizon)
            if "v_max" not in self._options:
                self._options["v_max"] = optimistic_value(env, self.gamma)
        self.replay_episodes = replay_episodes
        self.mismatch = False
        self.mismatch_step: int | None = None
        # The environment's state before each step of the last episode.
        self._last_states = np.zeros(0, dtype=np.int64)
        self._chunks: deque[_Chunk] = deque()
        self._stored_episodes = 0
        self.steps = 0
        self.episodes = 0
        self.hypothesis_changes = 0
        self._observation = env.reset(seed=seed)[0]
        self.fast = _fast_structure(env) if compiled is not False else None
        if self.fast is not None and tuple(self.fast.spec_names) != self.rewards:
            self.fast = None
        if compiled and self.fast is None:
            raise NmrlError("compiled=True needs a built-in environment with its reward spec")
        if self.fast is not None:
            f = self.fast
            self._episode_state = np.array([f.initial, 0, f.reward_initial, 0, 0], dtype=np.int64)
            # A step has at most as many distinct successors as the model has outcomes.
            width = int(f.model.successors.shape[2])
            self._options["width"] = max(width, int(self._options.get("width", 4)))
        self._automata: tuple[DFA, ...] = tuple(DFA.empty(self.alphabet) for _ in self.rewards)
        self._build()

    def _switch(self, automata: tuple[DFA, ...]) -> None:
        """Move to the product with new automata (if any changed)."""
        if any(a is not b for a, b in zip(automata, self._automata, strict=True)):
            self._automata = automata
            self._clear_mismatch()
            self.hypothesis_changes += 1
            log.info("new automata: %s states", [d.n_states for d in automata])
            self._build()

    def _clear_mismatch(self) -> None:
        self.mismatch = False
        self.mismatch_step = None

    def _mismatched(self, step: int) -> None:
        """A step ``step`` steps into an episode was paid otherwise than predicted."""
        self.mismatch = True
        if self.mismatch_step is None or step < self.mismatch_step:
            self.mismatch_step = step

    def _target(self) -> tuple[int, ...] | None:
        """A word to act out in the next episode; none by default."""
        return None

    def _after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        """Update the automata after an episode; subclasses decide how."""

    # -- the product with the hypotheses ---------------------------------------

    @property
    def automata(self) -> tuple[DFA, ...]:
        """The current hypotheses, one per reward type (in ``rewards`` order)."""
        return self._automata

    def _build(self) -> None:
        """A fresh table on the product with the current automata, then replay."""
        values = [0.0] * len(self._automata)
        self._view_delta, _, self._view_initial = joint_automaton(
            self._automata, values, len(self.alphabet)
        )
        self._n_q = int(self._view_delta.shape[0])
        while True:
            self.table = _Table(
                self.rl, self.indexer.n * self._n_q, self.n_actions, self.gamma, self._options
            )
            if all(
                self.table.replay(c.log, c.rewards, self._view_delta, self._view_initial)
                for c in self._chunks
            ):
                break
            self._options["width"] = 2 * int(self._options.get("width", 4))
        # Which reward types each view state says are paid, as bits in ``rewards`` order.
        bits = [float(1 << i) for i in range(len(self._automata))]
        self._view_mask = joint_automaton(self._automata, bits, len(self.alphabet))[1].astype(
            np.int64
        )
        self.table.plan()
        if self.fast is not None:
            self._paid_masks = np.array([self._mask(p) for p in self.fast.fired], dtype=np.int64)

    def _mask(self, paid: frozenset[str]) -> int:
        return sum(1 << i for i, r in enumerate(self.rewards) if r in paid)

    def _keep(self, chunk: _Chunk) -> None:
        """Store steps for replay, dropping the oldest beyond ``replay_episodes``."""
        self._chunks.append(chunk)
        self._stored_episodes += chunk.episodes
        while self._stored_episodes - self._chunks[0].episodes >= self.replay_episodes:
            self._stored_episodes -= self._chunks.popleft().episodes

    # -- learning --------------------------------------------------------------

    def learn(self, total_steps: int) -> AutomatonAgent:
        """Run at least ``total_steps`` more environment steps (whole episodes)."""
        if total_steps < 0:
            raise NmrlError(f"total_steps must be >= 0, not {total_steps}")
        end = self.steps + total_steps
        while self.steps < end:
            target = self._target()
            greedy = target is None and self._greedy_next()
            if self.fast is not None:
                self._segment(end - self.steps, target, greedy)
            else:
                self._episode(target, greedy)
        return self

    def _greedy_next(self) -> bool:
        """Whether the next episode follows the greedy policy (exploring only at
        the final rate ``epsilon_end``)."""
        return False

    #: Whether the RL algorithm learns from greedy episodes (see EDSMAgent).
    learn_from_greedy = True

    def _schedule(self, greedy: bool) -> tuple[float, float, float]:
        """The exploration schedule of an episode: the agent's, or for a greedy
        episode a constant ``epsilon_end``."""
        return (self.epsilon[1], self.epsilon[1], 0.0) if greedy else self.epsilon

    def _until_hook(self) -> tuple[int, bool]:
        """How long the compiled path may run before the automata may change:
        at most this many episodes (0: no limit), and whether to stop after the
        first episode with a mismatch. By default one episode."""
        return 1, False

    def _segment(
        self, steps: int, target: tuple[int, ...] | None = None, greedy: bool = False
    ) -> None:
        """Episodes on the compiled path, up to the next point the automata may
        change; with a ``target``, one episode that tries to act it out; with
        ``greedy``, one episode of the greedy policy (at the final exploration
        rate)."""
        assert self.fast is not None
        f, m = self.fast, self.fast.model
        horizon = m.horizon or 0
        special = target is not None or greedy
        learns = self.learn_from_greedy or not greedy
        episodes, watch = (1, False) if special else self._until_hook()
        epsilon = self._schedule(greedy)
        to_follow = (_NO_MASK, _NO_MASK)
        if target is not None:
            followed = np.array(target, dtype=np.int64)
            to_follow = (self._label_actions[followed], followed)
        steps = min(steps, _SEGMENT_STEPS)  # bounds the log's memory
        if episodes > 0:
            steps = min(steps, episodes * horizon)
        size = steps + horizon
        rows = np.zeros((size, 7), dtype=np.int64)
        rewards = np.zeros(size)
        state = self._episode_state
        state[3] = self._view_initial
        before = int(state[4])
        masks = self._paid_masks
        watched = (masks, self._view_mask) if watch else (_NO_MASK, _NO_MASK)
        common = (
            m.successors, f.cumulative, f.single, m.rewards, m.labels, m.terminal, f.initial,
            horizon, f.reward_delta, f.reward_paid, f.reward_initial, self._view_delta,
            self._view_initial, *watched, *to_follow, rows, rewards,
        )  # fmt: skip
        t = self.table
        if self.rl == "qlearning":
            args: tuple[Any, ...] = (
                t.q, steps, before + episodes if episodes else 0, True, self.steps, state,
                *common, t.alpha if learns else 0.0,
                t.gamma, True, *epsilon, self.env.unwrapped.np_random, self.rng,
            )  # fmt: skip
            done = K.qlearning_run(*args)
        else:
            args = (
                t.q, steps, before + episodes if episodes else 0, True, self.steps, state,
                t.schedule, *common,
                t.successors, t.counts, t.visits, t.reward_sums, t.ends, t.visited, t.known,
                t.v_max, t.gamma, t.horizon, 1000, 1e-9 * max(1.0, t.v_max),
                t.replan_interval, *epsilon, self.env.unwrapped.np_random, self.rng,
            )  # fmt: skip
            done = K.rmax_run(*args)
            if done < 0:
                raise NmrlError("R-max met more successors than the model has outcomes")
        self.steps += done
        finished = int(state[4]) - before
        self.episodes += finished
        rows, rewards = rows[:done], rewards[:done]
        ends = np.flatnonzero(rows[:, 4] > 0) + 1
        if not ends.size:  # only without a step limit: an episode still running
            raise NmrlError("the compiled path needs an environment with a step limit")
        wrong = np.flatnonzero(masks[rows[:, 5]] != self._view_mask[rows[:, 6]])
        if wrong.size:
            starts = np.concatenate(([0], ends[:-1]))
            episode_of = np.searchsorted(ends, wrong, side="right")
            self._mismatched(int((wrong - starts[episode_of]).min()) + 1)
        for labels, reward_states in zip(
            np.split(rows[: ends[-1], 2], ends[:-1]),
            np.split(rows[: ends[-1], 5], ends[:-1]),
            strict=True,
        ):
            paid = [f.fired[r] for r in reward_states.tolist()]
            self.store.add_indices(labels.tolist(), paid)
        if learns:
            self._keep(_Chunk(rows[: ends[-1]].copy(), rewards[: ends[-1]].copy(), finished))
        word = tuple(labels.tolist())
        last = int(ends[-2]) if ends.size > 1 else 0
        self._last_states = rows[last : ends[-1], 0].copy()
        if target is not None and word[: len(target)] != target:
            self._failed(target)
        if finished:
            self._after_episode(word, paid)

    def _episode(self, target: tuple[int, ...] | None, greedy: bool = False) -> None:
        """One episode on the Python path (through ``env.step``), acting out
        ``target``, or following the greedy policy."""
        if self.fast is not None:  # keep the compiled path's state in step
            self._episode_state[4] += 1
        following = target is not None
        s = self.indexer(self._observation)
        v = self._view_initial
        x = s * self._n_q + v
        labels: list[int] = []
        paid: list[frozenset[str]] = []
        rows: list[list[int]] = []
        rewards: list[float] = []
        start, stop, decay = self._schedule(greedy)
        learns = self.learn_from_greedy or not greedy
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
            v = int(self._view_delta[v, label])
            if self._mask(paid[-1]) != self._view_mask[v]:
                self._mismatched(len(labels))
            s2 = self.indexer(observation)
            x2 = s2 * self._n_q + v
            if learns:
                self.table.update(x, action, float(reward), x2, bool(terminated))
            end = 2 if terminated else 1 if truncated else 0
            rows.append([s, action, label, s2, end, 0, v])
            rewards.append(float(reward))
            s, x = s2, x2
            if terminated or truncated:
                break
        self.episodes += 1
        self._last_states = np.array([row[0] for row in rows], dtype=np.int64)
        if learns:
            self._keep(_Chunk(np.array(rows, dtype=np.int64), np.array(rewards), 1))
        self._observation = self.env.reset()[0]
        self.store.add_indices(labels, paid)
        if target is not None and tuple(labels[: len(target)]) != target:
            self._failed(target)
        self._after_episode(tuple(labels), paid)

    def _failed(self, target: tuple[int, ...]) -> None:
        """An episode tried to act out ``target`` and deviated."""

    def greedy_policy(self) -> GreedyPolicy:
        """The greedy policy on the product with the current hypotheses."""
        return GreedyPolicy(np.argmax(self.table.q, axis=1).astype(np.int64), self._automata)


class LStarAgent(AutomatonAgent):
    """Q-learning or R-max on the product with automata that L* learns as it goes.

    Algorithm 2 of Gaon & Brafman (2020). One L* learner per reward type is
    driven by the agent: its membership queries are answered from the trace
    store when it can, otherwise by acting the query word out in the
    environment (choosing, at each step, the action that emits the next label)
    for up to ``attempts`` episodes, after which the word is answered
    negative, as in the paper; when the trace deviates, the episode goes on
    with the exploration policy. Equivalence queries are answered by the first
    stored word the hypothesis gets wrong, and otherwise by the first such word
    in a later episode. See :class:`AutomatonAgent` for the rest.

    A word that cannot be acted out is not known to be negative: in a world
    where moves slip or hit walls, most long query words are never emitted,
    and many of them would be paid (on Robot World reward 1, two thirds of the
    forced negatives of the first 3M steps). Forcing them negative makes L*
    learn where the agent *can* go instead of what is paid, into automata of
    50 to 170 states. So by default (``unknown="passive"``) such a word is
    answered as a passive model of the stored traces labels it: the DFA that
    EDSM learns from every stored prefix (with :class:`EDSMAgent`'s state
    cap and retries), relearned when the store shows it wrong: it agrees with
    every answer the environment gave, so the answers L* gets stay those of
    one small automaton. Where the
    environment can act a word out, the answer is the environment's; where it
    cannot, any answer is consistent with everything the agent will ever see,
    and the passive model's keeps the hypothesis small. ``unknown="negative"``
    is the paper's rule.

    Parameters
    ----------
    env, rl, seed, rewards, alphabet, replay_episodes, gamma, epsilon_start, epsilon_end, \
epsilon_decay, **options
        As for :class:`AutomatonAgent`.
    attempts : int
        Episodes spent trying to act out one membership query.
    schedule : {"prioritised", "interleaved"}
        With several reward types: serve the first learner's queries first, or
        take turns.
    unknown : {"passive", "negative"}
        How a word still not acted out after ``attempts`` episodes is answered:
        as the passive model labels it, or negative (the paper). Without any
        paid trace in the store yet, the passive answer is negative too.
    max_states, retries
        For the passive model, as for :class:`EDSMAgent`.
    max_relearn_every : int
        The passive model is relearned at most every 10 episodes at first;
        the gap doubles, up to this many, while each new model is seen wrong
        again within it.

    Attributes
    ----------
    restarts : int
        Times a learner started again: because a word it had been answered
        (after ``attempts`` failed tries) turned out to be labelled otherwise,
        or because the passive model changed after it had answered some.
    guessed : int
        Membership queries answered without the environment (after
        ``attempts`` failed tries).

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
        attempts: int = 5,
        schedule: Literal["prioritised", "interleaved"] = "prioritised",
        unknown: Literal["passive", "negative"] = "passive",
        max_states: int = 20,
        retries: int = 20,
        max_relearn_every: int = 640,
        **kwargs: Any,
    ) -> None:
        if schedule not in ("prioritised", "interleaved"):
            raise NmrlError(f"schedule must be 'prioritised' or 'interleaved', not {schedule!r}")
        if unknown not in ("passive", "negative"):
            raise NmrlError(f"unknown must be 'passive' or 'negative', not {unknown!r}")
        if attempts < 1:
            raise NmrlError(f"attempts must be at least 1, not {attempts}")
        if max_relearn_every < 1:
            raise NmrlError(f"max_relearn_every must be at least 1, not {max_relearn_every}")
        self.attempts = attempts
        self.schedule = schedule
        self.unknown = unknown
        self.max_states = max_states
        self.retries = retries
        self.max_relearn_every = max_relearn_every
        self.guessed = 0
        # Per reward type: the passive model, the store's size and the episode
        # when it was learned, and the least gap before learning it again.
        self._passive: dict[str, tuple[DFA, int, int]] = {}
        self._passive_gap: dict[str, int] = {}
        self._guessed_by: dict[str, DFA | None] = {}
        self._tried: dict[tuple[int, ...], int] = {}
        self._store_checked: dict[str, DFA] = {}
        self._turn = 0
        self._encoded: dict[int, tuple[MembershipQuery, tuple[int, ...]]] = {}
        self.restarts = 0
        super().__init__(env, **kwargs)
        self.learners = {r: LStar(self.alphabet, store=self.store, reward=r) for r in self.rewards}
        self._automata = tuple(learner.hypothesis() for learner in self.learners.values())

    def _indices(self, query: MembershipQuery) -> tuple[int, ...]:
        """The symbol indices of a query's word (a learner hands the same query
        object until it is answered, so one encoding serves every look)."""
        cached = self._encoded.get(id(query))
        if cached is not None and cached[0] is query:
            return cached[1]
        word = tuple(self.alphabet.encode(query.word).tolist())
        if len(self._encoded) > 64:
            self._encoded.clear()
        self._encoded[id(query)] = (query, word)
        return word

    def _failed(self, target: tuple[int, ...]) -> None:
        self._tried[target] = self._tried.get(target, 0) + 1

    def _until_hook(self) -> tuple[int, bool]:
        # Only an equivalence query waits (no word to act out): its
        # counterexample is the first episode the hypotheses get wrong.
        return 0, True

    def _after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        self._pump(labels, paid)

    # -- the learners ----------------------------------------------------------

    def _pump(self, episode_word: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        """Answer what can be answered now; rebuild if a hypothesis changed."""
        for reward, learner in self.learners.items():
            while True:
                query = learner.next_query()
                if query is None:
                    break
                if isinstance(query, MembershipQuery):
                    word = self._indices(query)
                    if not word:  # never paid before the first step
                        learner.answer(query, False)
                        continue
                    if self._tried.get(word, 0) >= self.attempts:
                        model = self._passive_model(reward) if self.unknown == "passive" else None
                        if self._guessed_by.get(reward, model) is not model:
                            # Earlier guesses came from another model: start
                            # again, so that every answer is of one automaton.
                            # Words tried before are not acted out again.
                            learner = self._restart(reward, "the passive model changed")
                        self._guessed_by[reward] = model
                        self.guessed += 1
                        learner.answer(query, model is not None and model.accepts_indices(word))
                        continue
                    break
                cex = self._counterexample(reward, query, episode_word, paid)
                if cex is None:
                    break
                try:
                    learner.answer(query, self.alphabet.decode(cex))
                except LearningError:
                    # The counterexample contradicts an earlier answer: a word
                    # answered without the environment (after ``attempts``
                    # failures) was labelled otherwise after all. Start this
                    # learner again; the store now knows better.
                    learner = self._restart(reward, "an answer given unseen was wrong")
        self._switch(tuple(learner.hypothesis() for learner in self.learners.values()))

    def _restart(self, reward: str, why: str) -> LStar:
        log.info("L* for %s restarts: %s", reward, why)
        self.restarts += 1
        self._guessed_by.pop(reward, None)
        learner = self.learners[reward] = LStar(self.alphabet, store=self.store, reward=reward)
        return learner

    def _passive_model(self, reward: str) -> DFA | None:
        """EDSM's DFA of the stored traces for ``reward``, relearned when the
        store has grown, the gap has passed and the store shows it wrong."""
        if self.store.n_positive_traces == 0:
            return None
        held = self._passive.get(reward)
        gap = self._passive_gap.get(reward, 10)
        if held is not None:
            model, nodes, episode = held
            if nodes == self.store.n_nodes or self.episodes - episode < gap:
                return model
            if self.store.inconsistency(model, reward) is None:
                self._passive[reward] = (model, self.store.n_nodes, episode)
                return model
            # Seen wrong within twice its gap: wait longer before the next one.
            if self.episodes - episode <= 2 * gap:
                self._passive_gap[reward] = min(2 * gap, self.max_relearn_every)
        learned = _edsm_retrying(self.store.sample(reward), reward, self.max_states, self.retries)
        if learned is None:
            if held is not None:
                self._passive[reward] = (held[0], self.store.n_nodes, self.episodes)
            return held[0] if held is not None else None
        log.info("passive model for %s: %d states", reward, learned[0].n_states)
        self._passive[reward] = (learned[0], self.store.n_nodes, self.episodes)
        return learned[0]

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
            return self.store.inconsistency(dfa, reward)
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
                waiting.append(self._indices(query))
        if not waiting:
            return None
        if self.schedule == "interleaved":
            self._turn += 1
            return waiting[self._turn % len(waiting)]
        return waiting[0]


class EDSMAgent(AutomatonAgent):
    """Q-learning or R-max on the product with automata that EDSM learns from stored traces.

    Algorithm 1 of Gaon & Brafman (2020). Once at least ``min_positive``
    stored traces paid some reward, one DFA per reward type is learned with
    :func:`nmrl.learn.edsm` from the stored prefixes, and the agent moves to
    the product with them (see :class:`AutomatonAgent`). It learns again when
    its automata are seen wrong (or, as in the paper, after every batch of
    ``relearn_every`` episodes: ``relearn="always"``). The paper's practical
    limits are options, on by default: at most ``max_states`` states (more is a failure, and the old
    automaton stays), ``retries`` with halved negative lengths, a FIFO of at
    most ``max_negatives`` negative traces, and stored traces cut at the
    length of the shortest positive prefix times ``length_factor`` (None: no
    cut).

    Parameters
    ----------
    env, rl, seed, rewards, alphabet, replay_episodes, gamma, epsilon_start, epsilon_end, \
epsilon_decay, **options
        As for :class:`AutomatonAgent`.
    relearn_every : int
        Episodes between learning attempts, at the least (a batch of trials).
    max_relearn_every : int, optional
        With ``relearn="on_mismatch"``: while each new automaton is seen wrong
        within the current gap, the gap doubles, up to this many episodes; it
        halves again while automata last more than twice as long. Each attempt
        costs a pass over the store, and an automaton that is wrong at once
        gains little from being relearned at once: more evidence makes the
        next one better. None: ``relearn_every`` always.
    min_positive : int
        Positive traces needed before the first attempt.
    max_states, retries : int
        Passed to :func:`nmrl.learn.edsm`.
    max_negatives : int, optional
        The FIFO bound on stored negative traces.
    length_factor : float, optional
        Cut stored traces at this multiple of the shortest positive prefix.
    search : int
        Passed to :func:`nmrl.learn.edsm` (0: greedy EDSM).
    relearn : {"on_mismatch", "always"}
        Once something was learned, learn again only when some step since the
        last learning was paid otherwise than the automata predict (the
        default), or at every batch, as the paper does. Steps the current
        automata explain add evidence but no reason to change them, and the
        errors that do trigger learning are those of the agent's own policy:
        the automata get corrected where the policy goes. Relearning at every
        batch costs a pass over the whole store each time, which grows with
        it (on Robot World, more than 10x slower over a few million steps).
        With ``"on_mismatch"`` the compiled path runs until the first episode
        the automata get wrong, and ``relearn_every`` is the least number of
        episodes between two attempts.
    extend_length : bool
        Let the length cut grow to cover the earliest step of an episode at
        which the automata were seen wrong: otherwise an error beyond the cut
        is never stored, so no relearning can fix it.
    probe_every : int
        Once something was learned, every ``probe_every``-th episode is a
        probe (0: none), which acts out a word chosen by ``probe`` and then
        explores as usual. A wrong automaton the policy agrees with never
        shows a mismatch on the policy's own traces; a probe tries, next to
        them, what nothing has tried yet. Needs ``env.unwrapped.action_for_label``.
    eager_probes : int
        With ``probe="tests"``: after each change of the automata, up to this
        many probes come every other episode (the episodes alternate between
        the greedy policy and probes), until one finds no test left to make;
        then every ``probe_every``-th. A new automaton is most likely wrong,
        and the few tests a small one needs are made at once; the bound keeps
        a large one from turning most episodes into probes.
    probe_from : {"greedy", "previous"}
        With ``"greedy"`` (and ``probe_every`` at least 2) the episode before
        each probe follows the greedy policy, exploring only at the final
        rate ``epsilon_end``, so that probes deviate from what the policy
        does; with ``"previous"`` the probe follows whatever the previous
        episode was (under heavy exploration, a nearly random word). Fully
        greedy episodes (no exploration at all) lock Q-learning in: with
        initial values below the true ones, the actions it takes gain value
        and the others never catch up.
    probe : {"tests", "deviation"}
        What a probe acts out. ``"tests"`` (the default): conformance tests of
        the automata where the greedy episode went
        (:meth:`~nmrl.learn.coverage.TransitionTests.untested`). For a state
        ``q`` of the joint automaton, the first prefix of that episode that
        reaches it, a symbol ``b``, then the shortest word separating
        ``δ(q, b)`` from some other state ``q2``, for a triple ``(q, b, q2)``
        that no stored prefix has tested yet; first the triples that would
        change the greedy action at ``q`` if ``b`` led to ``q2``, the shortest
        first; then further tests chained on, up to the greedy episode's
        length and the store's cut. A wrong transition whose error shows only
        a few steps later (two labels off the policy's path, say) is found by
        a test and by no single deviation. ``"deviation"``: the greedy
        episode's labels up to their shortest deviation that no stored trace
        shows (:meth:`~nmrl.learn.TraceStore.unseen_deviation`); it is also
        what ``"tests"`` falls back on once every test was made. Either way, a
        probe or greedy episode that is first to show the automata wrong is
        learned from at once, whatever the gap since the last attempt.
    chain_tests : bool
        With ``probe="tests"``, chain further tests on after the first.
    max_test_states : int
        Test probes only while the joint automaton has at most this many
        states; beyond, deviations. A large product has many untested
        triples, its tests keep showing it wrong, and each time EDSM learns
        again from the whole store: on Robot World reward 4 (two reward
        types, 80–100 joint states) one seed's first 900k steps took 48 s with
        the bound and more than 150 s without (profiled: EDSM's merging most
        of it, marking what is tested a tenth).
    learn_from_greedy : bool, optional
        Whether the RL algorithm learns from the greedy episodes before
        probes (they are stored for the automaton learner either way). By
        default R-max does and Q-learning does not: with initial values below
        the true ones, Q-learning would grow the values of the actions the
        greedy policy takes, and those of a policy chosen under wrong automata
        stay ahead long after the automata are right. R-max's counts have no
        such bias; False is for Q-learning only.

    Attributes
    ----------
    learned : bool
        Whether a learning attempt was made.
    probes : int
        Probe episodes so far.
    samples : dict of str to Sample
        Per reward type, the sample the current automaton was learned from
        (after the retries' cuts); the automaton is consistent with it.
    failures : int
        Learning attempts that needed more than ``max_states`` states.

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> agent = EDSMAgent(env, seed=0, epsilon_decay=1e-4).learn(20_000)
    >>> agent.automata[0].n_states > 1
    True
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        *,
        relearn_every: int = 10,
        max_relearn_every: int | None = 640,
        min_positive: int = 3,
        max_states: int = 20,
        retries: int = 20,
        max_negatives: int | None = 5000,
        length_factor: float | None = 2.0,
        search: int = 0,
        relearn: Literal["always", "on_mismatch"] = "on_mismatch",
        extend_length: bool = True,
        probe_every: int = 4,
        eager_probes: int = 16,
        probe_from: Literal["greedy", "previous"] = "greedy",
        probe: Literal["deviation", "tests"] = "tests",
        chain_tests: bool = True,
        max_test_states: int = 32,
        learn_from_greedy: bool | None = None,
        **kwargs: Any,
    ) -> None:
        if relearn not in ("always", "on_mismatch"):
            raise NmrlError(f"relearn must be 'always' or 'on_mismatch', not {relearn!r}")
        self.relearn = relearn
        if relearn_every < 1:
            raise NmrlError(f"relearn_every must be at least 1, not {relearn_every}")
        self.relearn_every = relearn_every
        if max_relearn_every is not None and max_relearn_every < relearn_every:
            raise NmrlError(
                f"max_relearn_every ({max_relearn_every}) must be at least relearn_every "
                f"({relearn_every})"
            )
        self.max_relearn_every = max_relearn_every or relearn_every
        self._gap = relearn_every
        self.min_positive = min_positive
        self.max_states = max_states
        self.retries = retries
        self.length_factor = length_factor
        self.search = search
        self.extend_length = extend_length
        if probe_every < 0:
            raise NmrlError(f"probe_every must be >= 0, not {probe_every}")
        self.probe_every = probe_every
        if eager_probes < 0:
            raise NmrlError(f"eager_probes must be >= 0, not {eager_probes}")
        self.eager_probes = eager_probes
        self._eager_left = eager_probes
        if probe_from not in ("greedy", "previous"):
            raise NmrlError(f"probe_from must be 'greedy' or 'previous', not {probe_from!r}")
        self.probe_from = probe_from
        if probe not in ("deviation", "tests"):
            raise NmrlError(f"probe must be 'deviation' or 'tests', not {probe!r}")
        self.probe = probe
        self.chain_tests = chain_tests
        self.max_test_states = max_test_states
        self._tests: TransitionTests | None = None
        self._greedy_probes = probe_from == "greedy" and probe_every >= 2
        self._running_greedy = False
        # This episode (a probe or a greedy one) started with no mismatch seen.
        self._refutes = False
        self.probes = 0
        self._last_word: tuple[int, ...] | None = None
        self._path_states = np.zeros(0, dtype=np.int64)
        self.failures = 0
        self.learned = False
        self._learned_at = 0
        self._length_floor = 0
        self.samples: dict[str, Sample] = {}
        super().__init__(env, **kwargs)
        if learn_from_greedy is None:
            learn_from_greedy = self.rl == "rmax"
        elif not learn_from_greedy and self.rl == "rmax":
            raise NmrlError("learn_from_greedy=False is for Q-learning only")
        self.learn_from_greedy = learn_from_greedy
        self.store.max_negatives = max_negatives
        self._actionable = frozenset(
            i for i, name in enumerate(self.alphabet.names) if self._action_for(name) is not None
        )

    def _build(self) -> None:
        super()._build()
        self._tests = None
        self._eager_left = self.eager_probes  # new automata: test them soon

    @property
    def _probing(self) -> bool:
        return bool(self.probe_every and self._actionable and self.learned)

    @property
    def _interval(self) -> int:
        """Episodes from one probe to the next: 2 for the first test probes
        after a change of the automata (``eager_probes``), else ``probe_every``."""
        if self.probe == "tests" and self._eager_left > 0 and self._greedy_probes:
            return min(2, self.probe_every)
        return self.probe_every

    def _target(self) -> tuple[int, ...] | None:
        """A probe, when one is due: tests of the automata along the greedy
        episode's word, or its shortest deviation that no stored trace shows."""
        self._running_greedy = False
        self._refutes = False
        if not self._probing or self._last_word is None or self.episodes % self._interval:
            return None
        probe = None
        if self.probe == "tests" and self._n_q <= self.max_test_states:
            if self._tests is None:  # one per product: _build resets it
                self._tests = TransitionTests(
                    self.store, self._view_delta, self._view_mask, self._view_initial
                )
            probe = self._tests.untested(
                self._last_word,
                self._actionable,
                self.store.max_length,
                self._improves(),
                fill=len(self._last_word) if self.chain_tests else None,
            )
            # While tests are left to make, the next one soon (a few times).
            self._eager_left = self._eager_left - 1 if probe is not None else 0
        if probe is None:
            probe = self.store.unseen_deviation(self._last_word, self._actionable)
        if probe is not None:
            self.probes += 1
            self._refutes = not self.mismatch
        return probe

    def _improves(self) -> npt.NDArray[np.bool_]:
        """The tests that would change the greedy action: for each view state
        ``q`` the greedy episode reaches (in the environment state of the step
        it first does), by symbol ``b`` and alternative ``q2``, whether
        Q(q, b) + γ (V(q2) − V(δ(q, b))) beats V(q) if ``b`` led to ``q2``."""
        n_q, k = self._n_q, len(self.alphabet)
        marks = np.zeros((n_q, k, n_q), dtype=np.bool_)
        actions = self._label_actions
        word = self._last_word or ()
        q, seen = self._view_initial, set()
        for t, s in enumerate(self._path_states.tolist()):
            if q not in seen:
                seen.add(q)
                rows = self.table.q[s * n_q : (s + 1) * n_q]
                values = rows.max(axis=1)
                here = np.where(actions >= 0, rows[q, np.maximum(actions, 0)], -np.inf)
                after = values[self._view_delta[q]]  # V(δ(q, b)), by symbol
                gain = here[:, None] + self.gamma * (values[None, :] - after[:, None])
                marks[q] = gain > values[q] + 1e-9
            if t < len(word):
                q = int(self._view_delta[q, word[t]])
        return marks

    def _greedy_next(self) -> bool:
        # The episode before a probe shows the probe what the policy does.
        self._running_greedy = (
            self._greedy_probes
            and self._probing
            and self.episodes % self._interval == self._interval - 1
        )
        if self._running_greedy:  # the policy's own path, shown wrong: as for a probe
            self._refutes = not self.mismatch
        return self._running_greedy

    def _until_hook(self) -> tuple[int, bool]:
        # Up to the next probe (or the greedy episode before it), if probing;
        # then up to the next attempt to learn, or, if nothing is to be
        # learned until the automata are seen wrong, up to the first episode
        # they get wrong.
        to_probe = 0
        if self._probing:
            to_probe = self._interval - self.episodes % self._interval
            if self._greedy_probes:
                to_probe = max(1, to_probe - 1)
        if self.relearn == "on_mismatch" and self.learned and not self.mismatch:
            return to_probe, True
        to_learn = max(1, self._gap - (self.episodes - self._learned_at))
        return (min(to_learn, to_probe) if to_probe else to_learn), False

    def _after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        if self._running_greedy or not self._greedy_probes:
            self._last_word = labels
            self._path_states = self._last_states
        age = self.episodes - self._learned_at
        # A probe or greedy episode first to show the automata wrong: act at once.
        refuted = self._refutes and self.mismatch
        if age < self._gap and not refuted:
            return
        if self.store.n_positive_traces < self.min_positive:
            return
        if self.relearn == "on_mismatch" and self.learned:
            if not self.mismatch:
                return
            # Seen wrong within its gap: wait longer next time; lasting: less
            # long. (A refutation is acted on at once and leaves the gap be.)
            if not refuted and age <= self._gap:
                self._gap = min(2 * self._gap, self.max_relearn_every)
            elif not refuted and age > 2 * self._gap:
                self._gap = max(self._gap // 2, self.relearn_every)
        self._learned_at = self.episodes
        first = self.store.shortest_positive_prefix
        if self.extend_length and self.mismatch_step is not None:
            self._length_floor = max(self._length_floor, self.mismatch_step)
        if self.length_factor is not None and first is not None:
            cut = max(first, int(np.ceil(first * self.length_factor)), self._length_floor)
            self.store.max_length = cut
        self.learned = True
        automata = list(self._automata)
        for i, reward in enumerate(self.rewards):
            learned = self._learn(reward)
            if learned is None:
                self.failures += 1
                continue
            # The same DFA again keeps the table as it is.
            automata[i] = self._automata[i] if learned == self._automata[i] else learned
        self._clear_mismatch()
        self._switch(tuple(automata))

    def _learn(self, reward: str) -> DFA | None:
        """EDSM with the retry policy; remembers the sample that succeeded."""
        learned = _edsm_retrying(
            self.store.sample(reward), reward, self.max_states, self.retries, self.search
        )
        if learned is None:
            return None
        self.samples[reward] = learned[1]
        return learned[0]


def _edsm_retrying(
    sample: Sample, reward: str, max_states: int, retries: int, search: int = 0
) -> tuple[DFA, Sample] | None:
    """EDSM with the paper's retry policy: on needing more than ``max_states``
    states, try again with negatives only up to half the length, up to
    ``retries`` times. The DFA and the sample it fits, or None."""
    negative_length = int(sample.depth[sample.negative > 0].max(initial=0))
    for attempt in range(retries + 1):
        try:
            return edsm(sample, max_states=max_states, search=search), sample
        except LearningError as exc:
            log.info("EDSM for %s, attempt %d: %s", reward, attempt + 1, exc)
            negative_length //= 2
            sample = sample.restricted(max_negative_length=negative_length)
    return None


def make(name: str, env: gym.Env[Any, Any], *, seed: int = 0, **options: Any) -> Any:
    """An agent by name: ``qlearning``, ``rmax``, ``qlearning+oracle``, ``rmax+oracle``,
    ``qlearning+lstar``, ``rmax+lstar``, ``qlearning+edsm``, ``rmax+edsm``.

    The vanilla agents see the environment's state, the oracle agents the
    product with the true reward DFAs, the L* and EDSM agents the product with
    the automata they learn.
    """
    if name not in AGENTS:
        raise NmrlError(f"no agent {name!r}; the agents are {', '.join(AGENTS)}")
    rl, _, automata = name.partition("+")
    cls: type[TabularAgent] = QLearning if rl == "qlearning" else RMax
    if automata == "":
        return cls(env, seed=seed, **options)
    if automata == "oracle":
        return cls(ProductObservation(env, flatten=True), seed=seed, **options)
    learner = LStarAgent if automata == "lstar" else EDSMAgent
    return learner(env, rl=rl, seed=seed, **options)


#: The agents :func:`make` knows.
AGENTS = (
    "qlearning",
    "rmax",
    "qlearning+oracle",
    "rmax+oracle",
    "qlearning+lstar",
    "rmax+lstar",
    "qlearning+edsm",
    "rmax+edsm",
)
