"""The compiled loop of the tabular agents, shared by every RL algorithm.

An RL algorithm is a named tuple of tables (with the action values ``q``
among them) and a compiled ``update(tables, x, a, reward, x2, terminated,
truncated, epsilon, online) -> int`` that learns from one step (``online``:
as it happens, rather than replayed; a negative result: the tables need more
room, see :class:`~nmrl.agents.algorithms.RLAlgorithm`). :func:`run` runs whole
stretches of steps in one call, sampling the environment from its tabular
model with the environment's own random generator by the rule its ``step``
uses; the Python path calls the same ``update`` once per step around a real
``env.step``, so the two agree step for step.

:func:`run` and :func:`replay` are inlined into each algorithm's own compiled
``run`` and ``replay``, which pass its ``update``: numba then caches one
loop per algorithm, keyed by the algorithm's tables alone. (A cached function
that takes a compiled function as an argument cannot add a new signature to
a cache another process wrote: numba's index holds the argument's dispatcher,
which does not survive the round trip.)
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from nmrl._jit import inline_jit, jit
from nmrl.automata import JointAutomaton
from nmrl.envs.tabular import sample_outcome

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class Model(NamedTuple):
    """A tabular model as :func:`run` samples it (see :class:`~nmrl.envs.TabularModel`)."""

    successors: IntArray
    cumulative: FloatArray
    single: IntArray
    rewards: FloatArray
    labels: IntArray
    terminal: BoolArray
    starts: IntArray  # episode e starts in starts[e % len]
    horizon: int  # 0: none


class Automaton(NamedTuple):
    """A joint automaton as :func:`run` reads it: δ, the value paid and the
    reward types fired (as bits) on entering each state, the initial state,
    the states that end the episode (a reward machine's terminal ones), and
    for a view that shapes the rewards its potential Φ and γΦ (empty: no
    shaping; see :func:`learn_step`)."""

    delta: IntArray
    paid: FloatArray
    fired: IntArray
    initial: int
    terminal: BoolArray
    potential: FloatArray
    discounted: FloatArray


class Exploration(NamedTuple):
    """ε falls linearly by ``decay`` per step from ``start`` to ``end``; with
    ``random_ties`` the greedy choice breaks ties at random."""

    start: float
    end: float
    decay: float
    random_ties: bool


class Control(NamedTuple):
    """How long one call of :func:`run` goes on, and what it does on the way.

    It runs ``steps`` steps, or with ``whole_episodes`` on to the end of the
    episode; it stops early once the finished episodes reach
    ``until_episodes`` (if positive), and with ``watch`` at the end of the
    first episode in which a step fired otherwise than the view predicts.
    Without ``learn`` the tables are not updated; with ``counterfactual``
    each step updates them for every view state (:func:`learn_step`).
    """

    steps: int
    step0: int
    whole_episodes: bool
    until_episodes: int
    watch: bool
    learn: bool
    counterfactual: bool


class Follow(NamedTuple):
    """A word to act out at the start of the run's first episode (empty: none)."""

    actions: IntArray
    labels: IntArray


class Log(NamedTuple):
    """Per step ``[state, action, label, next state, end, reward state, view
    state]`` (end: 0, 1 truncated, 2 terminated by the reward automaton, 3
    terminated by the environment) and its reward (empty: none)."""

    rows: IntArray
    rewards: FloatArray


NO_FOLLOW = Follow(np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64))
NO_LOG = Log(np.zeros((0, 7), dtype=np.int64), np.zeros(0))


_NO_POTENTIAL = np.zeros(0)


def automaton(
    joint: JointAutomaton, potential: FloatArray | None = None, gamma: float = 1.0
) -> Automaton:
    """A joint automaton's arrays, for the kernels (with ``potential``: shaping
    the rewards by it, at discount ``gamma``)."""
    phi = _NO_POTENTIAL if potential is None else np.ascontiguousarray(potential, dtype=np.float64)
    return Automaton(
        joint.delta, joint.paid, joint.fired, joint.initial, joint.terminal, phi, gamma * phi
    )


