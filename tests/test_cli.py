import json
import subprocess
import sys

import pytest

from nmrl.automata import DFA, Alphabet
from nmrl.cli import main, parse_trace
from nmrl.errors import FormatError


def run(capsys, *argv):
    status = main(list(argv))
    out, err = capsys.readouterr()
    return status, out, err


def test_compile_summary(capsys):
    status, out, _ = run(capsys, "compile", "bandit/reward1")
    assert status == 0
    assert "four_then_three = 1 (regex): 6 states, 1 accepting" in out


def test_compile_json_matches_the_documented_format(capsys):
    status, out, _ = run(capsys, "compile", "bandit/reward1", "--format", "json")
    data = json.loads(out)
    assert data["alphabet"] == ["a1", "a2", "a3", "a4"]
    (reward,) = data["rewards"]
    assert (reward["name"], reward["value"], reward["language"]) == (
        "four_then_three",
        1.0,
        "regex",
    )
    assert reward["dfa"]["states"] == 6 and reward["dfa"]["initial"] == 0
    assert reward["dfa"]["accepting"] == [5]
    assert reward["dfa"]["delta"][0] == [1, 0, 0, 0]
    dfa = DFA.from_json({"alphabet": data["alphabet"], **reward["dfa"]})
    assert dfa.accepts(("a1",) * 4 + ("a3",))


def test_compile_dot_reads_back(capsys):
    status, out, _ = run(capsys, "compile", "bandit/reward3", "--format", "dot")
    assert status == 0 and out.startswith('digraph "three_three_two"')
    dfa = DFA.from_dot(out, alphabet=Alphabet.events(["a1", "a2", "a3", "a4"]))
    assert dfa.n_states == 4


def test_compile_hoa_reads_back_and_is_a_learning_target(capsys, tmp_path):
    from nmrl.spec import load_spec, parse_hoa

    status, out, _ = run(capsys, "compile", "bandit/reward4", "--format", "hoa")
    spec = load_spec("bandit/reward4")
    texts = [t + "--END--\n" for t in out.split("--END--\n") if t.strip()]
    assert status == 0 and len(texts) == len(spec.rewards) == 2
    for text, reward in zip(texts, spec.rewards.values(), strict=True):
        assert f'name: "{reward.name}"' in text
        assert parse_hoa(text) == reward.dfa
    (tmp_path / "r.hoa").write_text(texts[0])
    status, out, _ = run(capsys, "learn", "kv", "--target", str(tmp_path / "r.hoa"))
    assert status == 0 and out.startswith(
        f"learned {spec.rewards['four_then_three'].dfa.n_states} states"
    )
    (tmp_path / "bad.hoa").write_text('HOA: v1\nAP: 1 "p"\n--BODY--\nState: 0\n[1] 0\n--END--\n')
    status, _, err = run(capsys, "learn", "kv", "--target", str(tmp_path / "bad.hoa"))
    assert status == 2 and "bad.hoa:5:2: error: proposition 1 is not declared" in err


def test_spot_syntax_from_the_command_line(capsys, tmp_path):
    path = tmp_path / "s.nmr"
    path.write_text("alphabet propositions { p q }\nreward r = 1 ltlf { GFp -> X[!] q }\n")
    status, out, _ = run(capsys, "check", str(path), "--syntax", "spot", "--trace", "p {p,q}")
    assert status == 0 and "r (+1)" in out.splitlines()[2] and "-" in out.splitlines()[1]
    status, _, err = run(capsys, "compile", str(path))
    assert status == 2 and "s.nmr:2:29: error: unexpected '['" in err
    status, out, _ = run(capsys, "compile", str(path), "--syntax", "spot", "--format", "table")
    assert status == 0 and "6 states" in out


