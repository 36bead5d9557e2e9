"""Compiled pieces of the tabular agents, shared by their Python and fast paths.

The agents' decisions and updates are these functions in both paths, so the
two agree step for step: the Python path calls them once per step around a
real ``env.step``; the fast path runs whole stretches of steps in one call,
sampling the environment from its tabular model with the environment's own
random generator, in the same way the environment's ``step`` does.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nmrl._jit import jit

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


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
def choose(q: FloatArray, x: int, epsilon: float, rng: np.random.Generator) -> int:
    """ε-greedy: with probability ε a uniformly random action, else the greedy one."""
    if rng.random() < epsilon:
        return int(rng.random() * q.shape[1])
    return greedy(q[x])


@jit
def q_update(
    q: FloatArray,
    x: int,
    a: int,
    reward: float,
    x2: int,
    terminated: bool,
    alpha: float,
    gamma: float,
) -> None:
    """One Q-learning update; no bootstrap from a terminal state."""
    target = reward
    if not terminated:
        target += gamma * q[x2].max()
    q[x, a] += alpha * (target - q[x, a])


@jit
def sample_outcome(cumulative: FloatArray, single: int, u_source: np.random.Generator) -> int:
    """The outcome index a built-in environment's step picks.

    ``single`` is the only possible outcome, or -1 when there are several:
    then one uniform u is drawn and the first outcome whose cumulative
    probability exceeds u is taken, which is how the built-in environments
    sample their steps (one ``random()`` per step with several outcomes,
    none otherwise).
    """
    if single >= 0:
        return single
    u = u_source.random()
    last = cumulative.shape[0] - 1
    j = 0
    while j < last and u >= cumulative[j]:
        j += 1
    return j


@jit
def qlearning_run(
    q: FloatArray,
    n_steps: int,
    max_episodes: int,
    whole_episodes: bool,
    step0: int,
    episode: IntArray,
    successors: IntArray,
    cumulative: FloatArray,
    single: IntArray,
    rewards: FloatArray,
    labels: IntArray,
    terminal: npt.NDArray[np.bool_],
    initial: int,
    horizon: int,
    reward_delta: IntArray,
    reward_paid: FloatArray,
    reward_initial: int,
    view_delta: IntArray,
    view_initial: int,
    paid_mask: IntArray,
    view_mask: IntArray,
    target_actions: IntArray,
    target_labels: IntArray,
    log: IntArray,
    log_rewards: FloatArray,
    alpha: float,
    gamma: float,
    bootstrap_truncated: bool,
    eps_start: float,
    eps_end: float,
    eps_decay: float,
    env_rng: np.random.Generator,
    agent_rng: np.random.Generator,
) -> int:
    """Q-learning on a tabular model with reward DFAs, for at most ``n_steps`` steps.

    The reward DFAs run as one joint automaton (``reward_delta``, which pays
    ``reward_paid`` on entering a state); the agent sees ``state * n_view +
    view state``, where the view automaton is the reward automaton itself
    (an oracle), the automata the agent learned, or one state (vanilla).
    ``episode`` holds ``[state, steps taken, reward state, view state,
    episodes finished]``, updated in place so that a later call continues.
    The run also stops once ``max_episodes`` episodes have finished (if
    positive); with ``whole_episodes`` it runs past ``n_steps`` to the end of
    the episode (the log needs ``n_steps + horizon`` rows then). With a
    non-empty ``log`` each step is written to its row ``[state, action,
    label, next state, end, reward state, view state]`` (end: 0, 1
    truncated, 2 terminated; the states after the step) and its reward to
    ``log_rewards``. With non-empty ``paid_mask`` (the reward types, as bits,
    that each reward state pays) and ``view_mask`` (those each view state
    predicts), the run also stops at the end of the first episode in which
    a step was paid otherwise than the view predicts. With a non-empty
    ``target_labels``, the episode that starts the run tries to act them out:
    at its step t it takes ``target_actions[t]`` while every label so far was
    the target's (and the action is known, >= 0), then explores as usual.
    Returns the steps run.
    """
    n_view = view_delta.shape[0]
    logging = log.shape[0] > 0
    watch = paid_mask.shape[0] > 0
    mismatch = False
    following = episode[1] == 0 and target_labels.shape[0] > 0
    s, t, d, v = episode[0], episode[1], episode[2], episode[3]
    x = s * n_view + v
    bound = n_steps + horizon if whole_episodes else n_steps
    for k in range(bound):
        if following and (t >= target_labels.shape[0] or target_actions[t] < 0):
            following = False
        if following:
            a = target_actions[t]
        else:
            a = choose(q, x, epsilon_at(step0 + k, eps_start, eps_end, eps_decay), agent_rng)
        j = sample_outcome(cumulative[s, a], single[s, a], env_rng)
        s2 = successors[s, a, j]
        label = labels[s, a, j]
        if following and label != target_labels[t]:
            following = False
        d2 = reward_delta[d, label]
        v2 = view_delta[v, label]
        reward = rewards[s, a, j] + reward_paid[d2]
        t += 1
        terminated = terminal[s2]
        truncated = (not terminated) and horizon > 0 and t >= horizon
        x2 = s2 * n_view + v2
        stop = terminated or (truncated and not bootstrap_truncated)
        q_update(q, x, a, reward, x2, stop, alpha, gamma)
        if logging:
            log[k, 0], log[k, 1], log[k, 2], log[k, 3] = s, a, label, s2
            log[k, 4] = 2 if terminated else (1 if truncated else 0)
            log[k, 5], log[k, 6] = d2, v2
            log_rewards[k] = reward
        if watch and paid_mask[d2] != view_mask[v2]:
            mismatch = True
        if terminated or truncated:
            episode[4] += 1
            following = False
            s, t, d, v = initial, 0, reward_initial, view_initial
            x = s * n_view + v
            if (
                mismatch
                or (max_episodes > 0 and episode[4] >= max_episodes)
                or (whole_episodes and k + 1 >= n_steps)
            ):
                episode[0], episode[1], episode[2], episode[3] = s, t, d, v
                return k + 1
        else:
            s, d, v, x = s2, d2, v2, x2
    episode[0], episode[1], episode[2], episode[3] = s, t, d, v
    return bound


@jit
def replay(
    q: FloatArray,
    log: IntArray,
    log_rewards: FloatArray,
    view_delta: IntArray,
    view_initial: int,
    alpha: float,
    gamma: float,
    bootstrap_truncated: bool,
    successors: IntArray,
    counts: IntArray,
    visits: IntArray,
    reward_sums: FloatArray,
    ends: npt.NDArray[np.bool_],
    visited: IntArray,
    schedule: IntArray,
    rmax: bool,
) -> int:
    """Replay logged steps (rows as :func:`qlearning_run` writes them) through a view.

    Each episode starts in ``view_initial``. Q-learning updates ``q``; R-max
    (``rmax``) counts the transitions into its model instead, without
    planning. Returns -1 if an R-max pair needs more successor slots, else 0.
    """
    n_view = view_delta.shape[0]
    v = view_initial
    for k in range(log.shape[0]):
        s, a, label, s2, end = log[k, 0], log[k, 1], log[k, 2], log[k, 3], log[k, 4]
        v2 = view_delta[v, label]
        x, x2 = s * n_view + v, s2 * n_view + v2
        if rmax:
            count = rmax_record(
                successors, counts, visits, reward_sums, ends, visited, schedule,
                x, a, log_rewards[k], x2, end == 2,
            )  # fmt: skip
            if count < 0:
                return -1
        else:
            stop = end == 2 or (end == 1 and not bootstrap_truncated)
            q_update(q, x, a, log_rewards[k], x2, stop, alpha, gamma)
        v = view_initial if end else v2
    return 0


@jit
def rmax_record(
    successors: IntArray,
    counts: IntArray,
    visits: IntArray,
    reward_sums: FloatArray,
    ends: npt.NDArray[np.bool_],
    visited: IntArray,
    schedule: IntArray,
    x: int,
    a: int,
    reward: float,
    x2: int,
    terminated: bool,
) -> int:
    """Count one transition of the pair (x, a) into x2.

    A state acted in for the first time is appended to ``visited``
    (``schedule[3]`` counts them). Returns -1 if the pair has no room for
    another distinct successor (the caller grows the arrays), otherwise the
    pair's new visit count.
    """
    m = successors.shape[2]
    for j in range(m):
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
    return int(visits[x, a])


@jit
def rmax_plan(
    q: FloatArray,
    successors: IntArray,
    counts: IntArray,
    visits: IntArray,
    reward_sums: FloatArray,
    ends: npt.NDArray[np.bool_],
    visited: IntArray,
    n_visited: int,
    known: int,
    v_max: float,
    gamma: float,
    horizon: int,
    max_sweeps: int,
    tolerance: float,
) -> int:
    """Plan on the known model; ``q`` is overwritten with the action values.

    With a horizon H (episodic tasks), H sweeps of finite-horizon dynamic
    programming from zero: the values of the best H-step policy. Without
    one, value iteration warm-started from ``q`` until the largest change is
    at most ``tolerance`` (or ``max_sweeps``). Only the states the agent has
    acted in (``visited``) are swept; the others keep their optimistic
    values. Unknown pairs (fewer than ``known`` visits) are worth ``v_max``;
    states reached by a terminating step are worth 0. Returns the sweeps done.
    """
    n_actions, m = successors.shape[1], successors.shape[2]
    values = np.empty(successors.shape[0])
    for x in range(successors.shape[0]):
        values[x] = 0.0 if ends[x] else (q[x].max() if horizon <= 0 else v_max)
    if horizon > 0:
        for i in range(n_visited):
            values[visited[i]] = 0.0
    sweeps = horizon if horizon > 0 else max_sweeps
    new_values = values.copy()
    for sweep in range(sweeps):
        change = 0.0
        for i in range(n_visited):
            x = visited[i]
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
        values[:] = new_values
        if horizon <= 0 and change <= tolerance:
            return sweep + 1
    return sweeps


@jit
def rmax_run(
    q: FloatArray,
    n_steps: int,
    max_episodes: int,
    whole_episodes: bool,
    step0: int,
    episode: IntArray,
    schedule: IntArray,
    successors: IntArray,
    cumulative: FloatArray,
    single: IntArray,
    rewards: FloatArray,
    labels: IntArray,
    terminal: npt.NDArray[np.bool_],
    initial: int,
    horizon: int,
    reward_delta: IntArray,
    reward_paid: FloatArray,
    reward_initial: int,
    view_delta: IntArray,
    view_initial: int,
    paid_mask: IntArray,
    view_mask: IntArray,
    target_actions: IntArray,
    target_labels: IntArray,
    log: IntArray,
    log_rewards: FloatArray,
    model_successors: IntArray,
    model_counts: IntArray,
    model_visits: IntArray,
    model_rewards: FloatArray,
    model_ends: npt.NDArray[np.bool_],
    visited: IntArray,
    known: int,
    v_max: float,
    gamma: float,
    planning_horizon: int,
    max_sweeps: int,
    tolerance: float,
    replan_interval: int,
    eps_start: float,
    eps_end: float,
    eps_decay: float,
    env_rng: np.random.Generator,
    agent_rng: np.random.Generator,
) -> int:
    """R-max on a tabular model with reward DFAs, for at most ``n_steps`` steps.

    As :func:`qlearning_run`; ``schedule`` holds ``[pairs newly known since
    the last plan, steps since the last plan, plans made, states visited]``.
    Returns the steps run, or -1 if a pair needs more successor slots (cannot
    happen with the model's own branching).
    """
    n_view = view_delta.shape[0]
    logging = log.shape[0] > 0
    watch = paid_mask.shape[0] > 0
    mismatch = False
    following = episode[1] == 0 and target_labels.shape[0] > 0
    s, t, d, v = episode[0], episode[1], episode[2], episode[3]
    x = s * n_view + v
    bound = n_steps + horizon if whole_episodes else n_steps
    for k in range(bound):
        if following and (t >= target_labels.shape[0] or target_actions[t] < 0):
            following = False
        if following:
            a = target_actions[t]
        else:
            a = choose(q, x, epsilon_at(step0 + k, eps_start, eps_end, eps_decay), agent_rng)
        j = sample_outcome(cumulative[s, a], single[s, a], env_rng)
        s2 = successors[s, a, j]
        label = labels[s, a, j]
        if following and label != target_labels[t]:
            following = False
        d2 = reward_delta[d, label]
        v2 = view_delta[v, label]
        reward = rewards[s, a, j] + reward_paid[d2]
        t += 1
        terminated = terminal[s2]
        truncated = (not terminated) and horizon > 0 and t >= horizon
        x2 = s2 * n_view + v2
        count = rmax_record(
            model_successors, model_counts, model_visits, model_rewards, model_ends,
            visited, schedule, x, a, reward, x2, terminated,
        )  # fmt: skip
        if count < 0:
            return -1
        rmax_after_step(
            q, count, schedule, model_successors, model_counts, model_visits, model_rewards,
            model_ends, visited, known, v_max, gamma, planning_horizon, max_sweeps, tolerance,
            replan_interval,
        )  # fmt: skip
        if logging:
            log[k, 0], log[k, 1], log[k, 2], log[k, 3] = s, a, label, s2
            log[k, 4] = 2 if terminated else (1 if truncated else 0)
            log[k, 5], log[k, 6] = d2, v2
            log_rewards[k] = reward
        if watch and paid_mask[d2] != view_mask[v2]:
            mismatch = True
        if terminated or truncated:
            episode[4] += 1
            following = False
            s, t, d, v = initial, 0, reward_initial, view_initial
            x = s * n_view + v
            if (
                mismatch
                or (max_episodes > 0 and episode[4] >= max_episodes)
                or (whole_episodes and k + 1 >= n_steps)
            ):
                episode[0], episode[1], episode[2], episode[3] = s, t, d, v
                return k + 1
        else:
            s, d, v, x = s2, d2, v2, x2
    episode[0], episode[1], episode[2], episode[3] = s, t, d, v
    return bound


@jit
def rmax_after_step(
    q: FloatArray,
    count: int,
    schedule: IntArray,
    successors: IntArray,
    counts: IntArray,
    visits: IntArray,
    reward_sums: FloatArray,
    ends: npt.NDArray[np.bool_],
    visited: IntArray,
    known: int,
    v_max: float,
    gamma: float,
    planning_horizon: int,
    max_sweeps: int,
    tolerance: float,
    replan_interval: int,
) -> None:
    """Batched replanning: after ``replan_interval`` steps, if some pair became known."""
    if count == known:
        schedule[0] += 1
    schedule[1] += 1
    if schedule[0] > 0 and schedule[1] >= replan_interval:
        rmax_plan(
            q, successors, counts, visits, reward_sums, ends, visited, schedule[3], known,
            v_max, gamma, planning_horizon, max_sweeps, tolerance,
        )  # fmt: skip
        schedule[0] = 0
        schedule[1] = 0
        schedule[2] += 1
