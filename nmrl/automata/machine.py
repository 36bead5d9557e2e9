"""Reward machines: automata that pay rewards on their transitions.

A reward machine reads one symbol per environment step, moves along a
transition and pays what that transition pays (a Mealy machine). Its rewards
come in named *reward types*, each with a fixed value: a transition fires a
set of types and pays the sum of their values. The several reward DFAs of a
spec file are one such machine (a type per reward, see :meth:`from_joint`); a
machine read from a benchmark's task file has one type per distinct reward
value. States marked terminal end the episode: nothing is read from them.

Examples
--------
>>> from nmrl.automata import Alphabet
>>> ab = Alphabet.events("ab")
>>> # pays 1 on the first b after an a, then ends
>>> rm = RewardMachine.from_rewards(
...     ab, delta=[[1, 0], [1, 2], [2, 2]], rewards=[[0, 0], [0, 1], [0, 0]], terminal=[2]
... )
>>> rm.rewards("babba")
(0.0, 0.0, 1.0)
>>> rm.names, rm.values
(('1',), (1.0,))
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl.automata import _engine
from nmrl.automata.alphabet import Alphabet, Symbol
from nmrl.automata.dfa import DFA, Word, state_mask
from nmrl.automata.joint import END, JointAutomaton
from nmrl.errors import AutomatonError

__all__ = ["MAX_REWARD_TYPES", "RewardMachine", "task_union"]

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: The most reward types a machine can have (one bit each in ``fired``).
MAX_REWARD_TYPES = 62


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def value_name(value: float) -> str:
    """The name of the reward type that pays ``value`` in a machine read from rewards.

    Examples
    --------
    >>> value_name(1.0), value_name(-0.5), value_name(1e-7)
    ('1', '-0.5', '1e-07')
    """
    return repr(float(value)).removesuffix(".0")


class RewardMachine:
    """A complete deterministic machine that pays rewards on its transitions.

    ``delta[u, i]`` is the successor of state ``u`` on the ``i``-th symbol
    and ``fired[u, i]`` the reward types that transition fires, bit ``j`` for
    the ``j``-th of ``names``; it pays ``paid[u, i]``, the sum of their
    ``values``. Terminal states end the episode: what their rows say is never
    read (:meth:`minimize` makes them loops that pay nothing).

    The machine is immutable. :meth:`minimize` gives the minimal machine in
    canonical numbering, so two machines that fire the same reward types on
    every word (and end on the same steps) minimise to equal machines, with
    equal arrays; :meth:`equivalent` compares what they pay.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols, in column order.
    delta : array_like of int, shape (n_states, len(alphabet))
    fired : array_like of int, shape (n_states, len(alphabet))
        Bit masks of reward types.
    values : sequence of float
        Each reward type's value.
    names : sequence of str, optional
        The reward types' names (by default ``r0``, ``r1``, …).
    terminal : iterable of int, or array_like of bool
        The terminal states, as indices or as a mask.
    initial : int

    Raises
    ------
    AutomatonError
        If a table has the wrong shape or an entry out of range, a value is
        not finite, or a name repeats.

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> rm = RewardMachine(alphabet=ab, delta=[[1, 0], [1, 0]], fired=[[0, 0], [0, 1]],
    ...                    values=[2.0], names=["ab"])
    >>> rm.rewards("aabab")
    (0.0, 0.0, 2.0, 0.0, 2.0)
    >>> rm.minimize() == rm
    True
    """

    __slots__ = (
        "_alphabet",
        "_delta",
        "_fired",
        "_hash",
        "_initial",
        "_minimal",
        "_names",
        "_paid",
        "_terminal",
        "_values",
    )

    def __init__(
        self,
        *,
        alphabet: Alphabet,
        delta: npt.ArrayLike,
        fired: npt.ArrayLike,
        values: Sequence[float],
        names: Sequence[str] | None = None,
        terminal: Iterable[int] | npt.ArrayLike = (),
        initial: int = 0,
    ) -> None:
        if not isinstance(alphabet, Alphabet):
            raise AutomatonError(f"alphabet must be an Alphabet, not {type(alphabet).__name__}")
        tables = []
        for what, table in (("delta", delta), ("fired", fired)):
            try:
                array = np.array(table, dtype=np.int64)
            except (TypeError, ValueError, OverflowError):
                raise AutomatonError(f"{what} must be a rectangular table of integers") from None
            if array.ndim != 2 or array.shape[0] < 1 or array.shape[1] != len(alphabet):
                raise AutomatonError(
                    f"{what} must have shape (n_states >= 1, {len(alphabet)}), not {array.shape}"
                )
            tables.append(array)
        table, bits = tables
        n = table.shape[0]
        if bits.shape != table.shape:
            raise AutomatonError(f"fired must have shape {table.shape}, not {bits.shape}")
        if table.min() < 0 or table.max() >= n:
            raise AutomatonError(f"delta entries must be states in 0..{n - 1}")
        values = tuple(float(v) for v in values)
        if not all(np.isfinite(values)):
            raise AutomatonError(f"reward values must be finite, not {values}")
        names = tuple(names) if names is not None else tuple(f"r{i}" for i in range(len(values)))
        if len(names) != len(values):
            raise AutomatonError(f"{len(values)} values but {len(names)} names")
        if len(set(names)) != len(names) or not all(isinstance(x, str) and x for x in names):
            raise AutomatonError(f"reward type names must be distinct non-empty strings: {names}")
        if len(names) > MAX_REWARD_TYPES:
            raise AutomatonError(f"a machine has at most {MAX_REWARD_TYPES} reward types")
        if bits.min() < 0 or bits.max() >= 1 << len(names):
            raise AutomatonError(f"fired entries must be bit masks of {len(names)} reward types")
        if isinstance(initial, (bool, np.bool_)) or not isinstance(initial, (int, np.integer)):
            raise AutomatonError(f"initial must be a state index, not {initial!r}")
        if not 0 <= int(initial) < n:
            raise AutomatonError(f"initial state {initial} is not in 0..{n - 1}")
        self._set(
            alphabet, table, bits, values, names, state_mask(terminal, n, "terminal"), int(initial)
        )
        self._minimal = False

    def _set(
        self,
        alphabet: Alphabet,
        delta: IntArray,
        fired: IntArray,
        values: tuple[float, ...],
        names: tuple[str, ...],
        terminal: BoolArray,
        initial: int,
    ) -> None:
        self._alphabet = alphabet
        self._delta: IntArray = _readonly(delta.astype(np.int64, copy=False))
        self._fired: IntArray = _readonly(fired.astype(np.int64, copy=False))
        self._values = values
        self._names = names
        self._terminal: BoolArray = _readonly(terminal.astype(bool, copy=False))
        self._initial = initial
        self._paid: FloatArray | None = None
        self._hash: int | None = None

    @classmethod
    def _make(
        cls,
        alphabet: Alphabet,
        delta: IntArray,
        fired: IntArray,
        values: tuple[float, ...],
        names: tuple[str, ...],
        terminal: BoolArray,
        initial: int,
        *,
        minimal: bool = False,
    ) -> RewardMachine:
        """Build without validation (for tables nmrl's own algorithms produce)."""
        self = object.__new__(cls)
        self._set(alphabet, delta, fired, values, names, terminal, initial)
        self._minimal = minimal
        return self

    @classmethod
    def from_rewards(
        cls,
        alphabet: Alphabet,
        *,
        delta: npt.ArrayLike,
        rewards: npt.ArrayLike,
        terminal: Iterable[int] | npt.ArrayLike = (),
        initial: int = 0,
    ) -> RewardMachine:
        """The machine that pays ``rewards[u, i]`` on each transition.

        Each distinct non-zero value is one reward type, named by the value
        (:func:`value_name`), in increasing order of value.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine.from_rewards(ab, delta=[[0, 0]], rewards=[[-1, 0.5]])
        >>> rm.names, rm.fired.tolist()
        (('-1', '0.5'), [[1, 2]])
        """
        try:
            paid = np.array(rewards, dtype=np.float64)
        except (TypeError, ValueError):
            raise AutomatonError("rewards must be a rectangular table of numbers") from None
        if not np.isfinite(paid).all():
            raise AutomatonError("rewards must be finite")
        values = np.unique(paid[paid != 0])
        fired = np.zeros(paid.shape, dtype=np.int64)
        for bit, value in enumerate(values.tolist()):
            fired[paid == value] = 1 << bit
        return cls(
            alphabet=alphabet,
            delta=delta,
            fired=fired,
            values=values.tolist(),
            names=[value_name(v) for v in values.tolist()],
            terminal=terminal,
            initial=initial,
        )

    @classmethod
    def from_joint(cls, joint: JointAutomaton) -> RewardMachine:
        """A spec's reward DFAs, run in lock-step, as one machine (its numbering kept).

        Entering joint state ``q`` fires the rewards whose DFA accepts there,
        so a transition fires what its target state does.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> ends_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1])
        >>> rm = RewardMachine.from_joint(JointAutomaton(ab, [ends_a], [3.0], ["ends_a"]))
        >>> rm.rewards("aba")
        (3.0, 0.0, 3.0)
        """
        delta = np.asarray(joint.delta, dtype=np.int64)
        return cls._make(
            joint.alphabet,
            delta,
            np.asarray(joint.fired, dtype=np.int64)[delta],
            joint.values,
            joint.names,
            np.zeros(joint.n_states, dtype=bool),
            joint.initial,
        )

    # -- fields --------------------------------------------------------------

    @property
    def alphabet(self) -> Alphabet:
        """The symbols, in column order."""
        return self._alphabet

    @property
    def delta(self) -> IntArray:
        """The transition table, shape (n_states, len(alphabet)), read-only."""
        return self._delta

    @property
    def fired(self) -> IntArray:
        """The reward types each transition fires, as bit masks, read-only."""
        return self._fired

    @property
    def paid(self) -> FloatArray:
        """What each transition pays: the sum of the values of the types it fires."""
        if self._paid is None:
            paid = np.zeros(self._fired.shape)
            for bit, value in enumerate(self._values):
                paid += value * (self._fired >> bit & 1)
            self._paid = _readonly(paid)
        return self._paid

    @property
    def values(self) -> tuple[float, ...]:
        """Each reward type's value."""
        return self._values

    @property
    def names(self) -> tuple[str, ...]:
        """The reward types' names."""
        return self._names

    @property
    def terminal(self) -> BoolArray:
        """The mask of terminal states, read-only."""
        return self._terminal

    @property
    def initial(self) -> int:
        """The initial state."""
        return self._initial

    @property
    def n_states(self) -> int:
        """The number of states."""
        return int(self._delta.shape[0])

    def __len__(self) -> int:
        return self.n_states

    # -- running -------------------------------------------------------------

    def step(self, state: int, symbol: Symbol | Iterable[str]) -> tuple[int, float]:
        """The successor of ``state`` on ``symbol``, and what the transition pays."""
        i = self._alphabet.index(symbol)
        return int(self._delta[state, i]), float(self.paid[state, i])

    def rewards(self, word: Iterable[Symbol | Iterable[str]]) -> tuple[float, ...]:
        """What each step of ``word`` pays, up to the step that reaches a terminal state.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine.from_rewards(ab, delta=[[1, 0], [1, 1]], rewards=[[1, 0], [0, 0]],
        ...                                 terminal=[1])
        >>> rm.rewards("bbab"), rm.run("bbab")
        ((0.0, 0.0, 1.0), 1)
        """
        u = self._initial
        paid = self.paid
        index = self._alphabet.index
        out: list[float] = []
        if self._terminal[u]:
            return ()
        for symbol in word:
            i = index(symbol)
            out.append(float(paid[u, i]))
            u = int(self._delta[u, i])
            if self._terminal[u]:
                break
        return tuple(out)

    def run(self, word: Iterable[Symbol | Iterable[str]]) -> int:
        """The state reached after ``word`` (reading stops at a terminal state)."""
        u = self._initial
        index = self._alphabet.index
        for symbol in word:
            if self._terminal[u]:
                break
            u = int(self._delta[u, index(symbol)])
        return u

    # -- structure -----------------------------------------------------------

    def _frozen(self) -> tuple[IntArray, IntArray]:
        """``(delta, fired)`` with each terminal state a loop that fires nothing."""
        delta = self._delta.copy()
        fired = self._fired.copy()
        ends = np.flatnonzero(self._terminal)
        delta[ends] = ends[:, None]
        fired[ends] = 0
        return delta, fired

    def preimage(self, alphabet: Alphabet, image: npt.ArrayLike) -> RewardMachine:
        """The same machine read through a letter-to-letter map from another alphabet.

        Symbol ``i`` of ``alphabet`` stands for symbol ``image[i]`` of this
        machine's (as :meth:`nmrl.automata.DFA.preimage`): on a word over
        ``alphabet`` the result pays and ends as this machine does on its
        image. States and reward types are this machine's.

        Examples
        --------
        >>> rm = RewardMachine(alphabet=Alphabet.events("ab"), delta=[[0, 0]],
        ...                    fired=[[1, 0]], values=[1.0], names=["on_a"])
        >>> rm.preimage(Alphabet.events(["b", "a1", "a2"]), [1, 0, 0]).rewards(["a2", "b"])
        (1.0, 0.0)
        """
        to = np.asarray(image, dtype=np.int64)
        if to.shape != (len(alphabet),):
            raise AutomatonError(f"image must have one entry per symbol: shape ({len(alphabet)},)")
        if to.size and not 0 <= to.min() <= to.max() < len(self._alphabet):
            raise AutomatonError(f"image entries must be symbols in 0..{len(self._alphabet) - 1}")
        return RewardMachine._make(
            alphabet,
            np.ascontiguousarray(self._delta[:, to]),
            np.ascontiguousarray(self._fired[:, to]),
            self._values,
            self._names,
            self._terminal.copy(),
            self._initial,
        )

    def minimize(self) -> RewardMachine:
        """The minimal machine of the same behaviour, canonically numbered.

        Unreachable states are dropped, terminal states become loops that
        fire nothing, and states that fire the same reward types on every
        word (and end on the same steps) are merged; states are then numbered
        breadth-first from the initial state, successors in alphabet order.
        Reward types that the result never fires are dropped.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine.from_rewards(
        ...     ab, delta=[[1, 2], [3, 3], [3, 3], [3, 3]],
        ...     rewards=[[0, 0], [1, 1], [1, 1], [0, 0]], terminal=[3])
        >>> small = rm.minimize()
        >>> small.n_states, small.delta.tolist(), small.terminal.tolist()
        (3, [[1, 1], [2, 2], [2, 2]], [False, False, True])
        """
        if self._minimal:
            return self
        delta, fired = self._frozen()
        number, count = _engine.bfs_order(delta, self._initial)
        order = np.argsort(number)[number.size - count :]  # unreachable states are -1
        delta = number[delta[order]]
        fired = fired[order]
        terminal = self._terminal[order]
        # The first partition: what a state fires on each symbol, and whether it ends.
        _, blocks = np.unique(
            np.concatenate([terminal[:, None].astype(np.int64), fired], axis=1),
            axis=0,
            return_inverse=True,
        )
        blocks = blocks.reshape(-1).astype(np.int64)
        n_blocks = int(blocks.max()) + 1
        for _ in range(8 + 2 * int(np.log2(count))):
            signature = np.concatenate([blocks[:, None], blocks[delta]], axis=1)
            _, refined = np.unique(signature, axis=0, return_inverse=True)
            refined = refined.reshape(-1).astype(np.int64)
            if int(refined.max()) + 1 == n_blocks:
                break
            blocks, n_blocks = refined, int(refined.max()) + 1
        else:
            blocks, n_blocks = _engine.hopcroft(delta, blocks)
        representative = np.zeros(n_blocks, dtype=np.int64)
        representative[blocks[::-1]] = np.arange(count)[::-1]
        quotient = blocks[delta[representative]]
        number, _ = _engine.bfs_order(quotient, int(blocks[0]))
        order = np.argsort(number)
        fired = fired[representative[order]]
        # Reward types that no transition fires any more are dropped.
        used = [bit for bit in range(len(self._names)) if (fired >> bit & 1).any()]
        if len(used) < len(self._names):
            fired = sum(
                ((fired >> bit & 1) << i for i, bit in enumerate(used)), np.zeros_like(fired)
            )
        return RewardMachine._make(
            self._alphabet,
            number[quotient[order]],
            fired,
            tuple(self._values[bit] for bit in used),
            tuple(self._names[bit] for bit in used),
            terminal[representative[order]],
            0,
            minimal=True,
        )

    def is_minimal(self) -> bool:
        """Whether the machine is minimal and canonically numbered."""
        return self._minimal or self == self.minimize()

    def product(self, *others: RewardMachine) -> RewardMachine:
        """The machines run side by side: each pays its own types, the episode ends when all have.

        States are numbered in mixed radix, this machine's most significant; a
        machine that has ended stays where it is and pays nothing. The reward
        types of all machines must have distinct names.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> first_a = RewardMachine(alphabet=ab, delta=[[1, 0], [1, 1]], fired=[[1, 0], [0, 0]],
        ...                         values=[1.0], names=["a"], terminal=[1])
        >>> first_b = RewardMachine(alphabet=ab, delta=[[0, 1], [1, 1]], fired=[[0, 1], [0, 0]],
        ...                         values=[2.0], names=["b"], terminal=[1])
        >>> both = first_a.product(first_b)
        >>> both.rewards("aab"), both.rewards("ba")
        ((1.0, 0.0, 2.0), (2.0, 1.0))
        """
        machines = (self, *others)
        names: list[str] = []
        values: list[float] = []
        for m in machines:
            if m._alphabet != self._alphabet:
                raise AutomatonError(
                    f"cannot combine machines over {m._alphabet!r} and {self._alphabet!r}"
                )
            names.extend(m._names)
            values.extend(m._values)
        if len(set(names)) != len(names):
            raise AutomatonError(f"the machines' reward types share names: {names}")
        if len(names) > MAX_REWARD_TYPES:
            raise AutomatonError(f"a machine has at most {MAX_REWARD_TYPES} reward types")
        k = len(self._alphabet)
        delta = np.zeros((1, k), dtype=np.int64)
        fired = np.zeros((1, k), dtype=np.int64)
        terminal = np.ones(1, dtype=bool)
        initial, shift = 0, 0
        for m in machines:
            n = m.n_states
            m_delta, m_fired = m._frozen()
            delta = (delta[:, None, :] * n + m_delta[None, :, :]).reshape(-1, k)
            fired = (fired[:, None, :] | (m_fired[None, :, :] << shift)).reshape(-1, k)
            terminal = (terminal[:, None] & m._terminal[None, :]).reshape(-1)
            initial = initial * n + m._initial
            shift += len(m._names)
        return RewardMachine._make(
            self._alphabet, delta, fired, tuple(values), tuple(names), terminal, initial
        )

    # -- as DFAs -------------------------------------------------------------

    def _type_index(self, reward: int | str) -> int:
        if isinstance(reward, str):
            if reward not in self._names:
                raise AutomatonError(f"no reward type {reward!r}; the machine has {self._names}")
            return self._names.index(reward)
        if not 0 <= reward < len(self._names):
            raise AutomatonError(f"reward type {reward} is not in 0..{len(self._names) - 1}")
        return int(reward)

    def reward_dfa(self, reward: int | str) -> DFA:
        """The minimal DFA of the words whose last step fires the reward type ``reward``.

        Words that go on after a terminal state are not in it.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine(alphabet=ab, delta=[[1, 0], [1, 0]], fired=[[0, 0], [0, 1]],
        ...                    values=[1.0], names=["ab"])
        >>> rm.reward_dfa("ab").accepts("bab"), rm.reward_dfa(0).accepts("ba")
        (True, False)
        """
        bit = self._type_index(reward)
        _, fired = self._frozen()
        return self._last_step_dfa((fired >> bit & 1).astype(bool))

    def _last_step_dfa(self, hit: BoolArray) -> DFA:
        """The minimal DFA of the words whose last transition is one where ``hit`` holds."""
        delta, _ = self._frozen()
        # State (u, b): in u, and the last transition was a hit iff b.
        row = delta * 2 + hit.astype(np.int64)
        return DFA(
            alphabet=self._alphabet,
            delta=np.repeat(row, 2, axis=0),
            initial=2 * self._initial,
            accepting=np.tile(np.array([False, True]), self.n_states),
        ).minimize()

    def terminal_dfa(self) -> DFA:
        """The minimal DFA of the words after which the machine has ended.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine(alphabet=ab, delta=[[1, 0], [1, 1]], fired=[[0, 0], [0, 0]],
        ...                    values=[], terminal=[1])
        >>> rm.terminal_dfa().accepts("bab"), rm.terminal_dfa().accepts("bb")
        (True, False)
        """
        delta, _ = self._frozen()
        return DFA(
            alphabet=self._alphabet, delta=delta, initial=self._initial, accepting=self._terminal
        ).minimize()

    def to_joint(self) -> JointAutomaton:
        """The reward types' DFAs (:meth:`reward_dfa`) as a joint automaton that ends as it does.

        It pays what the machine pays on every word. If a terminal state can
        be reached, a last DFA of value 0 named :data:`~nmrl.automata.joint.END`
        accepts the words whose last step enters one, and ends the episode
        (``ending``).

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> rm = RewardMachine.from_rewards(ab, delta=[[1, 0], [1, 1]], rewards=[[1, 0], [0, 0]],
        ...                                 terminal=[1])
        >>> joint = rm.to_joint()
        >>> q = joint.delta[joint.initial, 0]
        >>> joint.names, float(joint.paid[q]), bool(joint.terminal[q])
        (('1', '_end'), 1.0, True)
        """
        dfas = [self.reward_dfa(i) for i in range(len(self._names))]
        names, values = list(self._names), list(self._values)
        if END in names:
            raise AutomatonError(f"{END!r} names the end of the episode, not a reward type")
        ends = self._ends_dfa()
        if not ends.is_empty():
            dfas.append(ends)
            names.append(END)
            values.append(0.0)
            return JointAutomaton(self._alphabet, dfas, values, names, ending=len(dfas) - 1)
        return JointAutomaton(self._alphabet, dfas, values, names)

    def _ends_dfa(self) -> DFA:
        """The minimal DFA of the words whose last step enters a terminal state."""
        delta, _ = self._frozen()
        live = ~self._terminal
        return self._last_step_dfa(live[:, None] & self._terminal[delta])

    # -- comparison ----------------------------------------------------------

    def counterexample(self, other: RewardMachine) -> Word | None:
        """A shortest word on which the machines pay differently or end differently.

        The word is one whose last step pays differently, or after which
        one machine has ended and the other has not; among the shortest, the
        first in alphabet order. None if the two pay the same on every word.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> ends_b = RewardMachine.from_rewards(ab, delta=[[0, 0]], rewards=[[0, 1]])
        >>> second_b = RewardMachine.from_rewards(
        ...     ab, delta=[[0, 1], [1, 1]], rewards=[[0, 0], [0, 1]])
        >>> ends_b.counterexample(second_b)
        ('b',)
        >>> ends_b.counterexample(ends_b.minimize()) is None
        True
        """
        if other._alphabet != self._alphabet:
            raise AutomatonError(
                f"cannot compare machines over {other._alphabet!r} and {self._alphabet!r}"
            )
        a_delta, _ = self._frozen()
        b_delta, _ = other._frozen()
        a_paid, b_paid = self.paid, other.paid
        a_end, b_end = self._terminal, other._terminal
        m = other.n_states
        if a_end[self._initial] != b_end[other._initial]:
            return ()
        if a_end[self._initial]:
            return None
        # Breadth-first over pairs of states neither of which has ended; a
        # level in discovery order, each pair reached by its first word.
        frontier = np.array([self._initial * m + other._initial], dtype=np.int64)
        levels: list[tuple[IntArray, IntArray]] = []
        seen = frontier.copy()
        while frontier.size:
            a, b = frontier // m, frontier % m
            a_next, b_next = a_delta[a], b_delta[b]
            differ = (a_paid[a] != b_paid[b]) | (a_end[a_next] != b_end[b_next])
            if differ.any():
                pair, symbol = divmod(int(np.flatnonzero(differ.ravel())[0]), differ.shape[1])
                path = [symbol]
                for parents, symbols in reversed(levels):
                    path.append(int(symbols[pair]))
                    pair = int(parents[pair])
                return self._alphabet.decode(reversed(path))
            going = ~(a_end[a_next] & b_end[b_next])
            codes = (a_next * m + b_next)[going]
            parents = np.nonzero(going)[0]
            symbols = np.nonzero(going)[1]
            fresh = ~np.isin(codes, seen)
            codes, parents, symbols = codes[fresh], parents[fresh], symbols[fresh]
            unique, first = np.unique(codes, return_index=True)
            first.sort()
            frontier = codes[first]
            levels.append((parents[first], symbols[first]))
            seen = np.union1d(seen, unique)
        return None

    def equivalent(self, other: RewardMachine) -> bool:
        """Whether the machines pay the same on every word and end on the same steps."""
        return self.counterexample(other) is None

    def __eq__(self, other: object) -> bool:
        """Structural equality: same alphabet, reward types, initial state and tables.

        For minimised machines this is equality of behaviour, reward type by
        reward type; use :meth:`equivalent` to compare what machines pay.
        """
        if not isinstance(other, RewardMachine):
            return NotImplemented
        return (
            self._alphabet == other._alphabet
            and self._names == other._names
            and self._values == other._values
            and self._initial == other._initial
            and bool(np.array_equal(self._terminal, other._terminal))
            and bool(np.array_equal(self._delta, other._delta))
            and bool(np.array_equal(self._fired, other._fired))
        )

    def __hash__(self) -> int:
        if self._hash is None:
            self._hash = hash(
                (
                    self._alphabet,
                    self._names,
                    self._values,
                    self._initial,
                    self._delta.shape,
                    self._delta.tobytes(),
                    self._fired.tobytes(),
                    self._terminal.tobytes(),
                )
            )
        return self._hash

    def __repr__(self) -> str:
        return (
            f"<RewardMachine {self.n_states} states over {len(self._alphabet)} symbols, "
            f"{len(self._names)} reward types, {int(self._terminal.sum())} terminal>"
        )


def task_union(
    machines: Sequence[RewardMachine],
    alphabet: Alphabet,
    image: Sequence[int],
    task_of: Sequence[int],
) -> RewardMachine:
    """One machine for the tasks of a multi-task world, from a machine per task.

    The world's first step in task ``i`` emits a label tagged with ``i``
    (``task_of``, see :func:`~nmrl.envs.with_tasks`): read in the initial
    state (0, where no task is known yet), it enters task ``i``'s machine,
    taking that machine's first step on the label it stands for (``image``).
    From there on the machine is task ``i``'s, reading every label as the
    symbol it stands for. An untagged label leaves state 0 as it is, paying
    nothing; a task whose machine starts in a terminal state ends on its
    first step, paying nothing. Reward types of the same name and value are one; a name that
    two machines give different values is tagged with its task's number.

    Parameters
    ----------
    machines : sequence of RewardMachine
        Task ``i``'s machine, over the alphabet that ``image`` maps into.
    alphabet : Alphabet
        The world's labels.
    image : sequence of int
        For each label, the symbol of the machines' alphabet it stands for.
    task_of : sequence of int
        For each label, the task whose first step it tags, or -1.

    Raises
    ------
    AutomatonError
        If the machines' alphabets differ, ``image`` or ``task_of`` do not fit
        them, or the tasks tagged are not one per machine.

    Examples
    --------
    >>> ab = Alphabet.events("ab")
    >>> first_a = RewardMachine.from_rewards(ab, delta=[[1, 0], [1, 1]], rewards=[[1, 0], [0, 0]])
    >>> first_b = RewardMachine.from_rewards(ab, delta=[[0, 1], [1, 1]], rewards=[[0, 2], [0, 0]])
    >>> tagged = Alphabet.events(["a", "b", "a@1", "b@1", "a@2", "b@2"])
    >>> both = task_union([first_a, first_b], tagged, [0, 1] * 3, [-1, -1, 0, 0, 1, 1])
    >>> both.rewards(["b@1", "a"]), both.rewards(["b@2", "a"])
    ((0.0, 1.0), (2.0, 0.0))
    """
    if not machines:
        raise AutomatonError("a union of tasks needs at least one machine")
    own = machines[0].alphabet
    if any(m.alphabet != own for m in machines):
        raise AutomatonError("the tasks' machines must have one alphabet")
    image_ = np.asarray(image, dtype=np.int64)
    task_ = np.asarray(task_of, dtype=np.int64)
    m = len(alphabet)
    if image_.shape != (m,) or task_.shape != (m,):
        raise AutomatonError(f"image and task_of need one entry per label ({m})")
    if image_.size and not 0 <= image_.min() <= image_.max() < len(own):
        raise AutomatonError(f"image entries must be symbols in 0..{len(own) - 1}")
    if sorted(set(task_[task_ >= 0].tolist())) != list(range(len(machines))):
        raise AutomatonError(f"the labels must tag tasks 0..{len(machines) - 1}, one per machine")
    types: dict[tuple[str, float], int] = {}
    bits: list[list[int]] = []
    for i, machine in enumerate(machines):
        row = []
        for name, value in zip(machine.names, machine.values, strict=True):
            taken = {n for n, _ in types}
            key = (name, value)
            if key not in types and name in taken:
                key = (f"{name}@{i + 1}", value)
            row.append(types.setdefault(key, len(types)))
        bits.append(row)
    if len(types) > MAX_REWARD_TYPES:
        raise AutomatonError(f"a machine has at most {MAX_REWARD_TYPES} reward types")
    offsets = np.cumsum([1] + [machine.n_states for machine in machines])
    delta = np.zeros((int(offsets[-1]), m), dtype=np.int64)
    fired = np.zeros_like(delta)
    terminal = np.zeros(delta.shape[0], dtype=bool)
    for i, machine in enumerate(machines):
        remapped = np.zeros_like(machine.fired)
        for j, bit in enumerate(bits[i]):
            remapped |= ((machine.fired >> j) & 1) << bit
        lo, hi = int(offsets[i]), int(offsets[i + 1])
        delta[lo:hi] = lo + machine.delta[:, image_]
        fired[lo:hi] = remapped[:, image_]
        terminal[lo:hi] = machine.terminal
        tags = task_ == i
        if machine.terminal[machine.initial]:  # the task ends at once: on its first step
            delta[0, tags] = lo + machine.initial
        else:
            delta[0, tags] = lo + machine.delta[machine.initial, image_[tags]]
            fired[0, tags] = remapped[machine.initial, image_[tags]]
    names = [name for name, _ in types]
    values = [value for _, value in types]
    return RewardMachine(
        alphabet=alphabet, delta=delta, fired=fired, values=values, names=names, terminal=terminal
    )
