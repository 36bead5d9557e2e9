"""What nmrl reads from an environment, declared: the environment contract.

An environment gives nmrl at most these, each optional:

- **labels** (:class:`LabelledEnv`): each step puts a symbol of its
  ``alphabet`` in ``info["label"]``. The reward wrapper, the trace store and
  the learners read it. Any gymnasium environment gets labels from a
  function of the transition with :class:`~nmrl.envs.Labelled`.
- **label classes** (:class:`ClassedLabelsEnv`): each label stands for a
  symbol of a coarser alphabet, in which reward specs may be written; the
  reward wrapper reads them through the map (the learners still see the
  labels themselves).
- **tasks** (:class:`MultiTaskEnv`): the episodes go through several tasks
  in turn, and the first step's label says which (a spec per task then
  makes one reward machine, :func:`~nmrl.automata.task_union`).
- **a tabular model** (:class:`TabularEnv`): its exact dynamics as a
  :class:`~nmrl.envs.TabularModel` whose state ``encode(obs)`` is the
  observation's. The solver needs it; the agents' compiled fast path needs
  it, and that the environment's ``step`` samples from it (as
  :class:`~nmrl.envs.ModelEnv` does).
- **acting out labels** (:class:`ActingEnv`): the action to try for a label,
  so that learners can act out words.
- **a discount** (:class:`DiscountedEnv`): the discount of its experiments;
  otherwise :data:`DEFAULT_DISCOUNT`.

The step limit is gymnasium's own: ``max_episode_steps`` at registration or
in ``gym.make``, which adds a ``TimeLimit`` wrapper (:func:`horizon_of`).

Examples
--------
>>> import gymnasium as gym
>>> import nmrl
>>> env = gym.make("nmrl/RobotWorld-v0", reward_spec="robot_world/reward1")
>>> isinstance(env.unwrapped, LabelledEnv), isinstance(env.unwrapped, TabularEnv)
(True, True)
>>> horizon_of(env), discount_of(env)
(60, 0.999999)
>>> discount_of(gym.make("FrozenLake-v1")) == DEFAULT_DISCOUNT
True
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import gymnasium as gym

if TYPE_CHECKING:
    from nmrl.automata import Alphabet
    from nmrl.envs.tabular import TabularModel

__all__ = [
    "DEFAULT_DISCOUNT",
    "ActingEnv",
    "ClassedLabelsEnv",
    "DiscountedEnv",
    "LabelledEnv",
    "MultiTaskEnv",
    "TabularEnv",
    "alphabet_of",
    "classes_of",
    "discount_of",
    "horizon_of",
]

#: The discount of an environment that declares none.
DEFAULT_DISCOUNT = 0.99


@runtime_checkable
class LabelledEnv(Protocol):
    """Each step's ``info["label"]`` is a symbol of ``alphabet``."""

    @property
    def alphabet(self) -> Alphabet:
        """The symbols the environment emits."""
        ...


@runtime_checkable
class ClassedLabelsEnv(Protocol):
    """Each label stands for a symbol of a coarser alphabet."""

    @property
    def label_classes(self) -> tuple[Alphabet, Sequence[int]]:
        """The coarser alphabet, and for each label (by index) the symbol it stands for."""
        ...


@runtime_checkable
class MultiTaskEnv(Protocol):
    """The episodes go through ``tasks`` tasks in turn; each label either tags
    the first step of a task or none (and its label classes give the label it
    stands for)."""

    tasks: int

    @property
    def label_tasks(self) -> Sequence[int]:
        """For each label (by index), the task whose first step it tags, or -1."""
        ...

    @property
    def label_classes(self) -> tuple[Alphabet, Sequence[int]]:
        """The alphabet of the labels untagged, and for each label the one it stands for."""
        ...


@runtime_checkable
class TabularEnv(Protocol):
    """The exact dynamics are a tabular model, numbered as the observations."""

    def tabular_model(self) -> TabularModel:
        """The model of the current task (raises NmrlError if there is none yet)."""
        ...

    def encode(self, observation: Any) -> int:
        """The model's state of an observation."""
        ...

    @property
    def fixed_model(self) -> bool:
        """Whether the model stays the same from episode to episode."""
        ...


@runtime_checkable
class ActingEnv(Protocol):
    """The action to try for each label, to act words out."""

    def action_for_label(self, label: str) -> int | None:
        """The action that emits ``label`` when it has an effect, or None."""
        ...


@runtime_checkable
class DiscountedEnv(Protocol):
    """The discount of the environment's experiments."""

    @property
    def default_discount(self) -> float:
        """The discount."""
        ...


def alphabet_of(env: gym.Env[Any, Any]) -> Alphabet | None:
    """The label alphabet of ``env`` or of a wrapper of it (:class:`LabelledEnv`), if any.

    Examples
    --------
    >>> alphabet_of(gym.make("nmrl/NonMarkovianBandit-v0")).names
    ('a1', 'a2', 'a3', 'a4')
    >>> alphabet_of(gym.make("FrozenLake-v1")) is None
    True
    """
    found = _outermost(env, LabelledEnv)
    return found.alphabet if found is not None else None


def classes_of(env: gym.Env[Any, Any]) -> tuple[Alphabet, Sequence[int]] | None:
    """The label classes of ``env`` or of a wrapper of it (:class:`ClassedLabelsEnv`), if any.

    Examples
    --------
    >>> coarse, image = classes_of(gym.make("nmrl/RobotWorld-v0", labelling="paper"))
    >>> coarse.names[image[-1]]
    'noop'
    >>> classes_of(gym.make("FrozenLake-v1")) is None
    True
    """
    found = _outermost(env, ClassedLabelsEnv)
    return found.label_classes if found is not None else None


def _outermost(env: gym.Env[Any, Any], kind: type[Any]) -> Any:
    """The outermost of ``env`` and the environments it wraps that is a ``kind``, or None."""
    current: Any = env
    while not isinstance(current, kind):
        if not isinstance(current, gym.Wrapper):
            return None
        current = current.env
    return current


def discount_of(env: gym.Env[Any, Any], gamma: float | None = None) -> float:
    """``gamma`` if given, else the environment's discount, else :data:`DEFAULT_DISCOUNT`."""
    if gamma is not None:
        return float(gamma)
    unwrapped = env.unwrapped
    if isinstance(unwrapped, DiscountedEnv):
        return float(unwrapped.default_discount)
    return DEFAULT_DISCOUNT


def horizon_of(env: gym.Env[Any, Any]) -> int | None:
    """The step limit of ``env``'s episodes (the least of its ``TimeLimit`` wrappers'), or None."""
    limits = []
    current: Any = env
    while isinstance(current, gym.Wrapper):
        if isinstance(current, gym.wrappers.TimeLimit):
            limits.append(int(current._max_episode_steps))
        current = current.env
    return min(limits, default=None)
