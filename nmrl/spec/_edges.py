"""What the two reward-machine formats share: placing an edge's symbols, writing a guard.

The benchmarks' task files (:mod:`nmrl.spec.machine_file`) and nmrl's own
machine syntax (:mod:`nmrl.spec.nmr_machine`) both describe a machine edge
by edge, each edge a propositional formula over the symbols it reads.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from nmrl.automata.alphabet import Alphabet

BoolArray = npt.NDArray[np.bool_]


def place_edge(
    delta: npt.NDArray[np.int64],
    outputs: npt.NDArray[np.generic],
    owner: npt.NDArray[np.int64],
    u: int,
    v: int,
    mask: BoolArray,
    output: float | int,
    index: int,
) -> tuple[int, int] | None:
    """Write edge ``index`` (state ``u`` to ``v`` on the symbols of ``mask``,
    with ``output``) into the tables, unless an earlier edge of ``u`` matches
    one of its symbols and disagrees: then (that edge's index, the symbol),
    and nothing is written. Edges that agree where they overlap are one."""
    taken = mask & (owner[u] >= 0)
    clash = taken & ((delta[u] != v) | (outputs[u] != output))
    if clash.any():
        symbol = int(np.flatnonzero(clash)[0])
        return int(owner[u, symbol]), symbol
    delta[u, mask] = v
    outputs[u, mask] = output
    owner[u, mask & ~taken] = index
    return None


def _events_formula(alphabet: Alphabet, mask: BoolArray, nothing: str | None, spaced: bool) -> str:
    names = alphabet.names
    inside = [names[i] for i in np.flatnonzero(mask)]
    outside = [names[i] for i in np.flatnonzero(~mask)]
    bar, amp = (" | ", " & ") if spaced else ("|", "&")
    forms = []
    if nothing not in inside:
        forms.append(bar.join(inside))
    if nothing not in outside:
        forms.append(amp.join(f"!{name}" for name in outside))
    return min(forms, key=len)


def cubes(mask: BoolArray, names: tuple[str, ...]) -> list[list[str]]:
    """A disjoint cover of the valuations in ``mask`` by conjunctions of literals.

    ``mask`` is over the valuations of ``names`` in binary counting (bit ``i``
    for the ``i``-th name); the cover follows a decision tree on the names,
    last name first, skipping a name where both branches are equal.
    """
    if mask.all():
        return [[]]
    if not mask.any():
        return []
    half = mask.size // 2
    low, high = mask[:half], mask[half:]
    last, rest = names[-1], names[:-1]
    if np.array_equal(low, high):
        return cubes(low, rest)
    return [[*c, f"!{last}"] for c in cubes(low, rest)] + [[*c, last] for c in cubes(high, rest)]


def guard_text(
    alphabet: Alphabet, mask: BoolArray, *, nothing: str | None, true: str, spaced: bool
) -> str:
    """A formula that holds on the symbols of ``mask``: ``true`` on all of them;
    over events the shorter of a disjunction of events and a conjunction of
    negated ones (never naming ``nothing``); over propositions a disjunction
    of conjunctions of literals. ``spaced`` puts spaces around ``&`` and ``|``.

    Examples
    --------
    >>> ab = Alphabet.events("abc")
    >>> guard_text(ab, np.array([True, True, False]), nothing=None, true="true", spaced=True)
    '!c'
    >>> pq = Alphabet.propositions("pq")
    >>> guard_text(pq, np.array([False, True, True, False]), nothing=None, true="True",
    ...            spaced=False)
    'p&!q|!p&q'
    """
    if mask.all():
        return true
    if alphabet.kind == "events":
        return _events_formula(alphabet, mask, nothing, spaced)
    bar, amp = (" | ", " & ") if spaced else ("|", "&")
    return bar.join(amp.join(cube) or true for cube in cubes(mask, alphabet.names))
