"""Tabular agents, composed of an RL algorithm and an automaton source.

An agent's name says its parts (see :mod:`nmrl.agents.registry`):
``qlearning`` and ``rmax`` see the environment's state alone; with
``+oracle`` the true reward DFAs' states too; with ``+lstar``, ``+kv`` or
``+edsm`` automata they learn as they go (Gaon & Brafman, 2020).

Examples
--------
>>> import gymnasium as gym
>>> import nmrl
>>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
>>> vanilla = nmrl.agents.make("qlearning", env, seed=0).learn(10_000)
>>> nmrl.solve.policy_value(env, vanilla.greedy_policy())  # one arm forever earns nothing
0.0
>>> "rmax+edsm" in nmrl.agents.AGENTS
True
"""

from nmrl.agents.agent import Agent
from nmrl.agents.algorithms import ALGORITHMS, Context, RLAlgorithm
from nmrl.agents.options import ExplorationOptions, Options
from nmrl.agents.registry import AGENTS, AgentKind, check_options, kind_of, make
from nmrl.agents.sources import SOURCES, AutomatonSource

__all__ = [
    "AGENTS",
    "ALGORITHMS",
    "SOURCES",
    "Agent",
    "AgentKind",
    "AutomatonSource",
    "Context",
    "ExplorationOptions",
    "Options",
    "RLAlgorithm",
    "check_options",
    "kind_of",
    "make",
]
