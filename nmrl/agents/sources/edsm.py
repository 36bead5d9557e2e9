"""Automata learned by EDSM from the stored traces (Gaon & Brafman, Algorithm 1)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
import numpy.typing as npt

from nmrl.agents.options import Options
from nmrl.agents.sources import Backoff, LearningOptions, Plan, check_merging
from nmrl.agents.sources.novelty import Novelty
from nmrl.automata import DFA
from nmrl.envs.contract import horizon_of
from nmrl.errors import OptionError
from nmrl.learn import Sample, TraceStore
from nmrl.learn._merging import EDSM
from nmrl.learn.coverage import TransitionTests
from nmrl.learn.edsm import Unseen, merge_retrying

if TYPE_CHECKING:
    from nmrl.agents.agent import Agent

__all__ = ["EDSMOptions", "EDSMSource", "edsm_retrying"]

log = logging.getLogger(__name__)

#: Exploring, a plan is at most this long without a step limit.
_PLAN_STEPS = 1000
#: Exploring, every episode asks for a plan until this many have passed since one had one.
_PLANLESS_EPISODES = 20


@dataclass(frozen=True)
class EDSMOptions(LearningOptions):
    """The EDSM source's options (the reasons behind each are in ``docs/agents.md``).

    Attributes
    ----------
    relearn : {"on_mismatch", "always"}
        Once something was learned, learn again only when a step was paid
        otherwise than the automata predict, or after every batch (the paper).
    relearn_every : int
        Episodes between learning attempts, at the least (a batch of trials).
    max_relearn_every : int, optional
        With ``"on_mismatch"``: the gap doubles up to this many episodes while
        each new automaton is seen wrong within it (None: ``relearn_every``).
    min_positive : int
        Paid traces needed before the first attempt.
    max_hypothesis_states : int
        EDSM fails beyond this many states (the old automaton stays).
    retries : int
        Attempts with halved negative lengths after a failure.
    consistent_states : int, optional
        When an attempt with negatives left out learns an automaton that
        some stored trace refutes, EDSM on every stored trace with up to
        this many states, whose automaton, if found, is taken instead (None,
        the default: the paper's policy, which keeps the refuted one; see
        ``docs/agents.md`` for when each is better).
    max_negatives : int, optional
        The FIFO bound on stored negative traces.
    max_positives : int, optional
        The FIFO bound on stored positive traces (None: none). With it, EDSM
        reads a sample of bounded size however long the agent runs.
    length_factor : float, optional
        Cut stored traces at this multiple of the shortest paid prefix.
    search : int
        Passed to :func:`nmrl.learn.edsm` (0: greedy EDSM).
    unseen : {"sink", "self-loop"}
        Where a learned automaton goes on a symbol its state never read in
        the stored traces: a rejecting sink (the default), or the same state
        (see ``docs/agents.md``).
    extend_length : bool
        Let the length cut grow to cover the earliest step seen wrong.
    probe_every : int
        Once something was learned, every ``probe_every``-th episode is a
        probe that acts out a word chosen by ``probe`` (0: no probes).
    max_probe_every : int, optional
        Each time ``probe_every`` probes in a row find the automata right,
        the interval between probes doubles, up to this many episodes; a
        change of the automata, or a probe or greedy episode that shows
        them wrong, sets it back to ``probe_every`` (None: no doubling).
    eager_probes : int
        After each change of the automata, up to this many probes come every
        other episode.
    probe_from : {"greedy", "previous"}
        Whether the episode before each probe follows the greedy policy.
    probe : {"tests", "deviation"}
        Probe with conformance tests of the automata along the greedy
        episode, or with its shortest deviation that no stored trace shows.
    chain_tests : bool
        With ``probe="tests"``, chain further tests on after the first.
    max_test_states : int
        Test probes only while the joint automaton has at most this many states.
    learn_from_greedy : bool, optional
        Whether the RL algorithm learns from the greedy episodes before
        probes; by default as the algorithm prefers (R-max does, Q-learning
        does not).
    explore : bool
        Episodes follow plans, in a model of the environment learned from
        the steps seen, to label contexts not yet met
        (:mod:`nmrl.agents.sources.novelty`), for as long as any is reachable.
    explore_memory : int
        The label changes a context remembers, besides the episode's first label.
    explore_blank : tuple of str
        Labels on which nothing happens: no change of context.
    keep_samples : bool
        Keep, per reward type, the sample its automaton was learned from
        (``samples``), to inspect. It holds up to the whole store's prefixes
        again, 20 bytes each, so it is off by default.
    """

    relearn: Literal["on_mismatch", "always"] = "on_mismatch"
    relearn_every: int = 10
    max_relearn_every: int | None = 640
    min_positive: int = 3
    max_hypothesis_states: int = 20
    retries: int = 20
    consistent_states: int | None = None
    max_negatives: int | None = 5000
    max_positives: int | None = None
    length_factor: float | None = 2.0
    search: int = 0
    unseen: Unseen = "sink"
    extend_length: bool = True
    probe_every: int = 4
    max_probe_every: int | None = 256
    eager_probes: int = 16
    probe_from: Literal["greedy", "previous"] = "greedy"
    probe: Literal["tests", "deviation"] = "tests"
    chain_tests: bool = True
    max_test_states: int = 32
    learn_from_greedy: bool | None = None
    explore: bool = False
    explore_memory: int = 2
    explore_blank: tuple[str, ...] = ("nothing",)
    keep_samples: bool = False

    def validate(self) -> None:
        super().validate()
        self.require(0 <= self.explore_memory <= 4, "explore_memory", "must be in 0..4")
        self.require(self.relearn_every >= 1, "relearn_every", "must be at least 1")
        most = self.max_relearn_every
        self.require(
            most is None or most >= self.relearn_every,
            "max_relearn_every",
            f"must be at least relearn_every ({self.relearn_every})",
        )
        self.require(self.min_positive >= 0, "min_positive", "must be >= 0")
        check_merging(self, self.max_hypothesis_states, self.retries, self.consistent_states)
        negatives = self.max_negatives
        self.require(negatives is None or negatives >= 0, "max_negatives", "must be >= 0")
        positives = self.max_positives
        self.require(positives is None or positives >= 0, "max_positives", "must be >= 0")
        factor = self.length_factor
        self.require(factor is None or factor > 0.0, "length_factor", "must be > 0")
        self.require(self.search >= 0, "search", "must be >= 0")
        self.require(self.probe_every >= 0, "probe_every", "must be >= 0")
        most_probe = self.max_probe_every
        self.require(
            most_probe is None or most_probe >= self.probe_every,
            "max_probe_every",
            f"must be at least probe_every ({self.probe_every})",
        )
        self.require(self.eager_probes >= 0, "eager_probes", "must be >= 0")
        self.require(self.max_test_states >= 1, "max_test_states", "must be at least 1")


def edsm_retrying(
    store: TraceStore,
    reward: str,
    max_hypothesis_states: int,
    retries: int,
    search: int = 0,
    consistent_states: int | None = None,
    unseen: Unseen = "sink",
) -> tuple[DFA, int | None] | None:
    """EDSM on the store's tree (read where it lies) with the paper's retry
    policy (:func:`nmrl.learn.edsm.merge_retrying`, ``consistent_states``
    there), a word labelled both ways counted as a failed attempt. The DFA
    and the bound on negatives it was learned with (None: all of them), or
    None."""
    log.debug("EDSM for %s", reward)
    return merge_retrying(
        store.prefix_tree(reward), EDSM, max_hypothesis_states, retries, unseen, True, search,
        conflicts_retry=True, consistent_states=consistent_states,
    )  # fmt: skip


class EDSMSource:
    """One DFA per reward type, learned by EDSM from the stored prefixes.

    Once at least ``min_positive`` stored traces were paid, one DFA per
    reward type is learned with :func:`nmrl.learn.edsm`; it is learned again
    when the automata are seen wrong (or after every batch of
    ``relearn_every`` episodes, as in the paper). The paper's practical
    limits are options, on by default. Probes act out words that test the
    automata where the greedy policy goes (see ``docs/agents.md``).

    Attributes
    ----------
    learned : bool
        Whether a learning attempt was made.
    probes : int
        Probe episodes so far.
    samples : dict of str to Sample
        Per reward type, the sample the current automaton was learned from
        (with the option ``keep_samples``; else empty).
    failures : int
        Attempts that needed more than ``max_hypothesis_states`` states.

    Examples
    --------
    >>> import gymnasium as gym
    >>> from nmrl.agents import make
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> agent = make("qlearning+edsm", env, seed=0, epsilon_decay=1e-4).learn(20_000)
    >>> agent.automata[0].n_states > 1
    True
    """

    name = "edsm"
    Options: type[Options] = EDSMOptions
    learns = True
    has_automata = True

    def __init__(self, options: EDSMOptions | None = None) -> None:
        self.options = o = options or EDSMOptions()
        self.replay_episodes = o.replay_episodes
        self.max_relearn_every = o.max_relearn_every or o.relearn_every
        self._gap = Backoff(o.relearn_every, least=o.relearn_every, most=self.max_relearn_every)
        # How soon after a learning attempt a refutation is acted on at once.
        self._refute_gap = Backoff(1, least=1, most=self.max_relearn_every)
        self._eager_left = o.eager_probes
        self._probe_gap = Backoff(
            o.probe_every, least=o.probe_every, most=o.max_probe_every or o.probe_every
        )
        self._confirmed = 0  # probes in a row that found the automata right
        self._probe_running = False
        self._tests: TransitionTests | None = None
        self._greedy_probes = o.probe_from == "greedy" and o.probe_every >= 2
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
        self.learn_from_greedy = True

    def attach(self, agent: Agent) -> tuple[DFA, ...]:
        self.agent = agent
        assert agent.alphabet is not None and agent.store is not None
        self.alphabet, self.store = agent.alphabet, agent.store
        algorithm = agent.algorithm_class
        choice = self.options.learn_from_greedy
        if choice is None:
            choice = algorithm.learn_from_greedy
        elif not choice and not algorithm.may_skip_greedy:
            raise OptionError(
                f"False is not for {algorithm.name}, which must learn from every episode",
                option="learn_from_greedy",
            )
        self.learn_from_greedy = choice
        self.store.max_negatives = self.options.max_negatives
        self.store.max_positives = self.options.max_positives
        self._actionable = frozenset(
            i for i, name in enumerate(self.alphabet.names) if agent.action_for(name) is not None
        )
        self.novelty: Novelty | None = None
        if self.options.explore:
            self.novelty = Novelty(
                n_states=agent.indexer.n,
                n_actions=agent.n_actions,
                n_symbols=len(self.alphabet),
                memory=self.options.explore_memory,
                horizon=horizon_of(agent.env) or _PLAN_STEPS,
                blank=[
                    i
                    for i, name in enumerate(self.alphabet.names)
                    if name in self.options.explore_blank
                ],
            )
        self._explored_at = 0  # the last episode that followed an exploration plan
        return tuple(DFA.empty(self.alphabet) for _ in agent.rewards)

    @property
    def _exploring(self) -> bool:
        """Whether exploration plans were found lately (then every episode asks for one)."""
        recent = self.agent.episodes - self._explored_at < _PLANLESS_EPISODES
        return self.novelty is not None and recent

    def queries(self) -> tuple[int, int]:
        """No queries: EDSM learns from the stored traces."""
        return 0, 0

    def rebuilt(self) -> None:
        self._tests = None
        self._eager_left = self.options.eager_probes  # new automata: test them soon
        self._probes_again()

    def _probes_again(self) -> None:
        """Probe every ``probe_every``-th episode again."""
        self._probe_gap.episodes = self._probe_gap.least
        self._confirmed = 0

    def failed(self, target: tuple[int, ...]) -> None:
        pass

    @property
    def _probing(self) -> bool:
        return bool(self.options.probe_every and self._actionable and self.learned)

    @property
    def _interval(self) -> int:
        """Episodes from one probe to the next: 2 for the first test probes
        after a change of the automata (``eager_probes``), else ``probe_every``,
        doubled while probes find the automata right (``max_probe_every``)."""
        probe_every = self.options.probe_every
        if self.options.probe == "tests" and self._eager_left > 0 and self._greedy_probes:
            return min(2, probe_every)
        return self._probe_gap.episodes

    def target(self) -> tuple[int, ...] | Plan | None:
        """A plan to label contexts not met yet (with ``explore``); otherwise a
        probe, when one is due: tests of the automata along the greedy
        episode's word, or its shortest deviation that no stored trace shows."""
        self._running_greedy = False
        self._probe_running = False
        self._refutes = False
        agent = self.agent
        if self.novelty is not None:
            plan = self.novelty.plan(agent.start_state())
            if plan is not None:
                self._explored_at = agent.episodes
                return Plan(*plan)
        if not self._probing or self._last_word is None or agent.episodes % self._interval:
            return None
        probe = None
        view = agent.view
        if self.options.probe == "tests" and view.n_states <= self.options.max_test_states:
            if self._tests is None:  # one per product: rebuilt() resets it
                self._tests = TransitionTests(self.store, view.delta, view.fired, view.initial)
            probe = self._tests.untested(
                self._last_word,
                self._actionable,
                self.store.max_length,
                self._improves(),
                fill=len(self._last_word) if self.options.chain_tests else None,
            )
            # While tests are left to make, the next one soon (a few times).
            self._eager_left = self._eager_left - 1 if probe is not None else 0
        if probe is None:
            probe = self.store.unseen_deviation(self._last_word, self._actionable)
        if probe is not None:
            self.probes += 1
            self._refutes = not agent.mismatch
            self._probe_running = True
        return probe

    def _improves(self) -> npt.NDArray[np.bool_]:
        """The tests that would change the greedy action: for each view state
        ``q`` the greedy episode reaches (in the environment state of the step
        it first does), by symbol ``b`` and alternative ``q2``, whether
        Q(q, b) + γ (V(q2) − V(δ(q, b))) beats V(q) if ``b`` led to ``q2``."""
        agent = self.agent
        view = agent.view
        n_q, k = view.n_states, len(self.alphabet)
        marks = np.zeros((n_q, k, n_q), dtype=np.bool_)
        actions = agent.label_actions
        word = self._last_word or ()
        q, seen = view.initial, set()
        table = agent.algorithm.q
        for t, s in enumerate(self._path_states.tolist()):
            if q not in seen:
                seen.add(q)
                rows = table[s * n_q : (s + 1) * n_q]
                values = rows.max(axis=1)
                here = np.where(actions >= 0, rows[q, np.maximum(actions, 0)], -np.inf)
                after = values[view.delta[q]]  # V(δ(q, b)), by symbol
                gain = here[:, None] + agent.gamma * (values[None, :] - after[:, None])
                marks[q] = gain > values[q] + 1e-9
            if t < len(word):
                q = int(view.delta[q, word[t]])
        return marks

    def greedy_next(self) -> bool:
        # The episode before a probe shows the probe what the policy does.
        interval = self._interval
        self._running_greedy = (
            self._greedy_probes and self._probing and self.agent.episodes % interval == interval - 1
        )
        if self._running_greedy:  # the policy's own path, shown wrong: as for a probe
            self._refutes = not self.agent.mismatch
        return self._running_greedy

    def until(self) -> tuple[int, bool]:
        # Up to the next probe (or the greedy episode before it), if probing;
        # then up to the next attempt to learn, or, if nothing is to be
        # learned until the automata are seen wrong, up to the first episode
        # they get wrong.
        agent = self.agent
        if self._exploring:
            return 1, False  # one episode: the next may have a plan
        to_probe = 0
        if self._probing:
            to_probe = self._interval - agent.episodes % self._interval
            if self._greedy_probes:
                to_probe = max(1, to_probe - 1)
        if self.options.relearn == "on_mismatch" and self.learned and not agent.mismatch:
            return to_probe, True
        to_learn = max(1, self._gap.episodes - (agent.episodes - self._learned_at))
        return (min(to_learn, to_probe) if to_probe else to_learn), False

    def after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        agent, o = self.agent, self.options
        if self.novelty is not None:
            self.novelty.observe(agent.last_rows)
        if self._running_greedy or not self._greedy_probes:
            self._last_word = labels
            self._path_states = agent.last_states
        age = agent.episodes - self._learned_at
        # A probe or greedy episode first to show the automata wrong: act at
        # once, unless automata learned so at once keep being refuted so soon.
        refuted = self._refutes and agent.mismatch
        if refuted:
            self._probes_again()
            refuted = age >= self._refute_gap.episodes
        elif self._probe_running and self._refutes:  # a probe found them right
            self._confirmed += 1
            if self._confirmed >= o.probe_every:
                self._probe_gap.lengthen()
                self._confirmed = 0
        if age < self._gap.episodes and not refuted:
            return
        if self.store.n_positive_traces < o.min_positive:
            return
        if o.relearn == "on_mismatch" and self.learned:
            if not agent.mismatch:
                return
            # Seen wrong within its gap: wait longer next time; lasting: less
            # long. (A refutation is acted on at once and leaves the gap be.)
            if not refuted and age <= self._gap.episodes:
                self._gap.lengthen()
            elif not refuted and age > 2 * self._gap.episodes:
                self._gap.shorten()
        if refuted:  # refuted soon after the last: the next may wait twice as long
            if age <= 2 * self._refute_gap.episodes:
                self._refute_gap.lengthen()
            else:
                self._refute_gap.episodes = 1
        self._learned_at = agent.episodes
        first = self.store.shortest_positive_prefix
        if o.extend_length and agent.mismatch_step is not None:
            self._length_floor = max(self._length_floor, agent.mismatch_step)
        if o.length_factor is not None and first is not None:
            cut = max(first, int(np.ceil(first * o.length_factor)), self._length_floor)
            self.store.max_length = cut
        # Once learned, only the automata seen wrong are learned again: the
        # others predicted every step since right.
        wrong = agent.mismatched if self.learned and o.relearn == "on_mismatch" else -1
        self.learned = True
        automata = list(agent.automata)
        for i, reward in enumerate(agent.rewards):
            if not wrong >> i & 1:
                continue
            learned = self._learn(reward)
            if learned is None:
                self.failures += 1
                continue
            # The same DFA again keeps the tables as they are.
            automata[i] = agent.automata[i] if learned == agent.automata[i] else learned
        agent.clear_mismatch()
        agent.switch(tuple(automata))

    def _learn(self, reward: str) -> DFA | None:
        """EDSM with the retry policy (``keep_samples``: remember the sample that succeeded)."""
        o = self.options
        learned = edsm_retrying(
            self.store, reward, o.max_hypothesis_states, o.retries, o.search, o.consistent_states,
            o.unseen,
        )  # fmt: skip
        if learned is None:
            return None
        if o.keep_samples:
            self.samples[reward] = self.store.sample(reward, max_negative_length=learned[1])
        return learned[0]
