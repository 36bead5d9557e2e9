"""R-max (Brafman & Tennenholtz, 2002), planning by value iteration on the known model."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit
from nmrl.agents import _kernels as K
from nmrl.agents.algorithms import Context
from nmrl.agents.options import Options

__all__ = ["RMaxAlgorithm", "RMaxOptions"]

log = logging.getLogger(__name__)

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]

#: Sweeps of value iteration per plan without a horizon, by default.
MAX_SWEEPS = 1000
#: Value iteration stops when no value moves by more than this times max(1, v_max).
TOLERANCE = 1e-9


@dataclass(frozen=True)
class RMaxOptions(Options):
    """R-max's options.

    Attributes
    ----------
    known_threshold : int
        Visits after which a (view, action) pair is known (K).
    v_max : float, optional
        The value of unknown pairs; by default the most an episode can pay.
    replan_interval : int
        Steps between plans, at the least.
    max_sweeps : int, optional
        Sweeps of value iteration per plan without a horizon (1000).
    """

    known_threshold: int = 10
    v_max: float | None = None
    replan_interval: int = 10_000
    max_sweeps: int | None = None

    def validate(self) -> None:
        self.require(self.known_threshold >= 1, "known_threshold", "must be at least 1")
        self.require(self.replan_interval >= 1, "replan_interval", "must be at least 1")
        sweeps = self.max_sweeps
        self.require(sweeps is None or sweeps >= 1, "max_sweeps", "must be at least 1")


class RMaxTables(NamedTuple):
    q: FloatArray
    successors: IntArray  # (views, actions, width): distinct successors seen, -1 padding
    counts: IntArray  # how often each
    visits: IntArray  # (views, actions)
    reward_sums: FloatArray
    ends: npt.NDArray[np.bool_]  # views reached by a terminating step
    visited: IntArray  # the views acted in, in order; schedule[3] of them
    # [pairs newly known since the last plan, steps since it, plans made, views visited]
    schedule: IntArray
    known: int
    v_max: float
    gamma: float
    horizon: int
    max_sweeps: int
    tolerance: float
    replan_interval: int


@jit
def plan(t: RMaxTables) -> int:
    """Plan on the known model; ``q`` is overwritten with the action values.

    With a horizon H (episodic tasks), H sweeps of finite-horizon dynamic
    programming from zero: the values of the best H-step policy (fewer once
    a sweep leaves every value exactly as it was). Without
    one, value iteration warm-started from ``q`` until the largest change is
    at most the tolerance (or ``max_sweeps``). Only the views the agent has
    acted in are swept; the others keep their optimistic values. Unknown
    pairs are worth ``v_max``; views reached by a terminating step are worth
    0. Returns the sweeps done.

    Each sweep after the first recomputes only the views with a successor
    whose value the last sweep changed: the others would get the same
    numbers again, so the result is that of full sweeps, bit for bit.
    """
    q, successors, counts, visits = t.q, t.successors, t.counts, t.visits
    ends, visited, reward_sums = t.ends, t.visited, t.reward_sums
    known, v_max, gamma, tolerance = t.known, t.v_max, t.gamma, t.tolerance
    n, n_actions, m = successors.shape[0], successors.shape[1], successors.shape[2]
    horizon, n_visited = t.horizon, t.schedule[3]
    values = np.empty(n)
    for x in range(n):
        values[x] = 0.0 if ends[x] else (q[x].max() if horizon <= 0 else v_max)
    if horizon > 0:
        for i in range(n_visited):
            values[visited[i]] = 0.0
    # Who reads whom: the known (view, successor) edges, then for each view
    # the swept views that have it as a known successor (readers[start[s]:start[s + 1]]).
    edge_from = np.empty(n_visited * n_actions * m, dtype=np.int64)
    edge_to = np.empty_like(edge_from)
    n_edges = 0
    for i in range(n_visited):
        x = visited[i]
        for a in range(n_actions):
            if visits[x, a] >= known:
                for j in range(m):
                    s = successors[x, a, j]
                    if s < 0:
                        break
                    edge_from[n_edges], edge_to[n_edges] = x, s
                    n_edges += 1
    start = np.zeros(n + 1, dtype=np.int64)
    for e in range(n_edges):
        start[edge_to[e] + 1] += 1
    for x in range(n):
        start[x + 1] += start[x]
    readers = np.empty(n_edges, dtype=np.int64)
    filled = start[:n].copy()
    for e in range(n_edges):
        readers[filled[edge_to[e]]] = edge_from[e]
        filled[edge_to[e]] += 1
    todo = visited[:n_visited].copy()
    n_todo = n_visited
    new_values = values.copy()
    changed = np.empty(n_visited, dtype=np.int64)
    queued = np.zeros(n, dtype=np.bool_)
    sweeps = horizon if horizon > 0 else t.max_sweeps
    for sweep in range(sweeps):
        change = 0.0
        n_changed = 0
        for i in range(n_todo):
            x = todo[i]
            best = -np.inf
            for a in range(n_actions):
                v = visits[x, a]
                if v < known:
                    new = v_max
                else:
                    total = 0.0
                    for j in range(m):
                        s = successors[x, a, j]
                        if s < 0:
                            break
                        total += counts[x, a, j] * values[s]
                    new = (reward_sums[x, a] + gamma * total) / v
                diff = abs(new - q[x, a])
                if diff > change:
                    change = diff
                q[x, a] = new
                if new > best:
                    best = new
            new_values[x] = 0.0 if ends[x] else best
            if new_values[x] != values[x]:
                changed[n_changed] = x
                n_changed += 1
        if horizon > 0 and n_changed == 0:
            return sweep + 1  # a fixed point: every later sweep gives these same values
        n_todo = 0
        for i in range(n_changed):
            x = changed[i]
            values[x] = new_values[x]
            for r in range(start[x], start[x + 1]):
                y = readers[r]
                if not queued[y]:
                    queued[y] = True
                    todo[n_todo] = y
                    n_todo += 1
        for i in range(n_todo):
            queued[todo[i]] = False
        if horizon <= 0 and change <= tolerance:
            return sweep + 1
    return sweeps


@inline_jit
def rmax_update(
    t: RMaxTables,
    x: int,
    a: int,
    reward: float,
    x2: int,
    terminated: bool,
    truncated: bool,
    epsilon: float,
    online: bool,
) -> int:
    """Count the step; online, replan (batched: once ``replan_interval`` steps
    have passed since the last plan and some pair has become known since)."""
    # Every array is taken out of the tables here, none in a branch: an
    # array read out of a tuple inside a branch costs about 100 ns compiled.
    successors, counts, visits, schedule = t.successors, t.counts, t.visits, t.schedule
    visited, reward_sums, ends = t.visited, t.reward_sums, t.ends
    for j in range(successors.shape[2]):
        if successors[x, a, j] == x2:
            counts[x, a, j] += 1
            break
        if successors[x, a, j] < 0:
            successors[x, a, j] = x2
            counts[x, a, j] = 1
            break
    else:
        return -1
    if visits[x].sum() == 0:
        visited[schedule[3]] = x
        schedule[3] += 1
    visits[x, a] += 1
    reward_sums[x, a] += reward
    if terminated:
        ends[x2] = True
    if online:
        if visits[x, a] == t.known:
            schedule[0] += 1
        schedule[1] += 1
        if schedule[0] > 0 and schedule[1] >= t.replan_interval:
            plan(t)
            schedule[0] = 0
            schedule[1] = 0
            schedule[2] += 1
    return 0


@jit
def rmax_run(
    tables: Any,
    control: K.Control,
    episode: IntArray,
    model: K.Model,
    reward: K.Automaton,
    view: K.Automaton,
    follow: K.Follow,
    log: K.Log,
    exploration: K.Exploration,
    env_rng: np.random.Generator,
    agent_rng: np.random.Generator,
) -> int:
    """The agents' loop (:func:`nmrl.agents._kernels.run`) with this update."""
    return K.run(
        rmax_update, tables, control, episode, model, reward, view, follow, log, exploration,
        env_rng, agent_rng,
    )  # fmt: skip


