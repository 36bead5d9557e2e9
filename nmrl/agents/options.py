"""Typed options for the parts of an agent, checked when they are made.

Each part of an agent (the exploration and discount every agent has, its RL
algorithm, its automaton source) declares its options as a frozen dataclass
derived from :class:`Options`. Values are checked against the field's type
when the dataclass is made; :func:`split` hands flat keyword options to the
parts and names the nearest valid option for one that no part has.

Examples
--------
>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Step(Options):
...     size: float = 0.1
>>> Step(size=1).size
1.0
>>> Step(size="fast")
Traceback (most recent call last):
...
nmrl.errors.OptionError: size: must be a number, not 'fast'
>>> split({"sise": 2}, [Step])
Traceback (most recent call last):
...
nmrl.errors.OptionError: sise: unknown option (did you mean 'size'?); the options are size
"""

from __future__ import annotations

import difflib
import math
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Any, Literal

from nmrl.errors import OptionError

__all__ = ["ExplorationOptions", "Options", "names", "split"]


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


#: Integer options stay below this in magnitude, so that the compiled loops hold them.
_INT_BOUND = 2**62


def _check(name: str, value: Any, kind: Any) -> Any:
    """``value`` as a value of type ``kind`` (ints are numbers), or an OptionError."""
    origin = typing.get_origin(kind)
    if origin in (typing.Union, types.UnionType):
        arms = typing.get_args(kind)
        if type(None) in arms and (value is None or (value == "none" and str not in arms)):
            return None  # "none": TOML has no null
        errors = []
        for arm in arms:
            if arm is type(None):
                continue
            try:
                return _check(name, value, arm)
            except OptionError as err:
                errors.append(err.message.removeprefix("must be ").split(", not ")[0])
        raise OptionError(
            f'must be {" or ".join([*errors, "None"])} ("none" in a config), not {value!r}',
            option=name,
        )
    if origin is Literal:
        choices = typing.get_args(kind)
        if value not in choices:
            listed = ", ".join(repr(c) for c in choices)
            raise OptionError(f"must be one of {listed}, not {value!r}", option=name)
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise OptionError(f"must be true or false, not {value!r}", option=name)
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise OptionError(f"must be an integer, not {value!r}", option=name)
        if not -_INT_BOUND < value < _INT_BOUND:
            raise OptionError(f"must be below 2**62 in magnitude, not {value!r}", option=name)
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, int | float) or math.isnan(value):
            raise OptionError(f"must be a number, not {value!r}", option=name)
        if not math.isfinite(value):
            raise OptionError(f"must be a finite number, not {value!r}", option=name)
        return float(value)
    if kind is str:
        if not isinstance(value, str):
            raise OptionError(f"must be a string, not {value!r}", option=name)
        return value
    return value  # an object option (a trace store, an alphabet): the part checks it


@dataclass(frozen=True)
class Options:
    """Base of the options dataclasses: each field's value is checked against its type.

    Subclasses add range checks in :meth:`validate`, raising
    :class:`~nmrl.errors.OptionError` through :meth:`require`.
    """

    def __post_init__(self) -> None:
        hints = _hints(type(self))
        for field in fields(self):
            value = _check(field.name, getattr(self, field.name), hints[field.name])
            object.__setattr__(self, field.name, value)
        self.validate()

    def validate(self) -> None:
        """Range checks across fields; none by default."""

    def require(self, condition: bool, option: str, message: str) -> None:
        """Raise an OptionError on ``option`` saying ``message`` unless ``condition``."""
        if not condition:
            raise OptionError(f"{message}, not {getattr(self, option)!r}", option=option)


@dataclass(frozen=True)
class ExplorationOptions(Options):
    """What every tabular agent has: its discount and its ε-greedy schedule.

    Attributes
    ----------
    gamma : float, optional
        The discount; by default the environment's (see
        :func:`nmrl.envs.discount_of`).
    epsilon_start, epsilon_end, epsilon_decay : float
        ε falls by ``epsilon_decay`` per step from ``epsilon_start`` to
        ``epsilon_end`` (0.9 to 0.1 at 1e-6, as in the paper).
    compiled : bool, optional
        Force the compiled fast path (True) or the Python path (False); by
        default compiled wherever the environment allows it.
    counterfactual : bool
        Learn from each step as if taken in every state of the agent's
        automata, paid what they predict there (counterfactual experience;
        needs automata and a reward spec that gives the reward values).
    shaping : bool
        Add potential-based shaping from the agent's automata: a step from
        view state ``u`` to ``u'`` is paid ``γΦ(u') - Φ(u)`` more, where
        ``-Φ`` is the automata's own value iteration
        (:meth:`~nmrl.automata.JointAutomaton.state_values`), the published
        reward-machine rule; it keeps the optimal policies (needs automata
        and the reward values, as ``counterfactual``).
    random_ties : bool
        Break ties between the best actions at random (by default the first
        wins), as the reward-machine benchmarks' agents do.
    record_episodes : bool
        Keep each finished episode's reward and length
        (:attr:`~nmrl.agents.Agent.episode_rewards`, ``episode_lengths``),
        for learning curves over the training episodes.
    """

    gamma: float | None = None
    epsilon_start: float = 0.9
    epsilon_end: float = 0.1
    epsilon_decay: float = 1e-6
    compiled: bool | None = None
    counterfactual: bool = False
    shaping: bool = False
    random_ties: bool = False
    record_episodes: bool = False

    def validate(self) -> None:
        gamma = self.gamma
        self.require(gamma is None or 0.0 <= gamma <= 1.0, "gamma", "must be in [0, 1]")
        for name in ("epsilon_start", "epsilon_end"):
            self.require(0.0 <= getattr(self, name) <= 1.0, name, "must be in [0, 1]")
        self.require(self.epsilon_decay >= 0.0, "epsilon_decay", "must be >= 0")


def names(classes: Sequence[type[Options]]) -> tuple[str, ...]:
    """Every option of ``classes``, in declaration order."""
    return tuple(dict.fromkeys(f.name for cls in classes for f in fields(cls)))


def split(values: Mapping[str, Any], classes: Sequence[type[Options]]) -> list[dict[str, Any]]:
    """Hand flat options to the parts that declare them (every part that does).

    Raises
    ------
    OptionError
        For an option no part declares, naming the nearest one that exists.
    """
    known = names(classes)
    for name in values:
        if name not in known:
            close = difflib.get_close_matches(name, known, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            listed = ", ".join(sorted(known))
            raise OptionError(f"unknown option{hint}; the options are {listed}", option=name)
    return [{f.name: values[f.name] for f in fields(cls) if f.name in values} for cls in classes]
