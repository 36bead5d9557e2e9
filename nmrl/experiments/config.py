"""Experiment configs: a TOML file that names the tasks, the agents and the protocol.

A config describes one sweep over (task x agent x run). Every key is checked
when the file is read, and a bad one is reported with the file and the key's
dotted path (:class:`~nmrl.errors.ConfigError`), before anything runs.

The keys::

    name = "bandit"                        # default: the file's stem
    description = "..."
    env = "nmrl/NonMarkovianBandit-v0"     # a gymnasium id
    env_options = {}                       # passed to gymnasium.make
    agents = ["rmax+oracle", "rmax+lstar"] # names of nmrl.agents.make
    runs = 11                              # seeds per (task, agent)
    root_seed = 2020                       # every run's seeds derive from it
    steps = 4_000_000                      # environment steps per run
    eval_every = 100_000                   # steps between evaluations
    eval_episodes = 20                     # episodes of the greedy policy per evaluation
    training_window = 100                  # default 0: also the reward per step of the
                                           # last 100 training episodes, normalised
    gamma = 0.99                           # default: the environment's

    [tasks]                                # name = spec (a path beside the
    reward1 = "bandit/reward1"             # config, or a shipped spec name), or
                                           # a reward machine ("office/t3", a .txt),
    m1 = { spec = "craft/t10", env_options = { map = 1 } }  # or a table: its own
                                           # env_options over the config's
    all = ["office/t1", "office/t2"]       # or a list: a multi-task world, one
                                           # spec per task, episodes in turn

    [options]                              # agent options: for every agent, then
    epsilon_decay = 1e-6                   # by RL algorithm, by automaton source
    [options.qlearning]                    # (vanilla, oracle, lstar, kv, lsharp, edsm) and by
    initial_value = 20.0                   # agent, each overriding the one before
    [options."rmax+edsm"]
    probe_every = 4

    [quick]                                # what --quick changes: any key above
    runs = 3                               # (tables are merged key by key)
    steps = 200_000

Examples
--------
>>> config = load_config("experiments/bandit", quick=True)
>>> config.name, len(config.tasks), config.runs
('bandit', 5, 5)
>>> config.options_for("qlearning+edsm")["initial_value"]
20.0
"""

from __future__ import annotations

import difflib
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from nmrl._files import InputError, read_input
from nmrl._resources import data_dir
from nmrl.agents.algorithms import ALGORITHMS
from nmrl.agents.registry import AGENTS, kind_of
from nmrl.agents.sources import SOURCES
from nmrl.errors import ConfigError, NmrlError, OptionError
from nmrl.spec import (
    Spec,
    check_machine_syntax,
    load_spec,
    machine_path,
    names_machine,
    resolve_spec,
)

__all__ = ["ExperimentConfig", "Task", "find_config", "load_config", "parse_config"]

_TASK_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]*")
_TASK_KEYS = ("spec", "env_options")
_KEYS = (
    "name",
    "description",
    "env",
    "env_options",
    "agents",
    "runs",
    "root_seed",
    "steps",
    "eval_every",
    "eval_episodes",
    "training_window",
    "gamma",
    "tasks",
    "options",
    "quick",
)
_REQUIRED = ("env", "agents", "tasks", "steps", "eval_every")
# The keys whose values decide what one run computes (a resumed sweep must agree on them).
PROTOCOL_KEYS = (
    "env",
    "env_options",
    "root_seed",
    "steps",
    "eval_every",
    "eval_episodes",
    "training_window",
    "gamma",
)


@dataclass(frozen=True)
class Task:
    """One reward task: a name, the spec it came from, the spec's text, and the
    environment options it sets over the config's. A multi-task world's task
    has a spec and a text per task (tuples)."""

    name: str
    spec: str | tuple[str, ...]
    text: str | tuple[str, ...]
    env_options: dict[str, Any] = field(default_factory=dict)


def _plain(value: str | tuple[str, ...]) -> str | list[str]:
    """A spec or its text as JSON data: one string, or a list of them."""
    return value if isinstance(value, str) else list(value)


