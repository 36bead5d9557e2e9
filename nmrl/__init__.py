"""nmrl: reinforcement learning with non-Markovian rewards.

Reward conditions are written as regular expressions, LTLf or pure-past LTL
formulas in spec files and compiled to minimal DFAs.

Examples
--------
>>> import nmrl
>>> spec = nmrl.load_spec("bandit/reward1")
>>> spec.rewards["four_then_three"].dfa.accepts(("a1", "a1", "a1", "a1", "a3"))
True
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import TYPE_CHECKING

from nmrl import envs  # registers the environments with gymnasium
from nmrl._files import input_limit, max_input_bytes
from nmrl.automata import DFA, Alphabet
from nmrl.errors import NmrlError
from nmrl.spec import Reward, Spec, load_spec, parse_spec

if TYPE_CHECKING:
    from nmrl import agents, solve

__version__ = "0.1.0"

# Imported on first use: the agents bring numba, which the spec tools do not need.
_LAZY = ("agents", "solve")


def __getattr__(name: str) -> ModuleType:
    if name in _LAZY:
        module = importlib.import_module(f"nmrl.{name}")
        globals()[name] = module
        return module
    raise AttributeError(f"module 'nmrl' has no attribute {name!r}")


__all__ = [
    "DFA",
    "Alphabet",
    "NmrlError",
    "Reward",
    "Spec",
    "__version__",
    "agents",
    "envs",
    "input_limit",
    "load_spec",
    "max_input_bytes",
    "parse_spec",
    "solve",
]
