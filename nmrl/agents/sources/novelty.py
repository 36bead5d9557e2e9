"""Exploration aimed at what the automata have not seen: plans to new label contexts.

A learned reward automaton can only be as good as the traces it is learned
from. In a world whose labels are events met along the way (the Office and
Craft worlds), a reward that needs several events in order (coffee, then
the office) is seldom paid by chance, so EDSM has nothing to learn from and
the hypothesis stays "never paid". :class:`Novelty` directs the episodes
instead. It keeps a model of the environment learned from the steps seen
(the last successor and label of each state and action), and the label
*contexts* met so far: the episode's first label and its last ``memory``
label changes (a blank label, on which nothing happens, is none). An
exploration episode follows a plan, made in that model, to the nearest
step that either tries an action never tried in its state or meets a label
not yet met in its context, then to the nearest from there, and so on.
Every context, and so every short sequence of events in each task (the
first label says which task it is in a multi-task world), is met once. The
automaton learned from these traces is then exploited by the RL algorithm
as usual.

The plans are breadth-first searches (compiled) over (state, context)
pairs; contexts are hashed, so nothing is of the size of all contexts.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from numba import types
from numba.typed import Dict

from nmrl._jit import jit

__all__ = ["Novelty"]

IntArray = npt.NDArray[np.int64]


@jit
def _context_after(
    context: IntArray, symbol: int, memory: int, blank: npt.NDArray[np.bool_]
) -> None:
    """Read ``symbol`` into ``context`` = [first label, last changes…] (-1: none), in place.

    A blank label (the step on which nothing happens) changes nothing but the first."""
    if context[0] < 0:
        context[0] = symbol
        return
    last = context[memory] if memory > 0 else -1
    if memory == 0 or symbol == last or blank[symbol]:
        return
    for i in range(1, memory):
        context[i] = context[i + 1]
    context[memory] = symbol


@jit
def _key(context: IntArray, base: int) -> int:
    key = 0
    for c in context:
        key = key * base + (c + 1)
    return key


@jit
def _plan(
    successors: IntArray,
    labels: IntArray,
    ends: npt.NDArray[np.bool_],
    seen: Dict,
    start: int,
    context0: IntArray,
    memory: int,
    n_symbols: int,
    max_steps: int,
    blank: npt.NDArray[np.bool_],
    actions_out: IntArray,
    labels_out: IntArray,
    order: IntArray,
) -> int:
    """Chain breadth-first searches from ``start`` to new (context, label) pairs or
    untried actions; the plan's actions and expected labels go to the outputs.
    Returns its length (0: nothing new is reachable)."""
    n_actions = successors.shape[1]
    width = memory + 1
    base = n_symbols + 1
    length = 0
    s0 = start
    c0 = context0.copy()
    # Breadth-first search nodes: state, context, parent, action.
    cap = 1 << 16
    node_s = np.empty(cap, dtype=np.int64)
    node_c = np.empty((cap, width), dtype=np.int64)
    parent = np.empty(cap, dtype=np.int64)
    via = np.empty(cap, dtype=np.int64)
    while length < max_steps:
        visited = Dict.empty(key_type=types.int64, value_type=types.int64)
        node_s[0] = s0
        node_c[0] = c0
        parent[0] = -1
        visited[_key(c0, base) * successors.shape[0] + s0] = 0
        head, tail = 0, 1
        goal, goal_action = -1, -1
        while head < tail and goal < 0:
            x = head
            head += 1
            s = node_s[x]
            for i in range(n_actions):
                a = order[(x + i) % n_actions]
                s2 = successors[s, a]
                if s2 < 0:  # never tried: the model does not know it
                    goal, goal_action = x, a
                    break
                label = labels[s, a]
                context = node_c[x].copy()
                _context_after(context, label, memory, blank)
                changed = context[0] != node_c[x][0] or (
                    memory > 0 and context[memory] != node_c[x][memory]
                )
                if changed or node_c[x][0] < 0:
                    pair = _key(node_c[x], base) * base + label
                    if pair not in seen:
                        goal, goal_action = x, a
                        break
                if ends[s, a]:
                    continue  # the episode would end there: nothing beyond
                key = _key(context, base) * successors.shape[0] + s2
                if key in visited:
                    continue
                if tail >= cap:
                    break
                visited[key] = tail
                node_s[tail] = s2
                node_c[tail] = context
                parent[tail] = x
                via[tail] = a
                tail += 1
        if goal < 0:
            break
        # The path to the goal node, then its action.
        depth = 0
        x = goal
        while parent[x] >= 0:
            depth += 1
            x = parent[x]
        if length + depth + 1 > max_steps:
            break
        x = goal
        for d in range(depth - 1, -1, -1):
            actions_out[length + d] = via[x]
            y = parent[x]
            labels_out[length + d] = labels[node_s[y], via[x]]
            x = y
        length += depth
        s = node_s[goal]
        actions_out[length] = goal_action
        labels_out[length] = labels[s, goal_action] if successors[s, goal_action] >= 0 else -1
        length += 1
        if successors[s, goal_action] < 0:
            break  # the model cannot say what comes next
        label = labels[s, goal_action]
        seen[_key(node_c[goal], base) * base + label] = 1  # planned: not a goal again
        c0 = node_c[goal].copy()
        _context_after(c0, label, memory, blank)
        if ends[s, goal_action]:
            break
        s0 = successors[s, goal_action]
    return length


@jit
def _observe(
    rows: IntArray,
    successors: IntArray,
    labels: IntArray,
    ends: npt.NDArray[np.bool_],
    seen: Dict,
    memory: int,
    n_symbols: int,
    blank: npt.NDArray[np.bool_],
) -> int:
    """Learn the model and the contexts met from logged steps ``[s, a, label, s2, end, …]``;
    the pairs met for the first time."""
    base = n_symbols + 1
    context = np.full(memory + 1, -1, dtype=np.int64)
    new = 0
    for k in range(rows.shape[0]):
        s, a, label, s2, end = rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3], rows[k, 4]
        successors[s, a] = s2
        labels[s, a] = label
        ends[s, a] = end >= 2
        pair = _key(context, base) * base + label
        if pair not in seen:
            seen[pair] = 1
            new += 1
        _context_after(context, label, memory, blank)
        if end > 0:
            context[:] = -1
    return new


class Novelty:
    """The model and contexts seen, and plans to what they have not.

    Parameters
    ----------
    n_states, n_actions, n_symbols : int
        The environment's states (as the agent numbers them), actions and labels.
    memory : int
        Label changes a context remembers besides the episode's first label.
    horizon : int
        The longest plan (the episode's step limit).
    blank : array_like of int, optional
        The labels on which nothing happens (a grid world's ``nothing``): they
        are no change.

    Examples
    --------
    >>> novelty = Novelty(n_states=2, n_actions=1, n_symbols=2, memory=1, horizon=10)
    >>> novelty.plan(0)  # nothing tried yet: try action 0
    ((0,), (-1,))
    >>> rows = np.array([[0, 0, 1, 1, 0, 0, 0], [1, 0, 0, 0, 1, 0, 0]])
    >>> novelty.observe(rows)  # (start, 1), then (1 first, 0)
    2
    """

    def __init__(
        self,
        *,
        n_states: int,
        n_actions: int,
        n_symbols: int,
        memory: int,
        horizon: int,
        blank: npt.ArrayLike | None = None,
    ) -> None:
        self.memory = memory
        self.blank = np.zeros(n_symbols, dtype=np.bool_)
        if blank is not None:
            self.blank[np.asarray(blank, dtype=np.int64)] = True
        self.n_symbols = n_symbols
        self.horizon = max(1, horizon)
        self.successors = np.full((n_states, n_actions), -1, dtype=np.int64)
        self.labels = np.zeros((n_states, n_actions), dtype=np.int64)
        self.ends = np.zeros((n_states, n_actions), dtype=np.bool_)
        self.seen = Dict.empty(key_type=types.int64, value_type=types.int64)
        self._exhausted: set[int] = set()  # starts from which nothing new is reachable
        self._actions = np.zeros(self.horizon, dtype=np.int64)
        self._labels = np.zeros(self.horizon, dtype=np.int64)
        self._order = np.arange(n_actions, dtype=np.int64)
        self.plans = 0

    def observe(self, rows: IntArray) -> int:
        """Learn from logged steps (the agent's log rows); the new (context, label) pairs."""
        if rows.shape[0] == 0:
            return 0
        known = int((self.successors >= 0).sum())
        new = int(
            _observe(
                np.ascontiguousarray(rows[:, :5]),
                self.successors,
                self.labels,
                self.ends,
                self.seen,
                self.memory,
                self.n_symbols,
                self.blank,
            )
        )
        if new or int((self.successors >= 0).sum()) != known:
            self._exhausted.clear()
        return new

    def plan(self, start: int) -> tuple[tuple[int, ...], tuple[int, ...]] | None:
        """The actions of a plan from ``start`` and the labels the model expects
        (-1 after an untried action); None if nothing new is reachable from there."""
        if start in self._exhausted:
            return None
        context = np.full(self.memory + 1, -1, dtype=np.int64)
        # The plan marks the pairs it means to meet; they are met (or not) for real later.
        seen = self.seen.copy()
        n = int(
            _plan(
                self.successors, self.labels, self.ends, seen, start, context, self.memory,
                self.n_symbols, self.horizon, self.blank, self._actions, self._labels,
                self._order,
            )
        )  # fmt: skip
        if n == 0:
            self._exhausted.add(start)
            return None
        self.plans += 1
        return tuple(self._actions[:n].tolist()), tuple(self._labels[:n].tolist())
