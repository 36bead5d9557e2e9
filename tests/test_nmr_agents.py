"""Agents that learn their reward automata with L* (Algorithm 2), and the agent factory."""

import importlib
import itertools

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import example, given, settings

from nmrl.agents import AGENTS, Agent, make
from nmrl.agents.sources.active import LStarSource
from nmrl.agents.sources.edsm import edsm_retrying
from nmrl.automata import DFA
from nmrl.envs import horizon_of
from nmrl.errors import NmrlError, OptionError
from nmrl.solve import Evaluator, optimal_value, policy_value
from nmrl.testing import spec_texts

BANDIT = "nmrl/NonMarkovianBandit-v0"
# Q-learning needs optimistic values to find the optimum of reward 2 (see the agents docs).
OPTIONS = {
    "rmax+lstar": ({"epsilon_decay": 5e-6, "replan_interval": 2_000}, 100_000),
    "qlearning+lstar": ({"epsilon_decay": 5e-6, "initial_value": 100.0}, 300_000),
    "sarsa+lstar": ({"epsilon_decay": 5e-6, "initial_value": 100.0}, 300_000),
    "rmax+kv": ({"epsilon_decay": 5e-6, "replan_interval": 2_000}, 100_000),
    "rmax+lsharp": ({"epsilon_decay": 5e-6, "replan_interval": 2_000}, 100_000),
}


@pytest.mark.parametrize("name", sorted(OPTIONS))
@pytest.mark.parametrize("i", range(1, 5))
def test_lstar_agents_learn_the_spec_and_reach_the_optimum_on_the_bandit(name, i):
    env = gym.make(BANDIT, reward_spec=f"bandit/reward{i}")
    options, steps = OPTIONS[name]
    agent = make(name, env, seed=0, **options).learn(steps)
    spec = env.get_wrapper_attr("nmr_spec")
    for learned, reward in zip(agent.automata, spec.rewards.values(), strict=True):
        assert learned.counterexample(reward.dfa) is None, reward.name
    assert policy_value(env, agent.greedy_policy()) == pytest.approx(optimal_value(env))


def up_to(alphabet, length):
    """The DFA of the non-empty words of at most ``length`` symbols."""
    delta = [[min(q + 1, length + 1)] * len(alphabet) for q in range(length + 2)]
    return DFA(alphabet=alphabet, delta=delta, accepting=range(1, length + 1))


BANDIT_ALPHABET = gym.make(BANDIT).unwrapped.alphabet


@settings(max_examples=30)
@given(text=spec_texts(BANDIT_ALPHABET, max_rewards=2, max_leaves=6))
@example(text="alphabet events { a1 a2 a3 a4 }\nreward A = -1.0 regex { (a1{0,2}){1,3} }\n")
def test_lstar_agents_learn_any_drawn_reward_in_the_rl_loop(text):
    """The environment pays a drawn spec's rewards; an L* agent that ran long
    enough holds, for every reward it was ever paid, DFAs that fit every
    trace it saw, and, for a reward worth having, the spec's DFA on every
    word an episode can show (an episode is 20 steps: longer words are never
    paid, and never seen). (A reward never paid cannot be learned: with
    ``(a2{2,}){2,}``, which only four a2 at the start of an episode pay,
    random play may never show it. A costly one is avoided where the agent
    believes it is paid, so a belief that it is paid on words the agent has
    not tried may never be refuted: with ``(a1{0,2}){1,3}`` worth -1, an
    agent that takes it for "a1 any number of times" never plays a1 six
    times in a row to find out.)"""
    env = gym.make(BANDIT, reward_spec=text)
    agent = make("rmax+lstar", env, seed=0, epsilon_decay=2e-5, replan_interval=2_000)
    agent.learn(60_000)
    spec = env.get_wrapper_attr("nmr_spec")
    seen = up_to(BANDIT_ALPHABET, horizon_of(env))
    for learned, reward in zip(agent.automata, spec.rewards.values(), strict=True):
        sample = agent.store.sample(reward.name)
        if not sample.positive.any():
            continue
        assert sample.inconsistency(learned) is None
        if reward.value > 0:
            wrong = ((learned ^ reward.dfa) & seen).shortest_word()
            assert wrong is None, f"{reward.name}: the learned DFA is wrong on {wrong}"


