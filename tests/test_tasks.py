"""Multi-task worlds: the episodes go through several tasks, one machine pays them all."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import nmrl  # noqa: F401
from nmrl.automata import Alphabet, RewardMachine, task_union
from nmrl.envs import NMRReward, OfficeWorld, task_label, tasks_machine, with_tasks
from nmrl.errors import AutomatonError, ConfigError, NmrlError
from nmrl.experiments.config import parse_config
from nmrl.experiments.runner import _training
from nmrl.testing import reward_machines

OFFICE = [f"office/t{i}" for i in range(1, 5)]
QL = {"alpha": 0.5, "epsilon_start": 0.1, "epsilon_end": 0.1, "initial_value": 2.0}


def test_each_task_starts_on_its_own_copy_of_the_start_with_tagged_labels():
    plain = OfficeWorld().tabular_model()
    model, image, task_of = with_tasks(plain, 3)
    n, m = plain.n_states, len(plain.alphabet)
    start = plain.initial_state
    assert model.cycle.tolist() == [n, n + 1, n + 2]
    assert np.allclose(model.initial[n:], 1 / 3) and not model.initial[:n].any()
    assert np.array_equal(model.successors[:n], plain.successors)
    assert np.array_equal(model.labels[:n], plain.labels)
    for task in range(3):
        copy = n + task
        assert np.array_equal(model.successors[copy], plain.successors[start])
        names = [model.alphabet.names[i] for i in model.labels[copy, :, 0]]
        own = [plain.alphabet.names[i] for i in plain.labels[start, :, 0]]
        assert names == [task_label(name, task) for name in own]
    assert [plain.alphabet.names[i] for i in image] == [
        name for _ in range(4) for name in plain.alphabet.names
    ]
    assert task_of.tolist() == [t for t in range(-1, 3) for _ in range(m)]


def test_a_model_that_cannot_cycle_is_refused():
    plain = OfficeWorld().tabular_model()
    with pytest.raises(NmrlError, match="positive integer"):
        with_tasks(plain, 0)
    model, _, _ = with_tasks(plain, 2)
    with pytest.raises(NmrlError, match="one initial state"):
        with_tasks(model, 2)


def test_the_episodes_go_through_the_tasks_and_a_seeded_reset_starts_again():
    env = OfficeWorld(tasks=3)
    assert env.observation_space.n == 108 + 3
    tasks = [env.reset(seed=1)[1]["task"]] + [env.reset()[1]["task"] for _ in range(4)]
    assert tasks == [0, 1, 2, 0, 1]
    obs, info = env.reset(seed=2)
    assert info["task"] == 0 and obs == 108 and env.position(obs) == env.start
    assert env.step(3)[4]["label"] == "a@1"  # left onto a, in task 1's first step
    assert env.step(3)[4]["label"] == "nothing"  # then the labels are the world's own


@settings(max_examples=60, deadline=None)
@given(
    st.lists(reward_machines(Alphabet.events("ab")), min_size=1, max_size=3),
    st.data(),
)
def test_the_union_pays_in_each_task_what_its_machine_pays(machines, data):
    k = len(machines)
    names = ["a", "b", *(task_label(x, t) for t in range(k) for x in "ab")]
    tagged = Alphabet.events(names)
    image = [0, 1] * (k + 1)
    task_of = [t for t in range(-1, k) for _ in range(2)]
    union = task_union(machines, tagged, image, task_of)
    for task, machine in enumerate(machines):
        word = data.draw(st.lists(st.sampled_from("ab"), min_size=1, max_size=8))
        first = task_label(word[0], task)
        if machine.terminal[machine.initial]:  # ends on the first step, paying nothing
            assert union.rewards([first, *word[1:]]) == (0.0,)
            continue
        expected = machine.rewards(word)  # stops where the machine ends the episode
        assert union.rewards([first, *word[1:]]) == expected
        end = machine.terminal[machine.run(word)]
        assert union.terminal[union.run([first, *word[1:]])] == end
    # Before a task is tagged, nothing is paid and no task is entered.
    assert union.rewards(["a", "b"]) == (0.0, 0.0) and union.run(["a", "b"]) == 0


def test_a_union_needs_one_tagged_task_per_machine():
    ab = Alphabet.events("ab")
    one = RewardMachine.from_rewards(ab, delta=[[0, 0]], rewards=[[1, 0]])
    tagged = Alphabet.events(["a", "b", "a@1", "b@1"])
    with pytest.raises(AutomatonError, match=r"tasks 0\.\.1"):
        task_union([one, one], tagged, [0, 1, 0, 1], [-1, -1, 0, 0])
    with pytest.raises(AutomatonError, match="one entry per label"):
        task_union([one], tagged, [0, 1], [-1, -1, 0, 0])


@pytest.mark.parametrize("task", range(4))
def test_a_multi_task_world_pays_each_task_as_the_single_task_world(task):
    many = gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE)
    one = gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE[task])
    rng = np.random.default_rng(task)
    many.reset(seed=0)
    for _ in range(task):
        many.reset()
    one.reset(seed=0)
    for _ in range(300):
        a = int(rng.integers(4))
        _, r1, end1, cut1, info1 = many.step(a)
        _, r2, end2, cut2, info2 = one.step(a)
        assert (r1, end1, cut1) == (r2, end2, cut2)
        if end1 or cut1:
            break


def test_the_normaliser_of_each_task_is_its_single_task_one():
    from nmrl.solve import Evaluator

    many = Evaluator(gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE))
    singles = [Evaluator(gym.make("nmrl/OfficeWorld-v0", reward_spec=s)) for s in OFFICE]
    for task, single in enumerate(singles):
        mine, theirs = (
            many.optimal_reward_per_step(0.1, task=task),
            single.optimal_reward_per_step(0.1),
        )
        assert mine.per_episode == pytest.approx(theirs.per_episode, rel=1e-12)
        assert mine.overall == pytest.approx(theirs.overall, rel=1e-12)
    # The discounted optimum of the world is the tasks' mean: episodes go through them evenly.
    assert many.optimal == pytest.approx(np.mean([s.optimal for s in singles]))
    with pytest.raises(NmrlError, match="not one of the world's 4 tasks"):
        many.optimal_reward_per_step(0.1, task=4)


def test_specs_that_are_not_one_per_task_are_refused():
    with pytest.raises(NmrlError, match="give one per task"):
        gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE, tasks=3)
    with pytest.raises(NmrlError, match="2 reward specs for a world of 3 tasks"):
        NMRReward(OfficeWorld(tasks=3), OFFICE[:2])
    with pytest.raises(NmrlError, match="not a multi-task world"):
        gym.make("nmrl/RobotWorld-v0", reward_spec=["robot_world/reward1"])
    with pytest.raises(NmrlError, match="is over"):
        tasks_machine(["bandit/reward1", "office/t1"], OfficeWorld(tasks=2))


def test_a_spec_over_the_worlds_labels_reads_the_tagged_ones_as_theirs():
    env = gym.make("nmrl/OfficeWorld-v0", tasks=2, reward_spec="office/t1")
    env.reset(seed=0)
    # t1: coffee, then the office; right onto a plant fails at once, tagged or not.
    assert env.step(1)[1:3] == (0.0, False)
    assert env.step(1)[1:3] == (0.0, True)


@pytest.mark.parametrize(
    "name",
    ["qlearning+oracle", "qlearning+oracle+crm+rs", "qlearning+edsm+crm", "rmax+oracle+crm"],
)
def test_both_paths_take_the_same_steps_in_a_multi_task_world(name):
    from nmrl.agents import make

    results = []
    for compiled in (True, False):
        env = gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE)
        options = QL if name.startswith("qlearning") else {"known_threshold": 1}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            agent = make(
                name, env, seed=5, gamma=0.9, random_ties=True, record_episodes=True,
                compiled=compiled, **options,
            )  # fmt: skip
        agent.learn(3_000)
        results.append((agent.q.copy(), agent.episode_rewards, agent.episode_lengths))
    (q1, r1, n1), (q2, r2, n2) = results
    assert np.array_equal(q1, q2) and np.array_equal(r1, r2) and np.array_equal(n1, n2)
    assert len(n1) >= 4  # the episodes went through every task


def test_crm_learns_all_four_tasks_from_each_others_steps():
    from nmrl.agents import make
    from nmrl.solve import Evaluator

    env = gym.make("nmrl/OfficeWorld-v0", reward_spec=OFFICE)
    agent = make("qlearning+oracle+crm", env, seed=0, gamma=0.9, **QL)
    agent.learn(60_000)
    evaluator = Evaluator(env, gamma=0.9)
    assert evaluator.normalised(agent.greedy_policy()) == pytest.approx(1.0)


class _Episodes:
    def __init__(self, rewards, lengths):
        self.episode_rewards = np.array(rewards, dtype=float)
        self.episode_lengths = np.array(lengths)


def test_the_training_measure_divides_each_episode_by_its_own_tasks_optimum():
    agent = _Episodes([1.0, 1.0, 2.0, 1.0, 1.0], [10, 20, 10, 10, 20])
    # Episodes 2, 3 and 4 are tasks 0, 1, 0 of two: per step 0.2 / 0.1, 0.1 / 0.05, 0.05 / 0.1.
    assert _training(agent, 3, [0.1, 0.05]) == pytest.approx((2.0 + 2.0 + 0.5) / 3)
    assert _training(agent, 100, [0.1]) == pytest.approx(np.mean([1.0, 0.5, 2.0, 1.0, 0.5]))
    assert np.isnan(_training(agent, 3, [0.1, 0.0]))


def test_a_config_task_may_be_a_list_of_specs_and_a_bad_one_is_located():
    text = """
name = "office-tasks"
env = "nmrl/OfficeWorld-v0"
agents = ["qlearning+oracle"]
runs = 1
steps = 2000
eval_every = 1000
training_window = 10
[tasks]
all = ["office/t1", "office/t2"]
"""
    config = parse_config(text, filename="c.toml")
    (task,) = config.tasks
    assert task.spec == ("office/t1", "office/t2") and len(task.text) == 2
    assert config.to_json()["tasks"]["all"]["spec"] == ["office/t1", "office/t2"]
    with pytest.raises(ConfigError) as info:
        parse_config(text.replace('"office/t2"]', '"office/t9"]'), filename="c.toml")
    assert info.value.key == "tasks.all[1]"


def test_a_multi_task_world_passes_gymnasiums_checks():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(OfficeWorld(tasks=2), skip_render_check=True)
        check_env(
            gym.make("nmrl/CraftWorld-v0", map=2, reward_spec=["craft/t1", "craft/t2"]).unwrapped,
            skip_render_check=True,
        )
