"""Tabular agents with fixed automata: optimality with the oracle, the two paths, seeds."""

import gymnasium as gym
import numpy as np
import pytest

import nmrl
from nmrl.agents import make
from nmrl.envs import ProductObservation
from nmrl.errors import NmrlError
from nmrl.solve import optimal_value, policy_value

BANDIT = "nmrl/NonMarkovianBandit-v0"
ROBOT = "nmrl/RobotWorld-v0"
AGENTS = {
    # Optimistic initial values: with 0, reward 2 gets stuck on a worse cycle.
    "qlearning": ({"epsilon_decay": 5e-6, "initial_value": 100.0}, 400_000),
    "rmax": ({"epsilon_decay": 2e-5, "replan_interval": 2_000}, 60_000),
    "sarsa": ({"epsilon_decay": 5e-6, "initial_value": 100.0}, 400_000),
}


def task(env_id, spec, oracle, flatten=True):
    env = gym.make(env_id, reward_spec=spec)
    return ProductObservation(env, flatten=flatten) if oracle else env


@pytest.mark.parametrize("agent", sorted(AGENTS))
@pytest.mark.parametrize("i", range(1, 5))
def test_oracle_agents_reach_the_optimum_on_the_bandit(agent, i):
    options, steps = AGENTS[agent]
    env = task(BANDIT, f"bandit/reward{i}", oracle=True)
    learner = make(agent, env, seed=0, **options).learn(steps)
    assert learner.compiled
    assert policy_value(env, learner.greedy_policy()) == pytest.approx(optimal_value(env))


@pytest.mark.parametrize("agent", sorted(AGENTS))
@pytest.mark.parametrize("i", range(1, 5))
def test_vanilla_agents_do_not(agent, i):
    options, steps = AGENTS[agent]
    env = task(BANDIT, f"bandit/reward{i}", oracle=False)
    learner = make(agent, env, seed=0, **options).learn(steps)
    assert policy_value(env, learner.greedy_policy()) < optimal_value(env) - 0.5


@pytest.mark.parametrize("name", sorted(AGENTS))
@pytest.mark.parametrize("env_id", [BANDIT, ROBOT])
@pytest.mark.parametrize("oracle", [False, True])
def test_compiled_and_python_paths_agree_step_for_step(name, env_id, oracle):
    spec = "bandit/reward4" if env_id == BANDIT else "robot_world/reward4"
    options = {"seed": 3, "epsilon_decay": 1e-3}  # past the floor: both paths keep it
    if name == "rmax":
        options["replan_interval"] = 150
    fast = make(name, task(env_id, spec, oracle), compiled=True, **options)
    slow = make(name, task(env_id, spec, oracle, flatten=False), compiled=False, **options)
    for chunk in (700, 1, 1299):  # chunks: state carries over between calls
        fast.learn(chunk)
        slow.learn(chunk)
        assert np.array_equal(fast.q, _reached_rows(slow.q, fast))
        assert (fast.steps, fast.episodes) == (slow.steps, slow.episodes)
    if name == "rmax":
        assert fast.algorithm.plans == slow.algorithm.plans >= 1
        visits = fast.algorithm.tables.visits
        assert np.array_equal(visits, _reached_rows(slow.algorithm.tables.visits, fast))


def _reached_rows(table, narrow):
    """A table of a view of every tuple of DFA states, on the joint states of
    ``narrow``'s view, as ``narrow`` numbers them.

    A flattened ProductObservation numbers the joint states that some word
    reaches; a tuple one shows every tuple of DFA states (their mixed-radix
    code). With no automata both are the plain table."""
    shown = narrow._shown()
    if shown is None:
        return table
    rows = table.reshape(-1, int(np.prod(shown.sizes)), *table.shape[1:])
    return rows[:, shown.codes].reshape(-1, *table.shape[1:])


@pytest.mark.parametrize("name", sorted(AGENTS))
@pytest.mark.parametrize("compiled", [True, False])
def test_the_oracle_source_sees_what_a_product_observation_shows(name, compiled):
    """``name+oracle`` tracks the reward DFAs itself; on a ProductObservation the
    vanilla agent reads them from the observation: the same view, the same run."""
    spec = "robot_world/reward4"
    options = {"seed": 5, "epsilon_decay": 1e-4, "compiled": compiled}
    own = make(f"{name}+oracle", task(ROBOT, spec, oracle=False), **options).learn(3_000)
    shown = make(name, task(ROBOT, spec, oracle=True), **options).learn(3_000)
    assert np.array_equal(own.q, shown.q)  # a flattened observation: the same joint states
    assert [d.n_states for d in own.greedy_policy().automata] == [
        d.n_states for d in shown.greedy_policy().automata
    ]


