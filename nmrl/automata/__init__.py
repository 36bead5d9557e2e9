"""Alphabets and DFAs: the automata core of nmrl.

Examples
--------
>>> from nmrl.automata import Alphabet, DFA
>>> ab = Alphabet.events(["a", "b"])
>>> ends_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])
>>> has_b = DFA(alphabet=ab, delta=[[0, 1], [1, 1]], accepting=[1])
>>> both = ends_a & has_b
>>> both.accepts(("b", "a")), both.accepts(("a",))
(True, False)
>>> (~(ends_a | has_b)).equivalent(~ends_a & ~has_b)
True
"""

from typing import TYPE_CHECKING, Any

from nmrl._limits import DEFAULT_MAX_STATES, max_states, state_limit
from nmrl.automata._engine import load_kernels
from nmrl.automata.alphabet import MAX_PROPOSITIONS, Alphabet, Symbol
from nmrl.automata.dfa import DFA, Word
from nmrl.automata.io import (
    dfa_from_dot,
    dfa_from_json,
    dfa_to_dot,
    dfa_to_json,
    dfa_to_networkx,
)
from nmrl.automata.joint import END, JointAutomaton
from nmrl.automata.machine import MAX_REWARD_TYPES, RewardMachine, task_union
from nmrl.automata.operations import (
    complement,
    concatenate,
    counterexample,
    difference,
    equivalent,
    intersection,
    is_empty,
    minimize,
    plus,
    power,
    reverse,
    star,
    symmetric_difference,
    union,
    without_empty_word,
)

if TYPE_CHECKING:
    from nmrl.automata.random import Seed, random_dfa


def __getattr__(name: str) -> Any:
    # Random DFAs bring numpy.random (about 20 ms), which compiling a spec
    # does not need: imported on first use.
    if name in ("Seed", "random_dfa"):
        from nmrl.automata import random

        value = globals()[name] = getattr(random, name)
        return value
    raise AttributeError(f"module 'nmrl.automata' has no attribute {name!r}")


__all__ = [
    "DEFAULT_MAX_STATES",
    "DFA",
    "END",
    "MAX_PROPOSITIONS",
    "MAX_REWARD_TYPES",
    "Alphabet",
    "JointAutomaton",
    "RewardMachine",
    "Seed",
    "Symbol",
    "Word",
    "complement",
    "concatenate",
    "counterexample",
    "dfa_from_dot",
    "dfa_from_json",
    "dfa_to_dot",
    "dfa_to_json",
    "dfa_to_networkx",
    "difference",
    "equivalent",
    "intersection",
    "is_empty",
    "load_kernels",
    "max_states",
    "minimize",
    "plus",
    "power",
    "random_dfa",
    "reverse",
    "star",
    "state_limit",
    "symmetric_difference",
    "task_union",
    "union",
    "without_empty_word",
]
