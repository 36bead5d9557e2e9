"""An agent: an RL algorithm on the product of an environment with an automaton source's automata.

:class:`Agent` owns the control loop. It runs the algorithm (a
:class:`~nmrl.agents.algorithms.RLAlgorithm`) on the view ``(environment
state, joint state of the automata)``; the automata come from an
:class:`~nmrl.agents.sources.AutomatonSource` (none, the true reward DFAs,
or automata learned as it goes). A source that learns sees every episode,
may ask for an episode that acts out a word or follows the greedy policy,
and hands the agent new automata, after which the tables are rebuilt and
every stored episode replayed through them (Gaon & Brafman, section 4).
"""

from __future__ import annotations

import logging
import warnings
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from nmrl.agents import _kernels as K
from nmrl.agents.algorithms import Context, RLAlgorithm
from nmrl.agents.options import ExplorationOptions, Options
from nmrl.agents.sources import Plan
from nmrl.automata import DFA, END, Alphabet, JointAutomaton
from nmrl.envs.contract import ActingEnv, LabelledEnv, TabularEnv, discount_of, horizon_of
from nmrl.envs.indexing import ObservationIndex
from nmrl.envs.tabular import TabularModel
from nmrl.envs.wrappers import NMRReward, ProductObservation, find_wrapper
from nmrl.errors import AutomatonError, NmrlError, NmrlWarning, OptionError
from nmrl.learn import TraceStore
from nmrl.solve import GreedyPolicy

if TYPE_CHECKING:
    from nmrl.agents.sources import AutomatonSource

__all__ = ["Agent"]

log = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]
#: The most steps one compiled segment runs (its log is 64 bytes a step).
_SEGMENT_STEPS = 250_000
#: Steps kept for replay are joined into chunks of at least this many
#: (replaying each short episode on its own costs a kernel call each).
_CHUNK_STEPS = 4096


@dataclass
class _Fast:
    """What the compiled path needs: the model and the reward DFAs as one joint automaton."""

    tabular: TabularModel
    model: K.Model
    reward: JointAutomaton
    reward_arrays: K.Automaton
    # The automata a ProductObservation on top shows (None: no such wrapper).
    shown: JointAutomaton | None
    fired: list[frozenset[str]]


#: Wrappers the compiled path sees through: they change no step (a step limit
#: the compiled path applies itself, order and API checks, episode statistics).
TRANSPARENT: tuple[type[gym.Wrapper[Any, Any, Any, Any]], ...] = (
    gym.wrappers.TimeLimit,
    gym.wrappers.OrderEnforcing,
    gym.wrappers.PassiveEnvChecker,
    gym.wrappers.RecordEpisodeStatistics,
)


def _fall_back(why: str) -> None:
    warnings.warn(f"the agent runs on the Python path: {why}", NmrlWarning, stacklevel=4)


def _fast_structure(env: gym.Env[Any, Any]) -> _Fast | None:
    """The fast path's view of ``env``, or None (with a warning saying why, if it
    is a tabular environment the compiled path could otherwise run)."""
    chain: list[Any] = []
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if not isinstance(current, TRANSPARENT):
            chain.append(current)
        current = current.env
    world = current
    if not isinstance(world, TabularEnv):
        return None
    if not world.fixed_model:
        _fall_back(f"the model of {type(world).__name__} changes from episode to episode")
        return None
    product = None
    if chain and isinstance(chain[0], ProductObservation):
        product = chain.pop(0)
    nmr = chain.pop(0) if chain and isinstance(chain[0], NMRReward) else None
    if chain:
        _fall_back(f"the compiled path cannot see through the wrapper {type(chain[0]).__name__}")
        return None
    if product is not None and (nmr is None or product.reward_spec != nmr.reward_spec):
        _fall_back("the ProductObservation tracks another spec than the NMRReward wrapper")
        return None
    try:
        model = world.tabular_model()
    except NmrlError:
        return None
    if not model.starts.size:
        _fall_back("the tabular model has several initial states")
        return None
    reward = nmr.joint if nmr is not None else JointAutomaton(model.alphabet, ())
    return _Fast(
        tabular=model,
        model=K.Model(
            model.successors,
            model.cumulative,
            model.single,
            model.rewards,
            model.labels,
            model.terminal,
            model.starts,
            horizon_of(env) or 0,
        ),
        reward=reward,
        reward_arrays=K.automaton(reward),
        shown=product.joint if product is not None else None,
        fired=[frozenset(reward.fired_names(q)) for q in range(reward.n_states)],
    )


