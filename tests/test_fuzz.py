"""Fuzzing the command line with mutated inputs: every outcome is success or exit 2.

Valid spec files, configs, DFA JSON and Abbadingo files are mutated byte-wise
(bytes inserted, deleted, replaced, runs duplicated) and structurally (tokens
of the format spliced in, JSON values replaced, TOML values retyped). Every
run must end with status 0 or 2 and no traceback, and within a hang guard:
a run that does not finish in 30 s fails the test (a bound on a hang, not a
speed target).
"""

import json
import signal
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nmrl.cli import main

ROOT = Path(__file__).resolve().parent.parent

SPECS = [p.read_bytes() for p in sorted((ROOT / "specs").rglob("*.nmr"))]
SPEC_TOKENS = [
    b"alphabet", b"events", b"propositions", b"reward", b"regex", b"ltlf", b"ppltl",
    b"{", b"}", b"(", b")", b"[", b"]", b"=", b"|", b"&", b"!", b"~", b"*", b"+", b"?",
    b"{3}", b"{2,}", b"{1,4}", b"{99999}", b"X", b"WX", b"F", b"G", b"U", b"R", b"Y", b"O",
    b"S", b"H", b"any", b"eps", b"none", b"true", b"false", b"last", b"first", b"1e999",
    b"-0", b"a1", b"clean", b"#", b"\n", b"\xff", b"\x00", b"\t",
]  # fmt: skip

CONFIG = b"""\
name = "fuzz"
env = "nmrl/NonMarkovianBandit-v0"
agents = ["qlearning+oracle", "rmax+edsm"]
steps = 1000
eval_every = 500
eval_episodes = 2
runs = 2
gamma = 0.99
[tasks]
t = "bandit/reward3"
[options]
epsilon_decay = 1e-5
[options.rmax]
known_threshold = 5
"""
TOML_VALUES = [
    b"-1", b"0", b"1e999", b"nan", b"inf", b'"x"', b"[]", b"{}", b"true", b"9223372036854775807",
    b"99999999999999999999", b'"CartPole-v1"', b'"robot_world/reward1"', b'"/dev/zero"', b"''",
]  # fmt: skip

DFA = {
    "alphabet": ["0", "1"],
    "states": 3,
    "initial": 0,
    "accepting": [2],
    "delta": [[1, 0], [1, 2], [1, 0]],
}
JSON_VALUES = [None, True, -1, 0, 2, 3, 10**30, 1.5, "x", [], {}, [[0, 0]], ["0"], {"kind": 1}]

ABBADINGO = b"6 2\n1 2 0 1\n0 1 1\n1 3 1 0 1\n0 0\n-1 2 1 1\n0 2 1 0\n"
ABBADINGO_TOKENS = [b"-1", b"0", b"1", b"2", b"100000000000", b"\n", b" ", b"x", b"-", b"\xff"]


@contextmanager
def hang_guard(seconds: int = 30) -> Iterator[None]:
    def stop(signum, frame):
        raise AssertionError(f"the command did not finish within {seconds} s")

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def byte_mutations(seed: bytes, tokens: list[bytes]) -> st.SearchStrategy[bytes]:
    """``seed`` with a few insertions, deletions, replacements or duplicated runs."""

    @st.composite
    def mutate(draw: st.DrawFn) -> bytes:
        data = bytearray(seed)
        for _ in range(draw(st.integers(1, 4))):
            at = draw(st.integers(0, len(data)))
            kind = draw(st.sampled_from(["insert", "delete", "replace", "token", "repeat"]))
            if kind == "insert":
                data[at:at] = draw(st.binary(min_size=1, max_size=4))
            elif kind == "delete":
                del data[at : at + draw(st.integers(1, 8))]
            elif kind == "replace" and at < len(data):
                data[at] = draw(st.integers(0, 255))
            elif kind == "token":
                data[at:at] = b" " + draw(st.sampled_from(tokens)) + b" "
            elif kind == "repeat":
                end = min(len(data), at + draw(st.integers(1, 20)))
                data[at:at] = data[at:end] * draw(st.integers(1, 50))
        return bytes(data)

    return mutate()


def run(capsys, *argv) -> None:
    with hang_guard():
        try:
            status = main([str(a) for a in argv])
        except SystemExit as exit_:  # argparse's own errors
            status = exit_.code
    err = capsys.readouterr().err
    assert status in (0, 2), err
    assert "Traceback" not in err


FUZZ = settings(
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


@FUZZ
@given(data=st.data())
def test_mutated_spec_files(data, tmp_path, capsys):
    seed = data.draw(st.sampled_from(SPECS))
    text = data.draw(byte_mutations(seed, SPEC_TOKENS))
    (tmp_path / "s.nmr").write_bytes(text)
    run(capsys, "compile", tmp_path / "s.nmr", "--max-states", "20000", "--format", "table")


@FUZZ
@given(data=st.data())
def test_mutated_configs(data, tmp_path, capsys):
    text = CONFIG
    if data.draw(st.booleans()):
        lines = text.split(b"\n")
        at = data.draw(st.sampled_from([i for i, line in enumerate(lines) if b" = " in line]))
        key = lines[at].split(b" = ")[0]
        lines[at] = key + b" = " + data.draw(st.sampled_from(TOML_VALUES))
        text = b"\n".join(lines)
    else:
        text = data.draw(byte_mutations(text, [*TOML_VALUES, b"[", b"]", b"=", b'"', b"\n"]))
    (tmp_path / "c.toml").write_bytes(text)
    run(capsys, "run", tmp_path / "c.toml", "--check", "--out", tmp_path / "out")


def json_mutations() -> st.SearchStrategy[bytes]:
    @st.composite
    def mutate(draw: st.DrawFn) -> bytes:
        if draw(st.booleans()):
            document: dict = json.loads(json.dumps(DFA))
            key = draw(st.sampled_from(sorted(DFA)))
            if draw(st.booleans()):
                document[key] = draw(st.sampled_from(JSON_VALUES))
            elif key == "delta":
                document["delta"][draw(st.integers(0, 2))][draw(st.integers(0, 1))] = draw(
                    st.sampled_from(JSON_VALUES)
                )
            else:
                del document[key]
            return json.dumps(document).encode()
        return draw(byte_mutations(json.dumps(DFA).encode(), [b"[", b"]", b"{", b"}", b",", b'"']))

    return mutate()


@FUZZ
@given(text=json_mutations())
def test_mutated_dfa_json(text, tmp_path, capsys):
    (tmp_path / "d.json").write_bytes(text)
    (tmp_path / "w.txt").write_bytes(ABBADINGO)
    run(capsys, "classify", tmp_path / "d.json", tmp_path / "w.txt")


@FUZZ
@given(data=st.data())
def test_mutated_abbadingo_files(data, tmp_path, capsys):
    text = data.draw(byte_mutations(ABBADINGO, ABBADINGO_TOKENS))
    (tmp_path / "w.txt").write_bytes(text)
    (tmp_path / "d.json").write_text(json.dumps(DFA))
    command = data.draw(st.sampled_from(["edsm", "rpni", "classify"]))
    if command == "classify":
        run(capsys, "classify", tmp_path / "d.json", tmp_path / "w.txt")
    else:
        run(capsys, "learn", command, tmp_path / "w.txt", "--max-hypothesis-states", "50")
