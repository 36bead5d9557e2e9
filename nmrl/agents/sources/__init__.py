"""Automaton sources: where an agent's automata come from, each one module.

A source hands the agent the automata of its view (one per reward type) and,
if it learns, sees every episode and may change them. :class:`AutomatonSource`
is the protocol; :data:`SOURCES` names the sources agent names may use:

- ``vanilla`` (:class:`~nmrl.agents.sources.fixed.NoAutomata`): the environment's
  state alone, the *vanilla* agent;
- ``oracle`` (:class:`~nmrl.agents.sources.fixed.GivenAutomata`): the true
  reward DFAs, or any automata given;
- ``lstar``, ``kv`` and ``lsharp`` (:class:`~nmrl.agents.sources.active.ActiveSource`):
  learned by L*, Kearns–Vazirani or L#, whose queries the agent answers
  (Algorithm 2 of Gaon & Brafman, 2020);
- ``edsm`` (:class:`~nmrl.agents.sources.edsm.EDSMSource`): learned by EDSM
  from the stored traces (Algorithm 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

from nmrl.agents.options import Options
from nmrl.automata import DFA

if TYPE_CHECKING:
    from nmrl.agents.agent import Agent

__all__ = ["SOURCES", "AutomatonSource", "Backoff", "LearningOptions", "Plan"]


class Plan(NamedTuple):
    """An episode to act out by its actions: take ``actions[t]`` while every
    label so far was the one ``labels`` expects (-1: unknown; the plan ends there)."""

    actions: tuple[int, ...]
    labels: tuple[int, ...]


@dataclass(frozen=True)
class LearningOptions(Options):
    """What every source that learns has.

    Attributes
    ----------
    replay_episodes : int
        How many recent episodes are kept to replay when the automata change.
    """

    replay_episodes: int = 100_000

    def validate(self) -> None:
        self.require(self.replay_episodes >= 1, "replay_episodes", "must be at least 1")


def check_merging(options: Options, max_states: int, retries: int, consistent: int | None) -> None:
    """Check the state-merging options (``max_hypothesis_states``, ``retries``,
    ``consistent_states``) that the EDSM source and the active sources'
    passive model share."""
    options.require(max_states >= 1, "max_hypothesis_states", "must be >= 1")
    options.require(retries >= 0, "retries", "must be >= 0")
    options.require(
        consistent is None or consistent > max_states,
        "consistent_states",
        f"must be more than max_hypothesis_states ({max_states})",
    )


@dataclass
class Backoff:
    """The gap, in episodes, before learning an automaton again.

    An automaton seen wrong soon after it was learned gains little from being
    learned again at once (more evidence makes the next one better), so the
    gap doubles, up to ``most``; one that lasted may shrink it again, down to
    ``least``. The sources decide what "soon" and "lasted" are.

    Examples
    --------
    >>> gap = Backoff(10, least=10, most=40)
    >>> gap.lengthen(), gap.lengthen(), gap.lengthen(), gap.shorten()
    (20, 40, 40, 20)
    """

    episodes: int
    least: int
    most: int

    def lengthen(self) -> int:
        """Double the gap (up to ``most``); the new gap."""
        self.episodes = min(2 * self.episodes, self.most)
        return self.episodes

    def shorten(self) -> int:
        """Halve the gap (down to ``least``); the new gap."""
        self.episodes = max(self.episodes // 2, self.least)
        return self.episodes


class AutomatonSource(Protocol):
    """Where an agent's automata come from, as the agent's loop calls it.

    Attributes
    ----------
    name : str
        Its name in agent names (``"edsm"`` in ``"rmax+edsm"``).
    Options : type
        Its options (a dataclass derived from :class:`~nmrl.agents.options.Options`).
    learns : bool
        Whether the automata may change; a source that does not learn gets
        no trace store and none of the episode hooks.
    has_automata : bool
        Whether the view has automata at all (False: the vanilla agent).
    learn_from_greedy : bool
        Whether the RL algorithm learns from the greedy episodes this source
        asks for.
    replay_episodes : int
        How many recent episodes the agent keeps for replay.
    """

    name: str
    Options: type[Options]
    learns: bool
    has_automata: bool
    learn_from_greedy: bool
    replay_episodes: int

    def attach(self, agent: Agent) -> tuple[DFA, ...]:
        """Bind to ``agent``; the initial automata."""
        ...

    def target(self) -> tuple[int, ...] | Plan | None:
        """A word (symbol indices) for the next episode to act out, a plan of
        actions to follow, or None."""
        ...

    def greedy_next(self) -> bool:
        """Whether the next episode follows the greedy policy (at the final ε)."""
        ...

    def until(self) -> tuple[int, bool]:
        """How long the compiled path may run before the automata may change:
        at most this many episodes (0: no limit), and whether to stop after
        the first episode with a mismatch."""
        ...

    def after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        """See an episode (its labels and the reward types fired at each step)."""
        ...

    def failed(self, target: tuple[int, ...]) -> None:
        """An episode tried to act out ``target`` and deviated."""
        ...

    def rebuilt(self) -> None:
        """The agent rebuilt its tables on new automata."""
        ...

    def queries(self) -> tuple[int, int]:
        """Membership and equivalence queries asked so far (0, 0 for a passive source)."""
        ...


def _registry() -> dict[str, Any]:
    from nmrl.agents.sources.active import KVSource, LSharpSource, LStarSource
    from nmrl.agents.sources.edsm import EDSMSource
    from nmrl.agents.sources.fixed import GivenAutomata, NoAutomata

    sources = (NoAutomata, GivenAutomata, LStarSource, KVSource, LSharpSource, EDSMSource)
    return {cls.name: cls for cls in sources}


#: The sources by name.
SOURCES: dict[str, type[AutomatonSource]] = _registry()