@settings(max_examples=12)
@given(text=spec_texts(BANDIT_ALPHABET, max_rewards=2, max_leaves=4))
def test_edsm_agents_fit_their_traces_for_any_drawn_reward(text):
    env = gym.make(BANDIT, reward_spec=text)
    agent = make("qlearning+edsm", env, seed=0, epsilon_decay=1e-4, keep_samples=True)
    agent.learn(5_000)
    for reward, automaton in zip(agent.rewards, agent.automata, strict=True):
        if reward in agent.source.samples:
            assert agent.source.samples[reward].inconsistency(automaton) is None
    assert np.isfinite(agent.q).all()


def test_both_schedules_learn_two_rewards():
    for schedule in ("prioritised", "interleaved"):
        env = gym.make(BANDIT, reward_spec="bandit/reward4")
        agent = make("rmax+lstar", env, seed=1, schedule=schedule, epsilon_decay=1e-5)
        agent.learn(60_000)
        spec = env.get_wrapper_attr("nmr_spec")
        assert all(
            a.equivalent(r.dfa) for a, r in zip(agent.automata, spec.rewards.values(), strict=True)
        )
        assert agent.hypothesis_changes >= 2


def test_stored_traces_agree_with_the_hypotheses_once_learned():
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make("qlearning+lstar", env, seed=2, epsilon_decay=1e-4).learn(20_000)
    sample = agent.store.sample("three_three_two")
    assert sample.inconsistency(agent.automata[0]) is None


def test_make_knows_every_agent():
    env = gym.make(BANDIT, reward_spec="bandit/reward1")
    agents = {name: make(name, env, seed=0) for name in AGENTS}
    for name, agent in agents.items():
        assert isinstance(agent, Agent)
        base = name.removesuffix("+rs").removesuffix("+crm")
        algorithm, _, source = base.partition("+")
        assert agent.algorithm_class.name == algorithm
        assert agent.source.name == (source or "vanilla")
        assert agent.exploration.counterfactual == ("+crm" in name)
        assert agent.exploration.shaping == name.endswith("+rs")
    assert isinstance(agents["qlearning+lstar"].source, LStarSource)
    assert make("qlearning+oracle", env).greedy_policy().automata  # the true DFAs
    assert not make("qlearning", env).greedy_policy().automata
    with pytest.raises(OptionError, match=r"no agent 'qlearnin' \(did you mean 'qlearning'"):
        make("qlearnin", env)
    with pytest.raises(OptionError, match="schedule: must be one of 'prioritised'"):
        make("qlearning+lstar", env, schedule="random")
    with pytest.raises(NmrlError, match="reward types"):
        make("qlearning+lstar", gym.make(BANDIT))


@pytest.mark.parametrize(
    ("name", "options", "message"),
    [
        (
            "rmax+lstar",
            {"known_treshold": 5},
            "known_treshold: unknown option .did you mean 'known_threshold'",
        ),
        ("qlearning", {"alpha": "fast"}, "alpha: must be a number, not 'fast'"),
        ("qlearning", {"alpha": -1.0}, r"alpha: must be in \(0, 1\], not -1.0"),
        ("rmax", {"known_threshold": 2.5}, "known_threshold: must be an integer, not 2.5"),
        ("rmax+edsm", {"probe": "random"}, "probe: must be one of 'tests', 'deviation'"),
        ("rmax+edsm", {"max_negatives": "many"}, "max_negatives: must be an integer or None"),
        ("rmax+edsm", {"max_negatives": "None"}, "max_negatives: must be an integer or None"),
        ("qlearning+oracle", {"probe_every": 4}, "probe_every: unknown option"),
        ("rmax", {"alpha": 0.5}, "alpha: unknown option"),
        ("qlearning+edsm", {"epsilon_start": 1.5}, r"epsilon_start: must be in \[0, 1\]"),
    ],
)
def test_options_are_checked_by_name_and_type(name, options, message):
    env = gym.make(BANDIT, reward_spec="bandit/reward1")
    with pytest.raises(OptionError, match=message):
        make(name, env, **options)


