"""Exact values: value iteration and policy evaluation on product MDPs."""

import dataclasses
import functools

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings

from nmrl.automata import JointAutomaton
from nmrl.envs import ACTIONS, NMRReward, NonMarkovianBandit, RobotWorld
from nmrl.errors import NmrlError
from nmrl.solve import (
    Evaluator,
    GreedyPolicy,
    _evaluate,
    normalised_value,
    optimal_value,
    policy_value,
    product,
    random_value,
    value_iteration,
)
from nmrl.spec import load_spec
from nmrl.testing import spec_texts

GAMMA = 0.99


def bandit_optimum(spec, horizon=20, gamma=GAMMA):
    """An independent dynamic program over the reward DFAs' joint state."""
    rewards = list(spec.rewards.values())

    @functools.cache
    def value(t, states):
        if t == horizon:
            return 0.0
        best = -np.inf
        for a in range(len(spec.alphabet)):
            nxt = tuple(int(r.dfa.delta[q, a]) for r, q in zip(rewards, states, strict=True))
            paid = sum(r.value for r, q in zip(rewards, nxt, strict=True) if r.dfa.accepting[q])
            best = max(best, paid + gamma * value(t + 1, nxt))
        return best

    return value(0, tuple(r.dfa.initial for r in rewards))


@pytest.mark.parametrize("i", range(1, 5))
def test_bandit_optimal_values(i):
    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec=f"bandit/reward{i}")
    expected = {
        1: sum(GAMMA ** (t - 1) for t in (5, 10, 15, 20)),
        2: sum(GAMMA ** (t - 1) for t in (8, 13, 18)),
        3: sum(GAMMA ** (t - 1) for t in range(3, 21, 3)),
    }.get(i, bandit_optimum(load_spec(f"bandit/reward{i}")))
    assert optimal_value(env) == pytest.approx(expected, abs=1e-9)


@settings(max_examples=40)
@given(text=spec_texts(load_spec("bandit/reward1").alphabet, max_rewards=2, max_leaves=5))
def test_value_iteration_agrees_with_an_independent_program(text):
    env = NMRReward(gym.wrappers.TimeLimit(NonMarkovianBandit(), 8), text)
    assert optimal_value(env) == pytest.approx(bandit_optimum(env.nmr_spec, horizon=8), abs=1e-9)


def test_greedy_oracle_policy_is_optimal_on_the_bandit():
    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward4")
    spec = env.get_wrapper_attr("nmr_spec")
    dfas = [r.dfa for r in spec.rewards.values()]
    values = [r.value for r in spec.rewards.values()]
    mdp = product(env.unwrapped.tabular_model(), dfas, values, horizon=20)
    _, q = value_iteration(mdp, GAMMA)
    greedy = GreedyPolicy(q.argmax(axis=1), automata=tuple(dfas))
    assert policy_value(env, greedy) == pytest.approx(optimal_value(env), abs=1e-9)
    always_a3 = GreedyPolicy(np.full(1, 2))  # vanilla: one state
    assert policy_value(env, always_a3) == 0.0


def test_policy_value_matches_monte_carlo_on_robot_world():
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=4, reward_spec="robot_world/reward4")
    env.reset(seed=0)
    rng = np.random.default_rng(7)
    # A fixed policy on the robot's state alone: clean, pick and put where they
    # work, otherwise a random move (slips make the episodes differ).
    world = env.unwrapped
    actions = rng.choice(4, size=900, p=[0.2, 0.3, 0.2, 0.3])
    for s in range(900):
        x, y, stains, fruits = world._decode(s)
        for action in ("clean", "pick", "put"):
            if world._legal((x, y, stains, fruits), action):
                actions[s] = ACTIONS.index(action)
    policy = GreedyPolicy(actions)
    gamma = 0.95
    exact = policy_value(env, policy, gamma=gamma)
    returns = []
    for episode in range(3000):
        obs, _ = env.reset(seed=episode)
        total, discount, done = 0.0, 1.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(
                int(actions[env.unwrapped.encode(obs)])
            )
            total += discount * reward
            discount *= gamma
            done = terminated or truncated
        returns.append(total)
    se = np.std(returns) / np.sqrt(len(returns))
    assert se > 0.05  # the episodes really differ
    assert abs(np.mean(returns) - exact) < 4 * se
    assert exact <= optimal_value(env, gamma=gamma) + 1e-9


