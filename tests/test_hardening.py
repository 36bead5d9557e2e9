"""Bad input, case by case: each gets one located message and exit 2 (or a clear NmrlError).

Every case here was once a traceback, an unbounded read, or accepted though
wrong. The CLI runs in-process, so an exception other than NmrlError fails the
test with its traceback.
"""

import json
import os
import shutil
import warnings

import gymnasium as gym
import pytest

import nmrl
from nmrl.cli import main
from nmrl.errors import AlphabetError, NmrlError, NmrlTypeError, SpecWarning

OK_CONFIG = """\
name = "ok"
env = "nmrl/NonMarkovianBandit-v0"
agents = ["qlearning+oracle"]
steps = 1000
eval_every = 500
eval_episodes = 2
runs = 1
[tasks]
t = "bandit/reward1"
"""

GOOD_DFA = {
    "alphabet": ["0", "1"],
    "states": 2,
    "delta": [[0, 1], [1, 1]],
    "initial": 0,
    "accepting": [1],
}


def run(capsys, *argv):
    try:
        status = main([str(a) for a in argv])
    except SystemExit as exit_:  # argparse's own errors
        status = exit_.code
    out, err = capsys.readouterr()
    assert "Traceback" not in err
    return status, out, err


def fails(capsys, *argv):
    """Run the command; it must exit 2. Its standard error."""
    status, _, err = run(capsys, *argv)
    assert status == 2, err
    return err


@pytest.fixture
def files(tmp_path):
    (tmp_path / "ok.toml").write_text(OK_CONFIG)
    (tmp_path / "good.json").write_text(json.dumps(GOOD_DFA))
    (tmp_path / "train.txt").write_text("2 2\n1 1 0\n0 1 1\n")
    return tmp_path


# -- nmrl run ---------------------------------------------------------------


def test_a_spec_over_another_alphabet_is_refused_at_the_task(capsys, files):
    config = files / "c.toml"
    config.write_text(OK_CONFIG.replace('"bandit/reward1"', '"robot_world/reward1"'))
    err = fails(capsys, "run", config, "--out", files / "out")
    assert "c.toml: tasks.t: the spec is over events {up down" in err
    assert "the environment's labels are events {a1 a2 a3 a4}" in err
    assert not (files / "out").exists()  # refused before any run


def test_gym_make_refuses_a_spec_over_another_alphabet():
    with pytest.raises(AlphabetError, match="bandit/reward1 is over events"):
        gym.make("nmrl/RobotWorld-v0", reward_spec="bandit/reward1")
    with pytest.raises(AlphabetError):
        nmrl.envs.ProductObservation(gym.make("nmrl/RobotWorld-v0"), "bandit/reward1")


def test_out_is_a_file(capsys, files):
    (files / "afile").write_text("x")
    err = fails(capsys, "run", files / "ok.toml", "--out", files / "afile")
    assert "afile: the results folder is a file, not a folder" in err


def test_out_in_a_folder_that_cannot_be_written(capsys, files):
    (files / "ro").mkdir()
    os.chmod(files / "ro", 0o500)
    try:
        if os.access(files / "ro", os.W_OK):
            pytest.skip("running as a user who can write anywhere")
        err = fails(capsys, "run", files / "ok.toml", "--out", files / "ro" / "sub")
        assert "cannot make the results folder: Permission denied" in err
    finally:
        os.chmod(files / "ro", 0o700)


def test_out_under_a_file_cannot_be_made(capsys, files):
    (files / "afile").write_text("x")
    err = fails(capsys, "run", files / "ok.toml", "--out", files / "afile" / "sub")
    assert "cannot make the results folder" in err


def test_an_unreachable_dask_scheduler_is_an_error(capsys, files, monkeypatch):
    pytest.importorskip("dask.distributed")
    from nmrl.experiments import runner

    monkeypatch.setattr(runner, "_CONNECT_TIMEOUT", 1)
    for address, says in (
        ("tcp://127.0.0.1:1", "Timed out trying to connect"),
        ("garbage", "missing port number"),
    ):
        argv = ("run", files / "ok.toml", "--out", files / "o", "--backend", "dask")
        err = fails(capsys, *argv, "--scheduler", address)
        assert f"cannot reach the Dask scheduler {address!r}" in err and says in err