@pytest.mark.parametrize("name", ["qlearning+edsm", "rmax+edsm", "sarsa+edsm"])
@pytest.mark.parametrize("i", range(1, 5))
def test_edsm_agents_learn_automata_consistent_with_their_traces(name, i):
    env = gym.make(BANDIT, reward_spec=f"bandit/reward{i}")
    options = {"relearn_every": 50, "min_positive": 5, "keep_samples": True}
    agent = make(name, env, seed=0, epsilon_decay=2e-5, **options)
    agent.learn(40_000)
    assert agent.hypothesis_changes >= 1
    for reward, automaton in zip(agent.rewards, agent.automata, strict=True):
        assert agent.source.samples[reward].inconsistency(automaton) is None
        assert automaton.n_states <= agent.source.options.max_hypothesis_states + 1  # the sink


def test_edsm_agents_do_not_keep_an_automaton_their_traces_refute():
    # Bandit reward 2 (15 states), the seed of one run of its 20-seed check:
    # EDSM needs 22 states for all the stored traces, so the paper's policy
    # halves the negatives' length and learns, again and again, a 9-state
    # automaton that a stored trace refutes, paid once an episode.
    def run(**options):
        env = gym.make(BANDIT, reward_spec="bandit/reward2")
        agent = make("rmax+edsm", env, seed=4214607666, epsilon_decay=1e-6, **options)
        agent.learn(60_000)
        evaluator = Evaluator(env, gamma=0.99)
        value = evaluator.rescale(evaluator.evaluate(agent.greedy_policy()).value)
        wrong = agent.store.inconsistency(agent.automata[0], "four_then_three_delayed")
        return value, wrong

    value, wrong = run(replan_interval=2000)  # the paper's policy, the default
    assert wrong is not None and value < 0.5
    value, wrong = run(replan_interval=2000, consistent_states=40)
    assert wrong is None and value > 0.99


def test_an_edsm_agents_unseen_symbols_go_where_its_option_says():
    from nmrl.agents.sources.edsm import edsm_retrying

    learned = {}
    for unseen in ("sink", "self-loop"):
        env = gym.make(BANDIT, reward_spec="bandit/reward3")
        agent = make("rmax+edsm", env, seed=0, epsilon_decay=1e-4, unseen=unseen).learn(5_000)
        reward = agent.rewards[0]
        expected = edsm_retrying(agent.store, reward, 20, 20, unseen=unseen)
        assert expected is not None
        assert agent.source._learn(reward) == expected[0]
        learned[unseen] = expected[0]
        if unseen == "self-loop":  # a symbol a state never read leaves it where it is
            assert learned["sink"] != learned["self-loop"]


def test_edsm_agents_keep_the_paper_limits_as_options():
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    options = {"seed": 0, "epsilon_decay": 1e-4, "max_negatives": 200}
    paper = make("qlearning+edsm", env, extend_length=False, **options).learn(10_000)
    assert paper.store.max_length == 2 * paper.store.shortest_positive_prefix
    assert paper.store.n_traces - paper.store.n_positive_traces <= 200
    # By default the cut grows to cover the earliest step the automata got wrong.
    grown = make("qlearning+edsm", gym.make(BANDIT, reward_spec="bandit/reward3"), **options)
    grown.learn(10_000)
    assert grown.store.max_length > 2 * grown.store.shortest_positive_prefix
    assert grown.store.max_length == grown.source._length_floor
    loose = make("qlearning+edsm", env, seed=0, length_factor=None, max_negatives=None)
    loose.learn(10_000)
    assert loose.store.max_length is None


