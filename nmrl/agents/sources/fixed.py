"""Sources whose automata never change: none (vanilla) and given (the oracle)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

from nmrl.agents.options import Options
from nmrl.automata import DFA
from nmrl.envs.wrappers import NMRReward, find_wrapper
from nmrl.errors import NmrlError

if TYPE_CHECKING:
    from nmrl.agents.agent import Agent

__all__ = ["FixedOptions", "GivenAutomata", "NoAutomata"]


@dataclass(frozen=True)
class FixedOptions(Options):
    """A fixed source has no options."""


class _Fixed:
    Options: type[Options] = FixedOptions
    learns = False
    learn_from_greedy = True
    replay_episodes = 0

    def target(self) -> tuple[int, ...] | None:
        return None

    def greedy_next(self) -> bool:
        return False

    def until(self) -> tuple[int, bool]:
        return 1, False

    def after_episode(self, labels: tuple[int, ...], paid: list[frozenset[str]]) -> None:
        pass

    def failed(self, target: tuple[int, ...]) -> None:
        pass

    def rebuilt(self) -> None:
        pass

    def queries(self) -> tuple[int, int]:
        return 0, 0


class NoAutomata(_Fixed):
    """No automata: the agent sees the environment's state alone (*vanilla*)."""

    name = "vanilla"
    has_automata = False

    def __init__(self, options: FixedOptions | None = None) -> None:
        pass

    def attach(self, agent: Agent) -> tuple[DFA, ...]:
        return ()


class GivenAutomata(_Fixed):
    """Given automata: by default the true reward DFAs of the environment's spec (the *oracle*).

    Parameters
    ----------
    options : FixedOptions, optional
    automata : sequence of DFA, optional
        The automata to see; by default those of the
        :class:`~nmrl.envs.NMRReward` wrapper's spec.
    """

    name = "oracle"
    has_automata = True

    def __init__(
        self, options: FixedOptions | None = None, *, automata: Sequence[DFA] | None = None
    ) -> None:
        self.automata = tuple(automata) if automata is not None else None

    def attach(self, agent: Agent) -> tuple[DFA, ...]:
        if self.automata is not None:
            return self.automata
        nmr = find_wrapper(agent.env, NMRReward)
        if nmr is None:
            raise NmrlError("the oracle needs an environment with an NMRReward wrapper")
        return nmr.automata