@dataclass(frozen=True)
class ExperimentConfig:
    """A resolved experiment config (see the module's docstring for the keys).

    Attributes
    ----------
    seeds : list of (int, int)
        Per run: the agent's seed (which also seeds the environment) and the
        evaluation episodes' seed, from ``numpy.random.SeedSequence(root_seed)``.
        Run ``i`` has the same seeds for every task and agent.
    """

    name: str
    env: str
    agents: tuple[str, ...]
    tasks: tuple[Task, ...]
    steps: int
    eval_every: int
    runs: int = 11
    root_seed: int = 0
    eval_episodes: int = 20
    training_window: int = 0
    gamma: float | None = None
    description: str = ""
    env_options: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    quick: bool = False
    source: str | None = None

    @property
    def seeds(self) -> list[tuple[int, int]]:
        """Per run index, (agent seed, evaluation seed)."""
        children = np.random.SeedSequence(self.root_seed).spawn(self.runs)
        return [tuple(int(x) for x in child.generate_state(2)) for child in children]  # type: ignore[misc]

    def env_for(self, task: Task) -> dict[str, Any]:
        """The options ``gymnasium.make`` gets for ``task``: the config's, then the task's."""
        return {**self.env_options, **task.env_options}

    def options_for(self, agent: str) -> dict[str, Any]:
        """The options ``agent`` gets: common, then its RL algorithm's, kind's and own."""
        merged = {k: v for k, v in self.options.items() if not isinstance(v, dict)}
        for table in _tables(agent):
            merged.update(self.options.get(table, {}))
        return merged

    def to_json(self) -> dict[str, Any]:
        """The resolved config as plain JSON data (saved beside the results)."""
        return {
            "name": self.name,
            "description": self.description,
            "env": self.env,
            "env_options": self.env_options,
            "agents": list(self.agents),
            "tasks": {
                t.name: {"spec": _plain(t.spec), "text": _plain(t.text)}
                | ({"env_options": t.env_options} if t.env_options else {})
                for t in self.tasks
            },
            "runs": self.runs,
            "root_seed": self.root_seed,
            "steps": self.steps,
            "eval_every": self.eval_every,
            "eval_episodes": self.eval_episodes,
            "training_window": self.training_window,
            "gamma": self.gamma,
            "options": self.options,
            "quick": self.quick,
            "source": self.source,
            "seeds": [list(s) for s in self.seeds],
        }


def _tables(agent: str) -> tuple[str, ...]:
    """The option tables that apply to ``agent``, each overriding the one before."""
    kind = kind_of(agent)
    named = [
        kind.base + "".join(f"+{m}" for m in kind.modifiers[:i])
        for i in range(len(kind.modifiers) + 1)
    ]
    return (kind.algorithm.name, kind.source.name, *named)


def find_config(name: str) -> Path:
    """The config file ``name``: a path, or a shipped config such as ``experiments/bandit``.

    Raises
    ------
    ConfigError
        If neither exists.

    Examples
    --------
    >>> find_config("experiments/bandit").name
    'bandit.toml'
    """
    if name == "":
        raise ConfigError("the config's name is empty", filename="''")
    path = Path(name)
    if path.exists():
        return path  # read_input refuses what is not a regular file
    shipped = data_dir("specs") / path.as_posix().removeprefix("specs/")
    for candidate in (shipped, shipped.with_suffix(".toml")):
        if candidate.is_file():
            return candidate
    raise ConfigError("no such config file (nor a shipped config of that name)", filename=name)


def load_config(name: str | Path, *, quick: bool = False) -> ExperimentConfig:
    """Read and check an experiment config file (a path or a shipped name).

    Parameters
    ----------
    name : str or Path
        The file, or a shipped config such as ``"experiments/robot_world"``.
    quick : bool
        Apply the file's ``[quick]`` table.

    Raises
    ------
    ConfigError
        If the file cannot be read, is not TOML, or a key is missing or wrong;
        the message names the file and the key.
    """
    path = find_config(str(name))
    try:
        text = read_input(path, what="config")
    except InputError as err:
        raise ConfigError(err.message, filename=err.where) from None
    return parse_config(text, filename=str(path), quick=quick)


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


#: The most steps a run may take: a day and more at the compiled loops' speed.
MAX_STEPS = 10**12
#: The most evaluations (checkpoints) a run may make.
MAX_EVALUATIONS = 100_000
#: The range of each integer key of a config.
_RANGES = {
    "steps": (1, MAX_STEPS),
    "eval_every": (1, MAX_STEPS),
    "runs": (1, 100_000),
    "eval_episodes": (0, 10_000_000),
    "training_window": (0, 10_000_000),
    "root_seed": (0, 2**63 - 1),
}


