"""The reward-machine benchmarks' grid worlds: Office and Craft, against their maps."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import nmrl  # noqa: F401
from nmrl.envs import CRAFT_MAPS, GRID_ACTIONS, NOTHING, CraftWorld, NMRReward, OfficeWorld
from nmrl.envs.wrappers import ProductObservation
from nmrl.errors import NmrlError

ROOT = Path(__file__).resolve().parents[1]
BENCHMARKS = ROOT.parent / "shared" / "benchmarks" / "reward-machines"


def moves(env, x, y):
    """Where each action takes the agent from (x, y), and the label, by stepping the env."""
    out = []
    model = env.tabular_model()
    for a in range(len(GRID_ACTIONS)):
        s2 = int(model.successors[env.cell(x, y), a, 0])
        out.append((env.position(s2), env.alphabet.names[model.labels[env.cell(x, y), a, 0]]))
    return out


def test_office_moves_are_the_layouts():
    layout = json.loads((ROOT / "specs" / "office" / "layout.json").read_text())
    env = OfficeWorld()
    blocked = {(x, y, a) for x, y, a in layout["blocked_moves"]}
    where = {tuple(c): letter for letter, cells in layout["objects"].items() for c in cells}
    step = {"up": (0, 1), "right": (1, 0), "down": (0, -1), "left": (-1, 0)}
    assert layout["actions"] == list(GRID_ACTIONS)
    for x in range(12):
        for y in range(9):
            for name, ((x2, y2), label) in zip(GRID_ACTIONS, moves(env, x, y), strict=True):
                dx, dy = step[name]
                expected = (x, y) if (x, y, name) in blocked else (x + dx, y + dy)
                assert (x2, y2) == expected, (x, y, name)
                assert label == where.get((x2, y2), NOTHING)
    # Every move off the grid is among the blocked ones: the layout walls it in.
    assert all((0, y, "left") in blocked for y in range(9))
    obs, _ = env.reset(seed=0)
    assert env.position(obs) == tuple(layout["start"]) == (2, 1)


@pytest.mark.parametrize("number", CRAFT_MAPS)
def test_craft_moves_are_the_maps(number):
    rows = (ROOT / "specs" / "craft" / "maps" / f"map_{number}.map").read_text().splitlines()
    env = CraftWorld(map=number)
    step = {"up": (0, -1), "right": (1, 0), "down": (0, 1), "left": (-1, 0)}
    assert (env.width, env.height) == (41, 41)
    for y, row in enumerate(rows):
        for x, char in enumerate(row):
            if char == "X":
                continue
            for name, ((x2, y2), label) in zip(GRID_ACTIONS, moves(env, x, y), strict=True):
                dx, dy = step[name]
                wall = rows[y + dy][x + dx] == "X"
                assert (x2, y2) == ((x, y) if wall else (x + dx, y + dy))
                target = rows[y2][x2]
                assert label == (target if target.isalpha() and target.islower() else NOTHING)
            if char == "A":
                assert env.position(env.reset(seed=1)[0]) == (x, y)


def test_craft_map_must_exist():
    with pytest.raises(NmrlError, match="map must be one of"):
        CraftWorld(map=11)


@pytest.mark.skipif(not BENCHMARKS.is_dir(), reason="the benchmark data is not beside the project")
def test_the_shipped_worlds_and_tasks_are_the_benchmarks():
    shipped = ROOT / "specs"
    assert (shipped / "office" / "layout.json").read_text() == (
        BENCHMARKS / "office" / "layout.json"
    ).read_text()
    pairs = [
        (shipped / "office" / f"t{i}.txt", BENCHMARKS / "office" / f"t{i}.txt") for i in range(1, 5)
    ]
    for i in range(1, 11):
        pairs.append(
            (shipped / "craft" / f"t{i}.txt", BENCHMARKS / "craft" / "tasks" / f"t{i}.txt")
        )
        pairs.append(
            (shipped / "water" / f"t{i}.txt", BENCHMARKS / "water" / "tasks" / f"t{i}.txt")
        )
    for i in CRAFT_MAPS:
        pairs.append(
            (
                shipped / "craft" / "maps" / f"map_{i}.map",
                BENCHMARKS / "craft" / "maps" / f"map_{i}.txt",
            )
        )
    for ours, theirs in pairs:
        assert ours.read_text() == theirs.read_text(), ours


UP, RIGHT, DOWN, LEFT = range(4)


def walk(env, actions):
    env.reset(seed=0)
    out = []
    for a in actions:
        _, r, terminated, truncated, info = env.step(a)
        out.append((info["label"], r, terminated))
    return out


def path_to(env, goal_letters):
    """A shortest action sequence visiting the letters in order (avoiding plants), by BFS."""
    model = env.tabular_model()
    s = model.initial_state
    actions = []
    for letter in goal_letters:
        target = {env.cell(*c) for c in env.objects[letter]}
        parent = {s: None}
        queue = [s]
        plants = {env.cell(*c) for c in env.objects.get("n", [])}
        for u in queue:
            if u in target:
                break
            for a in range(4):
                v = int(model.successors[u, a, 0])
                if v not in parent and v not in plants:
                    parent[v] = (u, a)
                    queue.append(v)
        u = next(u for u in queue if u in target)
        leg = []
        while parent[u] is not None:
            u, a = parent[u]
            leg.append(a)
        actions += leg[::-1]
        s = next(q for q in queue if q in target)
    return actions


@pytest.mark.parametrize(("task", "letters"), [(1, "fg"), (2, "eg"), (3, "efg"), (4, "abcd")])
def test_office_tasks_pay_once_at_the_end_and_end_the_episode(task, letters):
    env = gym.make("nmrl/OfficeWorld-v0", reward_spec=f"office/t{task}")
    steps = walk(env, path_to(env.unwrapped, letters))
    assert [r for _, r, _ in steps] == [0.0] * (len(steps) - 1) + [1.0]
    assert [t for _, _, t in steps] == [False] * (len(steps) - 1) + [True]
    # Without termination the episode goes on, and pays nothing more.
    going = gym.make("nmrl/OfficeWorld-v0", reward_spec=f"office/t{task}", terminate=False)
    more = walk(going, path_to(going.unwrapped, letters) + [UP, DOWN] * 3)
    assert sum(r for _, r, _ in more) == 1.0 and not any(t for _, _, t in more)


def test_a_machine_s_product_observation_appends_its_joint_automaton_s_states():
    nmr = NMRReward(OfficeWorld(), "office/t1")
    joint = nmr.joint
    assert joint.names == ("1", "_end") and joint.ending == 1
    env = ProductObservation(nmr)
    obs, _ = env.reset(seed=0)
    assert obs == (OfficeWorld().cell(2, 1), *joint.states(joint.initial))
    obs = env.step(RIGHT)[0]
    assert obs[1:] == joint.states(joint.initial)  # (3, 1): nothing there
    obs, _, terminated, _, _ = env.step(RIGHT)  # onto a plant: the machine ends
    assert (
        terminated and joint.terminal[joint.delta[joint.initial, OfficeWorld().alphabet.index("n")]]
    )
    flat = ProductObservation(NMRReward(OfficeWorld(), "office/t1"), flatten=True)
    assert flat.observation_space == gym.spaces.Discrete(108 * joint.n_states)
    # The tuple observation shows each DFA's state: every tuple is a joint state.
    assert env.joint.n_states == int(np.prod(joint.sizes)) > joint.n_states


def test_a_spec_over_the_grid_s_labels_works_as_a_machine_does():
    spec = (
        "alphabet events { a b c d e f g n nothing }\n"
        "reward coffee_office = 1 regex { [!n]* f [!g & !n]* g }"
    )
    env = gym.make("nmrl/OfficeWorld-v0", reward_spec=spec)
    steps = walk(env, path_to(env.unwrapped, "fg"))
    machine = walk(
        gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1"), path_to(env.unwrapped, "fg")
    )
    assert [r for _, r, _ in steps] == [r for _, r, _ in machine]
    assert not steps[-1][2] and machine[-1][2]  # a spec does not end the episode


# -- agents and the solver on the machines ------------------------------------


def shortest_paid_path(env, machine):
    """The fewest steps to the first paying transition, by breadth-first search over
    (cell, machine state) with the machine's own step: every benchmark task pays once,
    on the step into its success state."""
    model = env.tabular_model()
    start = (model.initial_state, machine.initial)
    depth = {start: 0}
    queue = [start]
    for s, u in queue:
        for a in range(model.n_actions):
            s2 = int(model.successors[s, a, 0])
            u2, paid = machine.step(u, env.alphabet.symbols[model.labels[s, a, 0]])
            if paid > 0:
                return depth[s, u] + 1
            if not machine.terminal[u2] and (s2, u2) not in depth:
                depth[s2, u2] = depth[s, u] + 1
                queue.append((s2, u2))
    return None


@pytest.mark.parametrize(
    ("env_id", "options", "task"),
    [
        *[("nmrl/OfficeWorld-v0", {}, f"office/t{i}") for i in range(1, 5)],
        ("nmrl/CraftWorld-v0", {"map": 1}, "craft/t1"),
        ("nmrl/CraftWorld-v0", {"map": 1}, "craft/t10"),
    ],
)
def test_the_solver_s_optimum_on_a_task_is_the_shortest_path_to_its_reward(env_id, options, task):
    from nmrl.solve import Evaluator

    env = gym.make(env_id, reward_spec=task, **options)
    machine = env.get_wrapper_attr("machine")
    steps = shortest_paid_path(env.unwrapped, machine)
    evaluator = Evaluator(env)
    assert evaluator.gamma == 0.9
    assert evaluator.optimal == pytest.approx(0.9 ** (steps - 1), rel=1e-12)


QL = {"alpha": 0.5, "epsilon_start": 0.1, "epsilon_end": 0.1, "initial_value": 2.0}


@pytest.mark.parametrize("counterfactual", [False, True])
def test_q_learning_on_the_product_with_a_machine_reaches_the_optimum(counterfactual):
    from nmrl.agents import make
    from nmrl.solve import Evaluator

    env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t3")
    agent = make("qlearning+oracle", env, seed=0, counterfactual=counterfactual, **QL)
    assert agent.compiled and agent.view.ending == 1
    agent.learn(100_000)
    assert Evaluator(env).normalised(agent.greedy_policy()) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("qlearning+oracle", QL),
        ("qlearning+oracle", {**QL, "random_ties": True}),
        ("qlearning+edsm", {**QL, "random_ties": True}),
        ("rmax+oracle", {"replan_interval": 20, "known_threshold": 1}),
        ("sarsa+oracle", {}),
        ("qlearning+edsm", QL),
        ("rmax+lstar", {"replan_interval": 200}),
    ],
)
def test_both_paths_take_the_same_steps_on_a_machine_task(name, options):
    from nmrl.agents import make

    results = {}
    for counterfactual, shaping in itertools.product((False, True), repeat=2):
        for compiled in (True, False):
            env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
            agent = make(
                name, env, seed=4, counterfactual=counterfactual, shaping=shaping,
                compiled=compiled, **options,
            )  # fmt: skip
            agent.learn(4_000)
            results[compiled] = (agent.q.copy(), agent.steps, agent.episodes)
        fast, python = results[True], results[False]
        assert np.array_equal(fast[0], python[0]) and fast[1:] == python[1:]
        assert fast[2] > 4_000 // 1_000  # episodes end on the machine's terminal states too


def test_the_reward_per_step_is_what_episodes_of_the_env_average_to():
    from nmrl.solve import Evaluator

    env = ProductObservation(gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1"), flatten=True)
    evaluator = Evaluator(env)
    exact = evaluator.optimal_reward_per_step(0.1)
    greedy = evaluator.optimal_policy().actions  # by product state, as the env's index
    # Without exploration: one reward in as many steps as the shortest path.
    steps = shortest_paid_path(env.unwrapped, env.get_wrapper_attr("machine"))
    plain = evaluator.optimal_reward_per_step(0.0)
    assert plain.per_episode == pytest.approx(1 / steps) == plain.overall
    # With it: the mean of 3,000 sampled episodes, within 5 standard errors.
    rng = np.random.default_rng(0)
    ratios, rewards, lengths = [], 0.0, 0
    obs, _ = env.reset(seed=0)
    for _ in range(3_000):
        total, length, done = 0.0, 0, False
        while not done:
            a = int(rng.integers(4)) if rng.random() < 0.1 else int(greedy[obs])
            obs, r, terminated, truncated, _ = env.step(a)
            total, length, done = total + r, length + 1, terminated or truncated
        ratios.append(total / length)
        rewards, lengths = rewards + total, lengths + length
        obs, _ = env.reset()
    error = np.std(ratios) / np.sqrt(len(ratios))
    assert abs(np.mean(ratios) - exact.per_episode) < 5 * error
    assert rewards / lengths == pytest.approx(exact.overall, rel=0.05)


def test_an_agent_that_learns_its_automata_learns_where_the_machine_ends_the_episode():
    from nmrl.agents import make
    from nmrl.solve import Evaluator

    env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
    agent = make("qlearning+edsm", env, seed=0, counterfactual=True, **QL)
    assert agent.rewards == ("1", "_end")
    agent.learn(40_000)
    assert agent.view.ending == 1
    truth = env.get_wrapper_attr("joint").dfas[1]
    # The end it learned is the machine's on the words of 100 random episodes.
    rng = np.random.default_rng(1)
    ended = 0
    for _ in range(100):
        env.reset()
        word, done = [], False
        while not done:
            _, _, terminated, truncated, info = env.step(int(rng.integers(4)))
            word.append(info["label"])
            done = terminated or truncated
            assert agent.automata[1].accepts(word) == truth.accepts(word) == terminated
        ended += terminated
    assert ended > 50
    assert Evaluator(env).normalised(agent.greedy_policy()) == pytest.approx(1.0)


@pytest.mark.parametrize("name", ["qlearning+oracle", "rmax+oracle", "qlearning+edsm", "qlearning"])
def test_recorded_episodes_are_the_same_on_both_paths_and_are_the_env_s(name):
    from nmrl.agents import make

    recorded = {}
    for compiled in (True, False):
        env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
        agent = make(name, env, seed=2, compiled=compiled, record_episodes=True)
        agent.learn(3_000).learn(2_000)
        recorded[compiled] = (agent.episode_rewards, agent.episode_lengths, agent.steps)
        assert len(agent.episode_lengths) == agent.episodes
        assert agent.episode_lengths.sum() <= agent.steps
        assert set(agent.episode_rewards.tolist()) <= {0.0, 1.0}
    fast, python = recorded[True], recorded[False]
    assert np.array_equal(fast[0], python[0]) and np.array_equal(fast[1], python[1])
    assert fast[2] == python[2]


def test_an_agent_that_records_no_episodes_says_so():
    from nmrl.agents import make

    agent = make("qlearning", gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1"))
    with pytest.raises(NmrlError, match="record_episodes=True"):
        _ = agent.episode_rewards


def test_a_crm_or_rs_agent_is_its_agent_with_counterfactual_experience_or_shaping():
    from nmrl.agents import make
    from nmrl.errors import OptionError

    def tables(name, **options):
        env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t3")
        return make(name, env, seed=1, **QL, **options).learn(5_000).q

    assert np.array_equal(
        tables("qlearning+oracle+crm"), tables("qlearning+oracle", counterfactual=True)
    )
    assert not np.array_equal(tables("qlearning+oracle+crm"), tables("qlearning+oracle"))
    with pytest.raises(OptionError, match="drop \\+crm"):
        tables("qlearning+oracle+crm", counterfactual=False)
    assert np.array_equal(
        tables("qlearning+oracle+crm+rs"),
        tables("qlearning+oracle", counterfactual=True, shaping=True),
    )
    assert not np.array_equal(tables("qlearning+oracle+rs"), tables("qlearning+oracle"))
    with pytest.raises(OptionError, match="drop \\+rs"):
        tables("qlearning+oracle+crm+rs", shaping=False)
    with pytest.raises(OptionError, match="shaping=True needs automata"):
        tables("qlearning", shaping=True)


def test_a_config_on_a_machine_task_records_the_benchmarks_training_measure(tmp_path):
    from nmrl.agents import make
    from nmrl.experiments import load_config
    from nmrl.experiments.runner import plans, run_one
    from nmrl.solve import Evaluator

    config = tmp_path / "office.toml"
    config.write_text(
        'env = "nmrl/OfficeWorld-v0"\nagents = ["qlearning+oracle+crm"]\nruns = 1\n'
        "steps = 20000\neval_every = 10000\neval_episodes = 0\ntraining_window = 50\n"
        '[tasks]\nt1 = "office/t1"\n[options]\nalpha = 0.5\ninitial_value = 2.0\n'
        "epsilon_start = 0.1\nepsilon_end = 0.1\n"
    )
    plan = plans(load_config(config))[0]
    rows = run_one(plan)["rows"]
    assert [r["step"] for r in rows] == [10_000, 20_000]
    # The same run by hand: the last 50 episodes' reward per step over the optimum's.
    env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
    agent = make(plan.agent, env, seed=plan.agent_seed, record_episodes=True, **plan.options)
    agent.learn(20_000)
    optimum = Evaluator(env).optimal_reward_per_step(0.1).per_episode
    mine = (agent.episode_rewards[-50:] / agent.episode_lengths[-50:]).mean() / optimum
    assert rows[-1]["training"] == pytest.approx(mine)
    assert 0.5 < rows[-1]["training"] < 1.5


def test_a_config_s_bad_reward_machine_is_a_located_error(tmp_path):
    from nmrl.cli import main

    (tmp_path / "t9.txt").write_text("0\n[1]\n(0,1,'a'&,ConstantRewardFunction(1))\n")
    config = tmp_path / "c.toml"
    config.write_text(
        'env = "nmrl/OfficeWorld-v0"\nagents = ["qlearning+oracle"]\nsteps = 10\n'
        'eval_every = 10\n[tasks]\nt9 = "t9.txt"\n'
    )
    with pytest.raises(
        NmrlError, match=r"tasks\.t9: cannot load the reward machine:\n.*t9.txt:3:9"
    ):
        from nmrl.experiments import load_config

        load_config(config)
    assert main(["run", str(config), "--check"]) == 2
    config.write_text(config.read_text().replace('"t9.txt"', '"nowhere.txt"'))
    assert main(["run", str(config), "--check"]) == 2


def test_a_config_s_task_may_set_the_environment_s_options(tmp_path):
    from nmrl.errors import ConfigError
    from nmrl.experiments import load_config
    from nmrl.experiments.runner import plans

    config = tmp_path / "c.toml"
    head = (
        'env = "nmrl/CraftWorld-v0"\nenv_options = { map = 3 }\nagents = ["qlearning+oracle"]\n'
        "steps = 10\neval_every = 10\nruns = 1\n[tasks]\n"
    )
    config.write_text(
        head + 'm1 = { spec = "craft/t10", env_options = { map = 1 } }\nm3 = "craft/t10"\n'
    )
    grid = plans(load_config(config))
    assert [(p.task, p.env_options) for p in grid] == [("m1", {"map": 1}), ("m3", {"map": 3})]
    assert grid[0].spec_text == grid[1].spec_text  # craft's events read the file's edges
    for task, where in [
        ('m1 = { spec = "craft/t10", env_options = { map = 12 } }', r"tasks\.m1\.env_options: map"),
        (
            'm1 = { spec = "craft/t10", env_option = { map = 1 } }',
            r"tasks\.m1\.env_option: unknown key \(did you mean 'env_options'\?\)",
        ),
        ("m1 = { env_options = { map = 1 } }", r"tasks\.m1: a task's table needs its spec"),
    ]:
        config.write_text(head + task + "\n")
        with pytest.raises(ConfigError, match=where):
            load_config(config)
