"""The grid worlds of the reward-machine benchmarks: Office and Craft.

Both are deterministic grids in which the agent moves up, right, down or
left (actions 0–3); a move into a wall leaves it where it is. Each step's
label is the letter of the object on the cell the agent is on after the
move, or ``nothing``: the propositions the benchmarks' reward machines read
(``specs/office/t*.txt``, ``specs/craft/t*.txt``). The worlds pay nothing
themselves; all reward comes from the machine. The maps are shipped with
nmrl (``specs/office/layout.json``, ``specs/craft/maps/map_*.map``).

Examples
--------
>>> env = OfficeWorld()
>>> env.reset(seed=0)[0] == env.cell(2, 1)
True
>>> [env.step(a)[4]["label"] for a in (3, 3, 3)]  # left onto a, left, left into a wall
['a', 'nothing', 'nothing']
>>> env.position(env.step(0)[0])
(0, 2)
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from nmrl._resources import data_dir
from nmrl.automata import Alphabet
from nmrl.envs.tabular import ModelEnv, TabularModel, make_model, with_tasks
from nmrl.errors import NmrlError

__all__ = ["GRID_ACTIONS", "NOTHING", "CraftWorld", "GridWorld", "OfficeWorld"]

#: The actions, in action-index order.
GRID_ACTIONS = ("up", "right", "down", "left")
#: The label of a step that ends on a cell with no object.
NOTHING = "nothing"


class GridWorld(ModelEnv):
    """A deterministic grid with objects on some cells, labelled by the object under the agent.

    The observation is the agent's cell, ``x + width * y``
    (:meth:`cell`). Subclasses give the map: its size, the moves walls block,
    the objects and the start.

    Parameters
    ----------
    width, height : int
    start : tuple of int
        The start cell ``(x, y)``.
    letters : sequence of str
        The objects' letters: the alphabet is these and ``nothing``.
    objects : dict
        Letter → the cells ``(x, y)`` it is on.
    blocked : set of tuple
        The ``(x, y, action)`` moves a wall blocks.
    step : dict
        Action name → the ``(dx, dy)`` it moves by.
    tasks : int
        With more than one, a multi-task world (:func:`~nmrl.envs.with_tasks`):
        the episodes go through the tasks in turn, each starting on its own
        copy of the start cell (observations ``width * height`` onwards), and
        the first step's label is tagged with the task (``"a@2"``); the tagged
        labels stand for the untagged ones (``label_classes``), so a spec or
        machine over the world's own labels reads them as those.
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012
    #: The discount of the benchmarks' protocol.
    default_discount = 0.9
    # Set in a multi-task world only (``tasks`` > 1).
    label_classes: tuple[Alphabet, tuple[int, ...]]
    label_tasks: npt.NDArray[np.int64]

    def __init__(
        self,
        *,
        width: int,
        height: int,
        start: tuple[int, int],
        letters: Sequence[str],
        objects: dict[str, list[tuple[int, int]]],
        blocked: set[tuple[int, int, str]],
        step: dict[str, tuple[int, int]],
        tasks: int = 1,
    ) -> None:
        super().__init__()
        self.width, self.height = width, height
        self.start = start
        self.objects = {letter: [tuple(c) for c in cells] for letter, cells in objects.items()}
        unknown = set(objects) - set(letters)
        if unknown:
            raise NmrlError(f"objects {sorted(unknown)} are not among the letters {letters}")
        self.alphabet = Alphabet.events([*letters, NOTHING])
        self.observation_space: spaces.Space[Any] = spaces.Discrete(width * height)
        self.action_space: spaces.Space[Any] = spaces.Discrete(len(GRID_ACTIONS))
        label = np.full((width, height), len(self.alphabet) - 1, dtype=np.int64)
        for letter, cells in self.objects.items():
            for x, y in cells:
                label[x, y] = self.alphabet.index(letter)
        n, k = width * height, len(GRID_ACTIONS)
        successors = np.zeros((n, k, 1), dtype=np.int64)
        labels = np.zeros((n, k, 1), dtype=np.int64)
        effects = np.zeros((n, k, 1), dtype=bool)
        for x in range(width):
            for y in range(height):
                for a, name in enumerate(GRID_ACTIONS):
                    dx, dy = step[name]
                    x2, y2 = x + dx, y + dy
                    inside = 0 <= x2 < width and 0 <= y2 < height
                    if not inside or (x, y, name) in blocked:
                        x2, y2 = x, y
                    successors[self.cell(x, y), a, 0] = self.cell(x2, y2)
                    labels[self.cell(x, y), a, 0] = label[x2, y2]
                    effects[self.cell(x, y), a, 0] = (x2, y2) != (x, y)
        initial = np.zeros(n)
        initial[self.cell(*start)] = 1.0
        self._grid = make_model(
            alphabet=self.alphabet,
            successors=successors,
            probabilities=np.ones((n, k, 1)),
            rewards=np.zeros((n, k, 1)),
            labels=labels,
            effects=effects,
            initial=initial,
            terminal=np.zeros(n),
        )
        self.tasks = tasks
        if tasks != 1:
            own = self.alphabet
            self._grid, image, self.label_tasks = with_tasks(self._grid, tasks)
            self.alphabet = self._grid.alphabet
            self.label_classes = (own, tuple(image.tolist()))
            self.observation_space = spaces.Discrete(n + tasks)

    def cell(self, x: int, y: int) -> int:
        """The observation of the agent on cell ``(x, y)``."""
        return x + self.width * y

    def position(self, observation: int) -> tuple[int, int]:
        """The cell ``(x, y)`` of an observation.

        Examples
        --------
        >>> OfficeWorld().position(13)
        (1, 1)
        """
        if int(observation) >= self.width * self.height:  # a task's start
            return self.start
        y, x = divmod(int(observation), self.width)
        return x, y

    def episode_model(self) -> TabularModel:
        """The exact model (the same in every episode)."""
        return self._grid

    def tabular_model(self) -> TabularModel:
        """The exact model (also before the first reset)."""
        return self._grid

    def observation_of(self, state: int) -> int:
        return state

    def encode(self, observation: Any) -> int:
        """The model state of an observation: the observation itself."""
        return int(observation)

    def action_for_label(self, label: str) -> int | None:
        """No single action emits a label: which one does depends on the cell."""
        return None


