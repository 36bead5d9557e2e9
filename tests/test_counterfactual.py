"""Counterfactual experience: every step learned in every state of the agent's automata."""

import gymnasium as gym
import numpy as np
import pytest

import nmrl  # noqa: F401
from nmrl.agents import make
from nmrl.errors import OptionError


def _bandit():
    return gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")


@pytest.mark.parametrize(
    "name", ["qlearning+oracle", "rmax+oracle", "sarsa+oracle", "rmax+edsm", "qlearning+lstar"]
)
def test_both_paths_learn_the_same_and_counterfactual_steps_change_what_is_learned(name):
    kw = {"replan_interval": 500} if name.startswith("rmax") else {}
    tables = {}
    for compiled in (True, False):
        for counterfactual in (True, False):
            agent = make(name, _bandit(), seed=3, counterfactual=counterfactual,
                         compiled=compiled, **kw).learn(3000)  # fmt: skip
            tables[compiled, counterfactual] = (agent.q.copy(), agent.steps, agent.episodes)
    for counterfactual in (True, False):
        fast, python = tables[True, counterfactual], tables[False, counterfactual]
        assert np.array_equal(fast[0], python[0]) and fast[1:] == python[1:]
    assert not np.array_equal(tables[True, True][0], tables[True, False][0])


def test_every_automaton_state_counts_each_step():
    # R-max on the product with the true DFA: with counterfactual steps, each
    # (state, action) of the environment is counted alike in every DFA state,
    # and the pay of a counterfactual step is the DFA's there.
    agent = make("rmax+oracle", _bandit(), seed=0, counterfactual=True, replan_interval=500)
    agent.learn(2000)
    n_view = agent.view.n_states
    tables = agent.algorithm.tables
    visits = tables.visits.reshape(-1, n_view, agent.n_actions)
    assert n_view > 1 and visits.sum() == 2000 * n_view
    assert (visits == visits[:, :1]).all()
    # Bandit reward 3 pays 1 on a2 after a3 a3: only from the DFA state after a3 a3.
    paid = agent.view.paid[agent.view.delta[:, 1]]  # a2 from each state
    sums = tables.reward_sums.reshape(-1, n_view, agent.n_actions)[:, :, 1]
    counts = visits[:, :, 1]
    assert np.allclose(sums, counts * paid[None, :])
    assert paid.max() == 1.0 and paid.min() == 0.0


def test_counterfactual_needs_automata_and_their_values():
    with pytest.raises(OptionError, match="needs automata"):
        make("rmax", _bandit(), counterfactual=True)
    env = gym.make("nmrl/NonMarkovianBandit-v0")
    from nmrl.automata import Alphabet

    alphabet = Alphabet.events(["a1", "a2", "a3", "a4"])
    with pytest.raises(OptionError, match="reward values"):
        make("qlearning+edsm", env, rewards=("r",), alphabet=alphabet, counterfactual=True)


def test_a_new_automaton_knows_what_the_old_one_knew():
    # What held R-max + EDSM back on Robot World reward 4 (benchmarks/collapse.py):
    # after a change of automata the tables are rebuilt from the stored steps,
    # and the product pairs no stored step reached stayed unknown. With
    # counterfactual steps every state of the new automata knows each tried
    # (state, action) pair, through replay as online.
    agent = make("rmax+edsm", _bandit(), seed=1, counterfactual=True, replan_interval=500)
    agent.learn(20_000)
    assert agent.hypothesis_changes >= 2 and agent.view.n_states > 1
    n_view = agent.view.n_states
    visits = agent.algorithm.tables.visits.reshape(-1, n_view, agent.n_actions)
    assert (visits == visits[:, :1]).all() and visits.sum() > 0
    plain = make("rmax+edsm", _bandit(), seed=1, replan_interval=500).learn(20_000)
    alone = plain.algorithm.tables.visits.reshape(-1, plain.view.n_states, plain.n_actions)
    assert not (alone == alone[:, :1]).all()  # without them, states of the view know less


def test_novelty_plans_reach_untried_actions_and_unmet_contexts():
    # States 0 and 1, then 2 behind a step that ends the episode; label 0 is
    # blank, label 1 ("b") is met on the ending step. Rows: [s, a, label, s2, end, ...].
    from nmrl.agents.sources.novelty import Novelty

    def rows(*steps):
        return np.array([[*step, 0, 0] for step in steps], dtype=np.int64)

    novelty = Novelty(n_states=3, n_actions=2, n_symbols=2, memory=1, horizon=10, blank=[0])
    assert novelty.plan(0) == ((0,), (-1,))  # nothing known: try an action
    # right to 1, left to 0, right, right to 2: "b", and the episode ends.
    met = novelty.observe(rows([0, 1, 0, 1, 0], [1, 0, 0, 0, 0], [0, 1, 0, 1, 0], [1, 1, 1, 2, 2]))
    assert met == 3  # the first label; blank after it; "b" after it
    # Left from 0 was never tried: the plan goes there at once.
    assert novelty.plan(0) == ((0,), (-1,))
    novelty.observe(rows([0, 0, 0, 0, 0], [0, 1, 0, 1, 0], [1, 1, 1, 2, 2]))
    # Every action of 0 and 1 tried, and 2 lies past the end: nothing new.
    assert novelty.plan(0) is None
    # The same world where "b" does not end the episode: 2's actions can be tried,
    # and the plan walks there by the model (right, right), then tries one.
    novelty = Novelty(n_states=3, n_actions=2, n_symbols=2, memory=1, horizon=10, blank=[0])
    novelty.observe(rows([0, 0, 0, 0, 0], [0, 1, 0, 1, 0], [1, 0, 0, 0, 0], [0, 1, 0, 1, 0],
                         [1, 1, 1, 2, 1]))  # fmt: skip
    actions, labels = novelty.plan(0)
    assert actions[:2] == (1, 1) and labels[:2] == (0, 1) and labels[2] == -1


@pytest.mark.parametrize("name", ["qlearning+edsm", "rmax+edsm"])
def test_exploring_edsm_agents_learn_alike_on_both_paths_and_meet_new_contexts(name):
    env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
    kw = {"replan_interval": 50} if name.startswith("rmax") else {}
    runs = {}
    for compiled in (True, False):
        agent = make(name, env, seed=4, explore=True, counterfactual=True,
                     compiled=compiled, **kw).learn(4000)  # fmt: skip
        runs[compiled] = agent
    fast, python = runs[True], runs[False]
    assert np.array_equal(fast.q, python.q) and fast.steps == python.steps
    assert fast.source.novelty.plans == python.source.novelty.plans > 10
    # The plans are followed: exploring pays more often early than not exploring.
    plain = make(name, env, seed=4, counterfactual=True, record_episodes=True, **kw)
    exploring = make(name, env, seed=4, counterfactual=True, record_episodes=True,
                     explore=True, **kw)  # fmt: skip
    paid = [a.learn(4000).episode_rewards.sum() for a in (plain, exploring)]
    assert paid[1] > paid[0]