def test_forward_evaluation_equals_backward_on_the_whole_product():
    # A policy with a view of its own (reward 1's DFA, for reward 4's task),
    # random over every (state, view state): the forward pass over reached
    # states must give what backward evaluation over the full product gives.
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=1, reward_spec="robot_world/reward4")
    env.reset(seed=0)
    view = load_spec("robot_world/reward1").rewards["pick_after_cleaning"].dfa
    evaluator = Evaluator(env)
    rng = np.random.default_rng(3)
    actions = rng.integers(7, size=900 * view.n_states)
    policy = GreedyPolicy(actions, (view,))
    dfas = [*evaluator.dfas, view]
    mdp = product(evaluator.model, dfas, [*evaluator.values, 0.0], horizon=evaluator.horizon)
    x = np.arange(mdp.n_states)
    s, q = np.divmod(x, mdp.n_q)
    weights = np.zeros(mdp.successors.shape[:2])
    weights[x, actions[s * view.n_states + q % view.n_states]] = 1.0
    backward = float(mdp.initial @ _evaluate(mdp, weights, evaluator.gamma))
    assert evaluator.value(policy) == pytest.approx(backward, rel=1e-12, abs=1e-12)
    assert backward < -10  # random moves: costs, and a real test of the rewards' sign


def test_random_value_and_the_normalised_scale():
    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward3")
    # Uniform pulls: a3 a3 a2 ends at step t >= 3 with probability 1/64, whatever came before.
    expected = sum(GAMMA ** (t - 1) / 64 for t in range(3, 21))
    assert random_value(env) == pytest.approx(expected, rel=1e-12)
    evaluator = Evaluator(env)
    _, q = value_iteration(evaluator.mdp, GAMMA)
    optimal = GreedyPolicy(q.argmax(axis=1), automata=tuple(evaluator.dfas))
    assert normalised_value(env, optimal) == pytest.approx(1.0)
    always_a1 = GreedyPolicy(np.zeros(1, dtype=np.int64))
    assert normalised_value(env, always_a1) == pytest.approx(
        -expected / (5.46089 - expected), rel=1e-5
    )
    one_arm = "alphabet events { a1 } reward every_pull = 1.0 regex { a1+ }"
    flat = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec=one_arm, n_arms=1)
    with pytest.raises(NmrlError, match="nothing to normalise"):
        normalised_value(flat, always_a1)


def test_all_eight_optimal_values_are_finite_and_ordered():
    for i in range(1, 5):
        env = gym.make("nmrl/RobotWorld-v0", layout_seed=0, reward_spec=f"robot_world/reward{i}")
        env.reset(seed=0)
        value = optimal_value(env)
        assert np.isfinite(value)
        if i == 4:
            one = optimal_value(
                gym.make("nmrl/RobotWorld-v0", layout_seed=0, reward_spec="robot_world/reward1")
            )
            assert value >= one - 1e-9  # reward 4 pays reward 1 and more


def test_errors():
    env = RobotWorld(layout_seed=0)
    with pytest.raises(NmrlError, match="NMRReward"):
        optimal_value(env)
    bandit = NMRReward(NonMarkovianBandit(), "bandit/reward1")
    with pytest.raises(NmrlError, match="entries"):
        policy_value(bandit, GreedyPolicy(np.zeros(3, dtype=np.int64)))
    model = NonMarkovianBandit().tabular_model()
    with pytest.raises(NmrlError, match="over"):
        product(model, [load_spec("robot_world/reward1").rewards["pick_after_cleaning"].dfa])
    with pytest.raises(NmrlError, match="gamma"):
        value_iteration(product(model, []), 1.5)


def test_expected_payments_equal_a_backward_count_on_the_whole_product():
    # The payments of a policy that sees the true DFAs, greedy on the optimal
    # values but random in a third of its states, per reward type, against
    # backward evaluation (gamma 1) of a product that pays 1 for that type
    # alone and nothing else.
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=2, reward_spec="robot_world/reward4")
    env.reset(seed=0)
    evaluator = Evaluator(env)
    view = tuple(evaluator.dfas)
    rng = np.random.default_rng(5)
    actions = value_iteration(evaluator.mdp, evaluator.gamma)[1].argmax(axis=1)
    # The noise drawn per tuple of DFA states, reached or not, and kept on the reached ones.
    codes = evaluator._true.codes
    tuples = int(np.prod(evaluator._true.sizes))
    noisy = rng.random(evaluator.model.n_states * tuples) < 1 / 3
    noise = np.zeros(noisy.size, dtype=np.int64)
    noise[noisy] = rng.integers(7, size=int(noisy.sum()))
    rows = (np.arange(evaluator.model.n_states)[:, None] * tuples + codes[None, :]).ravel()
    actions = np.where(noisy[rows], noise[rows], actions)
    policy = GreedyPolicy(actions, view)
    silent = dataclasses.replace(evaluator.model, rewards=np.zeros_like(evaluator.model.rewards))
    evaluation = evaluator.evaluate(policy)
    assert evaluation.value == pytest.approx(evaluator.value(policy), rel=1e-15)
    n_view = policy.n_q
    own = policy.view(evaluator.model.alphabet)
    index = {own.states(v): v for v in range(own.n_states)}
    both = JointAutomaton(evaluator.model.alphabet, [*view, *view])
    # Each joint state of the doubled DFAs, as the policy's view state of its second half.
    second = np.array([index[both.states(q)[len(view) :]] for q in range(both.n_states)])
    for i in range(len(view)):
        ones = [1.0 if j == i else 0.0 for j in range(len(view))]
        mdp = product(
            silent, [*view, *view], [*ones, *[0.0] * len(view)], horizon=evaluator.horizon
        )
        assert mdp.n_q == both.n_states
        x = np.arange(mdp.n_states)
        s, q = np.divmod(x, mdp.n_q)
        weights = np.zeros(mdp.successors.shape[:2])
        weights[x, actions[s * n_view + second[q]]] = 1.0
        count = float(mdp.initial @ _evaluate(mdp, weights, 1.0))
        assert evaluation.payments[i] == pytest.approx(count, rel=1e-12, abs=1e-12)
        assert 0.05 < count < evaluator.optimal_payments[i]  # paid, but less than the optimum


