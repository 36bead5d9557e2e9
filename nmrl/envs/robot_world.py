"""Robot World of Gaon & Brafman (2020), section 5."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from gymnasium import spaces

from nmrl.automata import Alphabet
from nmrl.envs.tabular import ModelEnv, TabularModel, make_model
from nmrl.errors import NmrlError

__all__ = ["ACTIONS", "RobotWorld"]

#: The actions, in action-index order.
ACTIONS = ("up", "down", "left", "right", "clean", "pick", "put")
_MOVES = {"up": (0, -1), "down": (0, 1), "left": (-1, 0), "right": (1, 0)}
# The two sides of each move (its slips): 90 degrees to the left and to the right.
_SIDES = {
    "up": ("left", "right"),
    "down": ("right", "left"),
    "left": ("down", "up"),
    "right": ("up", "down"),
}
FLOOR, HELD, BASKET = 0, 1, 2
SIZE = 5

State = tuple[int, int, tuple[bool, bool], tuple[int, int]]


class RobotWorld(ModelEnv):
    """A 5×5 grid: clean two stains, put two fruits in the basket.

    The observation is ``[x, y, stain1, stain2, fruit1, fruit2]``: the
    robot's column and row (0–4, row 0 at the top), whether each stain is
    still there (1) or cleaned (0), and where each fruit is (0 on the floor, 1
    held, 2 in the basket). Actions are ``up down left right clean pick put``
    (indices 0–6). ``info["label"]`` is the action's name if the step had an
    effect and ``noop`` otherwise, ``info["effect"]`` says which; these are
    the labels the reward specs ``specs/robot_world/*.nmr`` read.

    Where the paper (section 5) leaves gaps, this environment decides:

    * The robot starts at (0, 0), the top-left cell; the basket is at (4, 4),
      the bottom-right cell (the paper's figure is not available).
    * The two stains and two fruits are on four distinct cells, never the
      start or the basket, drawn from ``layout_seed``, or (if it is None)
      from the seed of the first ``reset``: the seed of the run. With
      ``new_layout_each_episode`` they are drawn again at every reset.
    * A move goes the intended way with probability 0.6 and slips 90 degrees
      to either side with 0.2 each; moving off the grid stays in place (and has
      no effect). A move is labelled with the action chosen, even if it
      slipped.
    * ``clean`` removes the stain on the robot's cell, ``pick`` picks up the
      fruit on the robot's cell (the robot can hold both), ``put`` puts one
      held fruit (the first) into the basket when the robot is on the basket.
      Each fails with probability 0.4 (nothing changes). ``put`` away from the
      basket has no possible effect: fruits are not dropped on the floor.
    * The environment's own reward is −1 for every move and for every
      clean / pick / put with no possible effect; a legal action that fails
      costs nothing. Rewards for the tasks come from the specs.
    * The episode terminates when both stains are clean and both fruits are in
      the basket, and is truncated after 60 steps (the registration's
      ``max_episode_steps``).
    * ``labelling="paper"`` labels each step as the paper's learners read it:
      the state reached and the action that reached it, ``s{state}_{action}``
      (state as in :meth:`encode`; "S_M also records the last applied
      action"), and ``noop`` for a step with no effect (the paper ignores
      them). Each label stands for the action (or ``noop``), so the reward
      specs, written over the actions, read these labels unchanged
      (:attr:`label_classes`); the learners see 6,301 symbols instead of 8.

    Parameters
    ----------
    layout_seed : int, optional
        Where the stains and fruits are.
    new_layout_each_episode : bool
        Draw the layout again at every reset (the model is then made anew
        at every reset, and the agents' compiled path does not apply).
    labelling : {"effects", "paper"}
        Label a step with its action, or with the state it reached and its action.
    render_mode : {"ansi"}, optional

    Examples
    --------
    >>> env = RobotWorld(layout_seed=0)
    >>> obs, info = env.reset(seed=0)
    >>> obs.tolist()
    [0, 0, 1, 1, 0, 0]
    >>> obs, reward, terminated, truncated, info = env.step(ACTIONS.index("clean"))
    >>> reward, info
    (-1.0, {'label': 'noop', 'effect': False})
    """

    metadata: dict[str, Any] = {"render_modes": ["ansi"]}  # noqa: RUF012
    #: The discount factor of the paper's Robot World experiments.
    default_discount = 0.999999
    start = (0, 0)
    basket = (SIZE - 1, SIZE - 1)

    def __init__(
        self,
        layout_seed: int | None = None,
        new_layout_each_episode: bool = False,
        labelling: Literal["effects", "paper"] = "effects",
        render_mode: str | None = None,
    ) -> None:
        if labelling not in ("effects", "paper"):
            raise NmrlError(f"labelling must be 'effects' or 'paper', not {labelling!r}")
        if render_mode not in (None, "ansi"):
            raise NmrlError(f"render_mode must be None or 'ansi', not {render_mode!r}")
        super().__init__()
        self.labelling = labelling
        self.render_mode = render_mode
        self.new_layout_each_episode = new_layout_each_episode
        self.fixed_model = not new_layout_each_episode
        self.effects = Alphabet.events([*ACTIONS, "noop"])
        if labelling == "paper":
            names = [f"s{s}_{a}" for s in range(self.n_states) for a in ACTIONS]
            self.alphabet = Alphabet.events([*names, "noop"])
        else:
            self.alphabet = self.effects
        self.observation_space = spaces.MultiDiscrete([SIZE, SIZE, 2, 2, 3, 3])
        self.action_space: spaces.Space[Any] = spaces.Discrete(len(ACTIONS))
        self.stains: tuple[tuple[int, int], ...] = ()
        self.fruits: tuple[tuple[int, int], ...] = ()
        self._layout_model: TabularModel | None = None
        if layout_seed is not None:
            self._place(np.random.default_rng(layout_seed))

    # -- layout and state ----------------------------------------------------

    def _place(self, rng: np.random.Generator) -> None:
        cells = [
            (x, y)
            for y in range(SIZE)
            for x in range(SIZE)
            if (x, y) not in (self.start, self.basket)
        ]
        chosen = rng.choice(len(cells), size=4, replace=False)
        picked = [cells[int(i)] for i in chosen]
        self.stains, self.fruits = tuple(picked[:2]), tuple(picked[2:])

    @property
    def n_states(self) -> int:
        """The number of states of the tabular model."""
        return SIZE * SIZE * 4 * 9

    def encode(self, observation: Any) -> int:
        """The index of an observation (or state) in the tabular model."""
        x, y, s1, s2, f1, f2 = (int(v) for v in np.asarray(observation).ravel())
        return ((((x * SIZE + y) * 2 + s1) * 2 + s2) * 3 + f1) * 3 + f2

    def _observation(self, state: State) -> np.ndarray:
        x, y, (s1, s2), (f1, f2) = state
        return np.array([x, y, int(s1), int(s2), f1, f2], dtype=np.int64)

    def _decode(self, index: int) -> State:
        index, f2 = divmod(index, 3)
        index, f1 = divmod(index, 3)
        index, s2 = divmod(index, 2)
        index, s1 = divmod(index, 2)
        x, y = divmod(index, SIZE)
        return (x, y, (bool(s1), bool(s2)), (f1, f2))

    def action_for_label(self, label: str) -> int | None:
        """The action to try for ``label``: the action of that name, or in it
        (``s7_pick``: ``pick``); None for ``noop``.

        The action emits its label only when it has an effect (and, with the
        paper's labels, reaches that state), so a learner acting out a word
        may fail and must try again.
        """
        action = label.rpartition("_")[2]
        return ACTIONS.index(action) if action in ACTIONS else None

    @property
    def label_classes(self) -> tuple[Alphabet, list[int]]:
        """The actions' alphabet (the reward specs'), and the action (or
        ``noop``) each label stands for.

        Examples
        --------
        >>> env = RobotWorld(layout_seed=0, labelling="paper")
        >>> effects, image = env.label_classes
        >>> effects.names[image[env.alphabet.index("s7_pick")]], len(env.alphabet)
        ('pick', 6301)
        """
        if self.labelling == "effects":
            return self.effects, list(range(len(self.effects)))
        n_actions = len(ACTIONS)
        return self.effects, [i % n_actions for i in range(len(self.alphabet) - 1)] + [n_actions]

    # -- dynamics ------------------------------------------------------------

    def _legal(self, state: State, action: str) -> bool:
        """Whether a clean / pick / put can have an effect here."""
        x, y, stains, fruits = state
        if action == "clean":
            return any(s and self.stains[i] == (x, y) for i, s in enumerate(stains))
        if action == "pick":
            return any(f == FLOOR and self.fruits[i] == (x, y) for i, f in enumerate(fruits))
        if action == "put":
            return (x, y) == self.basket and HELD in fruits
        return True

    def _apply(self, state: State, action: str, direction: str | None) -> tuple[State, bool]:
        """The next state after ``action`` (moving ``direction``; None = failed)."""
        x, y, stains, fruits = state
        if action in _MOVES:
            assert direction is not None
            dx, dy = _MOVES[direction]
            nx, ny = x + dx, y + dy
            if not (0 <= nx < SIZE and 0 <= ny < SIZE):
                return state, False
            return (nx, ny, stains, fruits), True
        if direction is None or not self._legal(state, action):
            return state, False
        if action == "clean":
            i = next(i for i, s in enumerate(stains) if s and self.stains[i] == (x, y))
            cleaned = tuple(False if j == i else s for j, s in enumerate(stains))
            return (x, y, (cleaned[0], cleaned[1]), fruits), True
        if action == "pick":
            i = next(i for i, f in enumerate(fruits) if f == FLOOR and self.fruits[i] == (x, y))
        else:
            i = fruits.index(HELD)
        new = HELD if action == "pick" else BASKET
        moved = tuple(new if j == i else f for j, f in enumerate(fruits))
        return (x, y, stains, (moved[0], moved[1])), True

    def _outcomes(self, state: State, action: str) -> list[tuple[float, str | None]]:
        if action in _MOVES:
            left, right = _SIDES[action]
            return [(0.6, action), (0.2, left), (0.2, right)]
        return [(0.6, action), (0.4, None)]

    def _cost(self, state: State, action: str) -> float:
        return -1.0 if action in _MOVES or not self._legal(state, action) else 0.0

    def _done(self, state: State) -> bool:
        return not any(state[2]) and all(f == BASKET for f in state[3])

    # -- the model's hooks ----------------------------------------------------

    def episode_model(self) -> TabularModel:
        """The model of the layout, drawn at the first reset (or every reset)."""
        if not self.stains or self.new_layout_each_episode:
            self._place(self.np_random)
            self._layout_model = None
        return self.tabular_model()

    def tabular_model(self) -> TabularModel:
        """The exact model over the 900 states of the current layout.

        Raises
        ------
        NmrlError
            Before the layout is drawn (at the first reset, without ``layout_seed``).
        """
        if not self.stains:
            raise NmrlError("the layout is drawn at the first reset(); call reset() first")
        if self._layout_model is None:
            self._layout_model = self._build_model()
        return self._layout_model

    def observation_of(self, state: int) -> np.ndarray:
        return np.array(_OBSERVATIONS[state], dtype=np.int64)

    def render(self) -> str | None:  # type: ignore[override]
        if self.render_mode != "ansi" or self._state < 0:
            return None
        x, y, stains, fruits = self._decode(self._state)
        rows = []
        for row in range(SIZE):
            cells = []
            for col in range(SIZE):
                cell = "."
                if (col, row) == self.basket:
                    cell = "B"
                for i, s in enumerate(stains):
                    if s and self.stains[i] == (col, row):
                        cell = "s"
                for i, f in enumerate(fruits):
                    if f == FLOOR and self.fruits[i] == (col, row):
                        cell = "f"
                if (col, row) == (x, y):
                    cell = "R"
                cells.append(cell)
            rows.append(" ".join(cells))
        held = sum(f == HELD for f in fruits)
        return "\n".join(rows) + f"\nholding {held}\n"

    def _build_model(self) -> TabularModel:
        """The exact model over the 900 states of the current layout."""
        n, a_count = self.n_states, len(ACTIONS)
        successors = np.zeros((n, a_count, 3), dtype=np.int64)
        probabilities = np.zeros((n, a_count, 3))
        rewards = np.zeros((n, a_count, 3))
        labels = np.full((n, a_count, 3), self.alphabet.index("noop"), dtype=np.int64)
        paper, k = self.labelling == "paper", len(ACTIONS)
        effects = np.zeros((n, a_count, 3), dtype=bool)
        terminal = np.zeros(n, dtype=bool)
        for s in range(n):
            state = self._decode(s)
            terminal[s] = self._done(state)
            for a, name in enumerate(ACTIONS):
                cost = self._cost(state, name)
                outcomes = self._outcomes(state, name)
                for j, (p, direction) in enumerate(outcomes):
                    nxt, effect = self._apply(state, name, direction)
                    successors[s, a, j] = self.encode(self._observation(nxt))
                    probabilities[s, a, j] = p
                    rewards[s, a, j] = cost
                    effects[s, a, j] = effect
                    if effect:
                        labels[s, a, j] = successors[s, a, j] * k + a if paper else a
                for j in range(len(outcomes), 3):
                    successors[s, a, j] = s
        initial = np.zeros(n)
        initial[self.encode(self._observation((*self.start, (True, True), (FLOOR, FLOOR))))] = 1
        return make_model(
            alphabet=self.alphabet,
            successors=successors,
            probabilities=probabilities,
            rewards=rewards,
            labels=labels,
            effects=effects,
            initial=initial,
            terminal=terminal,
        )


def _observations() -> list[tuple[int, ...]]:
    """Every state's observation ``(x, y, stain1, stain2, fruit1, fruit2)``, by index."""
    shape = (SIZE, SIZE, 2, 2, 3, 3)
    return [tuple(int(v) for v in np.unravel_index(s, shape)) for s in range(int(np.prod(shape)))]


_OBSERVATIONS = _observations()
