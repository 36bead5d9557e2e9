"""``import nmrl`` and the command line start without the heavy dependencies.

Each check runs in a fresh interpreter: the test process has them all loaded.
"""

import subprocess
import sys

import pytest

HEAVY = ("numpy", "lark", "gymnasium", "numba", "networkx", "matplotlib", "numpy.random")


def _run(code: str) -> str:
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout.strip()


def _loaded(statement: str) -> list[str]:
    code = f"import sys\n{statement}\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    return _run(code).split()


@pytest.mark.parametrize(
    "statement",
    [
        "import nmrl",
        "import nmrl.cli",
        "import nmrl.cli; nmrl.cli._parser()",  # what --help builds
        "import nmrl, nmrl.errors, nmrl._limits; nmrl.__version__",
    ],
)
def test_import_and_parser_load_no_heavy_dependency(statement: str) -> None:
    assert _loaded(statement) == []


def test_compiling_a_spec_loads_numpy_and_lark_only() -> None:
    statement = (
        "import contextlib, io, nmrl.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    assert nmrl.cli.main(['compile', 'bandit/reward1']) == 0"
    )
    assert _loaded(statement) == ["numpy", "lark"]


def test_a_name_of_nmrl_loads_its_module_on_first_use() -> None:
    assert _loaded("import nmrl; nmrl.load_spec") == ["numpy", "lark"]
    assert "numba" not in _loaded("import nmrl; nmrl.DFA")
    assert "numpy.random" in _loaded("from nmrl.automata import random_dfa")


@pytest.mark.parametrize(
    "imports",
    [
        "import nmrl\nimport gymnasium",
        "import gymnasium\nimport nmrl",
        "import nmrl.envs",
        # a look-up that imports nothing leaves the hook in place
        "import nmrl, importlib.util\nassert importlib.util.find_spec('gymnasium')\n"
        "import sys\nassert 'gymnasium' not in sys.modules\nimport gymnasium",
    ],
)
def test_environments_are_registered_in_either_order(imports: str) -> None:
    code = (
        f"{imports}\nimport sys\nimport gymnasium as gym\n"
        "env = gym.make('nmrl/RobotWorld-v0', reward_spec='robot_world/reward1')\n"
        "print(env.spec.id, env.spec.max_episode_steps)\n"
        "import nmrl\nprint(sum(type(f).__module__ == 'nmrl' for f in sys.meta_path))"
    )
    assert _run(code).split("\n") == ["nmrl/RobotWorld-v0 60", "0"]  # the hook is gone


def test_gymnasium_keeps_its_own_loader_behind_the_hook() -> None:
    code = (
        "import nmrl, gymnasium, importlib.resources as r\n"
        "print(gymnasium.__spec__.name, r.files('gymnasium').is_dir())"
    )
    assert _run(code) == "gymnasium True"


def test_unknown_name_is_an_attribute_error() -> None:
    import nmrl

    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        nmrl.nope  # noqa: B018
    assert {"DFA", "load_spec", "envs", "agents"} <= set(dir(nmrl))


def _grammar_copy(tmp_path, monkeypatch, name: str):  # type: ignore[no-untyped-def]
    import nmrl._resources as resources

    copy = tmp_path / f"{name}.lark"
    copy.write_text(resources.grammar_path(name).read_text(encoding="utf-8"), encoding="utf-8")
    monkeypatch.setattr(resources, "grammar_path", lambda _: copy)
    return resources, copy


def _cache_files(copy):  # type: ignore[no-untyped-def]
    return sorted((copy.parent / "__pycache__").glob(f"{copy.stem}.lark-*.cache"))


def test_parser_tables_are_cached_beside_the_grammar(tmp_path, monkeypatch) -> None:
    resources, copy = _grammar_copy(tmp_path, monkeypatch, "dot")
    first = resources.lalr_parser("dot")
    (cached,) = _cache_files(copy)
    again = resources.lalr_parser("dot")  # from the file
    text = 'digraph { 0 -> 1 [label="a"]; }'
    assert again.parse(text) == first.parse(text)
    assert cached.stat().st_size > 0


def test_a_corrupt_or_stale_cache_is_rebuilt(tmp_path, monkeypatch) -> None:
    resources, copy = _grammar_copy(tmp_path, monkeypatch, "dot")
    resources.lalr_parser("dot")
    (cached,) = _cache_files(copy)
    garbage = b"not a pickle\n\x00\x01"
    cached.write_bytes(garbage)
    text = 'digraph { 0 -> 1 [label="a"]; }'
    tree = resources.lalr_parser("dot").parse(text)
    assert tree.data == "start"
    assert cached.read_bytes() != garbage  # written afresh
    digest = cached.read_bytes().split(b"\n", 1)[0]  # lark's hash of grammar and options
    copy.write_text(copy.read_text(encoding="utf-8") + "\n// edited\n", encoding="utf-8")
    assert resources.lalr_parser("dot").parse(text) == tree
    assert cached.read_bytes().split(b"\n", 1)[0] != digest  # the stale tables replaced