class OfficeWorld(GridWorld):
    """The Office world: 12 × 9 cells in nine rooms, coffee, mail, the office, plants.

    ``x`` grows rightwards and ``y`` upwards, ``(0, 0)`` the bottom-left
    cell; the agent starts at ``(2, 1)``. Objects: ``a`` to ``d`` the rooms'
    marks, ``e`` the mail, ``f`` coffee (two cells), ``g`` the office, ``n``
    the plants (stepping on one fails every published task). Walls between
    rooms block moves, with doors between some (``specs/office/layout.json``).
    Episodes are truncated after 1,000 steps (the registration's
    ``max_episode_steps``), as in the published protocol.

    Examples
    --------
    >>> env = OfficeWorld()
    >>> env.alphabet.names
    ('a', 'b', 'c', 'd', 'e', 'f', 'g', 'n', 'nothing')
    >>> env.objects["f"]
    [(8, 2), (3, 6)]

    Parameters
    ----------
    tasks : int
        The number of tasks of a multi-task world (see :class:`GridWorld`).
    """

    def __init__(self, tasks: int = 1) -> None:
        layout = json.loads((data_dir("specs") / "office" / "layout.json").read_text())
        super().__init__(
            width=int(layout["width"]),
            height=int(layout["height"]),
            start=tuple(layout["start"]),  # type: ignore[arg-type]
            letters=sorted(layout["objects"]),
            objects=layout["objects"],
            blocked={(int(x), int(y), str(a)) for x, y, a in layout["blocked_moves"]},
            step={"up": (0, 1), "right": (1, 0), "down": (0, -1), "left": (-1, 0)},
            tasks=tasks,
        )


#: The Craft world's objects.
CRAFT_LETTERS = tuple("abcdefgh")
#: The Craft maps shipped: ``map=0`` to ``map=10``.
CRAFT_MAPS = tuple(range(11))


class CraftWorld(GridWorld):
    """The Craft world: 41 × 41 cells walled around, with raw materials and workshops.

    ``x`` is the column and ``y`` the row from the top of the map file
    (``specs/craft/maps/map_<map>.map``: ``X`` a wall, ``A`` the start, a
    letter an object); ``up`` goes towards row 0. Objects ``a`` to ``h``
    (wood, toolshed, workbench, grass, factory, iron, bridge, axe in the
    published tasks). Episodes are truncated after 1,000 steps.

    Parameters
    ----------
    map : int
        Which map, 0–10 (the published protocol runs maps 1–10).
    tasks : int
        The number of tasks of a multi-task world (see :class:`GridWorld`).

    Examples
    --------
    >>> env = CraftWorld(map=1)
    >>> env.width, env.height, env.start
    (41, 41, (20, 20))
    >>> env.objects["h"]
    [(12, 7), (33, 22)]
    """

    def __init__(self, map: int = 0, tasks: int = 1) -> None:
        if isinstance(map, bool) or map not in CRAFT_MAPS:
            raise NmrlError(f"map must be one of 0..{CRAFT_MAPS[-1]}, not {map!r}")
        self.map = map
        rows = (data_dir("specs") / "craft" / "maps" / f"map_{map}.map").read_text().splitlines()
        width, height = max(len(r) for r in rows), len(rows)
        objects: dict[str, list[tuple[int, int]]] = {}
        walls = set()
        start = (0, 0)
        for y, row in enumerate(rows):
            for x, char in enumerate(row.ljust(width)):
                if char == "X":
                    walls.add((x, y))
                elif char == "A":
                    start = (x, y)
                elif char != " ":
                    objects.setdefault(char, []).append((x, y))
        moves = {"up": (0, -1), "right": (1, 0), "down": (0, 1), "left": (-1, 0)}
        blocked = {
            (x, y, name)
            for x in range(width)
            for y in range(height)
            for name, (dx, dy) in moves.items()
            if (x + dx, y + dy) in walls
        }
        super().__init__(
            width=width,
            height=height,
            start=start,
            letters=CRAFT_LETTERS,
            objects=objects,
            blocked=blocked,
            step=moves,
            tasks=tasks,
        )
