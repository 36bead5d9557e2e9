"""The paper's environments, the NMR wrappers and tabular models.

Importing :mod:`nmrl` registers the environments with gymnasium (once
gymnasium is imported too, in either order):

- ``nmrl/NonMarkovianBandit-v0`` (:class:`NonMarkovianBandit`)
- ``nmrl/RobotWorld-v0`` (:class:`RobotWorld`)
- ``nmrl/OfficeWorld-v0`` (:class:`OfficeWorld`) and ``nmrl/CraftWorld-v0``
  (:class:`CraftWorld`, ``map=0`` to ``10``): the reward-machine benchmarks'
  grid worlds; given a list of specs, one per task, a multi-task world.

All take ``reward_spec=`` (a spec's text, a path or a shipped name such as
``"robot_world/reward1"``, or a reward machine's task file such as
``"office/t1"``), which wraps them in :class:`NMRReward`, and have their
step limits as ``max_episode_steps`` (the paper's 20 and 60; 1,000 for the
grid worlds).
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

from collections.abc import Sequence
from typing import Any

import gymnasium as gym

from nmrl.envs.bandit import NonMarkovianBandit
from nmrl.envs.contract import (
    DEFAULT_DISCOUNT,
    ActingEnv,
    ClassedLabelsEnv,
    DiscountedEnv,
    LabelledEnv,
    MultiTaskEnv,
    TabularEnv,
    classes_of,
    discount_of,
    horizon_of,
)
from nmrl.envs.grids import CRAFT_MAPS, GRID_ACTIONS, NOTHING, CraftWorld, GridWorld, OfficeWorld
from nmrl.envs.labelling import Labelled, Labelling
from nmrl.envs.robot_world import ACTIONS, RobotWorld
from nmrl.envs.tabular import ModelEnv, TabularModel, sample_outcome, task_label, with_tasks
from nmrl.envs.toy_text import ToyTextWorld, from_toy_text
from nmrl.envs.wrappers import (
    NMRReward,
    ProductObservation,
    find_wrapper,
    fit_spec,
    joint_of,
    spec_from,
    tasks_machine,
)
from nmrl.errors import NmrlError

__all__ = [
    "ACTIONS",
    "CRAFT_MAPS",
    "DEFAULT_DISCOUNT",
    "ENV_IDS",
    "GRID_ACTIONS",
    "NOTHING",
    "ActingEnv",
    "ClassedLabelsEnv",
    "CraftWorld",
    "DiscountedEnv",
    "GridWorld",
    "Labelled",
    "LabelledEnv",
    "Labelling",
    "ModelEnv",
    "MultiTaskEnv",
    "NMRReward",
    "NonMarkovianBandit",
    "OfficeWorld",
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
    "make_craft_world",
    "make_office_world",
    "make_robot_world",
    "sample_outcome",
    "spec_from",
    "task_label",
    "tasks_machine",
    "with_tasks",
]


def make_bandit(reward_spec: str | None = None, **kwargs: Any) -> gym.Env[Any, Any]:
    """A :class:`NonMarkovianBandit`, wrapped in :class:`NMRReward` if a spec is given."""
    env: gym.Env[Any, Any] = NonMarkovianBandit(**kwargs)
    return NMRReward(env, reward_spec) if reward_spec is not None else env


def make_robot_world(reward_spec: str | None = None, **kwargs: Any) -> gym.Env[Any, Any]:
    """A :class:`RobotWorld`, wrapped in :class:`NMRReward` if a spec is given."""
    env: gym.Env[Any, Any] = RobotWorld(**kwargs)
    return NMRReward(env, reward_spec) if reward_spec is not None else env


def _tasks(reward_spec: str | Sequence[str] | None, tasks: int | None) -> int:
    """How many tasks a grid world cycles through: one per spec of a sequence."""
    if reward_spec is None or isinstance(reward_spec, str):
        return 1 if tasks is None else tasks
    if tasks is not None and tasks != len(reward_spec):
        raise NmrlError(f"tasks={tasks} but {len(reward_spec)} reward specs: give one per task")
    return len(reward_spec)


def make_office_world(
    reward_spec: str | Sequence[str] | None = None,
    *,
    terminate: bool = True,
    tasks: int | None = None,
) -> gym.Env[Any, Any]:
    """An :class:`OfficeWorld`, wrapped in :class:`NMRReward` if a spec or machine is given.

    A machine's terminal states end the episode unless ``terminate=False``.
    A sequence of specs or machines makes a multi-task world of as many tasks
    (``tasks=``, without one).

    Examples
    --------
    >>> env = gym.make("nmrl/OfficeWorld-v0", reward_spec=["office/t1", "office/t3"])
    >>> env.reset(seed=0)[1]["task"], env.reset()[1]["task"], env.reset()[1]["task"]
    (0, 1, 0)
    """
    env: gym.Env[Any, Any] = OfficeWorld(tasks=_tasks(reward_spec, tasks))
    return NMRReward(env, reward_spec, terminate=terminate) if reward_spec is not None else env


def make_craft_world(
    reward_spec: str | Sequence[str] | None = None,
    *,
    map: int = 0,
    terminate: bool = True,
    tasks: int | None = None,
) -> gym.Env[Any, Any]:
    """A :class:`CraftWorld`, wrapped in :class:`NMRReward` if a spec or machine is given
    (a sequence of them: a multi-task world, as :func:`make_office_world`)."""
    env: gym.Env[Any, Any] = CraftWorld(map=map, tasks=_tasks(reward_spec, tasks))
    return NMRReward(env, reward_spec, terminate=terminate) if reward_spec is not None else env


#: The registered environment ids.
ENV_IDS = (
    "nmrl/NonMarkovianBandit-v0",
    "nmrl/RobotWorld-v0",
    "nmrl/OfficeWorld-v0",
    "nmrl/CraftWorld-v0",
)
_ENTRIES = ("make_bandit", "make_robot_world", "make_office_world", "make_craft_world")

for _id, _entry, _steps in zip(ENV_IDS, _ENTRIES, (20, 60, 1000, 1000), strict=True):
    if _id not in gym.registry:
        gym.register(id=_id, entry_point=f"nmrl.envs:{_entry}", max_episode_steps=_steps)