class _Episodes:
    """The rewards and lengths of the finished episodes, and of the one under way."""

    def __init__(self) -> None:
        self._rewards: list[float] = []
        self._lengths: list[int] = []
        self._reward = 0.0
        self._length = 0

    def step(self, reward: float, ended: bool) -> None:
        """One more step of the episode under way."""
        self._reward += reward
        self._length += 1
        if ended:
            self._rewards.append(self._reward)
            self._lengths.append(self._length)
            self._reward, self._length = 0.0, 0

    def add(self, ends: npt.NDArray[np.bool_], rewards: npt.NDArray[np.float64]) -> None:
        """Steps in order: whether each ended its episode, and what it paid."""
        cuts = np.flatnonzero(ends) + 1
        if not cuts.size:
            self._reward += float(rewards.sum())
            self._length += len(rewards)
            return
        starts = np.concatenate(([0], cuts[:-1]))
        sums = np.add.reduceat(rewards[: cuts[-1]], starts)
        lengths = cuts - starts
        sums[0] += self._reward
        lengths[0] += self._length
        self._rewards.extend(sums.tolist())
        self._lengths.extend(lengths.tolist())
        self._reward = float(rewards[cuts[-1] :].sum())
        self._length = len(rewards) - int(cuts[-1])

    def rewards(self) -> npt.NDArray[np.float64]:
        return np.array(self._rewards, dtype=np.float64)

    def lengths(self) -> IntArray:
        return np.array(self._lengths, dtype=np.int64)


#: The columns of a logged row that replay reads (state, action, label, next
#: state, end: :class:`nmrl.agents._kernels.Log`).
_REPLAYED = 5


@dataclass
class _Chunk:
    """Stored steps for replay: the replayed columns of the rows
    :func:`nmrl.agents._kernels.run` logs, in the smallest integer type that
    holds them (int16 on Robot World: 10 bytes a step and 8 for the reward,
    against the log's 64)."""

    log: npt.NDArray[np.signedinteger[Any]]
    rewards: npt.NDArray[np.float64]
    episodes: int

    @classmethod
    def of(cls, rows: IntArray, rewards: npt.NDArray[np.float64], episodes: int) -> _Chunk:
        """The chunk of logged ``rows`` (copied)."""
        columns = rows[:, :_REPLAYED]
        low, high = int(columns.min(initial=0)), int(columns.max(initial=0))
        dtype = next(
            t for t in (np.int8, np.int16, np.int32, np.int64)
            if np.iinfo(t).min <= low and high <= np.iinfo(t).max
        )  # fmt: skip
        return cls(columns.astype(dtype), rewards.copy(), episodes)

    def as_log(self) -> K.Log:
        """The steps as the kernels read them."""
        return K.Log(self.log.astype(np.int64), self.rewards)


def _no_action(label: str) -> int | None:
    return None


def _ending(
    paid_by: JointAutomaton | None, rewards: tuple[str, ...], automata: tuple[DFA, ...]
) -> int | None:
    """Which of the agent's automata ends the episode (that of :data:`END`), if one does:
    learned as the reward type of that name, or the spec's own automata given."""
    names = rewards
    if paid_by is not None and len(automata) == len(paid_by.dfas):
        if all(a is b for a, b in zip(automata, paid_by.dfas, strict=True)):
            names = paid_by.names
    if len(names) == len(automata) and END in names:
        return names.index(END)
    return None


def _ends(terminated: Any, truncated: Any, info: dict[str, Any]) -> tuple[bool, bool, bool]:
    """(terminated, terminated by the environment, truncated) of a step: a reward
    machine's end is the wrapper's, and it says whether the environment ended too."""
    return bool(terminated), bool(info.get("env_terminated", terminated)), bool(truncated)


def _joint_of(env: gym.Env[Any, Any]) -> JointAutomaton | None:
    """The reward automaton of the environment's NMRReward wrapper, if it has one."""
    nmr = find_wrapper(env, NMRReward)
    return nmr.joint if nmr is not None else None


def optimistic_value(env: gym.Env[Any, Any], gamma: float) -> float:
    """The most an episode can pay: the largest reward per step times the horizon.

    The reward per step is the sum of the spec's reward values (at least 1);
    without a step limit the horizon is 1/(1 - gamma).
    """
    joint = _joint_of(env)
    per_step = 1.0
    if joint is not None:
        per_step = max(1.0, sum(joint.values))
    horizon = horizon_of(env)
    return per_step * (horizon if horizon else 1.0 / max(1e-9, 1.0 - gamma))


