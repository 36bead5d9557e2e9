"""The one registry of agent names: an RL algorithm and an automaton source.

An agent's name is its algorithm's, then ``+`` and its source's, unless the
source is ``vanilla`` (no automata): ``"rmax"``, ``"qlearning+oracle"``,
``"rmax+edsm"``. An agent with automata may end with ``+crm``, ``+rs`` or
``+crm+rs``, which set options (:data:`MODIFIERS`): ``"qlearning+oracle+crm"``
learns from counterfactual experience (CRM), ``"qlearning+oracle+rs"`` from
rewards shaped by its automata's potential. :func:`make` builds one;
:func:`kind_of` says what a name is made of. Every part that reads agent
names (configs, the runner, the report, the command line) asks here.

Examples
--------
>>> kind_of("rmax+edsm").algorithm.name, kind_of("rmax+edsm").source.name
('rmax', 'edsm')
>>> kind_of("qlearning").source.name
'vanilla'
>>> kind_of("qlearning+oracle+crm").preset
{'counterfactual': True}
>>> kind_of("qlearning+oracle+crm+rs").base, kind_of("qlearning+oracle+crm+rs").modifiers
('qlearning+oracle', ('crm', 'rs'))
>>> kind_of("rmax+edms")
Traceback (most recent call last):
...
nmrl.errors.OptionError: agent: no agent 'rmax+edms' (did you mean 'rmax+edsm'?); ...
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym

from nmrl.agents.agent import Agent
from nmrl.agents.algorithms import ALGORITHMS, RLAlgorithm
from nmrl.agents.options import ExplorationOptions, Options, names, split
from nmrl.agents.sources import SOURCES, AutomatonSource
from nmrl.agents.sources.fixed import GivenAutomata
from nmrl.automata import DFA, Alphabet
from nmrl.errors import OptionError
from nmrl.learn import TraceStore

__all__ = ["AGENTS", "MODIFIERS", "AgentKind", "check_options", "kind_of", "make"]

VANILLA = "vanilla"

#: What a name's last parts may add to an agent with automata (in this
#: order, any of them), and the options each sets.
MODIFIERS: dict[str, dict[str, Any]] = {
    "crm": {"counterfactual": True},
    "rs": {"shaping": True},
}


@dataclass(frozen=True)
class AgentKind:
    """What an agent name is made of."""

    name: str
    algorithm: type[RLAlgorithm]
    source: type[AutomatonSource]
    modifiers: tuple[str, ...] = ()

    @property
    def base(self) -> str:
        """The name without its modifiers."""
        return self.name.removesuffix("".join(f"+{m}" for m in self.modifiers))

    @property
    def preset(self) -> dict[str, Any]:
        """The options its modifiers set."""
        return {k: v for m in self.modifiers for k, v in MODIFIERS[m].items()}

    @property
    def parts(self) -> tuple[type[Options], ...]:
        """The options dataclasses of its parts: exploration, algorithm, source."""
        return (ExplorationOptions, self.algorithm.Options, self.source.Options)

    @property
    def option_names(self) -> tuple[str, ...]:
        """Every option it takes."""
        return names(self.parts)

    def options(self, values: Mapping[str, Any]) -> tuple[ExplorationOptions, Options, Options]:
        """The parts' options from flat ones (unknown or ill-typed: an OptionError).

        A modifier's options are set; giving one of them another value is an error.
        """
        preset = self.preset
        for key, value in preset.items():
            if key in values and values[key] != value:
                modifier = next(m for m in self.modifiers if key in MODIFIERS[m])
                raise OptionError(
                    f"the agent {self.name!r} has {key}={value!r}; drop +{modifier} "
                    "from its name for another value",
                    option=key,
                )
        exploration, algorithm, source = split({**values, **preset}, self.parts)
        return (
            ExplorationOptions(**exploration),
            self.algorithm.Options(**algorithm),
            self.source.Options(**source),
        )


def _kinds() -> dict[str, AgentKind]:
    kinds = {}
    for source in SOURCES.values():
        for algorithm in ALGORITHMS.values():
            name = algorithm.name if source.name == VANILLA else f"{algorithm.name}+{source.name}"
            kinds[name] = AgentKind(name, algorithm, source)
    combinations = [
        tuple(m for i, m in enumerate(MODIFIERS) if bits >> i & 1)
        for bits in range(1, 1 << len(MODIFIERS))
    ]
    for kind in list(kinds.values()):
        if kind.source.has_automata:
            for modifiers in sorted(combinations, key=len):
                name = kind.name + "".join(f"+{m}" for m in modifiers)
                kinds[name] = AgentKind(name, kind.algorithm, kind.source, modifiers)
    return kinds


_KINDS = _kinds()
#: Every agent name, vanilla agents first, then by source.
AGENTS: tuple[str, ...] = tuple(_KINDS)


def kind_of(name: str) -> AgentKind:
    """What the agent ``name`` is made of.

    Raises
    ------
    OptionError
        If no agent has that name (the message names the nearest one).
    """
    kind = _KINDS.get(name)
    if kind is None:
        close = difflib.get_close_matches(str(name), AGENTS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise OptionError(
            f"no agent {name!r}{hint}; the agents are {', '.join(AGENTS)}", option="agent"
        )
    return kind


def check_options(name: str, options: Mapping[str, Any]) -> None:
    """Check an agent's options without building it (an OptionError if one is bad)."""
    kind_of(name).options(options)


