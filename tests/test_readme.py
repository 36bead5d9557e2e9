"""The README runs as written: its Python snippets, its commands, and the values they show.

A Python line ``expression  # 0.612`` claims the expression's value: the
comment's first word (a literal) must equal it, to the digits shown. A
command line ``$ nmrl ...`` runs in a scratch folder, and every output line
shown under it (``...`` aside) must be in its output.
"""

import ast
import re
import shlex
from pathlib import Path

import pytest

from nmrl.cli import main

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"^```(\w*)\n(.*?)^```", README, flags=re.M | re.S)
PYTHON = [body for lang, body in BLOCKS if lang == "python"]

#: Commands shown but not run here: the paper's whole protocol (an hour), a
#: Dask cluster at a placeholder address. The quick reproduction and its
#: report run in the slow test below.
NOT_RUN = ("robot_world.toml", "--scheduler tcp://host", "bandit.toml --quick", "report results")


def _claim(line: str) -> object:
    """The literal a comment claims as the line's value, or None."""
    if "#" not in line:
        return None
    comment = line.split("#", 1)[1].strip()
    word = re.match(r"(\[[^\]]*\]|\S+?)(?=[:\s,]|$)", comment)
    if word is None:
        return None
    try:
        return ast.literal_eval(word.group(1))
    except (ValueError, SyntaxError):
        return None


def _same(value: object, claimed: object) -> bool:
    if isinstance(claimed, float) and not isinstance(value, bool):
        digits = len(repr(claimed).split(".")[1]) if "." in repr(claimed) else 0
        return round(float(value), digits) == claimed  # type: ignore[arg-type]
    return value == claimed


@pytest.mark.parametrize("block", PYTHON, ids=[f"python-{i}" for i in range(len(PYTHON))])
def test_python_snippet(block, monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace: dict[str, object] = {}
    lines = block.splitlines()
    checked = 0
    for statement in ast.parse(block).body:
        code = compile(ast.Module([statement], []), "<README>", "exec")
        if isinstance(statement, ast.Expr):
            source = lines[statement.end_lineno - 1]
            claimed = _claim(source)
            value = eval(compile(ast.Expression(statement.value), "<README>", "eval"), namespace)
            if claimed is not None:
                assert _same(value, claimed), f"{source.strip()!r} gives {value!r}"
                checked += 1
        else:
            exec(code, namespace)
    assert checked or "def test_" in block, "the snippet claims no value"


def _commands() -> list[tuple[str, list[str]]]:
    found = []
    for lang, body in BLOCKS:
        if lang:
            continue
        current: tuple[str, list[str]] | None = None
        for line in body.splitlines():
            if line.startswith("$ "):
                current = (line[2:].split("  #")[0].strip(), [])
                found.append(current)
            elif current is not None and line.strip() and line.strip() != "...":
                current[1].append(line)
    return found


COMMANDS = [c for c in _commands() if not any(skip in c[0] for skip in NOT_RUN)]


def test_the_readme_shows_commands():
    assert len(COMMANDS) >= 8


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    folder = tmp_path_factory.mktemp("readme")
    (folder / "specs").symlink_to(ROOT / "specs")
    return folder


@pytest.mark.parametrize(("command", "shown"), COMMANDS, ids=[c for c, _ in COMMANDS])
def test_command(command, shown, scratch, capsys, monkeypatch):
    monkeypatch.chdir(scratch)
    argv = shlex.split(command.split(">")[0])
    assert argv[0] == "nmrl"
    # A command may read what the README's earlier ones wrote (the Abbadingo
    # problem, the learned DFA); under pytest-xdist those may have run in
    # another worker's folder, so run them here first.
    inputs = [
        a for i, a in enumerate(argv[2:], 2)
        if "." in a and not a.startswith("-") and argv[i - 1] != "--out"
    ]  # fmt: skip
    if any(not (scratch / a).exists() for a in inputs):
        for earlier, _ in COMMANDS[: COMMANDS.index((command, shown))]:
            assert main(shlex.split(earlier.split(">")[0])[1:]) == 0, earlier
    capsys.readouterr()
    assert main(argv[1:]) == 0
    out = capsys.readouterr().out
    for line in shown:
        assert line.rstrip() in out, line


@pytest.mark.slow
def test_the_main_command_and_its_report(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "specs").symlink_to(ROOT / "specs")
    main_command = re.search(r"(nmrl run specs/experiments/bandit\.toml --quick[^\n`]*)", README)
    assert main_command is not None
    argv = shlex.split(main_command.group(1))[1:]
    assert main(argv) == 0
    assert (tmp_path / "results/bandit/report/report.md").exists()
    assert main(["report", "results/bandit"]) == 0
    assert "steps to 95" in capsys.readouterr().out.lower()