# Every learning agent and every CRM agent; of the shaped ones two (shaping's
# own path is checked for every algorithm in test_grids.py and test_crm_shaping.py).
PATH_AGENTS = [
    *(a for a in AGENTS if "+" in a and not a.endswith(("+oracle", "+rs"))),
    "rmax+edsm+rs",
    "qlearning+kv+crm+rs",
]


@pytest.mark.parametrize("name", PATH_AGENTS)
@pytest.mark.parametrize(
    ("env_id", "spec"), [(BANDIT, "bandit/reward4"), ("nmrl/RobotWorld-v0", "robot_world/reward4")]
)
def test_compiled_and_python_paths_agree_for_learning_agents(name, env_id, spec):
    options = {"seed": 3, "epsilon_decay": 1e-4}
    if "rmax" in name:
        options["replan_interval"] = 500
    if "edsm" in name:
        options.update(relearn_every=20, min_positive=2)
    fast = make(name, gym.make(env_id, reward_spec=spec), compiled=True, **options)
    slow = make(name, gym.make(env_id, reward_spec=spec), compiled=False, **options)
    for chunk in (6_000, 4_000):
        fast.learn(chunk)
        slow.learn(chunk)
        assert fast.fast is not None and slow.fast is None
        assert (fast.steps, fast.episodes) == (slow.steps, slow.episodes)
        assert fast.hypothesis_changes == slow.hypothesis_changes
        assert all(a == b for a, b in zip(fast.automata, slow.automata, strict=True))
        assert (fast.q == slow.q).all()


def test_relearning_only_on_a_mismatch():
    env_id, spec = BANDIT, "bandit/reward3"
    options = {"seed": 1, "epsilon_decay": 1e-4, "relearn_every": 20, "min_positive": 2}
    lazy = make(
        "rmax+edsm",
        gym.make(env_id, reward_spec=spec),
        relearn="on_mismatch",
        keep_samples=True,
        **options,
    )
    slow = make(
        "rmax+edsm",
        gym.make(env_id, reward_spec=spec),
        relearn="on_mismatch",
        compiled=False,
        **options,
    )
    eager = make("rmax+edsm", gym.make(env_id, reward_spec=spec), relearn="always", **options)
    for agent in (lazy, slow, eager):
        agent.learn(30_000)
    assert all(a == b for a, b in zip(lazy.automata, slow.automata, strict=True))
    assert (lazy.q == slow.q).all()
    assert 1 <= lazy.hypothesis_changes <= eager.hypothesis_changes
    sample = lazy.source.samples["three_three_two"]
    assert sample.inconsistency(lazy.automata[0]) is None
    with pytest.raises(OptionError, match="relearn"):
        make("rmax+edsm", gym.make(env_id, reward_spec=spec), relearn="never")


class Jumpy(gym.Env):
    """Ten states; every step jumps to a random one and emits the action's name."""

    observation_space = gym.spaces.Discrete(10)
    action_space = gym.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return 0, {}

    def step(self, action):
        self.t += 1
        obs = int(self.np_random.integers(10))
        return obs, 0.0, False, self.t >= 10, {"label": "ab"[int(action)]}

    def action_for_label(self, label):
        return "ab".index(label)


def test_learning_agents_run_on_any_labelled_env_and_widen_their_model():
    from nmrl.envs import NMRReward

    env = NMRReward(Jumpy(), "alphabet events { a b } reward r = 1 regex { any* a b }")
    agent = make("rmax+lstar", env, seed=0, epsilon_decay=1e-3, replan_interval=200)
    agent.learn(5_000)
    assert agent.fast is None and agent.hypothesis_changes >= 1
    assert agent.automata[0].equivalent(env.nmr_spec.rewards["r"].dfa)
    assert agent.algorithm.tables.successors.shape[2] >= 8  # ten successors per pair: widened