def make(
    name: str,
    env: gym.Env[Any, Any],
    *,
    seed: int = 0,
    rewards: Sequence[str] | None = None,
    alphabet: Alphabet | None = None,
    store: TraceStore | None = None,
    automata: Sequence[DFA] | None = None,
    **options: Any,
) -> Agent:
    """An agent by name (see :data:`AGENTS`), with its parts' options.

    Parameters
    ----------
    name : str
        ``"qlearning"``, ``"rmax+oracle"``, ``"qlearning+lstar"``, ...
    env : gymnasium.Env
        The environment (a labelled one with an NMRReward wrapper for every
        source but ``vanilla``).
    seed : int
        Seeds the agent and the environment's first reset.
    rewards, alphabet, store
        For the sources that learn: the reward types, the labels and a trace
        store to start from (by default the spec's and an empty store).
    automata : sequence of DFA, optional
        For ``oracle``: the automata to see instead of the spec's.
    **options
        The options of the agent's parts: exploration
        (:class:`~nmrl.agents.options.ExplorationOptions`), the algorithm's
        and the source's; see ``docs/agents.md``.

    Raises
    ------
    OptionError
        For an unknown agent or option, or a bad value (naming the nearest
        valid name).

    Examples
    --------
    >>> import gymnasium as gym
    >>> import nmrl
    >>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    >>> agent = make("rmax+oracle", env, seed=0, replan_interval=500).learn(5_000)
    >>> round(nmrl.solve.policy_value(env, agent.greedy_policy()), 4)
    5.4609
    >>> make("rmax+lstar", env, known_treshold=5)
    Traceback (most recent call last):
    ...
    nmrl.errors.OptionError: known_treshold: unknown option (did you mean 'known_threshold'?); ...
    """
    kind = kind_of(name)
    exploration, algorithm_options, source_options = kind.options(options)
    if automata is not None:
        if kind.source.name != GivenAutomata.name:
            raise OptionError("only the oracle source takes automata", option="automata")
        source: AutomatonSource = GivenAutomata(automata=automata)
    else:
        source = kind.source(source_options)  # type: ignore[call-arg]
    return Agent(
        env,
        kind.algorithm,
        source,
        seed=seed,
        exploration=exploration,
        algorithm_options=algorithm_options,
        rewards=rewards,
        alphabet=alphabet,
        store=store,
    )
