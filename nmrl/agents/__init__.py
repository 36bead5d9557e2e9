"""Tabular agents: Q-learning and R-max, vanilla or oracle, with a compiled fast path.

Examples
--------
>>> import gymnasium as gym
>>> import nmrl
>>> env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
>>> vanilla = nmrl.agents.QLearning(env, seed=0).learn(10_000)
>>> nmrl.solve.policy_value(env, vanilla.greedy_policy())  # one arm forever earns nothing
0.0
"""

from nmrl.agents.nmr import AGENTS, AutomatonAgent, EDSMAgent, LStarAgent, make
from nmrl.agents.tabular import QLearning, RMax, TabularAgent

__all__ = [
    "AGENTS",
    "AutomatonAgent",
    "EDSMAgent",
    "LStarAgent",
    "QLearning",
    "RMax",
    "TabularAgent",
    "make",
]
