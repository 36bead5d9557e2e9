"""The paper's environments, the NMR wrappers and tabular models.

Importing :mod:`nmrl` registers the environments with gymnasium:

- ``nmrl/NonMarkovianBandit-v0`` (:class:`NonMarkovianBandit`)
- ``nmrl/RobotWorld-v0`` (:class:`RobotWorld`)

Both take ``reward_spec=`` (a spec's text, a path or a shipped name such as
``"robot_world/reward1"``), which wraps them in :class:`NMRReward`, and
have the paper's step limits as ``max_episode_steps`` (20 and 60).
:mod:`nmrl.envs.contract` says what nmrl reads from an environment; any
gymnasium environment gets labels from :class:`Labelled`.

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
from nmrl.envs.contract import (
    DEFAULT_DISCOUNT,
    ActingEnv,
    ClassedLabelsEnv,
    DiscountedEnv,
    LabelledEnv,
    TabularEnv,
    classes_of,
    discount_of,
    horizon_of,
)
from nmrl.envs.labelling import Labelled, Labelling
from nmrl.envs.robot_world import ACTIONS, RobotWorld
from nmrl.envs.tabular import ModelEnv, TabularModel, sample_outcome
from nmrl.envs.toy_text import ToyTextWorld, from_toy_text
from nmrl.envs.wrappers import (
    NMRReward,
    ProductObservation,
    find_wrapper,
    fit_spec,
    joint_of,
    spec_from,
)

__all__ = [
    "ACTIONS",
    "DEFAULT_DISCOUNT",
    "ENV_IDS",
    "ActingEnv",
    "ClassedLabelsEnv",
    "DiscountedEnv",
    "Labelled",
    "LabelledEnv",
    "Labelling",
    "ModelEnv",
    "NMRReward",
    "NonMarkovianBandit",
    "ProductObservation",
    "RobotWorld",
    "TabularEnv",
    "TabularModel",
    "ToyTextWorld",
    "classes_of",
    "discount_of",
    "find_wrapper",
    "fit_spec",
    "from_toy_text",
    "horizon_of",
    "joint_of",
    "make_bandit",
    "make_robot_world",
    "sample_outcome",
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

for _id, _entry, _steps in zip(ENV_IDS, ("make_bandit", "make_robot_world"), (20, 60), strict=True):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=f"nmrl.envs:{_entry}", max_episode_steps=_steps)