@pytest.mark.parametrize("name", sorted(AGENTS))
def test_seeds_reproduce_runs_exactly(name):
    runs = [
        make(name, task(ROBOT, "robot_world/reward3", True), seed=s).learn(20_000).q
        for s in (1, 1, 2)
    ]
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])


def test_oracle_rmax_gets_close_to_the_optimum_on_robot_world():
    env = task(ROBOT, "robot_world/reward1", True)
    agent = make("rmax", env, seed=0, known_threshold=3).learn(1_000_000)
    assert policy_value(env, agent.greedy_policy()) > optimal_value(env) - 0.1


def test_any_discrete_gymnasium_env_runs_on_the_python_path():
    env = gym.make("FrozenLake-v1", is_slippery=False)
    agent = make("qlearning", env, seed=0, gamma=0.9, epsilon_decay=1e-4).learn(20_000)
    assert not agent.compiled
    obs, _ = env.reset(seed=0)
    policy = agent.greedy_policy().actions
    for _ in range(20):
        obs, reward, terminated, truncated, _ = env.step(int(policy[obs]))
        if terminated or truncated:
            break
    assert reward == 1.0
    rmax = make("rmax", env, seed=0, gamma=0.9, replan_interval=200).learn(5_000)
    assert rmax.algorithm.plans > 0


def test_errors():
    with pytest.raises(NmrlError, match="compiled=True"):
        make("qlearning", gym.make("FrozenLake-v1"), compiled=True)
    with pytest.raises(NmrlError, match="discrete observation"):
        make("qlearning", gym.make("CartPole-v1"))
    with pytest.raises(NmrlError, match="total_steps"):
        make("qlearning", task(BANDIT, "bandit/reward1", True)).learn(-1)
    with pytest.raises(NmrlError, match="known_threshold: must be at least 1, not 0"):
        make("rmax", task(BANDIT, "bandit/reward1", True), known_threshold=0)


def test_package_exports():
    assert nmrl.agents.make is make and nmrl.solve.optimal_value is optimal_value


def test_expected_sarsa_targets_the_epsilon_greedy_expectation():
    """One update by hand: the target is r + γ ((1 − ε) max Q(x2) + ε mean Q(x2))."""
    from nmrl.agents.algorithms.qlearning import QTables
    from nmrl.agents.algorithms.sarsa import expected_sarsa_update

    q = np.array([[0.0, 0.0, 0.0], [1.0, 4.0, 1.0]])
    tables = QTables(q, 0.5, 0.9, True)
    expected_sarsa_update(tables, 0, 2, 1.0, 1, False, False, 0.3, True)
    target = 1.0 + 0.9 * (0.7 * 4.0 + 0.3 * 2.0)
    assert q[0, 2] == pytest.approx(0.5 * target)
    expected_sarsa_update(tables, 0, 1, 2.0, 1, True, False, 0.3, True)  # terminal: r alone
    assert q[0, 1] == pytest.approx(1.0)
    expected_sarsa_update(tables, 0, 0, 2.0, 1, False, True, 0.3, True)  # truncated: bootstrap
    assert q[0, 0] == pytest.approx(0.5 * (2.0 + 0.9 * (0.7 * 4.0 + 0.3 * 2.0)))


def test_the_compiled_path_sees_through_transparent_wrappers_and_says_why_it_falls_back():
    from nmrl.errors import NmrlWarning

    def wrapped():
        env = gym.make(ROBOT, reward_spec="robot_world/reward4", max_episode_steps=20)
        return gym.wrappers.RecordEpisodeStatistics(env)

    options = {"seed": 2, "epsilon_decay": 1e-4}
    fast = make("qlearning+oracle", wrapped(), **options).learn(3_000)
    slow = make("qlearning+oracle", wrapped(), compiled=False, **options).learn(3_000)
    assert fast.compiled and fast.fast.model.horizon == 20
    assert (fast.episodes, slow.episodes) == (150, 150)  # the step limit is the TimeLimit's
    assert np.array_equal(fast.q, slow.q)

    class Scaled(gym.RewardWrapper):
        def reward(self, reward):
            return 2 * reward

    with pytest.warns(NmrlWarning, match="cannot see through the wrapper Scaled"):
        agent = make("qlearning", Scaled(wrapped()), seed=0)
    assert not agent.compiled