def test_decompile_a_learned_dfa(capsys, tmp_path):
    out_file = tmp_path / "learned.json"
    status, _, _ = run(capsys, "learn", "lstar", "--target", "bandit/reward3", "--out",
                       str(out_file))  # fmt: skip
    assert status == 0
    status, out, _ = run(capsys, "decompile", str(out_file))
    assert status == 0 and out == "any* a3{2} a2\n"
    status, out, _ = run(capsys, "decompile", str(out_file), "--ppltl")
    assert status == 0 and out == "a2 & Y (a3 & Y a3)\n"
    status, out, _ = run(capsys, "compile", "robot_world/reward1", "--format", "regex")
    assert status == 0 and out == "pick_after_cleaning: any* clean any* clean any* pick\n"
    from nmrl.automata import random_dfa

    big = tmp_path / "big.json"
    big.write_text(json.dumps(random_dfa(Alphabet.events("abc"), 40, seed=3).to_json()))
    status, _, err = run(capsys, "decompile", str(big))
    assert status == 2 and "too large to write as a regular expression" in err
    status, _, err = run(capsys, "decompile", str(tmp_path / "missing.json"))
    assert status == 2 and "cannot read" in err


def test_compile_folder_with_tables(capsys):
    status, out, _ = run(capsys, "compile", "specs", "--format", "table")
    assert status == 0
    from pathlib import Path

    assert out.count("alphabet events") == len(list(Path("specs").rglob("*.nmr"))) == 10
    assert "->" in out and "*" in out


def test_compile_reward_machines_and_specs_as_machines(capsys, tmp_path):
    from nmrl.spec import load_machine, load_spec, parse_machine

    status, out, _ = run(capsys, "compile", "office/t1")
    assert status == 0
    assert out.startswith("office/t1: reward machine over propositions {f g n} (8 symbols)")
    assert "(3 minimal, 1 terminal); reward types: 1 = 1" in out
    # nmrl's machine syntax and the task-file format, each read back as the same machine.
    task = load_machine("office/t1").minimize()
    for form in ("nmr", "task"):
        status, out, _ = run(capsys, "compile", "office/t1", "--format", form)
        assert status == 0
        back = parse_machine(out, alphabet=task.alphabet).minimize()
        assert back.delta.tolist() == task.delta.tolist()
        assert back.paid.tolist() == task.paid.tolist()
    path = tmp_path / "t1.nmr"
    path.write_text(run(capsys, "compile", "office/t1", "--format", "nmr")[1])
    status, out, _ = run(capsys, "compile", str(path))
    assert status == 0 and "reward machine" in out
    # A spec's rewards as one machine: it pays what the spec pays.
    status, out, _ = run(capsys, "compile", "bandit/reward4", "--format", "nmr")
    assert status == 0
    machine, spec = parse_machine(out), load_spec("bandit/reward4")
    word = "a1 a1 a1 a1 a3 a3 a3 a2 a1 a1 a1 a1 a3".split()
    paid = [0.0] * len(word)
    for step, _, value in spec.paid(word):
        paid[step - 1] += value
    assert list(machine.rewards(word)) == paid
    # What a machine cannot be written as is a located error, exit 2.
    status, _, err = run(capsys, "compile", "office/t1", "--format", "dot")
    assert status == 2 and "office/t1: --format dot is for specs' DFAs" in err
    status, _, err = run(capsys, "compile", "office/t1", "--reward", "x")
    assert status == 2 and "this is a reward machine" in err


def test_compile_one_reward(capsys):
    status, out, _ = run(
        capsys, "compile", "bandit/reward4", "--reward", "three_three_two", "--format", "json"
    )
    assert [r["name"] for r in json.loads(out)["rewards"]] == ["three_three_two"]
    status, _, err = run(capsys, "compile", "bandit/reward4", "--reward", "nope")
    assert status == 2 and "no reward 'nope'" in err


def test_check_shows_the_paid_steps(capsys):
    status, out, _ = run(capsys, "check", "bandit/reward1", "--trace", "a1 a1 a1 a1 a3 a2")
    assert status == 0
    lines = out.splitlines()
    assert lines[5].split() == ["5", "a3", "four_then_three", "(+1)"]
    assert lines[6].split() == ["6", "a2", "-"]
    status, out, _ = run(
        capsys, "check", "bandit/reward1", "--trace", "a1 a1 a1 a1 a3", "--format", "json"
    )
    assert json.loads(out)[4] == {"step": 5, "symbol": "a3", "paid": ["four_then_three"]}