class Agent:
    """An RL algorithm on the product of an environment with an automaton source's automata.

    On a built-in environment (with an :class:`~nmrl.envs.NMRReward` wrapper
    and optionally a :class:`~nmrl.envs.ProductObservation` above it)
    learning runs compiled on the environment's tabular model, with the
    environment's own random generator, so it takes exactly the steps the
    environment would; elsewhere it runs through ``env.step``. Creating an
    agent resets the environment with the agent's seed; the environment then
    belongs to the agent (after compiled learning its own state is not the
    agent's).

    Make agents by name with :func:`nmrl.agents.make`; this constructor is
    for composing parts by hand.

    Parameters
    ----------
    env : gymnasium.Env
        A discrete environment; sources that learn need ``info["label"]``
        and ``info["nmr"]`` (an :class:`~nmrl.envs.NMRReward` wrapper).
    algorithm : type
        The RL algorithm (see :data:`nmrl.agents.algorithms.ALGORITHMS`).
    source : AutomatonSource
        Where the automata come from (see :mod:`nmrl.agents.sources`).
    seed : int
        Seeds the agent's generator and the environment's first reset.
    exploration : ExplorationOptions, optional
        The discount and the ε-greedy schedule.
    algorithm_options : Options, optional
        The algorithm's options (by default its defaults).
    rewards : sequence of str, optional
        The reward types a learning source learns (by default the spec's).
    alphabet : Alphabet, optional
        The labels (by default the spec's).
    store : TraceStore, optional
        Start from (and add to) this trace store.

    Attributes
    ----------
    steps, episodes : int
        Environment steps and episodes so far.
    mismatch : bool
        Whether some step since the automata last changed (or since the
        source last cleared it) fired otherwise than they predict.
    mismatch_step : int or None
        The earliest step of an episode (1-based) at which that happened.
    mismatched : int
        Which automata were wrong then: bit ``i`` for the ``i``-th reward type.
    hypothesis_changes : int
        How often the automata changed.
    """

    def __init__(
        self,
        env: gym.Env[Any, Any],
        algorithm: type[RLAlgorithm],
        source: AutomatonSource,
        *,
        seed: int = 0,
        exploration: ExplorationOptions | None = None,
        algorithm_options: Options | None = None,
        rewards: Sequence[str] | None = None,
        alphabet: Alphabet | None = None,
        store: TraceStore | None = None,
    ) -> None:
        if not isinstance(env.action_space, spaces.Discrete):
            raise NmrlError(f"tabular agents need a Discrete action space, not {env.action_space}")
        exploration = exploration or ExplorationOptions()
        self.env = env
        self.seed = seed
        self.algorithm_class = algorithm
        self.algorithm_options = algorithm_options or algorithm.Options()
        self.source = source
        self.exploration = exploration
        self.gamma = discount_of(env, exploration.gamma)
        self.epsilon = (
            exploration.epsilon_start,
            exploration.epsilon_end,
            exploration.epsilon_decay,
        )
        self.indexer = ObservationIndex(env.observation_space)
        self.n_actions = int(env.action_space.n)
        self.rng = np.random.default_rng(seed)
        self.steps = 0
        self.episodes = 0
        self.hypothesis_changes = 0
        self.mismatch = False
        self.mismatch_step: int | None = None
        self.mismatched = 0
        paid_by = _joint_of(env)
        learns = source.learns
        if rewards is None and learns:
            if paid_by is None:
                raise NmrlError(
                    "give the reward types (rewards=...) or an env with an NMRReward wrapper"
                )
            rewards = paid_by.names
        self.rewards: tuple[str, ...] = tuple(rewards or ())
        if alphabet is None and paid_by is not None:
            alphabet = paid_by.alphabet
        elif alphabet is None and isinstance(env.unwrapped, LabelledEnv):
            alphabet = env.unwrapped.alphabet
        if learns and not isinstance(alphabet, Alphabet):
            raise NmrlError("give the label alphabet (alphabet=...) for this environment")
        self.alphabet: Alphabet | None = alphabet
        self.store: TraceStore | None = None
        if learns:
            assert self.alphabet is not None
            self.store = store if store is not None else TraceStore(self.alphabet, self.rewards)
        unwrapped = env.unwrapped
        self.action_for: Callable[[str], int | None] = (
            unwrapped.action_for_label if isinstance(unwrapped, ActingEnv) else _no_action
        )
        names = self.alphabet.names if self.alphabet is not None else ()
        # The action that emits each label (-1: none), for acting out words.
        self.label_actions = np.array(
            [-1 if (a := self.action_for(name)) is None else a for name in names], dtype=np.int64
        )
        # The environment's state before each step of the last episode, and the
        # log rows ([state, action, label, next state, end, ...]) of the episodes
        # since the source last saw one.
        self.last_states = np.zeros(0, dtype=np.int64)
        self.last_rows = np.zeros((0, 7), dtype=np.int64)
        self._chunks: deque[_Chunk] = deque()
        self._pending: list[_Chunk] = []  # kept, not yet joined into a chunk
        self._pending_steps = 0
        self._stored_episodes = 0
        self._recorded = _Episodes() if exploration.record_episodes else None
        self._ties = exploration.random_ties
        self._observation: Any = env.reset(seed=seed)[0]
        self.fast = _fast_structure(env) if exploration.compiled is not False else None
        if self.fast is not None and (why := self._unfit(self.fast)) is not None:
            _fall_back(why)
            self.fast = None
        if exploration.compiled and self.fast is None:
            raise NmrlError(
                "compiled=True needs a tabular environment (nmrl.envs.TabularEnv, such as "
                "a ModelEnv) wrapped in its NMRReward only"
            )
        self._episode_state = np.zeros(5, dtype=np.int64)
        self._width = 4
        if self.fast is not None:
            f = self.fast
            self._episode_state[:3] = (f.model.starts[0], 0, f.reward.initial)
            self._width = int(f.model.successors.shape[2])  # its own outcomes: no more
        self._horizon = horizon_of(env) or 0
        self._v_max = optimistic_value(env, self.gamma)
        self._automata: tuple[DFA, ...] = source.attach(self)
        self._ending = _ending(paid_by, self.rewards, self._automata)
        self._values: tuple[float, ...] | None = None
        if exploration.counterfactual or exploration.shaping:
            self._values = self._reward_values(paid_by)
        if exploration.shaping and source.learns and self.gamma >= 1.0:
            # A hypothesis with a paying cycle has no finite potential undiscounted.
            raise OptionError(
                "shaping=True with automata that are learned needs a discount below 1, "
                f"not gamma={self.gamma}",
                option="shaping",
            )
        self._build()
        if self.fast is not None:
            self._episode_state[3] = self.view.initial

    def _reward_values(self, paid_by: JointAutomaton | None) -> tuple[float, ...]:
        """The value of each of the view's automata, from the spec, for counterfactual
        steps and shaping."""
        option = "counterfactual" if self.exploration.counterfactual else "shaping"
        if not self.source.has_automata:
            raise OptionError(
                f"{option}=True needs automata (an oracle, L*, KV or EDSM source)", option=option
            )
        names = self.rewards or (paid_by.names if paid_by is not None else ())
        if paid_by is None or len(names) != len(self._automata):
            raise OptionError(
                f"{option}=True needs the reward values: an env with an NMRReward wrapper",
                option=option,
            )
        value = dict(zip(paid_by.names, paid_by.values, strict=True))
        return tuple(float(value[name]) for name in names)

    def _unfit(self, fast: _Fast) -> str | None:
        """Why the compiled path cannot run this agent on ``fast`` (None: it can)."""
        if fast.shown is not None and self.source.has_automata:
            return "a ProductObservation shows automata, and the agent tracks its own"
        if self.source.learns and fast.reward.names != self.rewards:
            return f"the agent learns {self.rewards}, the spec pays {fast.reward.names}"
        return None

    # -- the product with the automata ----------------------------------------

    @property
    def compiled(self) -> bool:
        """Whether learning runs on the compiled fast path."""
        return self.fast is not None

    @property
    def automata(self) -> tuple[DFA, ...]:
        """The automata of the view, one per reward type (in ``rewards`` order)."""
        return self._automata

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """The action values the greedy policy reads, shape (views, actions)."""
        return self.algorithm.q

    def epsilon_now(self) -> float:
        """The current exploration rate (the kernels' :func:`~nmrl.agents._kernels.epsilon_at`,
        in Python: the same arithmetic, without a compiled call per step)."""
        start, end, decay = self.epsilon
        return max(end, start - decay * self.steps)

    def _context(self) -> Context:
        return Context(
            n_views=self.indexer.n * self.view.n_states,
            n_actions=self.n_actions,
            gamma=self.gamma,
            horizon=self._horizon,
            v_max=self._v_max,
            width=self._width,
        )

    def _shown(self) -> JointAutomaton | None:
        """The automata that a ProductObservation on top shows in the observation."""
        if self.fast is not None:
            return self.fast.shown
        product = find_wrapper(self.env, ProductObservation)
        return product.joint if product is not None else None

    def _build(self) -> None:
        """Fresh tables on the product with the current automata, then replay."""
        names = self.rewards if len(self.rewards) == len(self._automata) else None
        # Counterfactual steps are paid what the view predicts: it has the values then.
        # Learned automata keep every joint state: their tests consider the unreached ones.
        self.view = JointAutomaton(
            self._view_alphabet(),
            self._automata,
            self._values,
            names=names,
            ending=self._ending,
            reachable=not self.source.learns,
        )
        # The compiled path shows a ProductObservation's automata as the view.
        shown = self.fast.shown if self.fast is not None else None
        self._potential: npt.NDArray[np.float64] | None = None
        if self.exploration.shaping:
            try:
                self._potential = -self.view.state_values(self.gamma)
            except AutomatonError as err:
                raise OptionError(str(err), option="shaping") from None
        view = K.automaton(self.view, self._potential, self.gamma)
        self._kernel_view = K.automaton(shown) if shown is not None else view
        epsilon = self.epsilon_now()
        self._join()
        while True:
            self.algorithm: RLAlgorithm = self.algorithm_class(
                self.algorithm_options, self._context()
            )
            if all(self._replay(chunk, view, epsilon) for chunk in self._chunks):
                break
            self._width *= 2
        self.algorithm.after_replay()
        self.source.rebuilt()

    def _view_alphabet(self) -> Alphabet:
        if self.fast is not None:
            return self.fast.tabular.alphabet
        if self.alphabet is not None:
            return self.alphabet
        return Alphabet.events(["-"])  # no labels are read: one state, one column

    def _replay(self, chunk: _Chunk, view: K.Automaton, epsilon: float) -> bool:
        a, counterfactual = self.algorithm, self.exploration.counterfactual
        return bool(a.replay(a.tables, chunk.as_log(), view, counterfactual, epsilon) == 0)

    def switch(self, automata: tuple[DFA, ...]) -> None:
        """Move to the product with new automata (if any changed)."""
        if any(a is not b for a, b in zip(automata, self._automata, strict=True)):
            self._automata = automata
            self.clear_mismatch()
            self.hypothesis_changes += 1
            log.info("new automata: %s states", [d.n_states for d in automata])
            self._build()

    def clear_mismatch(self) -> None:
        """Forget the mismatches seen so far."""
        self.mismatch = False
        self.mismatch_step = None
        self.mismatched = 0

    def _mismatched(self, step: int, wrong: int) -> None:
        """A step ``step`` steps into an episode fired otherwise than predicted,
        by the automata of the bits of ``wrong``."""
        self.mismatch = True
        self.mismatched |= wrong
        if self.mismatch_step is None or step < self.mismatch_step:
            self.mismatch_step = step

    def _mask(self, paid: frozenset[str]) -> int:
        return sum(1 << i for i, r in enumerate(self.rewards) if r in paid)

    def _keep(self, chunk: _Chunk) -> None:
        """Store steps for replay, dropping the oldest beyond the source's ``replay_episodes``."""
        self._pending.append(chunk)
        self._pending_steps += len(chunk.log)
        self._stored_episodes += chunk.episodes
        if self._pending_steps >= _CHUNK_STEPS:
            self._join()
        limit = self.source.replay_episodes
        while self._chunks and self._stored_episodes - self._chunks[0].episodes >= limit:
            self._stored_episodes -= self._chunks.popleft().episodes

    def _join(self) -> None:
        """Join the steps kept since the last chunk into one chunk."""
        pending, self._pending, self._pending_steps = self._pending, [], 0
        if len(pending) == 1:
            self._chunks.append(pending[0])
        elif pending:
            log_ = np.concatenate([c.log for c in pending])
            rewards = np.concatenate([c.rewards for c in pending])
            self._chunks.append(_Chunk(log_, rewards, sum(c.episodes for c in pending)))

    # -- learning ---------------------------------------------------------------

    def learn(self, total_steps: int) -> Agent:
        """Run ``total_steps`` more environment steps of learning.

        With a source that learns, whole episodes: at least ``total_steps``.
        """
        if total_steps < 0:
            raise NmrlError(f"total_steps must be >= 0, not {total_steps}")
        if not self.source.learns:
            if self.fast is not None:
                self._run_fast(total_steps)
            else:
                self._run_python(total_steps)
            return self
        end = self.steps + total_steps
        while self.steps < end:
            wanted = self.source.target()
            target, actions = (
                (wanted.labels, wanted.actions)  # the actions are given, not the labels' own
                if isinstance(wanted, Plan)
                else (wanted, None)
            )
            greedy = target is None and self.source.greedy_next()
            if self.fast is not None:
                self._segment(end - self.steps, target, greedy, actions)
            else:
                self._episode(target, greedy, actions)
        return self

    def start_state(self) -> int:
        """The environment state (the agent's numbering) the next episode starts in."""
        if self.fast is not None:
            return int(self._episode_state[0])
        return int(self.indexer(self._observation))

    def _exploration(self, greedy: bool = False) -> K.Exploration:
        """The exploration schedule: the agent's, or for a greedy episode a
        constant ``epsilon_end``."""
        start, end, decay = self.epsilon
        ties = self.exploration.random_ties
        if greedy:
            return K.Exploration(end, end, 0.0, ties)
        return K.Exploration(start, end, decay, ties)

    def _call_kernel(self, control: K.Control, follow: K.Follow, log_: K.Log, greedy: bool) -> int:
        assert self.fast is not None
        f = self.fast
        a = self.algorithm
        done = int(
            a.run(
                a.tables,
                control,
                self._episode_state,
                f.model,
                f.reward_arrays,
                self._kernel_view,
                follow,
                log_,
                self._exploration(greedy),
                self.env.unwrapped.np_random,
                self.rng,
            )
        )
        if done < 0:
            raise NmrlError("R-max met more successors than the model has outcomes")
        return done

    def _run_fast(self, total_steps: int) -> None:
        counterfactual = self.exploration.counterfactual
        if self._recorded is None:
            control = K.Control(total_steps, self.steps, False, 0, False, True, counterfactual)
            self.steps += self._call_kernel(control, K.NO_FOLLOW, K.NO_LOG, False)
        else:  # logged, in segments that bound the log's memory
            left = total_steps
            while left > 0:
                steps = min(left, _SEGMENT_STEPS)
                rows, rewards = np.zeros((steps, 7), dtype=np.int64), np.zeros(steps)
                control = K.Control(steps, self.steps, False, 0, False, True, counterfactual)
                done = self._call_kernel(control, K.NO_FOLLOW, K.Log(rows, rewards), False)
                self._recorded.add(rows[:done, 4] > 0, rewards[:done])
                self.steps += done
                left -= done
        self.episodes = int(self._episode_state[4])

    @property
    def episode_rewards(self) -> npt.NDArray[np.float64]:
        """Each finished episode's reward, in order (with ``record_episodes=True``).

        Raises
        ------
        NmrlError
            If the agent does not record its episodes.
        """
        return self._episodes_recorded().rewards()

    @property
    def episode_lengths(self) -> IntArray:
        """Each finished episode's length in steps (with ``record_episodes=True``)."""
        return self._episodes_recorded().lengths()

    def _episodes_recorded(self) -> _Episodes:
        if self._recorded is None:
            raise NmrlError("the agent records no episodes: make it with record_episodes=True")
        return self._recorded

    def _update(
        self,
        s: int,
        v: int,
        a: int,
        label: int,
        reward: float,
        s2: int,
        end: tuple[bool, bool, bool],
    ) -> None:
        """One online update on the Python path (with room made if needed): the
        kernels' :func:`~nmrl.agents._kernels.learn_step`, step for step.
        ``end`` is (terminated, terminated by the environment, truncated)."""
        epsilon = self.epsilon_now()
        n, delta, paid = self.view.n_states, self.view.delta, self.view.paid
        terminated, env_ended, truncated = end
        v2 = int(delta[v, label])
        steps = []
        if self.exploration.counterfactual and n > 1:
            base = reward - float(paid[v2])
            for u in range(n):
                if u != v:
                    u2 = int(delta[u, label])
                    ends = env_ended or bool(self.view.terminal[u2])
                    steps.append(
                        (
                            s * n + u,
                            base + float(paid[u2]) + self._shaping(u, u2, ends),
                            s2 * n + u2,
                            ends,
                            truncated and not ends,
                            False,
                        )
                    )
        reward += self._shaping(v, v2, terminated)
        steps.append((s * n + v, reward, s2 * n + v2, terminated, truncated, True))
        for x, r, x2, done, cut, online in steps:
            while True:
                algorithm = self.algorithm
                if algorithm.update(algorithm.tables, x, a, r, x2, done, cut, epsilon, online) >= 0:
                    break
                algorithm.grow()

    def _shaping(self, v: int, v2: int, ends: bool) -> float:
        """The kernels' :func:`~nmrl.agents._kernels.shaping`, in Python."""
        phi = self._potential
        if phi is None:
            return 0.0
        return (0.0 if ends else self.gamma * float(phi[v2])) - float(phi[v])

    def _label_index(self, info: dict[str, Any]) -> int:
        """The step's label as a column of the view (0 for a one-state view, which reads none)."""
        if self.view.n_states == 1:
            return 0
        assert self.alphabet is not None
        return self.alphabet.index(info["label"])

    def _run_python(self, total_steps: int) -> None:
        n_view = self.view.n_states
        v = int(self._episode_state[3])
        for _ in range(total_steps):
            s = self.indexer(self._observation)
            a = K.choose(self.algorithm.q, s * n_view + v, self.epsilon_now(), self.rng, self._ties)
            observation, reward, terminated, truncated, info = self.env.step(a)
            label = self._label_index(info)
            s2 = self.indexer(observation)
            self.steps += 1
            ends = _ends(terminated, truncated, info)
            if self._recorded is not None:
                self._recorded.step(float(reward), bool(terminated or truncated))
            if terminated or truncated:
                self.episodes += 1
                self._observation, _ = self.env.reset()
                v_next = self.view.initial
            else:
                self._observation, v_next = observation, int(self.view.delta[v, label])
            self._update(s, v, a, label, float(reward), s2, ends)
            v = v_next
        self._episode_state[3] = v

    def _segment(
        self,
        steps: int,
        target: tuple[int, ...] | None,
        greedy: bool,
        actions: tuple[int, ...] | None = None,
    ) -> None:
        """Episodes on the compiled path, up to the next point the automata may
        change; with a ``target``, one episode that tries to act it out (with
        ``actions``, by taking those while the labels are the target's); with
        ``greedy``, one episode of the greedy policy (at the final exploration
        rate)."""
        assert self.fast is not None
        f = self.fast
        horizon = f.model.horizon
        special = target is not None or greedy
        learns = self.source.learn_from_greedy or not greedy
        episodes, watch = (1, False) if special else self.source.until()
        follow = K.NO_FOLLOW
        if target is not None:
            followed = np.array(target, dtype=np.int64)
            taken = (
                self.label_actions[followed]
                if actions is None
                else np.array(actions, dtype=np.int64)
            )
            follow = K.Follow(taken, followed)
        steps = min(steps, _SEGMENT_STEPS)  # bounds the log's memory
        if episodes > 0:
            steps = min(steps, episodes * horizon)
        size = steps + horizon
        rows = np.zeros((size, 7), dtype=np.int64)
        rewards = np.zeros(size)
        state = self._episode_state
        state[3] = self.view.initial
        before = int(state[4])
        until = before + episodes if episodes else 0
        counterfactual = self.exploration.counterfactual
        control = K.Control(steps, self.steps, True, until, watch, learns, counterfactual)
        done = self._call_kernel(control, follow, K.Log(rows, rewards), greedy)
        self.steps += done
        finished = int(state[4]) - before
        self.episodes += finished
        rows, rewards = rows[:done], rewards[:done]
        ends = np.flatnonzero(rows[:, 4] > 0) + 1
        if not ends.size:  # only without a step limit: an episode still running
            raise NmrlError("the compiled path needs an environment with a step limit")
        if self._recorded is not None:
            self._recorded.add(rows[:, 4] > 0, rewards)
        differ = f.reward.fired[rows[:, 5]] ^ self.view.fired[rows[:, 6]]
        wrong = np.flatnonzero(differ)
        if wrong.size:
            starts = np.concatenate(([0], ends[:-1]))
            episode_of = np.searchsorted(ends, wrong, side="right")
            step = int((wrong - starts[episode_of]).min()) + 1
            self._mismatched(step, int(np.bitwise_or.reduce(differ[wrong])))
        assert self.store is not None
        paid: list[frozenset[str]] = []
        for labels, reward_states in zip(
            np.split(rows[: ends[-1], 2], ends[:-1]),
            np.split(rows[: ends[-1], 5], ends[:-1]),
            strict=True,
        ):
            paid = [f.fired[r] for r in reward_states.tolist()]
            self.store.add_indices(labels.tolist(), paid)
        if learns:
            self._keep(_Chunk.of(rows[: ends[-1]], rewards[: ends[-1]], finished))
        word = tuple(labels.tolist())
        last = int(ends[-2]) if ends.size > 1 else 0
        self.last_states = rows[last : ends[-1], 0].copy()
        self.last_rows = rows[: ends[-1]]
        if target is not None and word[: len(target)] != target:
            self.source.failed(target)
        if finished:
            self.source.after_episode(word, paid)

    def _episode(
        self,
        target: tuple[int, ...] | None,
        greedy: bool = False,
        actions: tuple[int, ...] | None = None,
    ) -> None:
        """One episode on the Python path (through ``env.step``), acting out
        ``target`` (with ``actions``, as :meth:`_segment`), or following the
        greedy policy."""
        assert self.alphabet is not None and self.store is not None
        if self.fast is not None:  # keep the compiled path's state in step
            self._episode_state[4] += 1
        following = bool(target)  # as on the compiled path: an empty word is no target
        n_q = self.view.n_states
        s = self.indexer(self._observation)
        v = self.view.initial
        x = s * n_q + v
        labels: list[int] = []
        paid: list[frozenset[str]] = []
        rows: list[list[int]] = []
        rewards: list[float] = []
        start, stop, decay, _ = self._exploration(greedy)
        learns = self.source.learn_from_greedy or not greedy
        while True:
            action = None
            if following and target is not None and len(labels) < len(target):
                if actions is not None:
                    action = actions[len(labels)] if actions[len(labels)] >= 0 else None
                else:
                    action = self.action_for(self.alphabet.names[target[len(labels)]])
                if action is None:
                    following = False
            if action is None:
                epsilon = K.epsilon_at(self.steps, start, stop, decay)
                action = K.choose(self.algorithm.q, x, epsilon, self.rng, self._ties)
            observation, reward, terminated, truncated, info = self.env.step(action)
            self.steps += 1
            label = self.alphabet.index(info["label"])
            labels.append(label)
            paid.append(frozenset(info.get("nmr", ())))
            if following and target is not None and labels[-1] != target[len(labels) - 1]:
                following = False
            if following and target is not None and len(labels) == len(target):
                following = False
            v_before, v = v, int(self.view.delta[v, label])
            differ = self._mask(paid[-1]) ^ int(self.view.fired[v])
            if differ:
                self._mismatched(len(labels), differ)
            s2 = self.indexer(observation)
            x2 = s2 * n_q + v
            ends = _ends(terminated, truncated, info)
            if learns:
                self._update(s, v_before, action, label, float(reward), s2, ends)
            end = 3 if ends[1] else 2 if terminated else 1 if truncated else 0
            rows.append([s, action, label, s2, end, 0, v])
            rewards.append(float(reward))
            s, x = s2, x2
            if terminated or truncated:
                break
        self.episodes += 1
        if self._recorded is not None:
            self._recorded.add(np.array([row[4] > 0 for row in rows]), np.array(rewards))
        self.last_states = np.array([row[0] for row in rows], dtype=np.int64)
        self.last_rows = np.array(rows, dtype=np.int64).reshape(-1, 7)
        if learns:
            self._keep(_Chunk.of(self.last_rows, np.array(rewards), 1))
        self._observation = self.env.reset()[0]
        self.store.add_indices(labels, paid)
        if target is not None and tuple(labels[: len(target)]) != target:
            self.source.failed(target)
        self.source.after_episode(tuple(labels), paid)

    def greedy_policy(self) -> GreedyPolicy:
        """The greedy policy of the current tables, for :func:`nmrl.solve.policy_value`.

        Its automata are the view's; for an agent with no automata on a
        :class:`~nmrl.envs.ProductObservation`, the ones the observation shows.
        """
        actions = np.argmax(self.algorithm.q, axis=1).astype(np.int64)
        automata, ending, reachable = self._automata, self.view.ending, self.view.reachable
        joint: JointAutomaton | None = self.view
        shown = self._shown()
        if not automata and shown is not None:
            automata, ending, reachable, joint = shown.dfas, shown.ending, shown.reachable, shown
        joint = joint if automata else None
        return GreedyPolicy(actions, tuple(automata), ending, reachable, joint)

    def __repr__(self) -> str:
        name = self.algorithm_class.name
        if self.source.has_automata:
            name += f"+{self.source.name}"
        return (
            f"<Agent {name}: {self.steps} steps, {self.episodes} episodes, "
            f"{'compiled' if self.compiled else 'Python path'}>"
        )