@pytest.mark.slow  # compiles the loops from nothing, twice
def test_a_process_adds_its_kernels_to_a_cache_another_process_wrote(tmp_path):
    """Each process compiles the loop of the algorithms it uses into numba's
    cache; a later process with another algorithm adds its own to the same
    index (numba cannot re-save an index whose keys hold compiled functions
    from another process, so no kernel takes one as an argument)."""
    import os
    import subprocess
    import sys

    script = (
        "import gymnasium as gym, nmrl, sys\n"
        "env = gym.make('nmrl/NonMarkovianBandit-v0', reward_spec='bandit/reward3')\n"
        "print(nmrl.agents.make(sys.argv[1], env, seed=0).learn(2_000).compiled)\n"
    )
    environment = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    for name in ("qlearning", "rmax"):
        done = subprocess.run(
            [sys.executable, "-c", script, name], env=environment, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr[-2000:]
        assert done.stdout.strip() == "True"


def _plan_by_full_sweeps(t):
    """R-max's plan as first written: every swept view recomputed at every sweep."""
    q = t.q.copy()
    n, n_actions, m = t.successors.shape
    visited = [int(x) for x in t.visited[: t.schedule[3]]]
    values = [
        0.0 if t.ends[x] else (float(q[x].max()) if t.horizon <= 0 else t.v_max) for x in range(n)
    ]
    if t.horizon > 0:
        for x in visited:
            values[x] = 0.0
    for sweep in range(t.horizon if t.horizon > 0 else t.max_sweeps):
        change, new_values = 0.0, list(values)
        for x in visited:
            best = -np.inf
            for a in range(n_actions):
                v = int(t.visits[x, a])
                if v < t.known:
                    new = t.v_max
                else:
                    total = 0.0
                    for j in range(m):
                        s = int(t.successors[x, a, j])
                        if s < 0:
                            break
                        total += float(t.counts[x, a, j]) * values[s]
                    new = (float(t.reward_sums[x, a]) + t.gamma * total) / v
                change = max(change, abs(new - q[x, a]))
                q[x, a] = new
                best = max(best, new)
            new_values[x] = 0.0 if t.ends[x] else best
        if t.horizon > 0 and new_values == values:
            return q, sweep + 1
        values = new_values
        if t.horizon <= 0 and change <= t.tolerance:
            return q, sweep + 1
    return q, t.horizon if t.horizon > 0 else t.max_sweeps


@pytest.mark.parametrize("seed", range(40))
def test_rmax_plans_as_full_sweeps_would_bit_for_bit(seed):
    # The plan recomputes only the views whose successors changed; random
    # models, with and without a horizon, must give the same values exactly.
    from nmrl.agents.algorithms.rmax import RMaxTables, plan

    rng = np.random.default_rng(seed)
    n, k, width = int(rng.integers(1, 15)), int(rng.integers(1, 4)), int(rng.integers(1, 4))
    successors = np.full((n, k, width), -1, dtype=np.int64)
    counts = np.zeros((n, k, width), dtype=np.int64)
    for x in range(n):
        for a in range(k):
            chosen = rng.choice(n, size=int(rng.integers(0, min(n, width) + 1)), replace=False)
            successors[x, a, : chosen.size] = chosen
            counts[x, a, : chosen.size] = rng.integers(1, 4, chosen.size)
    visits = counts.sum(axis=2)
    order = rng.permutation(n)[: int(rng.integers(1, n + 1))]
    visited = np.zeros(n, dtype=np.int64)
    visited[: order.size] = order
    v_max = 1.0 / (1.0 - 0.9)
    tables = RMaxTables(
        q=rng.uniform(0.0, v_max, (n, k)),
        successors=successors,
        counts=counts,
        visits=visits,
        reward_sums=rng.uniform(-1.0, 1.0, (n, k)) * visits,
        ends=rng.random(n) < 0.2,
        visited=visited,
        schedule=np.array([0, 0, 0, order.size], dtype=np.int64),
        known=int(rng.integers(1, 4)),
        v_max=v_max,
        gamma=float(rng.uniform(0.5, 0.99)),
        horizon=int(rng.choice([0, 3, 40, 1000])),
        max_sweeps=1000,
        tolerance=1e-9 * v_max,
        replan_interval=1,
    )
    expected, expected_sweeps = _plan_by_full_sweeps(tables)
    sweeps = plan(tables)
    assert sweeps == expected_sweeps
    assert np.array_equal(tables.q, expected)