@pytest.mark.parametrize("rl", ["qlearning", "rmax"])
def test_carry_over_keeps_what_an_automaton_change_does_not_touch(rl):
    """Renumbering the automaton touches no state: every value and count carries over."""
    import numpy as np

    from nmrl.automata import DFA

    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    options = {"replan_interval": 500} if rl == "rmax" else {}
    agent = make(f"{rl}+lstar", env, seed=0, epsilon_decay=1e-4, **options)
    agent.learn(20_000)
    (old,) = agent.automata
    n = old.n_states
    perm = np.roll(np.arange(n), 1)  # old state q is new state perm[q]
    inverse = np.argsort(perm)
    renumbered = DFA(
        alphabet=old.alphabet,
        delta=perm[old.delta[inverse]],
        initial=int(perm[old.initial]),
        accepting=old.accepting[inverse],
    )
    assert renumbered.equivalent(old) and renumbered != old
    before = agent.algorithm.tables
    agent.switch((renumbered,))
    after = agent.algorithm.tables
    if rl == "qlearning":
        assert np.array_equal(after.q[perm], before.q)  # the bandit has one state: x = q
    else:
        assert np.array_equal(after.visits[perm], before.visits)
        assert np.array_equal(after.reward_sums[perm], before.reward_sums)


@pytest.mark.parametrize("rl", ["qlearning", "rmax"])
def test_carry_over_keeps_the_states_a_local_change_does_not_reach(rl):
    """A change to part of the automaton leaves the values of the part it cannot reach.

    The view: reward 3's DFA, where a4 leads to an absorbing sink. The change
    redirects one transition of the main part to a fresh copy of its target.
    Every stored step in the sink is in the sink under both automata, with
    the same successor, so the replay gives the sink's rows exactly what the
    agent learned online; rows of the main part do change.
    """
    import numpy as np

    from nmrl.automata import DFA

    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    dfa = env.get_wrapper_attr("nmr_spec").rewards["three_three_two"].dfa
    n = dfa.n_states
    sink = n
    delta = np.vstack([dfa.delta, np.full((1, 4), sink)])
    delta[:, 3] = sink  # a4 from anywhere: the sink
    accepting = np.append(dfa.accepting, False)
    old = DFA(alphabet=dfa.alphabet, delta=delta, initial=dfa.initial, accepting=accepting)
    q, a = int(dfa.initial), 2  # redirect (initial, a3) to a copy of its target
    target = int(delta[q, a])
    new_delta = np.vstack([delta, delta[target]])
    new_delta[q, a] = n + 1
    new = DFA(
        alphabet=dfa.alphabet,
        delta=new_delta,
        initial=dfa.initial,
        accepting=np.append(accepting, accepting[target]),
    )
    assert new.equivalent(old) and new.n_states == old.n_states + 1
    options = {"replan_interval": 500} if rl == "rmax" else {}
    # An EDSM source that never learns: the automata are the test's.
    agent = make(f"{rl}+edsm", env, seed=0, epsilon_decay=1e-4, min_positive=10**9, **options)
    agent.switch((old,))
    agent.learn(20_000)  # online, on the product with ``old``
    before = agent.algorithm.tables
    agent.switch((new,))
    after = agent.algorithm.tables
    assert after is not before
    # The bandit has one state, so a view state is a row.
    if rl == "qlearning":
        assert np.array_equal(after.q[sink], before.q[sink])
        assert before.q[sink].any()  # the sink was visited and learned
        assert not np.array_equal(after.q[q], before.q[q])  # the change is real
    else:
        for name in ("visits", "reward_sums", "counts", "successors"):
            assert np.array_equal(getattr(after, name)[sink], getattr(before, name)[sink]), name
        assert before.visits[sink].sum() > 1000
        assert (
            after.visits[n + 1].sum() > 0
            and after.visits[target].sum() < before.visits[target].sum()
        )


