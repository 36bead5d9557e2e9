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
    ["import nmrl\nimport gymnasium", "import gymnasium\nimport nmrl", "import nmrl.envs"],
)
def test_environments_are_registered_in_either_order(imports: str) -> None:
    code = (
        f"{imports}\nimport gymnasium as gym\n"
        "env = gym.make('nmrl/RobotWorld-v0', reward_spec='robot_world/reward1')\n"
        "print(env.spec.id, env.spec.max_episode_steps)"
    )
    assert _run(code) == "nmrl/RobotWorld-v0 60"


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