class _Checker:
    def __init__(self, filename: str) -> None:
        self.filename = filename

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(message, filename=self.filename, key=key)

    def unknown(self, key: str, known: tuple[str, ...], where: str = "") -> ConfigError:
        close = difflib.get_close_matches(key, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        return self.fail(where + key, f"unknown key{hint}; the keys are {', '.join(sorted(known))}")

    def integer(self, data: Mapping[str, Any], key: str, *, minimum: int, maximum: int) -> int:
        value = data[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            what = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
            raise self.fail(key, f"must be {what}, not {value!r}")
        if value > maximum:
            raise self.fail(key, f"must be at most {maximum:,}, not {value:,}")
        return value

    def string(self, data: Mapping[str, Any], key: str) -> str:
        value = data[key]
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"must be a non-empty string, not {value!r}")
        return value

    def table(self, data: Mapping[str, Any], key: str) -> dict[str, Any]:
        value = data[key]
        if not isinstance(value, dict):
            raise self.fail(key, f"must be a table, not {value!r}")
        return value


def _tasks(check: _Checker, table: dict[str, Any], base: Path | None) -> tuple[Task, ...]:
    if not table:
        raise check.fail("tasks", "must name at least one task")
    tasks = []
    for name, value in table.items():
        key = f"tasks.{name}"
        if not _TASK_NAME.fullmatch(name):
            raise check.fail(key, "a task name is letters, digits and . _ - (it names folders)")
        spec, env_options = value, {}
        if isinstance(value, dict):
            for inner in value:
                if inner not in _TASK_KEYS:
                    raise check.unknown(inner, _TASK_KEYS, where=f"{key}.")
            if "spec" not in value:
                raise check.fail(key, "a task's table needs its spec")
            spec, env_options = value["spec"], value.get("env_options", {})
            if not isinstance(env_options, dict):
                raise check.fail(f"{key}.env_options", f"must be a table, not {env_options!r}")
        if isinstance(spec, list) and spec:  # a multi-task world: one spec per task
            texts = tuple(_spec_text(check, f"{key}[{i}]", one, base) for i, one in enumerate(spec))
            tasks.append(Task(name=name, spec=tuple(spec), text=texts, env_options=env_options))
        else:
            text = _spec_text(check, key, spec, base)
            tasks.append(Task(name=name, spec=spec, text=text, env_options=env_options))
    return tuple(tasks)


def _spec_text(check: _Checker, key: str, spec: Any, base: Path | None) -> str:
    """The text of a task's spec or reward machine, checked (a bad one is located in its file)."""
    if not isinstance(spec, str) or not spec:
        raise check.fail(
            key, f"must be a spec file or a shipped spec name, or a list of them, not {spec!r}"
        )
    path = base / spec if base is not None else None
    where = str(path) if path is not None and path.is_file() else spec
    if names_machine(where):
        # A reward machine's file: read over the environment's labels when
        # the environment is made (checked with it, below).
        try:
            found = machine_path(where) or resolve_spec(where, suffix=".txt")
            text = read_input(found, what="reward machine file")
            check_machine_syntax(text, filename=where)  # located in its file
        except (InputError, NmrlError) as err:
            raise check.fail(key, f"cannot load the reward machine:\n{err}") from None
        return text
    try:
        loaded: Spec = load_spec(where)
    except NmrlError as err:
        raise check.fail(key, f"cannot load the spec:\n{err}") from None
    return loaded.source


def _options(check: _Checker, options: dict[str, Any]) -> None:
    tables = (*ALGORITHMS, *SOURCES, *AGENTS)
    for key, value in options.items():
        if isinstance(value, dict):
            if key not in tables:
                raise check.fail(
                    f"options.{key}",
                    "a table of options must be named after an RL algorithm "
                    f"({', '.join(ALGORITHMS)}), an automaton source ({', '.join(SOURCES)}) "
                    "or an agent",
                )
            for inner, v in value.items():
                if isinstance(v, dict):
                    raise check.fail(f"options.{key}.{inner}", "options do not nest further")


def parse_config(text: str, *, filename: str = "<string>", quick: bool = False) -> ExperimentConfig:
    """Check a config's TOML text and resolve it (see :func:`load_config`).

    Relative spec paths are taken beside ``filename``.

    Examples
    --------
    >>> text = '''
    ... env = "nmrl/NonMarkovianBandit-v0"
    ... agents = ["rmax+oracle"]
    ... steps = 1000
    ... eval_every = 500
    ... [tasks]
    ... three = "bandit/reward3"
    ... '''
    >>> parse_config(text).tasks[0].name
    'three'
    >>> parse_config(text.replace("steps = 1000", "stepz = 1000"))
    Traceback (most recent call last):
    ...
    nmrl.errors.ConfigError: <string>: stepz: unknown key (did you mean 'steps'?); ...
    """
    check = _Checker(filename)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise check.fail("", f"not valid TOML: {err}") from None
    for key in data:
        if key not in _KEYS:
            raise check.unknown(key, _KEYS)
    overrides = data.pop("quick", {})
    if not isinstance(overrides, dict):
        raise check.fail("quick", f"must be a table, not {overrides!r}")
    for key in overrides:
        if key not in _KEYS or key in ("quick", "name"):
            raise check.unknown(
                key, tuple(k for k in _KEYS if k not in ("quick", "name")), "quick."
            )
    if quick:
        if not overrides:
            raise check.fail("quick", "--quick needs a [quick] table in the config")
        data = _merge(data, overrides)
    for key in _REQUIRED:
        if key not in data:
            raise check.fail(key, "missing (required)")
    env = check.string(data, "env")
    try:
        import gymnasium as gym

        gym.spec(env)
    except Exception:
        raise check.fail("env", f"no gymnasium environment {env!r} is registered") from None
    agents = data["agents"]
    if not isinstance(agents, list) or not agents:
        raise check.fail("agents", "must be a non-empty list of agent names")
    for i, agent in enumerate(agents):
        try:
            kind_of(agent)
        except OptionError as err:
            raise check.fail(f"agents[{i}]", err.message) from None
    if len(set(agents)) != len(agents):
        raise check.fail("agents", "names an agent twice")
    resolved: dict[str, Any] = {}
    for key, (minimum, maximum) in _RANGES.items():
        if key in data:
            resolved[key] = check.integer(data, key, minimum=minimum, maximum=maximum)
    if resolved["eval_every"] > resolved["steps"]:
        raise check.fail("eval_every", f"is more than steps ({resolved['steps']})")
    if resolved["steps"] // resolved["eval_every"] > MAX_EVALUATIONS:
        raise check.fail(
            "eval_every",
            f"gives {resolved['steps'] // resolved['eval_every']:,} evaluations per run, "
            f"more than {MAX_EVALUATIONS:,}: make it at least "
            f"{-(-resolved['steps'] // MAX_EVALUATIONS):,}",
        )
    if "gamma" in data:
        gamma = data["gamma"]
        if isinstance(gamma, bool) or not isinstance(gamma, int | float) or not 0 < gamma <= 1:
            raise check.fail("gamma", f"must be a number in (0, 1], not {gamma!r}")
        resolved["gamma"] = float(gamma)
    for key in ("env_options", "options"):
        if key in data:
            resolved[key] = check.table(data, key)
    _options(check, resolved.get("options", {}))
    base = Path(filename).parent if filename != "<string>" else None
    tasks = _tasks(check, check.table(data, "tasks"), base)
    name = check.string(data, "name") if "name" in data else (
        Path(filename).stem if filename != "<string>" else "experiment")  # fmt: skip
    description = data.get("description", "")
    if not isinstance(description, str):
        raise check.fail("description", "must be a string")
    config = ExperimentConfig(
        name=name,
        description=description,
        env=env,
        agents=tuple(agents),
        tasks=tasks,
        quick=quick,
        source=filename,
        **resolved,
    )
    _try_agents(check, config)
    return config


def _try_agents(check: _Checker, config: ExperimentConfig) -> None:
    """Build each agent once on the first task, so that a bad option fails now."""
    import gymnasium as gym

    from nmrl.agents import make

    if config.env_options:  # the options alone first, so that their error names them
        try:
            gym.make(config.env, **config.env_options)
        except NmrlError as err:
            raise check.fail("env_options", str(err)) from None
        except TypeError:
            pass  # named below, with the reason
    envs = []
    for task in config.tasks:
        try:
            envs.append(gym.make(config.env, reward_spec=task.text, **config.env_for(task)))
        except NmrlError as err:
            where = f"tasks.{task.name}" + (".env_options" if task.env_options else "")
            raise check.fail(where, str(err)) from None
        except TypeError as err:
            message = str(err).split(" was raised from the environment creator")[0]
            if "reward_spec" in message:
                raise check.fail(
                    "env",
                    f"{config.env} takes no reward_spec: a config's environment is one of "
                    "nmrl's, or registered with an entry point that takes reward_spec "
                    "(docs/environments.md, 'Your own environment')",
                ) from None
            where = f"tasks.{task.name}.env_options" if task.env_options else "env_options"
            raise check.fail(where, f"the environment does not take them: {message}") from None
    env = envs[0]
    for agent in config.agents:
        options = config.options_for(agent)
        try:
            make(agent, env, seed=0, **_with_gamma(options, config.gamma))
        except OptionError as err:
            raise check.fail(
                _option_key(config, agent, err.option), f"agent {agent!r}: {err.message}"
            ) from None
        except NmrlError as err:
            raise check.fail("options", f"agent {agent!r}: {err}") from None


def _with_gamma(options: Mapping[str, Any], gamma: float | None) -> dict[str, Any]:
    """An agent's options with the config's discount, if it sets one."""
    return {**options, "gamma": gamma} if gamma is not None else dict(options)


def _option_key(config: ExperimentConfig, agent: str, option: str) -> str:
    """The dotted key that gave ``agent`` the option ``option`` (the last table wins)."""
    for table in reversed(_tables(agent)):
        if option in config.options.get(table, {}):
            return f"options.{table}.{option}" if "+" not in table else (
                f'options."{table}".{option}')  # fmt: skip
    return f"options.{option}"