def test_probes_find_the_evidence_the_policy_avoids():
    """Bandit reward 1's trap: EDSM learns "after a reward, five a1 then a3 pays",
    which the policy then plays (and is paid for), so no mismatch ever shows
    that four are enough. A probe deviates from the last episode where no
    stored trace has gone, and finds it."""
    spec = "bandit/reward1"
    options = {"seed": 0, "epsilon_decay": 1e-5, "initial_value": 20.0}
    probing = make("qlearning+edsm", gym.make(BANDIT, reward_spec=spec), **options)
    blind = make("qlearning+edsm", gym.make(BANDIT, reward_spec=spec), probe_every=0, **options)
    for agent in (probing, blind):
        agent.learn(20_000)
    truth = probing.env.get_wrapper_attr("nmr_spec").rewards["four_then_three"].dfa
    assert probing.source.probes > 0 and blind.source.probes == 0
    assert probing.automata[0].equivalent(truth)
    wrong = blind.automata[0].counterexample(truth)
    assert wrong is not None and wrong[:5] == ("a1", "a1", "a1", "a1", "a3")
    with pytest.raises(OptionError, match="probe_every"):
        make("qlearning+edsm", gym.make(BANDIT, reward_spec=spec), probe_every=-1)


def test_probes_deviate_from_an_episode_of_the_greedy_policy():
    """By default the episode before each probe follows the greedy policy (at
    the final exploration rate); a deviation probe deviates from its labels."""
    env = gym.make(BANDIT, reward_spec="bandit/reward1")
    agent = make(
        "qlearning+edsm", env, seed=0, epsilon_decay=1e-5, initial_value=20.0,
        probe="deviation", probe_every=4, max_probe_every=None,
    )  # fmt: skip
    seen: list[tuple[bool, tuple[int, ...] | None, tuple[int, ...]]] = []
    run = agent._segment

    def segment(steps, target=None, greedy=False, actions=None):
        before = agent.source._last_word
        run(steps, target, greedy, actions)
        seen.append((greedy, target, before))

    agent._segment = segment
    agent.learn(10_000)
    probes = [i for i, (_, target, _) in enumerate(seen) if target is not None]
    assert len(probes) > 20
    for i in probes:
        greedy, target, followed = seen[i]
        assert seen[i - 1][0] and not greedy  # a greedy episode just before
        assert followed is not None and target[:-1] == followed[: len(target) - 1]
        assert target[-1] != followed[len(target) - 1]
    every = agent.source.options.probe_every
    assert sum(greedy for greedy, _, _ in seen) <= agent.episodes // every + 1
    with pytest.raises(OptionError, match="probe_from"):
        make("qlearning+edsm", env, probe_from="random")


def test_probes_come_less_often_while_they_find_the_automata_right():
    """Each run of probe_every probes that find the automata right doubles the
    interval, up to max_probe_every; new automata bring it back to probe_every."""
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make(
        "qlearning+edsm", env, seed=0, epsilon_decay=1e-5, initial_value=20.0,
        probe_every=4, max_probe_every=32,
    )  # fmt: skip
    seen: list[tuple[int, int]] = []  # (interval between probes, automata changes so far)
    run = agent._segment

    def segment(steps, target=None, greedy=False, actions=None):
        run(steps, target, greedy, actions)
        seen.append((agent.source._interval, agent.hypothesis_changes))

    agent._segment = segment
    agent.learn(60_000)
    assert max(interval for interval, _ in seen) == 32
    # Each change of automata brings the interval back to probe_every (or 2, at first).
    changes = [i for i in range(1, len(seen)) if seen[i][1] != seen[i - 1][1]]
    assert changes and all(seen[i][0] <= 4 for i in changes)
    assert seen[-1][0] == 32
    steady = make(
        "qlearning+edsm", gym.make(BANDIT, reward_spec="bandit/reward3"), seed=0,
        epsilon_decay=1e-5, initial_value=20.0, probe_every=4, max_probe_every=None,
    ).learn(60_000)  # fmt: skip
    assert steady.source.probes > 2 * agent.source.probes
    with pytest.raises(OptionError, match="max_probe_every: must be at least probe_every"):
        make("qlearning+edsm", env, probe_every=8, max_probe_every=4)


