"""Automata learning: driven L* and Kearns–Vazirani, EDSM and RPNI, trace stores.

Examples
--------
>>> from nmrl.automata import Alphabet, random_dfa
>>> from nmrl.learn import LStar, DFATeacher, learn
>>> target = random_dfa(Alphabet.events("ab"), 8, seed=0)
>>> learn(LStar(target.alphabet), DFATeacher(target)).equivalent(target)
True
"""

from nmrl.learn.abbadingo import (
    AbbadingoProblem,
    abbadingo_alphabet,
    abbadingo_problem,
    abbadingo_sample,
    read_abbadingo,
    write_abbadingo,
)
from nmrl.learn.active import (
    ActiveLearner,
    EquivalenceQuery,
    LearnerStats,
    MembershipQuery,
    Query,
)
from nmrl.learn.edsm import Unseen, edsm, rpni
from nmrl.learn.kv import KV
from nmrl.learn.lsharp import LSharp
from nmrl.learn.lstar import LStar
from nmrl.learn.sample import PrefixTree, Sample
from nmrl.learn.teachers import DFATeacher, learn
from nmrl.learn.trace_store import Paid, TraceStore

__all__ = [
    "KV",
    "AbbadingoProblem",
    "ActiveLearner",
    "DFATeacher",
    "EquivalenceQuery",
    "LSharp",
    "LStar",
    "LearnerStats",
    "MembershipQuery",
    "Paid",
    "PrefixTree",
    "Query",
    "Sample",
    "TraceStore",
    "Unseen",
    "abbadingo_alphabet",
    "abbadingo_problem",
    "abbadingo_sample",
    "edsm",
    "learn",
    "read_abbadingo",
    "rpni",
    "write_abbadingo",
]
