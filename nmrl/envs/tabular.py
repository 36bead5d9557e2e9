"""Exact tabular models of environments: successors, probabilities, rewards, labels."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt

from nmrl.automata import Alphabet
from nmrl.errors import NmrlError

__all__ = ["ModelEnv", "TabularModel", "sample_outcome", "with_tasks"]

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
    cycle : int array, shape (k,)
        Empty, or the initial states in turn: episode ``e`` starts in
        ``cycle[e % k]`` (a multi-task world, :func:`with_tasks`). ``initial``
        is then how often each state starts an episode.
    """

    alphabet: Alphabet
    successors: IntArray
    probabilities: FloatArray
    rewards: FloatArray
    labels: IntArray
    effects: BoolArray
    initial: FloatArray
    terminal: BoolArray
    cycle: IntArray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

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
        if self.cycle.size:
            if self.cycle.ndim != 1 or not 0 <= self.cycle.min() <= self.cycle.max() < n:
                raise NmrlError(f"cycle must be a list of states in 0..{n - 1}")
            often = np.bincount(self.cycle, minlength=n) / self.cycle.size
            if not np.allclose(often, self.initial):
                raise NmrlError("with a cycle, initial must be how often each state starts")
        for array in (self.initial, self.terminal, self.cycle):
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
    def starts(self) -> IntArray:
        """The initial state of each episode in turn: the cycle, or the one initial
        state (empty if the initial state is drawn from several)."""
        if self.cycle.size:
            return self.cycle
        single = self.initial_state
        return np.array([single] if single >= 0 else [], dtype=np.int64)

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
        cycle=np.ascontiguousarray(arrays.get("cycle", ()), dtype=np.int64),
    )


def task_label(name: str, task: int) -> str:
    """The label of a multi-task world's first step in task ``task`` (from 0):
    the step's own label, tagged with the task's number (from 1).

    Examples
    --------
    >>> task_label("nothing", 0)
    'nothing@1'
    """
    return f"{name}@{task + 1}"


def with_tasks(model: TabularModel, tasks: int) -> tuple[TabularModel, IntArray, IntArray]:
    """A multi-task version of a model with one initial state: episode ``e`` is task ``e % tasks``.

    Each task gets its own copy of the initial state, appended after the
    model's states (the observation shows the task there, and only there);
    its steps are the initial state's, with each label tagged by the task
    (:func:`task_label`: the alphabet gains ``tasks`` copies of each symbol,
    after the model's own). A reward machine per task can then be one
    machine that the first step's label enters in that task's part
    (:func:`~nmrl.automata.task_union`), and every other state is shared by
    the tasks, so counterfactual experience crosses them.

    Returns
    -------
    model : TabularModel
        The multi-task model, its ``cycle`` the tasks' initial states.
    image : int array
        For each label, the model's own label it stands for.
    task_of : int array
        For each label, the task whose first step it tags, or -1.

    Raises
    ------
    NmrlError
        If the model has several initial states, or an alphabet of propositions.

    Examples
    --------
    >>> from nmrl.envs import OfficeWorld
    >>> tasks, image, task_of = with_tasks(OfficeWorld().tabular_model(), 2)
    >>> tasks.n_states, tasks.cycle.tolist(), tasks.alphabet.names[-1]
    (110, [108, 109], 'nothing@2')
    >>> int(image[-1]), int(task_of[-1]), int(task_of[0])
    (8, 1, -1)
    """
    start = model.initial_state
    if start < 0 or model.cycle.size:
        raise NmrlError("only a model with one initial state can cycle through tasks")
    if model.alphabet.kind != "events":
        raise NmrlError("a multi-task world tags its events; its alphabet must be of events")
    if isinstance(tasks, bool) or not isinstance(tasks, int) or tasks < 1:
        raise NmrlError(f"tasks must be a positive integer, not {tasks!r}")
    n, m = model.n_states, len(model.alphabet)
    names = model.alphabet.names
    alphabet = Alphabet.events(
        [*names, *(task_label(name, t) for t in range(tasks) for name in names)]
    )
    image = np.tile(np.arange(m, dtype=np.int64), tasks + 1)
    task_of = np.repeat(np.arange(-1, tasks, dtype=np.int64), m)
    copies = np.full(tasks, start)
    labels = np.concatenate(
        [model.labels, model.labels[copies] + m * (1 + np.arange(tasks))[:, None, None]]
    )
    initial = np.zeros(n + tasks)
    initial[n:] = 1.0 / tasks
    return (
        replace(
            model,
            alphabet=alphabet,
            successors=np.concatenate([model.successors, model.successors[copies]]),
            probabilities=np.concatenate([model.probabilities, model.probabilities[copies]]),
            rewards=np.concatenate([model.rewards, model.rewards[copies]]),
            labels=labels,
            effects=np.concatenate([model.effects, model.effects[copies]]),
            initial=initial,
            terminal=np.concatenate([model.terminal, np.zeros(tasks, dtype=bool)]),
            cycle=np.arange(n, n + tasks, dtype=np.int64),
        ),
        image,
        task_of,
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
    ``TimeLimit`` (``max_episode_steps``). If the model has a ``cycle``, the
    episodes start in its states in turn (``info["task"]`` at reset says
    which); a seeded reset starts the cycle again.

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
        self._episode = 0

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
        cycle = self._model.cycle
        if not cycle.size:
            self._state = self._model.sample_initial(self.np_random)
            return self.observation_of(self._state), {}
        if seed is not None:  # a seeded reset starts the cycle again
            self._episode = 0
        task = self._episode % cycle.size
        self._episode += 1
        self._state = int(cycle[task])
        return self.observation_of(self._state), {"task": task}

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
