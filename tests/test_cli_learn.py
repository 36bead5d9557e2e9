"""The ``nmrl learn`` and ``nmrl classify`` commands."""

import json

import pytest

from nmrl.automata import DFA, random_dfa
from nmrl.cli import main
from nmrl.learn import abbadingo_problem, abbadingo_sample, edsm, read_abbadingo, write_abbadingo
from nmrl.spec import load_spec


def run(capsys, *argv):
    status = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture
def problem(tmp_path):
    problem = abbadingo_problem(16, 1200, n_test=300, seed=0)
    alphabet = problem.target.alphabet
    (tmp_path / "train.abbadingo").write_text(write_abbadingo(alphabet, problem.train))
    unlabelled = [(w, -1) for w, _ in problem.test]
    (tmp_path / "test.abbadingo").write_text(write_abbadingo(alphabet, unlabelled))
    (tmp_path / "target.json").write_text(json.dumps(problem.target.to_json()))
    return problem


@pytest.mark.parametrize("algorithm", ["lstar", "kv", "lsharp"])
def test_active_learning_from_a_dfa_file(capsys, tmp_path, problem, algorithm):
    status, out, _ = run(
        capsys, "learn", algorithm, "--target", tmp_path / "target.json", "--format", "json"
    )
    assert status == 0
    document = json.loads(out)
    assert DFA.from_json(document["dfa"]) == problem.target.minimize()
    stats = document["stats"]
    assert stats["states"] == stats["target_states"] == problem.target.minimize().n_states
    assert stats["membership_queries"] > 0 and stats["equivalence_queries"] >= 1
    assert stats["symbols"] > 0 and stats["seconds"] >= 0


def test_active_learning_from_a_spec_with_prefix_answers(capsys):
    status, out, _ = run(capsys, "learn", "lstar", "--target", "bandit/reward1")
    assert status == 0
    assert "learned 6 states with lstar" in out and "from store: 0" in out
    status, out, _ = run(capsys, "learn", "lstar", "--target", "bandit/reward1", "--prefix-answers")
    assert status == 0
    assert "from store: 0" not in out
    status, _, err = run(capsys, "learn", "lstar", "--target", "bandit/reward4")
    assert status == 2 and "--reward" in err
    status, out, _ = run(
        capsys, "learn", "kv", "--target", "bandit/reward4", "--reward", "three_three_two"
    )
    reward = load_spec("bandit/reward4").rewards["three_three_two"].dfa
    assert status == 0 and f"learned {reward.n_states} states" in out


@pytest.mark.parametrize("algorithm", ["edsm", "rpni"])
def test_passive_learning_then_classify(capsys, tmp_path, problem, algorithm):
    out_file = tmp_path / "learned.json"
    status, out, _ = run(
        capsys, "learn", algorithm, tmp_path / "train.abbadingo", "--out", out_file
    )
    assert status == 0 and "written to" in out
    learned = DFA.from_json(json.loads(out_file.read_text())["dfa"])
    status, out, _ = run(capsys, "classify", out_file, tmp_path / "test.abbadingo")
    assert status == 0
    labels = [int(x) for x in out.split()]
    assert labels == [int(learned.accepts(w)) for w, _ in problem.test]
    if algorithm == "edsm":
        assert sum(a == b for a, (_, b) in zip(labels, problem.test, strict=True)) >= 297


def test_edsm_bound_and_errors_exit_2(capsys, tmp_path, problem):
    train = tmp_path / "train.abbadingo"
    status, _, err = run(capsys, "learn", "edsm", train, "--max-hypothesis-states", "2")
    assert status == 2 and "max_hypothesis_states=2" in err
    for flags, options in [
        (["--search", "3"], {"search": 3}),
        (["--max-hypothesis-states", "2", "--retries", "9", "--consistent-states", "40"],
         {"max_hypothesis_states": 2, "retries": 9, "consistent_states": 40}),
    ]:  # fmt: skip
        out_file = tmp_path / "learned.json"
        status, out, _ = run(capsys, "learn", "edsm", train, *flags, "--out", out_file)
        assert status == 0 and "learned" in out
        learned = DFA.from_json(json.loads(out_file.read_text())["dfa"])
        assert learned == edsm(abbadingo_sample(*read_abbadingo(train)), **options)
    status, _, err = run(capsys, "learn", "rpni", train, "--search", "3")
    assert status == 2 and "edsm only" in err
    status, _, err = run(capsys, "learn", "edsm", tmp_path / "missing")
    assert status == 2 and "cannot read" in err
    status, _, err = run(capsys, "learn", "edsm", "--target", tmp_path / "target.json")
    assert status == 2 and "sample file" in err
    status, _, err = run(capsys, "learn", "lstar", train)
    assert status == 2 and "--target" in err
    status, _, err = run(capsys, "classify", train, tmp_path / "test.abbadingo")
    assert status == 2 and "not JSON" in err and "train.abbadingo:1" in err
    bad = tmp_path / "bad.abbadingo"
    bad.write_text("1 2\n1 3 0 1\n")
    status, _, err = run(capsys, "learn", "rpni", bad)
    assert status == 2 and "bad.abbadingo:2" in err and "length says 3" in err


def test_classify_refuses_another_alphabet(capsys, tmp_path):
    dfa = random_dfa(load_spec("bandit/reward1").alphabet, 3, seed=0)
    (tmp_path / "d.json").write_text(json.dumps(dfa.to_json()))
    (tmp_path / "w").write_text("1 2\n1 1 0\n")
    status, _, err = run(capsys, "classify", tmp_path / "d.json", tmp_path / "w")
    assert status == 2 and "2 symbols" in err
