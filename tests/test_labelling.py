"""Specs on gymnasium's own environments: the labelling wrapper and the toy-text adapter.

The exact optimal values of the solver are checked against programs that share
nothing with it: an expectimax over whole label histories on gymnasium's own
transition table, with the rewards decided by the spec's semantics (not its
DFA), and a hand-written product for a spec whose memory is one bit.
"""

import functools

import gymnasium as gym
import numpy as np
import pytest

from nmrl.agents import make
from nmrl.envs import Labelled, NMRReward, from_toy_text, horizon_of
from nmrl.envs.toy_text import model_of_toy_text
from nmrl.errors import NmrlError
from nmrl.solve import Evaluator, optimal_value, policy_value
from nmrl.spec import parse_spec

HOLES, GOAL = {5, 7, 11, 12}, 15


def lake_label(s, action, s2, info):
    """FrozenLake 4x4: holes, the goal, otherwise the column entered."""
    return "hole" if s2 in HOLES else "goal" if s2 == GOAL else f"c{s2 % 4}"


LAKE_SYMBOLS = ["c0", "c1", "c2", "c3", "hole", "goal"]
# Paid each time a step into column 2 follows a step into column 1.
LAKE_SPEC = (
    "alphabet events { c0 c1 c2 c3 hole goal }\nreward east = 2 regex { any* c1 c2 }\n"
    "reward home = 5 ltlf { F (goal & last) }"
)


def history_optimum(table, spec, start, horizon, gamma):
    """max over history-dependent policies, by expectimax on (state, word)."""
    rewards = list(spec.rewards.values())

    @functools.cache
    def paid(word):
        return sum(r.value for r in rewards if r.holds_by_definition(word))

    @functools.cache
    def value(s, word):
        if len(word) == horizon or s in HOLES or s == GOAL:
            return 0.0
        best = -np.inf
        for a in range(4):
            total = 0.0
            for p, s2, r, _ in table[s][a]:
                next_word = (*word, lake_label(s, a, int(s2), {}))
                total += p * (r + paid(next_word) + gamma * value(int(s2), next_word))
            best = max(best, total)
        return best

    return value(start, ())


@pytest.mark.parametrize("slippery", [True, False])
def test_frozen_lake_optimum_agrees_with_an_expectimax_over_histories(slippery):
    horizon, gamma = 6, 0.9
    env = from_toy_text(
        "FrozenLake-v1", lake_label, LAKE_SYMBOLS, is_slippery=slippery, max_episode_steps=horizon
    )
    env = NMRReward(env, LAKE_SPEC)
    table = gym.make("FrozenLake-v1", is_slippery=slippery).unwrapped.P
    expected = history_optimum(table, parse_spec(LAKE_SPEC), 0, horizon, gamma)
    assert expected > 0.5  # the spec pays within the horizon (the lake alone: at most 0.59)
    assert optimal_value(env, gamma=gamma) == pytest.approx(expected, abs=1e-12)


def test_oracle_q_learning_reaches_the_optimum_on_slippery_frozen_lake():
    env = NMRReward(from_toy_text("FrozenLake-v1", lake_label, LAKE_SYMBOLS), LAKE_SPEC)
    assert horizon_of(env) == 100  # the registered step limit
    agent = make("qlearning+oracle", env, seed=0, gamma=0.95, epsilon_decay=2e-6)
    agent.learn(1_500_000)
    assert agent.compiled
    evaluator = Evaluator(env, gamma=0.95)
    # A stationary policy against the optimum over time-dependent ones: close.
    assert evaluator.normalised(agent.greedy_policy()) >= 0.97


def cliff_label(s, action, s2, info):
    """CliffWalking: the top row, the goal, otherwise a step."""
    return "goal" if s2 == 47 else "top" if s2 < 12 else "step"


CLIFF_SPEC = "alphabet events { top goal step }\nreward scenic = 40 regex { any* top any* goal }"


def cliff_optimum(table, horizon, gamma):
    """The hand-written product: the state and whether the top row was visited."""

    @functools.cache
    def value(s, seen, t):
        if t == horizon or s == 47:
            return 0.0
        best = -np.inf
        for a in range(4):
            ((p, s2, r, _),) = table[s][a]
            s2 = int(s2)
            now = seen or s2 < 12
            bonus = 40.0 if s2 == 47 and now else 0.0
            best = max(best, r + bonus + gamma * value(s2, now, t + 1))
        return best

    return value(36, False, 0)


