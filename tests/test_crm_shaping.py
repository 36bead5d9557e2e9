"""Counterfactual experience and shaping keep the optimum: random machines on random worlds.

Each example draws a small deterministic world (a tabular model whose steps
emit labels) and a reward machine over its labels, with terminal states. The
exact solver gives the optimal action values of the product; shaping by the
machine's potential must leave the optimal policies alone, and Q-learning on
the product, with CRM, with shaping and with both, must converge to an
optimal policy.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from nmrl.agents import make
from nmrl.automata import Alphabet, RewardMachine
from nmrl.envs import NMRReward, TabularModel
from nmrl.envs.toy_text import ToyTextWorld
from nmrl.solve import ProductMDP, product, value_iteration
from nmrl.testing import reward_machines

GAMMA = 0.9
LABELS = Alphabet.events("abc")
ENDS = st.sampled_from([False, False, False, True])  # whether a world state ends the episode


@st.composite
def worlds(draw: st.DrawFn, alphabet: Alphabet = LABELS) -> TabularModel:
    """Deterministic worlds of three to five states and three actions, each step
    labelled; states other than the first may end the episode."""
    n, actions = draw(st.integers(3, 5)), 3
    cells = st.lists(st.integers(0, n - 1), min_size=n * actions, max_size=n * actions)
    labels = st.lists(st.integers(0, len(alphabet) - 1), min_size=n * actions, max_size=n * actions)
    shape = (n, actions, 1)
    initial = np.zeros(n)
    initial[0] = 1.0
    return TabularModel(
        alphabet=alphabet,
        successors=np.array(draw(cells), dtype=np.int64).reshape(shape),
        probabilities=np.ones(shape),
        rewards=np.zeros(shape),
        labels=np.array(draw(labels), dtype=np.int64).reshape(shape),
        effects=np.ones(shape, dtype=bool),
        initial=initial,
        terminal=np.array([False, *draw(st.lists(ENDS, min_size=n - 1, max_size=n - 1))]),
    )


def environment(model: TabularModel, machine: RewardMachine) -> gym.Env:
    """The world under the machine, with episodes of at most 12 steps."""
    world = gym.wrappers.TimeLimit(ToyTextWorld(model), max_episode_steps=12)
    return NMRReward(world, reward_spec=machine)


def exact(env: gym.Env) -> tuple[ProductMDP, np.ndarray, np.ndarray]:
    """The product without a step limit, its optimal values and action values."""
    joint = env.get_wrapper_attr("joint")
    model = env.unwrapped.tabular_model()
    mdp = product(model, joint.dfas, joint.values, ending=joint.ending)
    values, q = value_iteration(mdp, GAMMA, tolerance=1e-13)
    return mdp, values, q


def value_of(mdp: ProductMDP, actions: np.ndarray) -> float:
    """The exact value of a deterministic policy from the initial state (no step limit)."""
    values = np.zeros(mdp.n_states)
    chosen = np.arange(mdp.n_states)
    for _ in range(2_000):  # 0.9 ** 2000: far below the tolerance
        new = mdp.rewards[chosen, actions, 0] + GAMMA * values[mdp.successors[chosen, actions, 0]]
        new[mdp.terminal] = 0.0
        values = new
    return float(mdp.initial @ values)


CASES = st.tuples(
    worlds(), reward_machines(LABELS, min_states=2, max_states=4, values=(-1.0, 0.5, 1.0, 2.0))
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(CASES)
def test_shaping_by_the_machine_s_potential_keeps_the_optimal_action_values_up_to_it(case):
    model, machine = case
    env = environment(model, machine)
    mdp, values, q = exact(env)
    joint = env.get_wrapper_attr("joint")
    phi = -joint.state_values(GAMMA)
    # The shaped product: each step paid γΦ(u') - Φ(u) more, Φ = 0 once it ended.
    u = np.arange(mdp.n_states) % mdp.n_q
    u2 = mdp.successors % mdp.n_q
    after = np.where(mdp.terminal[mdp.successors], 0.0, GAMMA * phi[u2])
    shaped = ProductMDP(
        successors=mdp.successors,
        probabilities=mdp.probabilities,
        rewards=mdp.rewards + after - phi[u][:, None, None],
        terminal=mdp.terminal,
        initial=mdp.initial,
        horizon=None,
        n_q=mdp.n_q,
    )
    _, shaped_q = value_iteration(shaped, GAMMA, tolerance=1e-13)
    live = ~mdp.terminal
    # Ng, Harada and Russell's theorem: Q'(x, a) = Q(x, a) - Φ(u).
    assert np.allclose(shaped_q[live], (q - phi[u][:, None])[live], atol=1e-9)
    best = shaped_q.argmax(axis=1)
    assert value_of(mdp, best) == pytest.approx(float(mdp.initial @ values), abs=1e-9)


def _depth(mdp: ProductMDP) -> int:
    """How many steps the farthest reachable product state is from the initial ones."""
    frontier = set(np.flatnonzero(mdp.initial > 0).tolist())
    seen, depth = set(frontier), 0
    while frontier:
        step = {int(t) for q in frontier for t in mdp.successors[q].ravel()} - seen
        if not step:
            break
        seen |= step
        frontier = {q for q in step if not mdp.terminal[q]}
        depth += 1
    return depth


AGENTS = [
    "qlearning+oracle",
    "qlearning+oracle+crm",
    "qlearning+oracle+rs",
    "qlearning+oracle+crm+rs",
]


@settings(
    max_examples=12,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
)
@given(CASES)
def test_q_learning_with_crm_and_shaping_converges_to_an_optimal_policy(case):
    model, machine = case
    env = environment(model, machine)
    mdp, values, q = exact(env)
    optimum = float(mdp.initial @ values)
    assume(value_of(mdp, q.argmin(axis=1)) < optimum - 1e-3)  # a choice that matters
    # Uniform exploration in episodes of 12 steps meets a product state first
    # reached after d steps about once in 3^d episodes: keep the cases whose
    # every state is within 5 steps, which 30,000 steps cover many times.
    assume(_depth(mdp) <= 5)
    for name in AGENTS:
        # Uniform exploration and full steps: every entry is backed up exactly, again and again.
        agent = make(name, env, seed=0, gamma=GAMMA, alpha=1.0, epsilon_start=1.0, epsilon_end=1.0)
        assert agent.compiled
        agent.learn(30_000)
        actions = agent.greedy_policy().actions
        assert value_of(mdp, actions) == pytest.approx(optimum, abs=1e-6), name


def office() -> gym.Env:
    return gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t3")


def ends_at_once() -> gym.Env:
    """A world whose first step ends the episode, under a machine that would pay on."""
    shape = (2, 2, 1)
    model = TabularModel(
        alphabet=LABELS,
        successors=np.ones(shape, dtype=np.int64),
        probabilities=np.ones(shape),
        rewards=np.zeros(shape),
        labels=np.zeros(shape, dtype=np.int64),  # "a"
        effects=np.ones(shape, dtype=bool),
        initial=np.array([1.0, 0.0]),
        terminal=np.array([False, True]),
    )
    machine = RewardMachine(
        alphabet=LABELS, delta=[[1, 0, 0], [1, 1, 1]], fired=[[0, 0, 0], [0, 1, 0]], values=[1.0]
    )
    return environment(model, machine)


@pytest.mark.parametrize("world", [office, ends_at_once])
@pytest.mark.parametrize("compiled", [True, False])
@pytest.mark.parametrize("counterfactual", [False, True])
def test_a_shaped_step_is_paid_its_potential_s_difference_more(world, compiled, counterfactual):
    """One update with α = 1 from zero tables: shaping adds γΦ(u') - Φ(u) for every
    view state the step updates (all of them with CRM), Φ = 0 once the episode
    ended, on both paths."""
    tables = {}
    for shaping in (False, True):
        env = world()
        agent = make(
            "qlearning+oracle", env, seed=5, alpha=1.0, compiled=compiled,
            counterfactual=counterfactual, shaping=shaping,
        )  # fmt: skip
        agent.learn(1)
        tables[shaping] = agent.q.reshape(-1, agent.view.n_states, agent.n_actions)
    view, gamma = agent.view, agent.gamma
    phi = -view.state_values(gamma)
    assert np.ptp(phi) > 0
    changed = np.argwhere(tables[True] != tables[False])
    pairs = {(int(x), int(b)) for x, _, b in changed}
    assert len(pairs) == 1  # one step: one environment state and action
    [(s, a)] = pairs
    label = int(env.unwrapped.tabular_model().labels[s, a, 0])
    updated = range(view.n_states) if counterfactual else [view.initial]
    assert {int(u) for u in changed[:, 1]} <= set(updated)
    ended = bool(env.unwrapped.tabular_model().terminal[
        env.unwrapped.tabular_model().successors[s, a, 0]
    ])  # fmt: skip
    for u in updated:
        u2 = view.delta[u, label]
        after = 0.0 if ended or view.terminal[u2] else gamma * phi[u2]
        assert tables[True][s, u, a] - tables[False][s, u, a] == pytest.approx(after - phi[u])


def test_shaping_needs_a_finite_potential():
    from nmrl.errors import OptionError

    env = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t3")
    with pytest.raises(OptionError, match="shaping=True with automata that are learned"):
        make("qlearning+edsm+rs", env, gamma=1.0)
    bandit = gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="bandit/reward1")
    with pytest.raises(OptionError, match="shaping: with gamma = 1 a cycle of the automaton pays"):
        make("qlearning+oracle+rs", bandit, gamma=1.0)
    assert make("qlearning+oracle+rs", env, gamma=1.0).compiled  # ends: a finite potential