def test_test_probes_find_an_error_two_labels_off_the_policys_path():
    """On bandit reward 3, EDSM's usual wrong automaton ("after a3 a3 a2, a3
    starts afresh") is wrong only on words such as a3 a3 a2 a3 a3 a2, two labels
    off what its policy plays: no single deviation shows it, a test of the
    transition (paid state, a3) with the word separating its two candidate
    targets does."""
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    truth = env.get_wrapper_attr("nmr_spec").rewards["three_three_two"].dfa
    seen = up_to(BANDIT_ALPHABET, horizon_of(env))
    wrong = {}
    for probe in ("tests", "deviation"):
        for seed in range(5):
            agent = make(
                "qlearning+edsm", gym.make(BANDIT, reward_spec="bandit/reward3"), seed=seed,
                epsilon_decay=1e-5, initial_value=20.0, probe=probe, probe_every=4,
            ).learn(3_000)  # fmt: skip
            wrong[probe, seed] = ((agent.automata[0] ^ truth) & seen).shortest_word()
    assert all(wrong["tests", seed] is None for seed in range(5)), wrong
    assert any(wrong["deviation", seed] is not None for seed in range(5))
    with pytest.raises(OptionError, match="probe: must be"):
        make("qlearning+edsm", env, probe="random")


def test_a_probe_or_greedy_episode_first_showing_the_automata_wrong_is_learned_from_at_once():
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make("qlearning+edsm", env, seed=0, epsilon_decay=1e-5, probe="tests")
    source = agent.source
    after = source.after_episode
    refuting = []

    def record(labels, paid):
        clean, wrong = source._refutes, agent.mismatch
        after(labels, paid)
        if clean and wrong:
            refuting.append((source._learned_at, agent.episodes, agent.mismatch))

    source.after_episode = record
    agent.learn(3_000)
    assert refuting  # some probe showed a clean automaton wrong
    for learned_at, episodes, mismatch in refuting:
        assert learned_at == episodes and not mismatch


@pytest.mark.parametrize("compiled", [True, False])
def test_q_learning_does_not_learn_from_the_greedy_episodes_before_probes(compiled):
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    for learns in (False, True):
        agent = make(
            "qlearning+edsm", env, seed=0, epsilon_decay=1e-5, compiled=compiled,
            learn_from_greedy=learns if learns else None,
        ).learn(500)  # fmt: skip
        q, kept, traces = agent.q.copy(), agent._stored_episodes, agent.store.n_traces
        if compiled:
            agent._segment(1_000, None, True)
        else:
            agent._episode(None, True)
        assert agent.store.n_traces == traces + 1  # stored for the automaton learner
        assert (agent._stored_episodes > kept) == learns
        assert (not np.array_equal(agent.q, q)) == learns
    with pytest.raises(OptionError, match="learn_from_greedy: False is not for rmax"):
        make("rmax+edsm", env, learn_from_greedy=False)
    assert make("rmax+edsm", env).source.learn_from_greedy


def test_unseen_deviation_skips_what_is_stored_and_what_is_cut():
    from nmrl.learn import TraceStore

    store = TraceStore(gym.make(BANDIT).unwrapped.alphabet, max_length=3)
    for word in ("a1 a1 a1", "a2", "a3", "a4", "a1 a2", "a1 a3", "a1 a4"):
        store.add(word.split(), [None] * len(word.split()))
    assert store.unseen_deviation([0, 0, 0]) == (0, 0, 1)
    assert store.unseen_deviation([0, 0, 0], allowed={3}) == (0, 0, 3)
    store.max_length = 2  # (0, 0, x) would be cut: nothing to probe within the limit
    store.add(["a1", "a1"], [None, None])
    assert store.unseen_deviation([0, 0, 0]) is None


