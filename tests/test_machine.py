"""Reward machines: minimisation, comparison, products, their DFAs, and the task-file format."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nmrl.automata import END, Alphabet, JointAutomaton, RewardMachine
from nmrl.errors import (
    AlphabetError,
    AutomatonError,
    SpecFileError,
    SpecSemanticError,
    SpecSyntaxError,
)
from nmrl.spec import (
    is_machine_text,
    is_nmr_machine_text,
    load_machine,
    load_spec,
    machine_path,
    machine_text,
    names_machine,
    nmr_machine_text,
    parse_machine,
)
from nmrl.testing import reward_machines

BENCHMARKS = (
    Path(__file__).resolve().parents[1].parent / "shared" / "benchmarks" / "reward-machines"
)
OFFICE = Alphabet.events([*"abcdefgn", "nothing"])


def machines(alphabet: Alphabet | None = None) -> st.SearchStrategy[RewardMachine]:
    """Small machines over two or three events, with up to two reward types and terminals."""
    return reward_machines(alphabet)


def words(alphabet: Alphabet, most: int) -> list[tuple[str, ...]]:
    """Every word of up to ``most`` symbols, shortest first, in alphabet order."""
    symbols = [str(s) for s in alphabet.symbols]
    return [w for n in range(most + 1) for w in itertools.product(symbols, repeat=n)]


def reference(
    machine: RewardMachine, word: tuple[str, ...]
) -> tuple[tuple[frozenset[str], ...], bool]:
    """Read ``word`` with the raw tables: the types fired at each step, and whether it ended."""
    u = machine.initial
    fired: list[frozenset[str]] = []
    for symbol in word:
        if machine.terminal[u]:
            break
        i = machine.alphabet.index(symbol)
        bits = int(machine.fired[u, i])
        fired.append(frozenset(n for j, n in enumerate(machine.names) if bits >> j & 1))
        u = int(machine.delta[u, i])
    return tuple(fired), bool(machine.terminal[u])


def paid(machine: RewardMachine, word: tuple[str, ...]) -> tuple[tuple[float, ...], bool]:
    fired, ended = reference(machine, word)
    value = dict(zip(machine.names, machine.values, strict=True))
    return tuple(sum(value[n] for n in step) for step in fired), ended


@settings(max_examples=200, deadline=None)
@given(machines(), st.randoms(use_true_random=False))
def test_a_minimal_machine_fires_what_the_machine_fires_and_is_canonical(
    machine: RewardMachine, rng: object
) -> None:
    small = machine.minimize()
    assert small.n_states <= machine.n_states
    for word in words(machine.alphabet, 5):
        assert reference(small, word) == reference(machine, word), word
    assert small.minimize() is small
    assert small.is_minimal()
    # The same machine with its states renumbered minimises to the same arrays.
    order = list(range(machine.n_states))
    rng.shuffle(order)  # type: ignore[attr-defined]
    number = np.empty(machine.n_states, dtype=np.int64)
    number[order] = np.arange(machine.n_states)
    renumbered = RewardMachine(
        alphabet=machine.alphabet,
        delta=number[machine.delta[order]],
        fired=machine.fired[order],
        values=machine.values,
        names=machine.names,
        terminal=machine.terminal[order],
        initial=int(number[machine.initial]),
    )
    assert renumbered.minimize() == small
    assert hash(renumbered.minimize()) == hash(small)


@settings(max_examples=300, deadline=None)
@given(st.data())
def test_the_counterexample_is_the_first_shortest_word_on_which_the_machines_differ(
    data: st.DataObject,
) -> None:
    first = data.draw(machines())
    second = data.draw(machines(first.alphabet))
    found = first.counterexample(second)
    # States of machines of 5 states each are told apart by words of at most 9 symbols.
    differing = [w for w in words(first.alphabet, 6) if paid(first, w) != paid(second, w)]
    if found is None:
        assert differing == []
        assert first.equivalent(second)
    else:
        assert paid(first, found) != paid(second, found)
        if len(found) <= 6:
            assert found == differing[0]
        else:
            assert differing == []


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_minimal_machines_are_equal_iff_they_pay_the_same(data: st.DataObject) -> None:
    # Reward types by value, from the values the machine can pay: what a step
    # fires is what it pays.
    def by_value(m: RewardMachine) -> RewardMachine:
        m = m.minimize()
        return RewardMachine.from_rewards(
            m.alphabet, delta=m.delta, rewards=m.paid, terminal=m.terminal, initial=m.initial
        )

    first = by_value(data.draw(machines()))
    second = by_value(data.draw(machines(first.alphabet)))
    assert (first.minimize() == second.minimize()) == first.equivalent(second)


@settings(max_examples=200, deadline=None)
@given(machines())
def test_each_reward_types_dfa_accepts_the_words_whose_last_step_fires_it(
    machine: RewardMachine,
) -> None:
    ends = machine.terminal_dfa()
    dfas = [machine.reward_dfa(name) for name in machine.names]
    for word in words(machine.alphabet, 5):
        fired, ended = reference(machine, word)
        assert ends.accepts(word) == ended
        for name, dfa in zip(machine.names, dfas, strict=True):
            last = len(fired) == len(word) and bool(word) and name in fired[-1]
            assert dfa.accepts(word) == last, (name, word)
    # The joint automaton of those DFAs pays the same, and goes on paying nothing;
    # it ends the episode on the step the machine does.
    joint = machine.to_joint()
    as_machine = RewardMachine.from_joint(joint)
    for word in words(machine.alphabet, 4):
        rewards, ended = paid(machine, word)
        assert as_machine.rewards(word) == (*rewards, *([0.0] * (len(word) - len(rewards))))
        if len(rewards) == len(word):
            q = joint.initial
            for symbol in word:
                q = int(joint.delta[q, joint.alphabet.index(symbol)])
            assert bool(joint.terminal[q]) == (
                ended and bool(word) and not machine.terminal[machine.initial]
            )
    assert (joint.ending is not None) == (END in joint.names)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_a_product_pays_what_its_machines_pay_and_ends_when_both_have(
    data: st.DataObject,
) -> None:
    first = data.draw(machines())
    second = data.draw(machines(first.alphabet))
    second = RewardMachine(
        alphabet=second.alphabet,
        delta=second.delta,
        fired=second.fired,
        values=second.values,
        names=[f"second_{n}" for n in second.names],
        terminal=second.terminal,
        initial=second.initial,
    )
    both = first.product(second)
    for word in words(first.alphabet, 4):
        fired_a, ended_a = reference(first, word)
        fired_b, ended_b = reference(second, word)
        fired, ended = reference(both, word)
        assert ended == (ended_a and ended_b)
        padded_a = [*fired_a, *[frozenset()] * (len(fired) - len(fired_a))]
        padded_b = [*fired_b, *[frozenset()] * (len(fired) - len(fired_b))]
        assert list(fired) == [a | b for a, b in zip(padded_a, padded_b, strict=True)]


def test_a_machine_with_a_reward_type_name_twice_in_a_product_is_an_error() -> None:
    ab = Alphabet.events("ab")
    rm = RewardMachine(alphabet=ab, delta=[[0, 0]], fired=[[1, 0]], values=[1.0], names=["x"])
    with pytest.raises(AutomatonError, match="share names"):
        rm.product(rm)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"delta": [[0, 2]], "fired": [[0, 0]]}, "delta entries"),
        ({"delta": [[0, 0]], "fired": [[0, 2]]}, "bit masks of 1"),
        ({"delta": [[0]], "fired": [[0]]}, "shape"),
        ({"delta": [[0, 0]], "fired": [[0, 0]], "values": [float("nan")]}, "finite"),
        ({"delta": [[0, 0]], "fired": [[0, 0]], "terminal": [3]}, "terminal states"),
        ({"delta": [[0, 0]], "fired": [[0, 0]], "initial": 1}, "initial state"),
    ],
)
def test_a_malformed_machine_is_an_error(kwargs: dict[str, object], message: str) -> None:
    arguments = {"alphabet": Alphabet.events("ab"), "values": [1.0], **kwargs}
    with pytest.raises(AutomatonError, match=message):
        RewardMachine(**arguments)  # type: ignore[arg-type]


def test_a_spec_s_joint_automaton_is_a_machine_that_pays_what_its_dfas_pay() -> None:
    from nmrl.envs.wrappers import joint_of
    from nmrl.spec import load_spec

    spec = load_spec("robot_world/reward4")
    joint = joint_of(spec)
    machine = RewardMachine.from_joint(joint)
    assert machine.names == tuple(spec.rewards)
    rng = np.random.default_rng(0)
    symbols = spec.alphabet.symbols
    for _ in range(200):
        word = tuple(str(symbols[i]) for i in rng.integers(0, len(symbols), size=12))
        expected = [
            sum(r.value for r in spec.rewards.values() if r.dfa.accepts(word[: t + 1]))
            for t in range(len(word))
        ]
        assert list(machine.rewards(word)) == expected
    assert machine.minimize().equivalent(machine)


# -- the task-file format ------------------------------------------------------


@settings(max_examples=200, deadline=None)
@given(machines())
def test_task_text_reads_back_as_the_same_machine(machine: RewardMachine) -> None:
    by_value = RewardMachine.from_rewards(
        machine.alphabet,
        delta=machine.delta,
        rewards=machine.paid,
        terminal=machine.terminal,
        initial=machine.initial,
    )
    for m in (by_value, by_value.minimize()):
        back = parse_machine(machine_text(m), alphabet=m.alphabet)
        assert back.minimize() == by_value.minimize()


@settings(max_examples=100, deadline=None)
@given(st.data())
def test_task_text_over_propositions_and_with_an_empty_event_reads_back(
    data: st.DataObject,
) -> None:
    alphabet = data.draw(
        st.sampled_from(
            [Alphabet.propositions(["p", "q"]), Alphabet.propositions(["p", "q", "r"]), OFFICE]
        )
    )
    nothing = "nothing" if alphabet.kind == "events" else None
    machine = data.draw(machines(alphabet))
    by_value = RewardMachine.from_rewards(
        alphabet,
        delta=machine.delta,
        rewards=machine.paid,
        terminal=machine.terminal,
        initial=machine.initial,
    )
    text = machine_text(by_value, nothing=nothing)
    if nothing is not None:
        assert "nothing" not in text
    back = parse_machine(text, alphabet=alphabet, nothing=nothing)
    assert back.minimize() == by_value.minimize()


def test_office_task_1_pays_for_coffee_brought_to_the_office_and_ends_on_a_plant() -> None:
    rm = load_machine("office/t1", alphabet=OFFICE, nothing="nothing")
    assert rm.rewards(["nothing", "f", "e", "g", "a"]) == (0.0, 0.0, 0.0, 1.0)
    assert rm.rewards(["g", "f", "n", "g"]) == (0.0, 0.0, 0.0)
    assert rm.terminal[rm.run(["g", "f", "n"])]
    assert rm.minimize().n_states == 3


@pytest.mark.skipif(not BENCHMARKS.is_dir(), reason="the benchmark data is not beside the project")
@pytest.mark.parametrize(
    ("folder", "alphabet"),
    [
        ("office", OFFICE),
        ("craft/tasks", Alphabet.events([*"abcdefgh", "nothing"])),
        ("water/tasks", Alphabet.propositions("abcdef")),
    ],
)
def test_every_benchmark_task_reads_and_reads_back(folder: str, alphabet: Alphabet) -> None:
    nothing = "nothing" if alphabet.kind == "events" else None
    paths = sorted((BENCHMARKS / folder).glob("t*.txt"))
    assert len(paths) in (4, 10)
    for path in paths:
        rm = load_machine(path, alphabet=alphabet, nothing=nothing).minimize()
        assert rm.names == ("1",) and rm.terminal.sum() == 1
        back = parse_machine(machine_text(rm, nothing=nothing), alphabet=alphabet, nothing=nothing)
        assert back.minimize() == rm


@pytest.mark.parametrize(
    ("text", "error", "where", "message"),
    [
        ("0\n[1]\n(0,1,'a',ConstantRewardFunction(1)", SpecSyntaxError, (3, 35), "end of text"),
        ("0\n[1]\n(0,1,'a'&,ConstantRewardFunction(1))", SpecSyntaxError, (3, 9), "'&'"),
        ("0\n[1]\n(0,1,'a&',ConstantRewardFunction(1))", SpecSyntaxError, (3, 9), "expected"),
        ("0 [1]\n(0,1,'x',ConstantRewardFunction(1))", SpecSemanticError, (2, 7), "'x'"),
        ("0 [1]\n(0,1,'nothing',ConstantRewardFunction(1))", SpecSemanticError, (2, 7), "unknown"),
        ("0 [1]\n(0,1,'a',RewardControl(1))", SpecSemanticError, (2, 10), "ConstantReward"),
        (
            "0 [1]\n(0,1,'a|b',ConstantRewardFunction(1))\n(0,0,'!b',ConstantRewardFunction(0))",
            SpecSemanticError,
            (3, 2),
            "line 2 both leave state 0 on a",
        ),
    ],
)
def test_a_bad_task_file_is_a_located_error(
    text: str, error: type[Exception], where: tuple[int, int], message: str
) -> None:
    with pytest.raises(error, match=message) as caught:
        parse_machine(text, alphabet=OFFICE, nothing="nothing", filename="t9.txt")
    assert (caught.value.line, caught.value.column) == where  # type: ignore[attr-defined]
    assert str(caught.value).startswith(f"t9.txt:{where[0]}:{where[1]}: error:")


def test_a_missing_task_file_is_a_file_error(tmp_path: Path) -> None:
    with pytest.raises(SpecFileError, match=r"t1\.txt"):
        load_machine(tmp_path / "t1.txt")


def test_edges_that_agree_where_they_overlap_are_one_edge() -> None:
    text = "0 [1]\n(0,1,'a|b',ConstantRewardFunction(1))\n(0,1,'b|c',ConstantRewardFunction(1))"
    rm = parse_machine(text, alphabet=OFFICE, nothing="nothing")
    assert [rm.rewards([s]) for s in "abcd"] == [(1.0,), (1.0,), (1.0,), (0.0,)]


def test_a_joint_automaton_and_its_machine_agree_on_the_bandit() -> None:
    from nmrl.envs.wrappers import joint_of
    from nmrl.spec import load_spec

    joint: JointAutomaton = joint_of(load_spec("bandit/reward4"))
    machine = RewardMachine.from_joint(joint)
    assert machine.n_states == joint.n_states
    assert np.array_equal(machine.paid, joint.paid[joint.delta])


# Machines in nmrl's own syntax (`.nmr` files: nmrl.spec.nmr_machine).

OFFICE_T1_NMR = """\
# Office task 1 written as a machine: coffee, then the office; a plant ends it.
alphabet events { a b c d e f g n nothing }
reward delivered = 1
machine {
    initial start
    terminal done
    start -> start   : !f & !n
    start -> coffee  : f          # the coffee machine
    coffee -> coffee : !g & !n
    coffee -> done   : g / delivered
}
"""


def test_an_nmr_machine_pays_as_the_task_file_it_transcribes() -> None:
    written = parse_machine(OFFICE_T1_NMR)
    assert written.names == ("delivered",) and written.alphabet == OFFICE
    task = load_machine("office/t1", alphabet=OFFICE, nothing="nothing")
    # The same machine but for the reward type's name (the task file names it by value).
    renamed = RewardMachine(
        alphabet=OFFICE,
        delta=written.delta,
        fired=written.fired,
        values=written.values,
        names=["1"],
        terminal=written.terminal,
        initial=written.initial,
    )
    assert renamed.minimize() == task.minimize()


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_nmr_machine_text_reads_back_as_the_same_machine(data: st.DataObject) -> None:
    alphabet = data.draw(
        st.sampled_from(
            [Alphabet.events("ab"), Alphabet.events("abc"), Alphabet.propositions(["p", "q"])]
        )
    )
    machine = data.draw(machines(alphabet))
    text = nmr_machine_text(machine)
    assert is_machine_text(text) and is_nmr_machine_text(text)
    back = parse_machine(text)
    assert back.names == machine.names and back.values == machine.values
    assert back.minimize() == machine.minimize()


def test_an_nmr_machine_is_read_over_labels_in_another_order() -> None:
    reordered = Alphabet.events(["nothing", *"gfedcbna"])
    rm = parse_machine(OFFICE_T1_NMR, alphabet=reordered)
    assert rm.alphabet == reordered
    assert rm.rewards(["nothing", "f", "a", "g", "a"]) == (0.0, 0.0, 0.0, 1.0)
    with pytest.raises(AlphabetError, match="over events"):
        parse_machine(OFFICE_T1_NMR, alphabet=Alphabet.events("ab"))


def test_an_nmr_machine_file_is_a_machine_not_a_spec(tmp_path: Path) -> None:
    path = tmp_path / "coffee.nmr"
    path.write_text(OFFICE_T1_NMR)
    assert names_machine(path) and machine_path(path) == path
    assert load_machine(path) == parse_machine(OFFICE_T1_NMR)
    spec = tmp_path / "spec.nmr"
    spec.write_text("alphabet events { a machine }\nreward r = 1 regex { machine{2} }\n")
    assert not names_machine(spec) and machine_path(spec) is None
    with pytest.raises(SpecSemanticError, match="a reward machine, not a spec") as caught:
        load_spec(path)
    assert (caught.value.line, caught.value.column) == (4, 1)


@pytest.mark.parametrize(
    ("text", "error", "where", "message"),
    [
        ("machine {\n  initial 0\n  0 -> 1 : a &\n}", SpecSyntaxError, (4, 1), "'}'"),
        ("machine {\n  initial 0\n  0 -> 1 : x\n}", SpecSemanticError, (3, 12), "'x' is not"),
        ("machine {\n  0 -> 1 : a\n}", SpecSemanticError, (1, 1), "no initial state"),
        ("machine {\n  initial 0\n  initial 1\n}", SpecSemanticError, (3, 11), "second initial"),
        ("machine {\n  initial 0\n  0 -> 1 : a / paid\n}", SpecSemanticError, (3, 16), "'paid'"),
        (
            "machine {\n  initial 0\n  terminal 1\n  1 -> 0 : a\n}",
            SpecSemanticError,
            (4, 3),
            "state 1 is terminal",
        ),
        (
            "machine {\n  initial 0\n  0 -> 1 : a | b\n  0 -> 0 : !b\n}",
            SpecSemanticError,
            (4, 3),
            "line 5 both leave state 0 on a",  # line 5 of the file
        ),
    ],
)
def test_a_bad_nmr_machine_is_a_located_error(
    text: str, error: type[Exception], where: tuple[int, int], message: str
) -> None:
    head = "alphabet events { a b c }\nreward r = 1\n"
    with pytest.raises(error, match=message) as caught:
        parse_machine(head + text, filename="m.nmr")
    line, column = where
    assert (caught.value.line, caught.value.column) == (line + 2, column)  # type: ignore[attr-defined]


def test_an_environment_takes_an_nmr_machine_as_its_reward_spec(tmp_path: Path) -> None:
    import gymnasium as gym

    import nmrl  # noqa: F401
    from nmrl.envs.wrappers import machine_from

    path = tmp_path / "coffee.nmr"
    path.write_text(OFFICE_T1_NMR)
    for reward_spec in (OFFICE_T1_NMR, str(path)):
        env = gym.make("nmrl/OfficeWorld-v0", reward_spec=reward_spec)
        task = gym.make("nmrl/OfficeWorld-v0", reward_spec="office/t1")
        mine = machine_from(reward_spec, env)
        theirs = machine_from("office/t1", task)
        assert mine is not None and theirs is not None
        assert mine.minimize().delta.tolist() == theirs.minimize().delta.tolist()
        assert mine.minimize().paid.tolist() == theirs.minimize().paid.tolist()
