"""The environments, their tabular models and the NMR wrappers."""

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given
from hypothesis import strategies as st

import nmrl
from nmrl.envs import (
    ACTIONS,
    ENV_IDS,
    NMRReward,
    NonMarkovianBandit,
    ProductObservation,
    RobotWorld,
    horizon_of,
)
from nmrl.errors import NmrlError
from nmrl.spec import load_spec
from nmrl.testing import spec_texts

SPECS = {
    "nmrl/NonMarkovianBandit-v0": [f"bandit/reward{i}" for i in range(1, 5)],
    "nmrl/RobotWorld-v0": [f"robot_world/reward{i}" for i in range(1, 5)],
    "nmrl/OfficeWorld-v0": [f"office/t{i}" for i in range(1, 5)],
    "nmrl/CraftWorld-v0": ["craft/t1", "craft/t10"],
}


def quiet_check(env, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        warnings.filterwarnings("ignore", message=".*render fps.*")
        # check_env warns on any wrapped env; the wrappers are checked all the same.
        warnings.filterwarnings("ignore", message=".*different from the unwrapped version.*")
        check_env(env, **kwargs)


@pytest.mark.parametrize("env_id", sorted(i for i in gym.registry if i.startswith("nmrl/")))
def test_every_registered_env_passes_check_env(env_id):
    assert env_id in ENV_IDS
    quiet_check(gym.make(env_id).unwrapped)
    for spec in SPECS[env_id]:
        env = gym.make(env_id, reward_spec=spec)
        quiet_check(env.unwrapped)
        product = ProductObservation(env.env.env, flatten=True)  # below the checkers
        quiet_check(product, skip_render_check=True)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_spec_rebuilds_the_wrappers(env_id):
    env = ProductObservation(gym.make(env_id, reward_spec=SPECS[env_id][-1]), flatten=True)
    again = gym.make(env.spec)
    assert again.observation_space == env.observation_space
    rewards = []
    for e in (env, again):
        e.reset(seed=5)
        rng = np.random.default_rng(0)
        rewards.append([e.step(int(rng.integers(e.action_space.n)))[1:3] for _ in range(15)])
    assert rewards[0] == rewards[1]


@given(
    text=spec_texts(load_spec("bandit/reward1").alphabet, max_rewards=2, max_leaves=5),
    actions=st.lists(st.integers(0, 3), min_size=1, max_size=20),
)
def test_nmr_rewards_are_the_dfas_run_on_the_trace(text, actions):
    env = NMRReward(NonMarkovianBandit(), text)
    env.reset(seed=0)
    spec = env.nmr_spec
    labels = [spec.alphabet.names[a] for a in actions]
    paid = {}
    for step, _name, value in spec.paid(tuple(labels)):
        paid[step] = paid.get(step, 0.0) + value
    for t, a in enumerate(actions, start=1):
        _, reward, _, _, info = env.step(a)
        assert reward == pytest.approx(paid.get(t, 0.0))
        assert info["env_reward"] == 0.0
        assert set(info["nmr"]) == {n for s, n, _ in spec.paid(tuple(labels)) if s == t}


def test_product_observation_tracks_the_dfas():
    env = ProductObservation(NMRReward(NonMarkovianBandit(), "bandit/reward1"))
    obs, _ = env.reset(seed=0)
    dfa = env.automata[0]
    assert obs == (0, dfa.initial)
    word = [0, 0, 0, 0, 2]
    for i, a in enumerate(word, start=1):
        obs, _, _, _, info = env.step(a)
        assert obs == (0, dfa.run(dfa.alphabet.decode(word[:i])))
        assert info["automaton_states"] == (obs[1],)
    flat = ProductObservation(
        NMRReward(RobotWorld(layout_seed=1), "robot_world/reward4"), flatten=True
    )
    obs, _ = flat.reset(seed=0)
    joint = flat.joint  # the joint states that some word reaches: at most the DFAs' tuples
    assert flat.observation_space.n == 900 * joint.n_states
    assert joint.n_states <= int(np.prod([d.n_states for d in flat.automata]))
    assert 0 <= obs < flat.observation_space.n
    with pytest.raises(NmrlError, match="reward_spec"):
        ProductObservation(RobotWorld())


def put(env, state):
    """Put Robot World in ``state`` (x, y, stains, fruits)."""
    env._state = env.encode(env._observation(state))


def test_robot_world_labels_and_costs():
    env = RobotWorld(layout_seed=0)
    env.reset(seed=1)
    stain = env.stains[0]
    outcomes = set()
    for _ in range(200):
        put(env, (*stain, (True, True), (0, 0)))
        _, reward, _, _, info = env.step(ACTIONS.index("clean"))
        outcomes.add((reward, info["label"], info["effect"]))
    assert outcomes == {(0.0, "clean", True), (0.0, "noop", False)}
    put(env, (0, 0, (True, True), (0, 0)))
    _, reward, _, _, info = env.step(ACTIONS.index("up"))  # into the wall
    assert (reward, info["label"], info["effect"]) == (-1.0, "noop", False)
    _, reward, _, _, info = env.step(ACTIONS.index("put"))  # nothing held
    assert (reward, info["label"]) == (-1.0, "noop")


def test_robot_world_terminates_when_done_and_truncates_at_60():
    env = gym.make("nmrl/RobotWorld-v0", layout_seed=0)
    world = env.unwrapped
    env.reset(seed=0)
    put(world, (*world.basket, (False, False), (2, 1)))
    _, _, terminated, truncated, _ = env.step(ACTIONS.index("put"))
    while not terminated:
        put(world, (*world.basket, (False, False), (2, 1)))
        _, _, terminated, truncated, _ = env.step(ACTIONS.index("put"))
    assert terminated and not truncated
    assert horizon_of(env) == 60 and horizon_of(world) is None
    env.reset(seed=0)
    steps = 0
    truncated = False
    while not truncated:
        _, _, terminated, truncated, _ = env.step(ACTIONS.index("up"))
        steps += 1
        assert not terminated
    assert steps == 60


def test_layouts_come_from_the_seed():
    a, b = RobotWorld(), RobotWorld()
    a.reset(seed=3)
    b.reset(seed=3)
    assert a.stains == b.stains and a.fruits == b.fruits
    cells = set(a.stains) | set(a.fruits)
    assert len(cells) == 4 and a.start not in cells and a.basket not in cells
    fixed = RobotWorld(layout_seed=3)
    layout = (fixed.stains, fixed.fruits)
    fixed.reset(seed=11)
    assert (fixed.stains, fixed.fruits) == layout
    moving = RobotWorld(layout_seed=3, new_layout_each_episode=True)
    seen = set()
    for seed in range(5):
        moving.reset(seed=seed)
        seen.add((moving.stains, moving.fruits))
    assert len(seen) > 1
    with pytest.raises(NmrlError, match="reset"):
        RobotWorld().tabular_model()


def test_paper_labelling():
    """The paper's labels: the state reached and the action, noop without effect;
    the reward specs read them through their classes, and pay as on the actions."""
    env = RobotWorld(layout_seed=0, labelling="paper")
    effects = RobotWorld(layout_seed=0)
    assert len(env.alphabet) == 900 * 7 + 1
    obs, _ = env.reset(seed=0)
    obs, _, _, _, info = env.step(ACTIONS.index("up"))  # into the wall
    assert info["label"] == "noop" and not info["effect"]
    obs, _, _, _, info = env.step(ACTIONS.index("right"))
    moved = info["effect"]
    assert info["label"] == (f"s{env.encode(obs)}_right" if moved else "noop")
    coarse, image = env.label_classes
    assert coarse == effects.alphabet
    model, plain = env.tabular_model(), effects.tabular_model()
    assert np.array_equal(np.asarray(image)[model.labels], plain.labels)
    assert np.array_equal(model.successors, plain.successors)
    paper = NMRReward(env, "robot_world/reward3")
    assert len(paper.nmr_spec.alphabet) == 900 * 7 + 1
    word = ["s1_right", "s2_right", "noop", "s2_pick"]
    assert paper.nmr_spec.paid(word) == [(4, "pick_after_two_rights", 10.0)]
    with pytest.raises(NmrlError, match="standing for events"):
        NMRReward(env, "bandit/reward1")


def sampled_frequencies(env, state, action, n, rng_seed):
    env.reset(seed=rng_seed)
    counts = {}
    for _ in range(n):
        env._state = state
        obs, reward, _, _, info = env.step(action)
        key = (env.encode(obs), reward, info["label"], info["effect"])
        counts[key] = counts.get(key, 0) + 1
    return counts


@pytest.mark.parametrize("action", range(len(ACTIONS)))
def test_robot_world_model_matches_sampled_dynamics(action):
    env = RobotWorld(layout_seed=2)
    env.reset(seed=0)
    model = env.tabular_model()
    n = 4000
    states = [
        env.encode([2, 2, 1, 1, 0, 0]),
        env.encode([*env.stains[0], 1, 1, 0, 0]),
        env.encode([*env.fruits[1], 0, 1, 0, 0]),
        env.encode([*env.basket, 0, 0, 1, 1]),
        env.encode([0, 4, 1, 0, 2, 0]),
    ]
    for s in states:
        counts = sampled_frequencies(env, s, action, n, rng_seed=s)
        expected = {}
        for j in range(3):
            p = model.probabilities[s, action, j]
            if p:
                label = model.alphabet.names[model.labels[s, action, j]]
                key = (
                    int(model.successors[s, action, j]),
                    float(model.rewards[s, action, j]),
                    label,
                    bool(model.effects[s, action, j]),
                )
                expected[key] = expected.get(key, 0.0) + p
        assert set(counts) <= set(expected)
        for key, p in expected.items():
            se = np.sqrt(p * (1 - p) / n)
            assert abs(counts.get(key, 0) / n - p) <= 4 * se + 1e-12, (s, action, key)


def test_bandit_model_and_validation():
    model = NonMarkovianBandit(n_arms=3).tabular_model()
    assert (model.n_states, model.n_actions) == (1, 3)
    assert horizon_of(gym.make("nmrl/NonMarkovianBandit-v0", max_episode_steps=7)) == 7
    assert model.labels[0, :, 0].tolist() == [0, 1, 2]
    with pytest.raises(NmrlError, match="n_arms"):
        NonMarkovianBandit(n_arms=0)
    env = NonMarkovianBandit()
    env.reset()
    with pytest.raises(NmrlError, match=r"action must be in 0\.\.3, not 7"):
        env.step(7)


class _EmitsUp(gym.Wrapper):
    """Labels every step "up", without declaring an alphabet."""

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, {**info, "label": "up"}


def test_labels_the_spec_does_not_know_are_reported():
    # An env that declares its alphabet is checked when wrapped (test_hardening);
    # one that does not is checked label by label.
    env = NMRReward(_EmitsUp(gym.make("FrozenLake-v1")), "bandit/reward1")
    env.reset(seed=0)
    with pytest.raises(NmrlError, match="label the spec does not know"):
        env.step(0)


def test_nmrl_import_registers_the_envs():
    assert nmrl.envs.ENV_IDS[0] in gym.registry
