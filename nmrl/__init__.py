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

from nmrl import agents, envs, solve
from nmrl.automata import DFA, Alphabet
from nmrl.errors import NmrlError
from nmrl.spec import Reward, Spec, load_spec, parse_spec

__version__ = "0.1.0"

__all__ = [
    "DFA",
    "Alphabet",
    "NmrlError",
    "Reward",
    "Spec",
    "__version__",
    "agents",
    "envs",
    "load_spec",
    "parse_spec",
    "solve",
]