@pytest.mark.parametrize(
    ("replace", "key", "says"),
    [
        ("steps = 1000", "steps", "must be at most 1,000,000,000,000, not 9,223,372"),
        ("eval_every = 500", "eval_every", "evaluations per run, more than 100,000"),
        ("runs = 1", "runs", "must be a positive integer, not -1"),
        ("", "options.qlearning.alpha", "must be a number, not 'fast'"),
        ("", "options.qlearning.alpha", "must be in (0, 1], not -1.0"),
    ],
)
def test_config_numbers_are_range_checked(capsys, files, replace, key, says):
    text = {
        "steps": OK_CONFIG.replace("steps = 1000", "steps = 9223372036854775807"),
        "eval_every": OK_CONFIG.replace("steps = 1000", "steps = 1000000000").replace(
            "eval_every = 500", "eval_every = 1"
        ),
        "runs": OK_CONFIG.replace("runs = 1", "runs = -1"),
    }.get(key)
    if text is None:
        value = '"fast"' if "fast" in says else "-1.0"
        text = OK_CONFIG + f"[options.qlearning]\nalpha = {value}\n"
    (files / "c.toml").write_text(text)
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out")
    assert f"c.toml: {key}: " in err and says in err
    assert "numba" not in err.lower()


def test_an_env_that_takes_no_spec_is_named_as_such(capsys, files):
    (files / "c.toml").write_text(OK_CONFIG.replace("nmrl/NonMarkovianBandit-v0", "CartPole-v1"))
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out")
    assert "c.toml: env: CartPole-v1 takes no reward_spec" in err
    assert "env_options" not in err and "alphabet events" not in err  # no spec text


def test_env_options_the_env_does_not_take(capsys, files):
    (files / "c.toml").write_text(OK_CONFIG + "[env_options]\nfoo = 1\n")
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out")
    assert "c.toml: env_options: the environment does not take them" in err and "'foo'" in err


def test_env_options_the_env_refuses_are_named(capsys, files):
    (files / "c.toml").write_text(
        'env = "nmrl/RobotWorld-v0"\nagents = ["rmax"]\nsteps = 100\neval_every = 100\n'
        'env_options = { labelling = "papr" }\n[tasks]\nr = "robot_world/reward1"\n'
    )
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out")
    assert "c.toml: env_options: labelling must be 'effects' or 'paper', not 'papr'" in err


def test_a_config_that_is_not_utf8_is_located(capsys, files):
    (files / "c.toml").write_bytes(OK_CONFIG.encode() + b"# caf\xe9\n")
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out")
    assert "c.toml:10:6: the config is not UTF-8 text (byte 0xe9)" in err


# -- nmrl report ------------------------------------------------------------


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("results")
    (folder / "ok.toml").write_text(OK_CONFIG)
    assert main(["run", str(folder / "ok.toml"), "--out", str(folder / "r"), "--no-report"]) == 0
    return folder / "r"


def test_report_on_a_broken_config_json(capsys, results, tmp_path):
    folder = tmp_path / "r"
    shutil.copytree(results, folder)
    (folder / "config.json").write_text("{oops")
    err = fails(capsys, "report", folder)
    assert "config.json:1:2: not JSON" in err
    (folder / "config.json").write_text("[" * 100_000)
    assert "config.json: not JSON: nested too deep" in fails(capsys, "report", folder)
    (folder / "config.json").write_text("[1, 2]")
    assert "config.json: not a config" in fails(capsys, "report", folder)


def test_report_on_results_that_are_not_text(capsys, results, tmp_path):
    folder = tmp_path / "r"
    shutil.copytree(results, folder)
    (folder / "results.csv").write_bytes(b"task,agent\n\xff\xfe" + bytes(range(256)))
    err = fails(capsys, "report", folder)
    assert "results.csv:2:1: the results file is not UTF-8 text (byte 0xff)" in err


