"""The shipped specs of the paper's tasks."""

import pytest

import nmrl
from nmrl.errors import SpecFileError
from nmrl.spec import builtin_specs, compile_body, load_spec, parse_body, resolve_spec


def test_all_paper_specs_are_shipped():
    names = builtin_specs()
    for task in ("bandit", "robot_world"):
        for i in range(1, 5):
            assert f"{task}/reward{i}" in names


@pytest.mark.parametrize("name", builtin_specs())
def test_each_spec_quotes_the_paper_and_compiles(name):
    text = resolve_spec(name).read_text()
    assert "Gaon & Brafman 2020, section 5" in text
    assert "Decisions:" in text
    spec = load_spec(name)
    for reward in spec.rewards.values():
        assert reward.dfa.is_minimal() and not reward.dfa.accepts(())


def paid(name, trace):
    return [(t, n) for t, n, _ in load_spec(name).paid(trace.split())]


def test_bandit_reward1():
    assert paid("bandit/reward1", "a1 a1 a1 a1 a3") == [(5, "four_then_three")]
    assert paid("bandit/reward1", "a1 a1 a1 a3") == []
    assert paid("bandit/reward1", "a2 a1 a1 a1 a1 a1 a3 a1 a1 a1 a1 a3") == [
        (7, "four_then_three"),
        (12, "four_then_three"),
    ]
    assert paid("bandit/reward1", "a1 a1 a4 a1 a1 a3") == []


def test_bandit_reward2_is_delayed_three_steps():
    assert paid("bandit/reward2", "a1 a1 a1 a1 a3 a2 a2 a2") == [(8, "four_then_three_delayed")]
    assert paid("bandit/reward2", "a1 a1 a1 a1 a3 a2 a2") == []


def test_bandit_reward3():
    assert paid("bandit/reward3", "a3 a3 a2 a3 a3 a3 a2") == [
        (3, "three_three_two"),
        (7, "three_three_two"),
    ]
    assert paid("bandit/reward3", "a3 a2") == []


def test_bandit_reward4_pays_both_types():
    assert paid("bandit/reward4", "a1 a1 a1 a1 a3 a3 a2") == [
        (5, "four_then_three"),
        (7, "three_three_two"),
    ]


def test_robot_reward1_every_pick_after_two_cleans():
    assert paid("robot_world/reward1", "pick clean up clean noop pick put pick") == [
        (6, "pick_after_cleaning"),
        (8, "pick_after_cleaning"),
    ]
    assert paid("robot_world/reward1", "clean pick") == []


def test_robot_reward1_equals_its_regex_reading():
    spec = load_spec("robot_world/reward1")
    regex = compile_body(
        parse_body("any* clean any* clean any* pick", "regex"), "regex", spec.alphabet
    )
    assert spec.rewards["pick_after_cleaning"].dfa == regex


def test_robot_reward2_first_pick_after_cleaning_delayed():
    assert paid("robot_world/reward2", "pick clean clean up pick noop noop noop pick") == [
        (8, "first_pick_after_cleaning_delayed")
    ]
    assert paid("robot_world/reward2", "clean clean pick up up up pick up up up") == [
        (6, "first_pick_after_cleaning_delayed")
    ]


def test_robot_reward3_two_effective_rights():
    assert paid("robot_world/reward3", "right noop right pick") == [(4, "pick_after_two_rights")]
    assert paid("robot_world/reward3", "right up right pick") == []


def test_robot_reward3_strict_lets_nothing_between_the_rights_and_the_pick():
    spec = "robot_world/reward3_strict"
    assert paid(spec, "right right pick") == [(3, "pick_right_after_two_rights")]
    assert paid(spec, "right noop right pick") == []
    assert paid(spec, "right right noop pick") == []


def test_load_spec_by_path_and_name():
    by_name = nmrl.load_spec("bandit/reward1")
    by_path = nmrl.load_spec(resolve_spec("bandit/reward1"))
    assert by_name.rewards["four_then_three"].dfa == by_path.rewards["four_then_three"].dfa
    assert nmrl.load_spec("specs/bandit/reward1.nmr").alphabet == by_name.alphabet


def test_missing_spec_file():
    with pytest.raises(SpecFileError, match="no such spec"):
        load_spec("no/such/spec")


def test_unreadable_and_non_utf8_files(tmp_path):
    folder = tmp_path / "folder.nmr"
    folder.mkdir()
    with pytest.raises(SpecFileError, match="not a regular file"):
        load_spec(folder)
    bad = tmp_path / "bad.nmr"
    bad.write_bytes(b"alphabet events { a }\nreward r = 1 regex { \xff }\n")
    with pytest.raises(SpecFileError) as info:
        load_spec(bad)
    assert (info.value.line, info.value.column) == (2, 22)
    assert "not UTF-8" in str(info.value)


def test_reward_holds_by_definition_matches_its_dfa():
    spec = load_spec("bandit/reward4")
    trace = "a3 a3 a2 a1 a1 a1 a1 a3".split()
    for reward in spec.rewards.values():
        for t in range(1, len(trace) + 1):
            assert reward.paid(trace[:t]) == reward.holds_by_definition(trace[:t])


def test_the_three_readings_in_the_docs_are_equal():
    spec = nmrl.parse_spec(
        """
        alphabet events { up down left right clean pick put noop }
        reward r1 = 10 ppltl { pick & Y O (clean & Y O clean) }
        reward r2 = 10 regex { any* clean any* clean any* pick }
        reward r3 = 10 ltlf  { F (clean & X F (clean & X F (pick & last))) }
        """
    )
    r1, r2, r3 = (spec.rewards[n].dfa for n in ("r1", "r2", "r3"))
    assert r1 == r2 == r3


def test_coffee_example_from_the_docs():
    spec = nmrl.parse_spec(
        """
        alphabet propositions { coffee_asked coffee_served }
        reward coffee = 5 ppltl { coffee_served & Y (!coffee_served S coffee_asked) }
        """
    )
    reward = spec.rewards["coffee"]
    assert reward.paid([{"coffee_asked"}, set(), {"coffee_served"}])
    assert not reward.paid([{"coffee_asked"}, {"coffee_served"}, {"coffee_served"}])
    assert not reward.paid([{"coffee_served"}])
