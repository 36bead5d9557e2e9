"""Exact tabular models of environments: successors, probabilities, rewards, labels."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from nmrl.automata import Alphabet
from nmrl.errors import NmrlError

__all__ = ["ModelEnv", "TabularModel", "sample_outcome"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def sample_outcome(cumulative: FloatArray, single: int, rng: np.random.Generator) -> int:
    """The outcome a tabular environment's step takes: the one rule of sampling.

    ``single`` is the only possible outcome, or -1 when there are several:
    then one uniform u is drawn and the first outcome whose cumulative
    probability exceeds u is taken (one ``random()`` per step with several
    outcomes, none otherwise). The compiled agents run this same function,
    compiled, so their steps are the environment's.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> sample_outcome(np.array([0.6, 0.8, 1.0]), -1, rng), sample_outcome(np.ones(1), 0, rng)
    (1, 0)
    """
    if single >= 0:
        return single
    u = rng.random()
    last = len(cumulative) - 1
    j = 0
    while j < last and u >= cumulative[j]:
        j += 1
    return j


@dataclass(frozen=True, eq=False)
class TabularModel:
    """The exact dynamics of a finite environment, as arrays.

    From state ``s`` under action ``a`` the environment moves, with
    probability ``probabilities[s, a, j]``, to ``successors[s, a, j]``, pays
    its own (Markovian) reward ``rewards[s, a, j]`` and emits the label
    ``labels[s, a, j]`` (an index into ``alphabet``); ``effects[s, a, j]``
    says whether the step had an effect. Outcomes of probability 0 pad the
    last axis. Terminal states end the episode. The step limit is not the
    model's: it is the environment's ``TimeLimit`` (see
    :func:`~nmrl.envs.horizon_of`).

    Attributes
    ----------
    alphabet : Alphabet
        The labels.
    successors : int array, shape (S, A, B)
    probabilities : float array, shape (S, A, B)
        Each ``probabilities[s, a]`` sums to 1.
    rewards : float array, shape (S, A, B)
    labels : int array, shape (S, A, B)
    effects : bool array, shape (S, A, B)
    initial : float array, shape (S,)
        The distribution of the initial state.
    terminal : bool array, shape (S,)
    """

    alphabet: Alphabet
    successors: IntArray
    probabilities: FloatArray
    rewards: FloatArray
    labels: IntArray
    effects: BoolArray
    initial: FloatArray
    terminal: BoolArray

    def __post_init__(self) -> None:
        shape = self.successors.shape
        if len(shape) != 3:
            raise NmrlError(f"successors must have shape (S, A, B), not {shape}")
        for name in ("probabilities", "rewards", "labels", "effects"):
            if getattr(self, name).shape != shape:
                raise NmrlError(f"{name} must have shape {shape}")
        if self.initial.shape != (shape[0],) or self.terminal.shape != (shape[0],):
            raise NmrlError(f"initial and terminal must have shape ({shape[0]},)")
        if not np.allclose(self.probabilities.sum(axis=2), 1.0):
            raise NmrlError("the outcome probabilities of each (state, action) must sum to 1")
        if not np.isclose(self.initial.sum(), 1.0):
            raise NmrlError("the initial distribution must sum to 1")
        n, k = shape[0], len(self.alphabet)
        if self.successors.size and not 0 <= self.successors.min() <= self.successors.max() < n:
            raise NmrlError(f"successors must be states in 0..{n - 1}")
        if self.labels.size and not 0 <= self.labels.min() <= self.labels.max() < k:
            raise NmrlError(f"labels must be symbols of the alphabet, in 0..{k - 1}")
        for name in ("successors", "probabilities", "rewards", "labels", "effects"):
            getattr(self, name).setflags(write=False)
        for array in (self.initial, self.terminal):
            array.setflags(write=False)

    @property
    def n_states(self) -> int:
        """The number of states."""
        return int(self.successors.shape[0])

    @property
    def n_actions(self) -> int:
        """The number of actions."""
        return int(self.successors.shape[1])

    @cached_property
    def cumulative(self) -> FloatArray:
        """The cumulative outcome probabilities of each (state, action)."""
        cumulative = np.cumsum(self.probabilities, axis=2)
        cumulative.setflags(write=False)
        return cumulative

    @cached_property
    def single(self) -> IntArray:
        """The only possible outcome of each (state, action), or -1 if there are several."""
        possible = self.probabilities > 0
        single = np.where(possible.sum(axis=2) == 1, possible.argmax(axis=2), -1).astype(np.int64)
        single.setflags(write=False)
        return single

    @cached_property
    def rows(self) -> tuple[list[Any], ...]:
        """The arrays a step reads, as nested lists (fast to index one by one from
        Python): cumulative, single, successors, rewards, label names, effects,
        terminal."""
        names = self.alphabet.names
        labels = [[[names[i] for i in row] for row in state] for state in self.labels.tolist()]
        return (
            self.cumulative.tolist(),
            self.single.tolist(),
            self.successors.tolist(),
            self.rewards.tolist(),
            labels,
            self.effects.tolist(),
            self.terminal.tolist(),
        )

    @cached_property
    def initial_state(self) -> int:
        """The initial state, if there is one only; else -1."""
        states = np.flatnonzero(self.initial)
        return int(states[0]) if states.size == 1 else -1

    def sample_initial(self, rng: np.random.Generator) -> int:
        """An initial state, drawn by :func:`sample_outcome` (no draw if there is one only)."""
        cumulative = np.cumsum(self.initial)
        return sample_outcome(cumulative, self.initial_state, rng)

    def __repr__(self) -> str:
        return f"<TabularModel: {self.n_states} states, {self.n_actions} actions>"


def make_model(**arrays: Any) -> TabularModel:
    """A model from arrays, converted to the dtypes the solvers expect."""
    return TabularModel(
        alphabet=arrays["alphabet"],
        successors=np.ascontiguousarray(arrays["successors"], dtype=np.int64),
        probabilities=np.ascontiguousarray(arrays["probabilities"], dtype=np.float64),
        rewards=np.ascontiguousarray(arrays["rewards"], dtype=np.float64),
        labels=np.ascontiguousarray(arrays["labels"], dtype=np.int64),
        effects=np.ascontiguousarray(arrays["effects"], dtype=bool),
        initial=np.ascontiguousarray(arrays["initial"], dtype=np.float64),
        terminal=np.ascontiguousarray(arrays["terminal"], dtype=bool),
    )


class ModelEnv(gym.Env[Any, Any]):
    """An environment whose ``step`` samples its tabular model: its one source of dynamics.

    A subclass builds the model (:meth:`episode_model`, called at each reset)
    and maps model states to observations (:meth:`observation_of` and
    :meth:`encode`); ``reset`` and ``step`` are this class's. A step draws its
    outcome by :func:`sample_outcome` with the environment's generator, the
    rule the agents' compiled path runs, so the two take the same steps. It
    emits ``info["label"]`` (the outcome's symbol) and ``info["effect"]``.
    Episodes end at terminal states; the step limit is gymnasium's
    ``TimeLimit`` (``max_episode_steps``).

    Attributes
    ----------
    alphabet : Alphabet
        The labels (set by the subclass).
    fixed_model : bool
        Whether the model stays the same from episode to episode (then the
        compiled path may run on it).
    """

    alphabet: Alphabet
    fixed_model = True

    def __init__(self) -> None:
        self._model: TabularModel | None = None
        self._state = -1

    def episode_model(self) -> TabularModel:
        """The model of the episode that starts now (called by ``reset``)."""
        raise NotImplementedError

    def observation_of(self, state: int) -> Any:
        """The observation of a model state."""
        raise NotImplementedError

    def encode(self, observation: Any) -> int:
        """The model state of an observation."""
        raise NotImplementedError

    def step_info(self, state: int, action: int, info: dict[str, Any]) -> None:
        """Add to a step's ``info`` (from ``state`` by ``action``); nothing by default."""

    def tabular_model(self) -> TabularModel:
        """The model of the current episode.

        Raises
        ------
        NmrlError
            Before the first reset.
        """
        if self._model is None:
            raise NmrlError("the model is made at the first reset(); call reset() first")
        return self._model

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        super().reset(seed=seed)
        self._model = self.episode_model()
        self._state = self._model.sample_initial(self.np_random)
        return self.observation_of(self._state), {}

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        model = self._model
        if model is None:
            raise NmrlError("call reset() before step()")
        if not self.action_space.contains(action):
            raise NmrlError(f"action must be in 0..{model.n_actions - 1}, not {action!r}")
        s, a = self._state, int(action)
        cumulative, single, successors, rewards, labels, effects, terminal = model.rows
        j = sample_outcome(cumulative[s][a], single[s][a], self.np_random)
        s2 = successors[s][a][j]
        info: dict[str, Any] = {"label": labels[s][a][j], "effect": effects[s][a][j]}
        self.step_info(s, a, info)
        self._state = s2
        return self.observation_of(s2), rewards[s][a][j], terminal[s2], False, info