@jit
def shaping(view: Automaton, v: int, v2: int, ends: bool) -> float:
    """What potential-based shaping adds to a step from view state ``v`` to ``v2``:
    ``γΦ(v2) - Φ(v)``, with ``Φ = 0`` once the episode ended (Ng et al., ICML 1999)."""
    if view.potential.shape[0] == 0:
        return 0.0
    return float((0.0 if ends else view.discounted[v2]) - view.potential[v])


@jit
def epsilon_at(step: int, start: float, end: float, decay: float) -> float:
    """The exploration rate after ``step`` steps: linear from start to end."""
    return max(end, start - decay * step)


@jit
def greedy(values: FloatArray) -> int:
    """The first action of highest value."""
    best = 0
    for a in range(1, values.shape[0]):
        if values[a] > values[best]:
            best = a
    return best


@jit
def choose(
    q: FloatArray, x: int, epsilon: float, rng: np.random.Generator, random_ties: bool
) -> int:
    """ε-greedy: with probability ε a uniformly random action, else the greedy
    one (with ``random_ties``, one of the best drawn uniformly, if they are several)."""
    if rng.random() < epsilon:
        return int(rng.random() * q.shape[1])
    best = greedy(q[x])
    if random_ties:
        ties = 0
        for a in range(q.shape[1]):
            if q[x, a] == q[x, best]:
                ties += 1
        if ties > 1:
            pick = int(rng.random() * ties)
            for a in range(q.shape[1]):
                if q[x, a] == q[x, best]:
                    if pick == 0:
                        return a
                    pick -= 1
    return best


_sample = jit(sample_outcome)


@inline_jit
def learn_step(
    update: Any,
    tables: Any,
    view: Automaton,
    counterfactual: bool,
    s: int,
    v: int,
    a: int,
    label: int,
    r: float,
    s2: int,
    terminated: bool,
    env_ended: bool,
    truncated: bool,
    epsilon: float,
    online: bool,
) -> int:
    """Learn from one step from view state ``v``; ``counterfactual``: from every view state.

    Counterfactual experience (Toro Icarte et al., ICML 2018; JAIR 2022): the
    step from environment state ``s`` could have been taken in any state
    ``u`` of the view, which would then have gone to ``δ(u, label)`` and paid
    what the view predicts there, ``r`` with the view's prediction for the
    real step replaced by its prediction for ``u``'s; it ends the episode
    if the environment ended it (``env_ended``) or the view ends there. The
    other view states are updated first (as replayed steps, ``online``
    false), the real one last. A view with a potential shapes each of these
    rewards by its own step (:func:`shaping`). Returns ``update``'s result
    (negative: more room needed).
    """
    n_view = view.delta.shape[0]
    v2 = view.delta[v, label]
    if counterfactual and n_view > 1:
        base = r - view.paid[v2]
        for u in range(n_view):
            if u == v:
                continue
            u2 = view.delta[u, label]
            x, x2 = s * n_view + u, s2 * n_view + u2
            ends = env_ended or view.terminal[u2]
            r_u = base + view.paid[u2] + shaping(view, u, u2, ends)
            if update(tables, x, a, r_u, x2, ends, truncated and not ends, epsilon, False) < 0:
                return -1
    r_v = r + shaping(view, v, v2, terminated)
    return int(update(tables, s * n_view + v, a, r_v, s2 * n_view + v2, terminated, truncated,
                      epsilon, online))  # fmt: skip


