"""Exact tabular models of environments: successors, probabilities, rewards, labels."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl.automata import Alphabet
from nmrl.errors import NmrlError

__all__ = ["TabularModel", "sample_outcome"]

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
    last = cumulative.shape[0] - 1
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
    last axis. Terminal states end the episode; ``horizon`` (if not None)
    truncates it after that many steps.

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
    horizon : int or None
    """

    alphabet: Alphabet
    successors: IntArray
    probabilities: FloatArray
    rewards: FloatArray
    labels: IntArray
    effects: BoolArray
    initial: FloatArray
    terminal: BoolArray
    horizon: int | None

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
        for array in (self.successors, self.probabilities, self.rewards, self.labels):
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

    def sample(self, state: int, action: int, rng: np.random.Generator) -> int:
        """The outcome index of one step, drawn by :func:`sample_outcome`."""
        return sample_outcome(self.cumulative[state, action], int(self.single[state, action]), rng)

    def __repr__(self) -> str:
        return (
            f"<TabularModel: {self.n_states} states, {self.n_actions} actions, "
            f"horizon {self.horizon}>"
        )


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
        horizon=arrays["horizon"],
    )
