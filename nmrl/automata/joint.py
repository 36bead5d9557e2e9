"""Several DFAs over one alphabet run in lock-step, as one automaton.

A spec's rewards are one DFA each; an agent, the reward wrapper and the
solver read them together. :class:`JointAutomaton` is that product: one
transition table over the joint states, and for each joint state the reward
types whose DFA accepts there and the value they pay.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from nmrl.automata.alphabet import Alphabet
from nmrl.automata.dfa import DFA
from nmrl.errors import AutomatonError

__all__ = ["END", "JointAutomaton", "reached"]

#: The name of the reward type that a reward machine's steps into a terminal
#: state fire (its value is 0): the end of the episode, learned like a reward.
END = "_end"

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]


def reached(delta: IntArray, initial: int) -> IntArray:
    """The states of a transition table that some word reaches from ``initial``,
    in breadth-first order (``initial`` first, each state's successors by symbol).

    Examples
    --------
    >>> reached(np.array([[2, 0], [1, 1], [2, 0]]), 0).tolist()
    [0, 2]
    """
    order = [initial]
    number = {initial}
    for state in order:  # grows as it goes: breadth first
        for nxt in delta[state].tolist():
            if nxt not in number:
                number.add(nxt)
                order.append(nxt)
    return np.array(order, dtype=np.int64)


class JointAutomaton:
    """DFAs run side by side on one word: the joint states reachable from the start.

    The joint states are the tuples of DFA states ``(q1, …, qn)`` that some
    word reaches, numbered in the order of their mixed-radix codes (the
    first DFA most significant; :meth:`states` decodes one). DFAs derived
    from one machine (a reward machine's reward types and its end) reach few
    of their tuples: Craft's ten tasks as one machine have two DFAs of 37
    states each, and 37 of their 1,369 tuples are reachable. With
    ``reachable=False``, every tuple is a joint state, numbered by its code
    (the views of agents that learn their automata: their tests of a
    hypothesis consider joint states it does not reach). Entering joint state ``q`` fires the
    reward types whose DFA accepts there: ``fired[q]`` has bit ``i`` set for
    the ``i``-th DFA, and ``paid[q]`` is the sum of their values. With no
    DFAs the automaton has one state, which fires nothing.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols; every DFA must be over it.
    dfas : sequence of DFA
    values : sequence of float, optional
        The value each DFA's reward pays (by default 0 each).
    names : sequence of str, optional
        The reward types' names (by default ``r0``, ``r1``, …).
    ending : int, optional
        The DFA (an index into ``dfas``) whose firing ends the episode: a
        reward machine's step into a terminal state, as the zero-valued
        reward type :data:`END`. ``terminal[q]`` says whether joint state
        ``q`` fires it. By default no joint state ends the episode.
    reachable : bool
        Only the tuples some word reaches (the default), or all of them.

    Raises
    ------
    AutomatonError
        If a DFA is over another alphabet, or the lengths disagree.

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> ends_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])
    >>> joint = JointAutomaton(ab, [ends_a, ends_a], [1.0, 2.0])
    >>> joint.delta.tolist(), joint.paid.tolist(), joint.fired.tolist()
    ([[1, 0], [1, 0]], [0.0, 3.0], [0, 3])
    >>> joint.states(1), joint.fired_names(1)
    ((1, 1), ('r0', 'r1'))
    >>> JointAutomaton(ab, [ends_a, ends_a], [1.0, 0.0], ending=1).terminal.tolist()
    [False, True]
    >>> JointAutomaton(ab, [ends_a, ends_a], [1.0, 2.0], reachable=False).paid.tolist()
    [0.0, 2.0, 1.0, 3.0]
    """

    __slots__ = (
        "_codes",
        "_sizes",
        "_states",
        "alphabet",
        "delta",
        "dfas",
        "ending",
        "fired",
        "initial",
        "names",
        "paid",
        "reachable",
        "terminal",
        "values",
    )

    def __init__(
        self,
        alphabet: Alphabet,
        dfas: Sequence[DFA],
        values: Sequence[float] | None = None,
        names: Sequence[str] | None = None,
        *,
        ending: int | None = None,
        reachable: bool = True,
    ) -> None:
        self.alphabet = alphabet
        self.dfas: tuple[DFA, ...] = tuple(dfas)
        self.values = tuple(float(v) for v in values) if values is not None else (0.0,) * len(dfas)
        self.names = tuple(names) if names is not None else tuple(f"r{i}" for i in range(len(dfas)))
        if not len(self.values) == len(self.names) == len(self.dfas):
            raise AutomatonError(
                f"{len(self.dfas)} DFAs, {len(self.values)} values and {len(self.names)} names"
            )
        k = len(alphabet)
        delta = np.zeros((1, k), dtype=np.int64)
        paid = np.zeros(1)
        fired = np.zeros(1, dtype=np.int64)
        initial = 0
        for i, (dfa, value) in enumerate(zip(self.dfas, self.values, strict=True)):
            if dfa.alphabet != alphabet:
                raise AutomatonError(f"a DFA is over {dfa.alphabet!r}, not {alphabet!r}")
            n = dfa.n_states
            delta = (delta[:, None, :] * n + dfa.delta[None, :, :]).reshape(-1, k)
            paid = (paid[:, None] + value * dfa.accepting[None, :]).reshape(-1)
            fired = (fired[:, None] + (dfa.accepting[None, :].astype(np.int64) << i)).reshape(-1)
            initial = initial * n + dfa.initial
        codes = np.arange(delta.shape[0])
        if reachable:  # only the tuples that some word reaches, in the order of their codes
            codes = np.sort(reached(delta, int(initial)))
            local = np.zeros(delta.shape[0], dtype=np.int64)
            local[codes] = np.arange(codes.size)
            delta, paid, fired = local[delta[codes]], paid[codes], fired[codes]
            initial = int(local[initial])
        terminal = np.zeros(delta.shape[0], dtype=bool)
        if ending is not None:
            if not 0 <= ending < len(self.dfas):
                raise AutomatonError(f"ending must be a DFA's index, not {ending!r}")
            terminal = (fired >> ending & 1).astype(bool)
        self.ending = ending
        delta = np.ascontiguousarray(delta)  # one memory layout: one compiled kernel
        for array in (delta, paid, fired, terminal):
            array.setflags(write=False)
        self.terminal: npt.NDArray[np.bool_] = terminal
        self.delta: IntArray = delta
        self.paid: FloatArray = paid
        self.fired: IntArray = fired
        self.initial = int(initial)
        self._sizes = tuple(d.n_states for d in self.dfas)
        self._codes: IntArray = codes
        self.reachable = reachable
        self._states: list[tuple[int, ...]] | None = None

    @property
    def n_states(self) -> int:
        """The number of joint states."""
        return int(self.delta.shape[0])

    @property
    def sizes(self) -> tuple[int, ...]:
        """Each DFA's number of states: the radix of the joint states' codes."""
        return self._sizes

    @property
    def codes(self) -> IntArray:
        """Each joint state's mixed-radix code: its index among all the DFAs' tuples."""
        return self._codes

    def states(self, joint: int) -> tuple[int, ...]:
        """The DFAs' states in joint state ``joint``."""
        if self.n_states > 1 << 16:
            return self._decode(joint)
        if self._states is None:  # all of them at once: a wrapper asks at every step
            self._states = [self._decode(q) for q in range(self.n_states)]
        return self._states[joint]

    def _decode(self, joint: int) -> tuple[int, ...]:
        digits = []
        joint = int(self._codes[joint])
        for n in reversed(self._sizes):
            joint, q = divmod(joint, n)
            digits.append(q)
        return tuple(reversed(digits))

    def fired_names(self, joint: int) -> tuple[str, ...]:
        """The names of the reward types that entering ``joint`` fires."""
        bits = int(self.fired[joint])
        return tuple(name for i, name in enumerate(self.names) if bits >> i & 1)

    def state_values(self, gamma: float) -> FloatArray:
        """Each joint state's best discounted payment, as if any label could come next.

        Value iteration on the automaton alone (each label an action):
        ``V(q) = max over labels l of paid[q'] + γ V(q')`` with ``q' = δ(q, l)``,
        and ``V(q') = 0`` where ``q'`` ends the episode. This is the value a
        reward machine's shaping potential is made of (Toro Icarte et al.,
        JAIR 2022: the potential of ``q`` is ``-V(q)``).

        Parameters
        ----------
        gamma : float
            The discount, in [0, 1].

        Raises
        ------
        AutomatonError
            If ``gamma`` is outside [0, 1], or is 1 and some cycle pays a
            positive amount (no value is finite then).

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> ends_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])
        >>> JointAutomaton(ab, [ends_a], [1.0]).state_values(0.5).tolist()
        [2.0, 2.0]
        >>> JointAutomaton(ab, [ends_a], [1.0]).state_values(1.0)
        Traceback (most recent call last):
        ...
        nmrl.errors.AutomatonError: with gamma = 1 a cycle of the automaton pays: no finite value
        """
        if not 0.0 <= gamma <= 1.0:
            raise AutomatonError(f"gamma must be in [0, 1], not {gamma!r}")
        delta, paid = self.delta, self.paid
        go_on = ~self.terminal[delta]
        values = np.zeros(self.n_states)
        # Undiscounted, the values are those of paths of at most n steps, unless a
        # cycle pays: one more sweep then still changes them.
        sweeps = self.n_states + 1 if gamma == 1.0 else 100_000
        for _ in range(sweeps):
            new: FloatArray = np.max(
                paid[delta] + gamma * np.where(go_on, values[delta], 0.0), axis=1
            )
            if np.array_equal(new, values):  # the exact fixed point
                return new
            values = new
        if gamma == 1.0:
            raise AutomatonError("with gamma = 1 a cycle of the automaton pays: no finite value")
        return values

    def __repr__(self) -> str:
        return f"<JointAutomaton: {len(self.dfas)} DFAs, {self.n_states} joint states>"