def test_cliff_walking_optimum_agrees_with_a_hand_written_product_and_q_learning_reaches_it():
    gamma = 0.99
    cliff = functools.partial(
        from_toy_text, "CliffWalking-v1", cliff_label, ["top", "goal", "step"]
    )
    env = NMRReward(cliff(max_episode_steps=50), CLIFF_SPEC)  # registered with no step limit
    table = gym.make("CliffWalking-v1").unwrapped.P
    expected = cliff_optimum(table, horizon_of(env), gamma)
    optimum = optimal_value(env, gamma=gamma)
    assert optimum == pytest.approx(expected, abs=1e-9)
    # Without the spec, the shortest path along the cliff is better: the spec matters.
    plain = NMRReward(cliff(max_episode_steps=50), CLIFF_SPEC.replace("= 40", "= 0"))
    assert optimal_value(plain, gamma=gamma) < optimum - 10
    agent = make("qlearning+oracle", env, seed=0, gamma=gamma, epsilon_decay=1e-6)
    agent.learn(2_000_000)
    assert agent.compiled
    assert policy_value(env, agent.greedy_policy(), gamma=gamma) == pytest.approx(optimum)
    vanilla = make("qlearning", env, seed=0, gamma=gamma, epsilon_decay=1e-6).learn(2_000_000)
    assert policy_value(env, vanilla.greedy_policy(), gamma=gamma) < optimum - 1


def test_the_adapted_world_steps_by_its_model_and_both_paths_agree():
    env = from_toy_text("FrozenLake-v1", lake_label, LAKE_SYMBOLS)
    world = env.unwrapped
    model = world.tabular_model()
    assert model.n_states == 16 and model.terminal[sorted(HOLES | {GOAL})].all()
    table = gym.make("FrozenLake-v1").unwrapped.P
    for s in range(16):
        for a in range(4):
            ours = [
                (int(s2), p)
                for s2, p in zip(model.successors[s, a], model.probabilities[s, a], strict=True)
                if p > 0
            ]
            assert sorted(ours) == sorted((int(t[1]), t[0]) for t in table[s][a])
    options = {"seed": 4, "epsilon_decay": 1e-4, "gamma": 0.95}

    def make_env():
        return NMRReward(from_toy_text("FrozenLake-v1", lake_label, LAKE_SYMBOLS), LAKE_SPEC)

    for name in ("qlearning+oracle", "rmax+edsm"):
        fast = make(name, make_env(), compiled=True, **options).learn(3_000)
        slow = make(name, make_env(), compiled=False, **options).learn(3_000)
        assert (fast.steps, fast.episodes) == (slow.steps, slow.episodes)
        assert np.array_equal(fast.q, slow.q)


def test_the_labelling_wrapper_labels_any_env_and_names_a_bad_symbol():
    env = Labelled(
        gym.make("FrozenLake-v1"), lambda o, a, o2, i: lake_label(o, a, o2, i), LAKE_SYMBOLS
    )
    env = NMRReward(env, LAKE_SPEC)
    env.reset(seed=0)
    _, _, _, _, info = env.step(2)
    assert info["label"] in LAKE_SYMBOLS and "nmr" in info
    agent = make("qlearning+edsm", env, seed=0, gamma=0.95, epsilon_decay=1e-4).learn(2_000)
    assert not agent.compiled  # no tabular model behind a plain gymnasium env
    bad = Labelled(gym.make("FrozenLake-v1"), lambda o, a, o2, i: "lava", LAKE_SYMBOLS)
    bad.reset(seed=0)
    with pytest.raises(NmrlError, match="returned 'lava', which is not a symbol"):
        bad.step(0)
    with pytest.raises(NmrlError, match="not a symbol"):
        model_of_toy_text(gym.make("FrozenLake-v1"), lambda *t: "lava", LAKE_SYMBOLS)
    with pytest.raises(NmrlError, match="no transition table"):
        model_of_toy_text(gym.make("CartPole-v1"), lake_label, LAKE_SYMBOLS)
    with pytest.raises(NmrlError, match="cannot make the toy-text environment 'NoLake-v1'"):
        from_toy_text("NoLake-v1", lake_label, LAKE_SYMBOLS)
    with pytest.raises(NmrlError, match="slippy"):
        from_toy_text("FrozenLake-v1", lake_label, LAKE_SYMBOLS, slippy=True)