@inline_jit
def run(
    update: Any,
    tables: Any,
    control: Control,
    episode: IntArray,
    model: Model,
    reward: Automaton,
    view: Automaton,
    follow: Follow,
    log: Log,
    exploration: Exploration,
    env_rng: np.random.Generator,
    agent_rng: np.random.Generator,
) -> int:
    """An RL algorithm on a tabular model, its reward automaton and a view automaton.

    The agent sees ``state * n_view + view state``: the view is the reward
    automaton itself (an oracle), automata the agent learned, or one state
    (vanilla). ``episode`` holds ``[state, steps taken, reward state, view
    state, episodes finished]``, updated in place so that a later call
    continues. The episode that starts the run acts out ``follow`` while
    every label so far was the word's (and its action is known, >= 0), then
    explores as usual. Returns the steps run, or -1 if ``update`` asked for
    more room (the tables were left as before that step).
    """
    n_view = view.delta.shape[0]
    logging = log.rows.shape[0] > 0
    mismatch = False
    following = episode[1] == 0 and follow.labels.shape[0] > 0
    s, t, d, v = episode[0], episode[1], episode[2], episode[3]
    x = s * n_view + v
    start, end, decay, random_ties = exploration
    bound = control.steps + model.horizon if control.whole_episodes else control.steps
    for k in range(bound):
        if following and (t >= follow.labels.shape[0] or follow.actions[t] < 0):
            following = False
        if following:
            a = follow.actions[t]
        else:
            epsilon = epsilon_at(control.step0 + k, start, end, decay)
            a = choose(tables.q, x, epsilon, agent_rng, random_ties)
        j = _sample(model.cumulative[s, a], model.single[s, a], env_rng)
        s2 = model.successors[s, a, j]
        label = model.labels[s, a, j]
        if following and label != follow.labels[t]:
            following = False
        d2 = reward.delta[d, label]
        v2 = view.delta[v, label]
        r = model.rewards[s, a, j] + reward.paid[d2]
        t += 1
        env_ended = model.terminal[s2]
        terminated = env_ended or reward.terminal[d2]
        truncated = (not terminated) and model.horizon > 0 and t >= model.horizon
        x2 = s2 * n_view + v2
        if control.learn:
            epsilon = epsilon_at(control.step0 + k + 1, start, end, decay)
            if learn_step(update, tables, view, control.counterfactual, s, v, a, label, r, s2,
                          terminated, env_ended, truncated, epsilon, True) < 0:  # fmt: skip
                return -1
        if logging:
            rows = log.rows
            rows[k, 0], rows[k, 1], rows[k, 2], rows[k, 3] = s, a, label, s2
            rows[k, 4] = 3 if env_ended else (2 if terminated else (1 if truncated else 0))
            rows[k, 5], rows[k, 6] = d2, v2
            log.rewards[k] = r
        if control.watch and reward.fired[d2] != view.fired[v2]:
            mismatch = True
        if terminated or truncated:
            episode[4] += 1
            following = False
            s = model.starts[episode[4] % model.starts.shape[0]]
            t, d, v = 0, reward.initial, view.initial
            x = s * n_view + v
            if (
                mismatch
                or (control.until_episodes > 0 and episode[4] >= control.until_episodes)
                or (control.whole_episodes and k + 1 >= control.steps)
            ):
                episode[0], episode[1], episode[2], episode[3] = s, t, d, v
                return k + 1
        else:
            s, d, v, x = s2, d2, v2, x2
    episode[0], episode[1], episode[2], episode[3] = s, t, d, v
    return bound


@inline_jit
def replay(
    update: Any, tables: Any, log: Log, view: Automaton, counterfactual: bool, epsilon: float
) -> int:
    """Learn from logged steps (rows as :func:`run` writes them) seen through a view
    (with ``counterfactual``, from every view state, as :func:`learn_step`).

    Each episode starts in the view's initial state. Returns -1 if ``update``
    asked for more room, else 0.
    """
    v = view.initial
    for k in range(log.rows.shape[0]):
        row = log.rows[k]
        s, a, label, s2, end = row[0], row[1], row[2], row[3], row[4]
        if learn_step(update, tables, view, counterfactual, s, v, a, label, log.rewards[k], s2,
                      end >= 2, end == 3, end == 1, epsilon, False) < 0:  # fmt: skip
            return -1
        v = view.initial if end else view.delta[v, label]
    return 0
