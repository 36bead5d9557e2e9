"""The paper's environments, the NMR wrappers and tabular models.

Importing :mod:`nmrl` registers the environments with gymnasium:

- ``nmrl/NonMarkovianBandit-v0`` (:class:`NonMarkovianBandit`)
- ``nmrl/RobotWorld-v0`` (:class:`RobotWorld`)

Both take ``reward_spec=`` (a spec's text, a path or a shipped name such as
``"robot_world/reward1"``), which wraps them in :class:`NMRReward`.

Examples
--------
>>> import gymnasium as gym
>>> import nmrl
>>> env = gym.make("nmrl/RobotWorld-v0", reward_spec="robot_world/reward1")
>>> obs, info = env.reset(seed=3)
>>> obs, r, terminated, truncated, info = env.step(env.action_space.sample())
>>> sorted(info)
['automaton_states', 'effect', 'env_reward', 'label', 'nmr', 'nmr_reward']
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from nmrl.envs.bandit import NonMarkovianBandit
from nmrl.envs.robot_world import ACTIONS, RobotWorld
from nmrl.envs.tabular import TabularModel
from nmrl.envs.wrappers import NMRReward, ProductObservation, find_wrapper, spec_from

__all__ = [
    "ACTIONS",
    "ENV_IDS",
    "NMRReward",
    "NonMarkovianBandit",
    "ProductObservation",
    "RobotWorld",
    "TabularModel",
    "find_wrapper",
    "make_bandit",
    "make_robot_world",
    "spec_from",
]


def make_bandit(reward_spec: str | None = None, **kwargs: Any) -> gym.Env[Any, Any]:
    """A :class:`NonMarkovianBandit`, wrapped in :class:`NMRReward` if a spec is given."""
    env: gym.Env[Any, Any] = NonMarkovianBandit(**kwargs)
    return NMRReward(env, reward_spec) if reward_spec is not None else env


def make_robot_world(reward_spec: str | None = None, **kwargs: Any) -> gym.Env[Any, Any]:
    """A :class:`RobotWorld`, wrapped in :class:`NMRReward` if a spec is given."""
    env: gym.Env[Any, Any] = RobotWorld(**kwargs)
    return NMRReward(env, reward_spec) if reward_spec is not None else env


#: The registered environment ids.
ENV_IDS = ("nmrl/NonMarkovianBandit-v0", "nmrl/RobotWorld-v0")

for _id, _entry in zip(ENV_IDS, ("make_bandit", "make_robot_world"), strict=True):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=f"nmrl.envs:{_entry}")