def test_check_bad_symbol_exits_2(capsys):
    status, _, err = run(capsys, "check", "bandit/reward1", "--trace", "a1 a7")
    assert status == 2
    assert "trace symbol 2 (column 4)" in err and "'a7'" in err


def test_spec_errors_exit_2_with_location(capsys, tmp_path):
    bad = tmp_path / "bad.nmr"
    bad.write_text("alphabet events { a b }\nreward r = 1 regex { a c }\n")
    status, out, err = run(capsys, "compile", str(bad))
    assert status == 2 and out == ""
    lines = err.splitlines()
    assert lines[0] == f"{bad}:2:24: error: atom 'c' is not declared in the alphabet {{a b}}"
    assert lines[1] == "  reward r = 1 regex { a c }"
    assert lines[2] == "  " + " " * 23 + "^"


@pytest.mark.parametrize(
    ("language", "body"),
    [
        ("ltlf", "X " * 3000 + "a"),
        ("regex", "a " * 3000),
        ("ppltl", "O (a & " * 1500 + "b" + ")" * 1500),
    ],
)
def test_too_deeply_nested_body_exits_2_with_location(capsys, tmp_path, language, body):
    deep = tmp_path / "deep.nmr"
    deep.write_text(f"alphabet propositions {{ a b }}\nreward r = 1 {language} {{ {body} }}\n")
    status, out, err = run(capsys, "compile", str(deep))
    assert status == 2 and out == "" and "Traceback" not in err
    first = err.splitlines()[0]
    assert first.startswith(f"{deep}:2:") and "too deep to compile" in first


def test_missing_file_exits_2(capsys):
    status, _, err = run(capsys, "compile", "nowhere.nmr")
    assert status == 2 and "nowhere.nmr" in err and "Traceback" not in err


def test_specs_lists_shipped_specs(capsys):
    status, out, _ = run(capsys, "specs")
    assert "robot_world/reward4" in out.split()


def test_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["compile"])
    assert info.value.code == 2


def test_the_installed_command_never_prints_a_traceback(tmp_path):
    bad = tmp_path / "bad.nmr"
    bad.write_text("alphabet events { a }\nreward r = 1 regex { a ) }\n")
    proc = subprocess.run(
        [sys.executable, "-m", "nmrl.cli", "compile", str(bad)], capture_output=True, text=True
    )
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and ":2:24: error: unexpected ')'" in proc.stderr


def test_parse_trace_for_propositions():
    ab = Alphabet.propositions(["p", "q"])
    assert parse_trace("{p,q} {} q {q p}", ab) == [3, 0, 2, 3]
    with pytest.raises(FormatError, match="symbol 2"):
        parse_trace("p {r}", ab)
    with pytest.raises(FormatError, match="brace"):
        parse_trace("p {q", ab)


def test_agents_lists_the_registry_and_one_agents_options(capsys):
    from nmrl.agents import AGENTS

    status, out, _ = run(capsys, "agents")
    assert status == 0 and [line.split()[0] for line in out.splitlines()] == list(AGENTS)
    status, out, _ = run(capsys, "agents", "rmax+edsm")
    assert status == 0
    assert "known_threshold = 10  (int)" in out and "probe = 'tests'" in out
    assert "alpha" not in out  # Q-learning's, not R-max's
    status, _, err = run(capsys, "agents", "rmax+edms")
    assert status == 2 and "did you mean 'rmax+edsm'" in err


def test_check_runs_a_trace_through_a_reward_machine(capsys):
    status, out, _ = run(capsys, "check", "office/t1", "--trace", "{} {f} {} {g} {}")
    assert status == 0
    assert "   4  {g}     1 (+1) (the machine's episode ends)" in out
    assert out.endswith("total 1 over 5 step(s)\n")
    status, out, _ = run(capsys, "check", "office/t1", "--trace", "{f} {n} {g}", "--format", "json")
    rows = json.loads(out)
    assert rows[1]["ends"] and all(row["paid"] == [] for row in rows)  # a plant: no pay after
    status, _, err = run(capsys, "check", "office/t1", "--trace", "{x}")
    assert status == 2 and "x" in err