# -- DFA JSON and Abbadingo files ----------------------------------------------


@pytest.mark.parametrize(
    ("document", "says"),
    [
        ({**GOOD_DFA, "delta": [[0, 10**30], [1, 1]]}, "delta[0][1]: expected a state from 0 to 1"),
        ({**GOOD_DFA, "states": 10**30}, "states: expected 1 to 4,194,304 states"),
        ({**GOOD_DFA, "initial": -1}, "initial: expected a state from 0 to 1, got -1"),
        ({**GOOD_DFA, "accepting": [7]}, "accepting[0]: expected a state from 0 to 1"),
    ],
)
def test_dfa_json_numbers_out_of_range(capsys, files, document, says):
    (files / "d.json").write_text(json.dumps(document))
    assert says in fails(capsys, "classify", files / "d.json", files / "train.txt")


def test_dfa_json_nested_too_deep(capsys, files):
    (files / "d.json").write_text("[" * 100_000 + "]" * 100_000)
    for argv in (("classify", files / "d.json", files / "train.txt"),
                 ("learn", "lstar", "--target", files / "d.json")):  # fmt: skip
        assert "d.json: not JSON: nested too deep" in fails(capsys, *argv)


def test_words_files_that_are_not_utf8(capsys, files):
    (files / "w.txt").write_bytes(b"2 2\n1 1 0\n0 1 \xff\n")
    for argv in (("classify", files / "good.json", files / "w.txt"),
                 ("learn", "edsm", files / "w.txt")):  # fmt: skip
        assert "w.txt:3:5: the sample file is not UTF-8 text (byte 0xff)" in fails(capsys, *argv)


def test_an_abbadingo_alphabet_too_large(capsys, files):
    (files / "w.txt").write_text("1 100000000000\n1 1 0\n")
    err = fails(capsys, "learn", "edsm", files / "w.txt")
    assert "w.txt:1: the header must be 'N K' with N >= 0 and 1 <= K <= 65,536" in err


def test_a_conflicting_sample_names_both_lines(capsys, files):
    (files / "w.txt").write_text("3 2\n1 2 0 1\n-1 2 0 1\n0 2 0 1\n")
    err = fails(capsys, "learn", "edsm", files / "w.txt")
    assert "w.txt:4: the word '0 1' is labelled 0 here and 1 at line 2" in err


@pytest.mark.parametrize(
    "argv",
    [
        ("learn", "edsm", "TRAIN", "--search", "-1"),
        ("learn", "edsm", "TRAIN", "--retries", "-1"),
        ("learn", "edsm", "TRAIN", "--max-hypothesis-states", "0"),
        ("compile", "bandit/reward1", "--max-states", "0"),
        ("run", "CONFIG", "--workers", "0"),
        ("run", "CONFIG", "--runs", "x"),
        ("compile", "bandit/reward1", "--max-input-size", "1X"),
    ],
)
def test_bad_numbers_on_the_command_line(capsys, files, argv):
    paths = {"TRAIN": files / "train.txt", "CONFIG": files / "ok.toml"}
    err = fails(capsys, *(paths.get(a, a) for a in argv))
    assert f"argument {argv[-2]}" in err


# -- reading files within bounds --------------------------------------------


def test_non_regular_files_are_refused(capsys, tmp_path):
    os.mkfifo(tmp_path / "fifo")
    for path, kind in (("/dev/zero", "a character device"), (tmp_path / "fifo", "a pipe")):
        for argv in (("compile", path), ("learn", "edsm", path), ("run", path)):
            assert f"is not a regular file ({kind})" in fails(capsys, *argv)


def test_files_past_the_input_limit_are_refused_unless_raised(capsys, tmp_path):
    spec = tmp_path / "big.nmr"
    spec.write_text(
        "alphabet events { a b }\n" + "# padding\n" * 200_000 + "reward r = 1 regex { a }\n"
    )
    err = fails(capsys, "compile", spec, "--max-input-size", "1M")
    assert "big.nmr: error: the spec file is larger than the input limit of 1 MiB" in err
    status, out, _ = run(capsys, "compile", spec, "--max-input-size", "3M")
    assert status == 0 and "reward r = 1" in out
    with nmrl.input_limit(1 << 20), pytest.raises(NmrlError, match="input limit"):
        nmrl.load_spec(spec)