def test_optimal_payments_and_regret():
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=1, reward_spec="robot_world/reward4")
    env.reset(seed=0)
    evaluator = Evaluator(env)
    # Both reward types are worth earning: the optimum is paid each, in expectation,
    # more than half an episode.
    assert (evaluator.optimal_payments > 0.5).all()  # 1.91 and 0.88 here
    assert evaluator.unit == 10.0 and evaluator.regret(evaluator.optimal) == 0.0
    assert evaluator.regret(evaluator.random) == pytest.approx(
        (evaluator.optimal - evaluator.random) / 10.0
    )
    no_limit = NMRReward(NonMarkovianBandit(), "bandit/reward3")  # episodes never end
    assert np.isnan(Evaluator(no_limit, gamma=0.9).optimal_payments).all()


def test_bandit_reward4_both_needs_both_automata_and_reward4_does_not():
    def stationary(env):
        """The policy over the arm's state and the DFAs' states that is best without a horizon."""
        spec = env.get_wrapper_attr("nmr_spec")
        dfas = [r.dfa for r in spec.rewards.values()]
        values = [r.value for r in spec.rewards.values()]
        _, q = value_iteration(product(env.unwrapped.tabular_model(), dfas, values), GAMMA)
        return GreedyPolicy(q.argmax(axis=1), automata=tuple(dfas))

    env = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward4_both")
    evaluator = Evaluator(env)
    assert evaluator.optimal_payments.tolist() == [2.0, 4.0]
    best_cycle = evaluator.evaluate(stationary(env))
    assert best_cycle.payments.tolist() == [3.0, 2.0]  # a1 a1 a1 a1 a3 a3 a2, again
    assert 0.95 < evaluator.normalised(stationary(env)) < 0.97
    arms = "alphabet events { a1 a2 a3 a4 }\n"
    for alone in (
        "reward r = 1.75 regex { any* a1{4} a3 }",
        "reward r = 1.0 regex { any* a3 a3 a2 }",
    ):
        one = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec=arms + alone)
        value = policy_value(env, stationary(one))  # what ignoring the other automaton earns
        assert (value - evaluator.random) / (evaluator.optimal - evaluator.random) < 0.93
    equal = Evaluator(gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward4"))
    assert equal.optimal_payments.tolist() == [0.0, 6.0]  # reward 1 never pays at the optimum


@pytest.mark.parametrize(
    ("env_id", "spec", "options"),
    [
        ("nmrl/OfficeWorld-v0", "office/t3", {}),
        ("nmrl/CraftWorld-v0", "craft/t2", {"map": 0}),
        ("nmrl/RobotWorld-v0", "robot_world/reward4", {"layout_seed": 1}),
    ],
)
def test_the_evaluator_s_reachable_part_gives_the_whole_product_s_values(env_id, spec, options):
    from nmrl.solve import _per_step, _reachable

    env = gym.make(env_id, reward_spec=spec, **options)
    env.reset(seed=0)
    evaluator = Evaluator(env)
    whole = evaluator.mdp
    part, index = _reachable(whole)
    assert part.n_states < whole.n_states  # the automata's product has states no one reaches
    values, q = value_iteration(whole, evaluator.gamma)
    assert evaluator.optimal == pytest.approx(float(whole.initial @ values), rel=1e-12)
    n_actions = whole.successors.shape[1]
    uniform = np.full((whole.n_states, n_actions), 1.0 / n_actions)
    random = float(whole.initial @ _evaluate(whole, uniform, evaluator.gamma))
    assert evaluator.random == pytest.approx(random, rel=1e-12, abs=1e-12)
    # The optimal policy acts as the whole product's greedy one wherever a policy goes.
    actions = evaluator.optimal_policy().actions
    assert np.array_equal(actions[index], q.argmax(axis=1)[index])
    if evaluator.horizon is not None:
        per_step = _per_step(whole, q.argmax(axis=1), 0.1)
        assert evaluator.optimal_reward_per_step(0.1).per_episode == pytest.approx(
            per_step.per_episode, rel=1e-12
        )