@jit
def rmax_replay(
    tables: Any, log: K.Log, view: K.Automaton, counterfactual: bool, epsilon: float
) -> int:
    """Replay logged steps (:func:`nmrl.agents._kernels.replay`) with this update."""
    return K.replay(rmax_update, tables, log, view, counterfactual, epsilon)


class RMaxAlgorithm:
    """R-max: unknown pairs are worth ``v_max``; plans on the empirical model of the known ones.

    A pair (view, action) is *known* once it was tried ``known_threshold``
    times, so the greedy policy seeks the unknown ones out. In an environment
    with a step limit a plan is the finite-horizon dynamic program over that
    many steps; otherwise value iteration, warm-started, to convergence.
    Replanning is batched. As in the paper's experiments, actions are
    ε-greedy with respect to the planned values.

    References
    ----------
    R. I. Brafman and M. Tennenholtz, "R-max — a general polynomial time
    algorithm for near-optimal reinforcement learning", JMLR 3, 2002.
    """

    name = "rmax"
    Options: type[Options] = RMaxOptions
    update = staticmethod(rmax_update)
    run = staticmethod(rmax_run)
    replay = staticmethod(rmax_replay)
    learn_from_greedy = True
    may_skip_greedy = False

    def __init__(self, options: RMaxOptions, context: Context) -> None:
        n, k, width = context.n_views, context.n_actions, context.width
        v_max = float(context.v_max if options.v_max is None else options.v_max)
        self._tables = RMaxTables(
            q=np.full((n, k), v_max),
            successors=np.full((n, k, width), -1, dtype=np.int64),
            counts=np.zeros((n, k, width), dtype=np.int64),
            visits=np.zeros((n, k), dtype=np.int64),
            reward_sums=np.zeros((n, k)),
            ends=np.zeros(n, dtype=bool),
            visited=np.zeros(n, dtype=np.int64),
            schedule=np.zeros(4, dtype=np.int64),
            known=options.known_threshold,
            v_max=v_max,
            gamma=context.gamma,
            horizon=context.horizon,
            max_sweeps=options.max_sweeps or MAX_SWEEPS,
            tolerance=TOLERANCE * max(1.0, v_max),
            replan_interval=options.replan_interval,
        )

    @property
    def tables(self) -> RMaxTables:
        return self._tables

    @property
    def q(self) -> FloatArray:
        return self._tables.q

    @property
    def plans(self) -> int:
        """How many times the agent planned while it learned."""
        return int(self._tables.schedule[2])

    def grow(self) -> None:
        """Room for twice as many distinct successors per pair."""
        t = self._tables
        log.debug("R-max model widened to %d successors per pair", 2 * t.successors.shape[2])
        self._tables = t._replace(
            successors=np.concatenate([t.successors, np.full_like(t.successors, -1)], axis=2),
            counts=np.concatenate([t.counts, np.zeros_like(t.counts)], axis=2),
        )

    def after_replay(self) -> None:
        """Plan on what the replay counted."""
        plan(self._tables)
        self._tables.schedule[:2] = 0
