"""Automata learned by L* or Kearns–Vazirani, whose queries the agent answers (Algorithm 2)."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, Literal

from nmrl.agents.options import Options
from nmrl.agents.sources import Backoff, LearningOptions, check_merging
from nmrl.agents.sources.edsm import edsm_retrying
from nmrl.automata import DFA
from nmrl.errors import LearningError
from nmrl.learn import KV, ActiveLearner, EquivalenceQuery, LSharp, LStar, MembershipQuery

if TYPE_CHECKING:
    from nmrl.agents.agent import Agent

__all__ = ["ActiveOptions", "ActiveSource", "KVSource", "LStarSource"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ActiveOptions(LearningOptions):
    """The options of the L* and KV sources.

    Attributes
    ----------
    attempts : int
        Episodes spent trying to act out one membership query.
    schedule : {"prioritised", "interleaved"}
        With several reward types: serve the first learner's queries first,
        or take turns.
    unknown : {"passive", "negative"}
        How a word still not acted out after ``attempts`` episodes is
        answered: as a passive model of the stored traces labels it (EDSM's
        DFA of them), or negative (the paper's rule).
    max_hypothesis_states, retries : int
        For the passive model, as for the EDSM source.
    consistent_states : int, optional
        For the passive model, as for the EDSM source.
    max_relearn_every : int
        The passive model is relearned at most every 10 episodes at first;
        the gap doubles, up to this many, while each new model is seen wrong
        again within it.
    relearn_growth : float
        Nor is it checked against the store or relearned before the store
        holds this fraction more prefixes than when it was last checked or
        learned: over a run, both then cost a constant times doing it once
        on the final store.
    """

    attempts: int = 5
    schedule: Literal["prioritised", "interleaved"] = "prioritised"
    unknown: Literal["passive", "negative"] = "passive"
    max_hypothesis_states: int = 20
    retries: int = 20
    consistent_states: int | None = None
    max_relearn_every: int = 640
    relearn_growth: float = 0.0

    def validate(self) -> None:
        super().validate()
        self.require(self.attempts >= 1, "attempts", "must be at least 1")
        self.require(self.max_relearn_every >= 1, "max_relearn_every", "must be at least 1")
        self.require(self.relearn_growth >= 0, "relearn_growth", "must be >= 0")
        check_merging(self, self.max_hypothesis_states, self.retries, self.consistent_states)


class ActiveSource:
    """One active learner per reward type, driven by the agent (Gaon & Brafman, Algorithm 2).

    Membership queries are answered from the trace store when it can,
    otherwise by acting the word out in the environment for up to
    ``attempts`` episodes, after which the word is answered as ``unknown``
    says. Equivalence queries are answered by the first stored word the
    hypothesis gets wrong, and otherwise by the first such word in a later
    episode. See ``docs/agents.md`` for why words that cannot be acted out
    get the passive model's answer by default.

    Attributes
    ----------
    learners : dict of str to ActiveLearner
        The learner of each reward type.
    restarts : int
        Times a learner started again (an answer given unseen was wrong, or
        the passive model changed after it had answered some).
    guessed : int
        Membership queries answered without the environment.
    """

    name: ClassVar[str]
    learner_class: ClassVar[type[ActiveLearner]]
    Options: type[Options] = ActiveOptions
    learns = True
    has_automata = True
    learn_from_greedy = True

    def __init__(self, options: ActiveOptions | None = None) -> None:
        self.options = options or ActiveOptions()
        self.replay_episodes = self.options.replay_episodes
        self.guessed = 0
        self.restarts = 0
        # Per reward type: the passive model, the store's size and the episode
        # when it was learned, and the least gap before learning it again.
        self._passive: dict[str, tuple[DFA | None, int, int]] = {}
        self._looked_at: dict[str, int] = {}  # the store's size at each model's last check
        self._passive_gap: dict[str, Backoff] = {}
        self._guessed_by: dict[str, DFA | None] = {}
        self._tried: dict[tuple[int, ...], int] = {}
        self._store_checked: dict[str, DFA] = {}
        self._turn = 0
        self._encoded: dict[int, tuple[MembershipQuery, tuple[int, ...]]] = {}
        self.learners: dict[str, ActiveLearner] = {}

    def attach(self, agent: Agent) -> tuple[DFA, ...]:
        self.agent = agent
        assert agent.alphabet is not None and agent.store is not None
        self.alphabet, self.store = agent.alphabet, agent.store
        self.learners = {r: self._new_learner(r) for r in agent.rewards}
        return tuple(learner.hypothesis() for learner in self.learners.values())

    def _new_learner(self, reward: str) -> ActiveLearner:
        return self.learner_class(self.alphabet, store=self.store, reward=reward)

    def queries(self) -> tuple[int, int]:
        """Membership and equivalence queries asked so far, over all learners."""
        stats = [learner.stats for learner in self.learners.values()]
        return sum(s.membership_queries for s in stats), sum(s.equivalence_queries for s in stats)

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

    def failed(self, target: tuple[int, ...]) -> None:
        self._tried[target] = self._tried.get(target, 0) + 1

    def greedy_next(self) -> bool:
        return False

    def until(self) -> tuple[int, bool]:
        # Only an equivalence query waits (no word to act out): its
        # counterexample is the first episode the hypotheses get wrong.
        return 0, True

    def rebuilt(self) -> None:
        pass

    def after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        """Answer what can be answered now; switch if a hypothesis changed."""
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
                    if self._tried.get(word, 0) >= self.options.attempts:
                        model = (
                            self._passive_model(reward)
                            if self.options.unknown == "passive"
                            else None
                        )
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
                cex = self._counterexample(reward, query, labels, paid)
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
        self.agent.switch(tuple(learner.hypothesis() for learner in self.learners.values()))

    def _restart(self, reward: str, why: str) -> ActiveLearner:
        log.info("%s for %s restarts: %s", self.name, reward, why)
        self.restarts += 1
        self._guessed_by.pop(reward, None)
        learner = self.learners[reward] = self._new_learner(reward)
        return learner

    def _passive_model(self, reward: str) -> DFA | None:
        """EDSM's DFA of the stored traces for ``reward``, relearned when the
        store has grown (by ``relearn_growth``), the gap has passed and the
        store shows it wrong."""
        store, episodes = self.store, self.agent.episodes
        if store.n_positive_traces == 0:
            return None
        held = self._passive.get(reward)
        backoff = self._passive_gap.setdefault(
            reward, Backoff(10, least=10, most=self.options.max_relearn_every)
        )
        gap = backoff.episodes
        if held is not None:
            model, nodes, episode = held
            if (
                nodes == store.n_nodes
                or episodes - episode < gap
                or store.n_nodes < (1 + self.options.relearn_growth) * self._looked_at[reward]
            ):
                return model
            self._looked_at[reward] = store.n_nodes
            if model is not None and store.inconsistency(model, reward) is None:
                self._passive[reward] = (model, store.n_nodes, episode)
                return model
            # Seen wrong within twice its gap: wait longer before the next one.
            if episodes - episode <= 2 * gap:
                backoff.lengthen()
        o = self.options
        learned = edsm_retrying(
            store, reward, o.max_hypothesis_states, o.retries, consistent_states=o.consistent_states
        )
        self._looked_at[reward] = store.n_nodes
        if learned is None:  # keep the model held (if any) until the next attempt
            model = held[0] if held is not None else None
            self._passive[reward] = (model, store.n_nodes, episodes)
            return model
        log.info("passive model for %s: %d states", reward, learned[0].n_states)
        self._passive[reward] = (learned[0], store.n_nodes, episodes)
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

    def target(self) -> tuple[int, ...] | None:
        """The membership query word to act out in the next episode, if any."""
        waiting = []
        for learner in self.learners.values():
            query = learner.next_query()
            if isinstance(query, MembershipQuery):
                waiting.append(self._indices(query))
        if not waiting:
            return None
        if self.options.schedule == "interleaved":
            self._turn += 1
            return waiting[self._turn % len(waiting)]
        return waiting[0]


class LStarSource(ActiveSource):
    """Automata learned by L* (Angluin's observation table, Rivest–Schapire counterexamples).

    Examples
    --------
    >>> import gymnasium as gym
    >>> from nmrl.agents import make
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> agent = make("qlearning+lstar", env, seed=0, epsilon_decay=1e-4).learn(30_000)
    >>> spec = env.get_wrapper_attr("nmr_spec")
    >>> agent.automata[0].equivalent(spec.rewards["three_three_two"].dfa)
    True
    """

    name = "lstar"
    learner_class = LStar


class KVSource(ActiveSource):
    """Automata learned by Kearns–Vazirani's discrimination tree (fewer membership queries)."""

    name = "kv"
    learner_class = KV


class LSharpSource(ActiveSource):
    """Automata learned by L# (apartness on the tree of the answered words)."""

    name = "lsharp"
    learner_class = LSharp