class Hopeless(dict):
    def get(self, key, default=None):
        return 10**9  # every word counts as tried and failed


def test_a_wrong_forced_negative_restarts_the_learner():
    """With the paper's rule, words that could not be acted out are answered
    negative; when a trace later shows one was paid, its learner starts again
    instead of failing."""
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make("qlearning+lstar", env, seed=0, attempts=1, epsilon_decay=1e-4, unknown="negative")
    agent.source._tried = Hopeless()
    agent.learn(1_000)  # 3 restarts by then
    assert agent.source.restarts >= 1
    assert agent.source.learners["three_three_two"].next_query() is not None  # still learning


def test_words_not_acted_out_are_answered_by_one_passive_model():
    """By default a word the agent failed to act out is answered as EDSM's
    model of the stored traces labels it: every answer the learner holds is
    the store's where the store knows, the current model's elsewhere."""
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make("qlearning+lstar", env, seed=0, attempts=1, epsilon_decay=1e-4)
    source = agent.source
    source._tried = Hopeless()
    agent.learn(20_000)
    reward = "three_three_two"
    learner, model = source.learners[reward], source._guessed_by[reward]
    assert source.guessed > 0 and model is not None
    assert agent.store.inconsistency(model, reward) is None
    answers = learner._cache
    known = {w: agent.store.membership_indices(w, reward) for w in answers}
    assert any(label is None for label in known.values())  # some answers were guesses
    for word, label in answers.items():
        expected = known[word] if known[word] is not None else model.accepts_indices(word)
        assert label == (expected if word else False), word


@pytest.mark.parametrize("growth", [0.0, 3.0])
def test_the_passive_model_is_relearned_only_once_the_store_has_grown(monkeypatch, growth):
    """With ``relearn_growth=g`` each passive model is learned on a store
    holding at least (1 + g) times the prefixes of the one before."""
    active = importlib.import_module("nmrl.agents.sources.active")
    sizes: list[int] = []

    def counted(store, *args, **options):
        sizes.append(store.n_nodes)
        return edsm_retrying(store, *args, **options)

    monkeypatch.setattr(active, "edsm_retrying", counted)
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make(
        "qlearning+lstar", env, seed=0, attempts=1, epsilon_decay=1e-4, relearn_growth=growth
    )
    agent.source._tried = Hopeless()
    agent.learn(20_000)
    assert len(sizes) >= 3
    ratios = [b / a for a, b in itertools.pairwise(sizes)]
    if growth:
        assert min(ratios) >= 1 + growth
    else:  # without it, two models follow each other closer (the check above can fail)
        assert min(ratios) < 4


def test_lstar_with_passive_answers_reaches_the_optimum_on_robot_world():
    """Most membership queries cannot be acted out in Robot World's slippery
    grid; answered negative, they blow the automaton up and the policy's value
    collapses (the benchmark's Robot World L* tables)."""
    env = gym.make("nmrl/RobotWorld-v0", reward_spec="robot_world/reward1")
    options = {"epsilon_start": 0.3, "epsilon_end": 0.05, "epsilon_decay": 1e-7}
    agent = make("rmax+lstar", env, seed=0, gamma=0.999999, known_threshold=5, **options)
    agent.learn(1_000_000)
    assert agent.source.guessed > 100
    assert agent.automata[0].n_states <= 6
    assert Evaluator(env, gamma=0.999999).normalised(agent.greedy_policy()) >= 0.95


def test_edsm_agents_bound_their_positive_traces():
    env = gym.make(BANDIT, reward_spec="bandit/reward3")
    agent = make("rmax+edsm", env, seed=0, epsilon_decay=1e-4, max_positives=40)
    agent.learn(20_000)
    assert agent.store.max_positives == 40
    assert 0 < agent.store.n_positive_traces <= 40
    assert agent.source.learned
    with pytest.raises(OptionError, match="max_positives"):
        make("rmax+edsm", gym.make(BANDIT, reward_spec="bandit/reward3"), max_positives=-1)