def test_an_empty_spec_name(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.nmr").write_text("alphabet events { a } reward r = 1 regex { a }")
    assert "'': error: the spec's name is empty" in fails(capsys, "compile", "")
    with pytest.raises(NmrlError, match="name is empty"):
        gym.make("nmrl/NonMarkovianBandit-v0", reward_spec="")


# -- spec text ----------------------------------------------------------------


def spec_file(tmp_path, body, value="1"):
    path = tmp_path / "s.nmr"
    path.write_text(f"alphabet events {{ a b }}\nreward r = {value} regex {{ {body} }}\n")
    return path


@pytest.mark.parametrize(
    ("language", "body"), [("regex", "none"), ("regex", "a & b"), ("ltlf", "F (a & b)")]
)
def test_a_reward_that_can_never_be_paid_warns(capsys, tmp_path, language, body):
    path = tmp_path / "s.nmr"
    path.write_text(f"alphabet events {{ a b }}\nreward r = 1 {language} {{ {body} }}\n")
    status, _, err = run(capsys, "compile", path)
    assert status == 0
    column = len(f"reward r = 1 {language} {{ ") + 1
    assert f"s.nmr:2:{column}: warning: reward 'r' can never be paid" in err
    with pytest.warns(SpecWarning, match="never be paid"):
        nmrl.load_spec(path)


def test_a_payable_reward_does_not_warn(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        nmrl.load_spec(spec_file(tmp_path, "a b"))


def test_reward_values_that_round_to_zero_and_negative_zero(capsys, tmp_path):
    err = fails(capsys, "compile", spec_file(tmp_path, "a", "1e-999"))
    assert "s.nmr:2:12: error: the reward value 1e-999 is too small: it rounds to 0" in err
    assert "1e999 is not a finite number" in fails(
        capsys, "compile", spec_file(tmp_path, "a", "1e999")
    )
    status, out, _ = run(capsys, "compile", spec_file(tmp_path, "a", "-0"))
    assert status == 0 and "reward r = 0 (regex)" in out
    assert nmrl.load_spec(spec_file(tmp_path, "a", "0.000")).rewards["r"].value == 0


def test_an_error_on_a_long_line_shows_a_window_of_it(capsys, tmp_path):
    err = fails(capsys, "compile", spec_file(tmp_path, "a " * 5000 + "c " + "a " * 5000))
    assert "atom 'c' is not declared" in err or "nests operators" in err
    assert len(err.splitlines()[1]) < 90  # the excerpt


def test_a_caret_under_the_column_in_a_long_line(capsys, tmp_path):
    body = "[a | b] " * 30 + "c"  # the bad atom far to the right
    err = fails(capsys, "compile", spec_file(tmp_path, body))
    excerpt, caret = err.splitlines()[1:3]
    assert len(excerpt) < 90 and excerpt.startswith("  ...")
    assert excerpt[caret.index("^")] == "c"


def test_a_set_in_a_trace_over_events(capsys):
    err = fails(capsys, "check", "bandit/reward1", "--trace", "a1 {a1}")
    assert "trace symbol 2 (column 4): '{a1}' is a set of propositions" in err


# -- the Python API -------------------------------------------------------------


@pytest.mark.parametrize("text", [123, None, b"alphabet events { a } reward r = 1 regex { a }"])
def test_spec_texts_of_the_wrong_type(text):
    with pytest.raises(NmrlTypeError, match="a spec text is a str"):
        nmrl.parse_spec(text)


def test_reward_spec_of_the_wrong_type():
    with pytest.raises(NmrlTypeError, match="reward_spec is a spec's text"):
        gym.make("nmrl/NonMarkovianBandit-v0", reward_spec=123)


def test_dfa_operators_with_other_types_are_type_errors():
    dfa = nmrl.load_spec("bandit/reward1").rewards["four_then_three"].dfa
    for operation in (lambda: dfa & 3, lambda: dfa | "x", lambda: 3 ^ dfa, lambda: dfa - None):
        with pytest.raises(TypeError, match="unsupported operand"):
            operation()


@pytest.mark.parametrize(
    ("option", "value", "says"),
    [
        ("known_threshold", "99999999999999999999", "must be below 2**62 in magnitude"),
        ("replan_interval", "-99999999999999999999", "must be below 2**62 in magnitude"),
        ("epsilon_decay", "inf", "must be a finite number, not inf"),
    ],
)
def test_agent_options_out_of_the_compiled_loops_range(capsys, files, option, value, says):
    text = OK_CONFIG.replace('"qlearning+oracle"', '"rmax+oracle"')
    (files / "c.toml").write_text(text + f"[options.rmax]\n{option} = {value}\n")
    err = fails(capsys, "run", files / "c.toml", "--check")
    assert f"c.toml: options.rmax.{option}: agent 'rmax+oracle': {says}" in err


def test_a_body_too_deep_to_compile_stops_the_parse():
    from nmrl.errors import SpecSemanticError
    from nmrl.spec.parser import parse_spec_tree

    text = (
        "alphabet events { a b }\nreward r = 1 regex { " + "(a | " * 2000 + "b" + ")" * 2000 + " }"
    )
    with pytest.raises(SpecSemanticError, match="nests operators more than 1000 deep"):
        parse_spec_tree(text)  # the parser, before any compilation
    parens = "alphabet events { a b }\nreward r = 1 regex { " + "(" * 2000 + "b" + ")" * 2000 + " }"
    assert nmrl.parse_spec(parens).rewards["r"].dfa.accepts("b")  # parentheses add no depth


def test_long_sequences_of_steps_compile_as_one_word():
    # 900 steps nest 900 deep: past what recursion allowed (about 330), now a
    # direct chain automaton.
    spec = nmrl.parse_spec(
        "alphabet events { a b }\nreward r = 1 regex { any* " + "a b " * 450 + "}"
    )
    dfa = spec.rewards["r"].dfa
    assert dfa.accepts("b" + "ab" * 450) and not dfa.accepts("ab" * 449 + "aa")
    assert dfa.n_states == 901  # the KMP automaton of (ab)^450: one state per prefix


def test_a_spec_compiles_each_distinct_body_once():
    text = "alphabet events { a b }\n" + "".join(
        f"reward r{i} = 1 regex {{ any* a b }}\n" for i in range(3)
    )
    rewards = nmrl.parse_spec(text).rewards
    assert rewards["r0"].dfa is rewards["r1"].dfa is rewards["r2"].dfa


@pytest.mark.parametrize("document", ["[1, 2]", '{"held": 3}', '{"held": {"tasks": []}}'])
def test_a_results_folder_whose_config_json_nmrl_did_not_write(capsys, files, document):
    (files / "out").mkdir()
    (files / "out" / "config.json").write_text(document)
    for extra in ((), ("--check",)):
        err = fails(capsys, "run", files / "ok.toml", "--out", files / "out", *extra)
        assert "config.json: not a config that 'nmrl run' wrote" in err


def test_check_refuses_a_folder_of_another_protocol(capsys, files):
    assert main(["run", str(files / "ok.toml"), "--out", str(files / "out"), "--no-report"]) == 0
    (files / "c.toml").write_text(OK_CONFIG.replace("steps = 1000", "steps = 2000"))
    err = fails(capsys, "run", files / "c.toml", "--out", files / "out", "--check")
    assert "holds runs whose 'steps' was 1000" in err
    status, out, _ = run(capsys, "run", files / "ok.toml", "--out", files / "out", "--check")
    assert status == 0 and "valid; 1 tasks x 1 agents x 1 runs = 1 runs" in out


def test_an_abbadingo_problem_past_the_state_limit(capsys, tmp_path):
    err = fails(capsys, "abbadingo", "1000000000", "--out", tmp_path / "p")
    assert "more than the state limit of 4,194,304" in err
    assert not (tmp_path / "p").exists()
