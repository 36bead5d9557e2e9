"""The immutable deterministic finite automaton of nmrl."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
import numpy.typing as npt

from nmrl.automata import _engine
from nmrl.automata.alphabet import Alphabet, Symbol
from nmrl.errors import AutomatonError

__all__ = ["DFA", "Word"]

#: A word: a tuple of symbols (event names, or sets of propositions).
Word = tuple[Symbol, ...]


def _readonly(array: npt.NDArray[Any]) -> npt.NDArray[Any]:
    array.setflags(write=False)
    return array


def state_mask(states: Iterable[int] | npt.ArrayLike, n: int, what: str) -> npt.NDArray[np.bool_]:
    """A boolean mask over ``n`` states from state indices or a mask (``what`` names them).

    Raises
    ------
    AutomatonError
        If a mask has the wrong shape or an index is out of range.

    Examples
    --------
    >>> state_mask([2], 3, "accepting").tolist()
    [False, False, True]
    """
    array = np.asarray(states if isinstance(states, np.ndarray) else list(states))  # type: ignore[arg-type]
    if array.dtype == np.bool_:
        if array.shape != (n,):
            raise AutomatonError(f"the {what} mask must have shape ({n},), not {array.shape}")
        return array.copy()
    mask = np.zeros(n, dtype=bool)
    if array.size == 0:
        return mask
    if array.ndim != 1 or not np.issubdtype(array.dtype, np.integer):
        raise AutomatonError(f"{what} must be state indices or a boolean mask")
    if array.min() < 0 or array.max() >= n:
        raise AutomatonError(f"{what} states must be in 0..{n - 1}")
    mask[array] = True
    return mask


class DFA:
    """A complete deterministic finite automaton over an :class:`Alphabet`.

    The automaton is immutable: its tables are read-only numpy arrays.
    ``delta[q, i]`` is the successor of state ``q`` on the ``i``-th symbol.
    Operations that build automata (``&``, ``|``, ``^``, ``-``, ``~``,
    :meth:`minimize`) return new ones; those that combine languages return the
    minimal DFA in canonical numbering.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols, in column order.
    delta : array_like of int, shape (n_states, len(alphabet))
        The transition table.
    initial : int
        The initial state.
    accepting : iterable of int, or array_like of bool with shape (n_states,)
        The accepting states, as indices or as a mask.

    Raises
    ------
    AutomatonError
        If the table has the wrong shape or entries out of range, or a state
        index is out of range.

    Examples
    --------
    >>> ab = Alphabet.events(["a", "b"])
    >>> ends_in_a = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], initial=0, accepting=[1])
    >>> ends_in_a.accepts(("b", "a")), ends_in_a.accepts(("a", "b"))
    (True, False)
    >>> (~ends_in_a).accepts(("a", "b"))
    True
    >>> ends_in_a.counterexample(DFA.universal(ab))
    ()
    """

    # The transitions are held in one or both of two forms, each computed from
    # the other when first needed: the full table ``_delta`` (one column per
    # symbol), and ``_table`` over symbol classes with ``_class_of`` (the class
    # of each symbol). Classes group the symbols whose columns are equal and
    # are numbered in the order of their smallest symbol, so no two columns of
    # ``_table`` are equal and the compressed form is as canonical as the full
    # one. Operations work on the compressed form: on a wide alphabet it is
    # often far smaller.
    __slots__ = (
        "_accepting",
        "_alphabet",
        "_class_of",
        "_delta",
        "_hash",
        "_initial",
        "_minimal",
        "_table",
    )

    def __init__(
        self,
        *,
        alphabet: Alphabet,
        delta: npt.ArrayLike,
        initial: int = 0,
        accepting: Iterable[int] | npt.ArrayLike,
    ) -> None:
        if not isinstance(alphabet, Alphabet):
            raise AutomatonError(f"alphabet must be an Alphabet, not {type(alphabet).__name__}")
        try:
            table = np.array(delta, dtype=np.int64)
        except (TypeError, ValueError, OverflowError):
            raise AutomatonError("delta must be a rectangular table of integers") from None
        if table.ndim != 2 or table.shape[0] < 1:
            raise AutomatonError(
                f"delta must have shape (n_states >= 1, {len(alphabet)}), not {table.shape}"
            )
        n, k = table.shape
        if k != len(alphabet):
            raise AutomatonError(
                f"delta has {k} columns but the alphabet has {len(alphabet)} symbols"
            )
        if table.min() < 0 or table.max() >= n:
            raise AutomatonError(f"delta entries must be states in 0..{n - 1}")
        if isinstance(initial, (bool, np.bool_)) or not isinstance(initial, (int, np.integer)):
            raise AutomatonError(f"initial must be a state index, not {initial!r}")
        if not 0 <= int(initial) < n:
            raise AutomatonError(f"initial state {initial} is not in 0..{n - 1}")
        mask = state_mask(accepting, n, "accepting")
        self._alphabet = alphabet
        self._delta: npt.NDArray[np.int32] | None = _readonly(table.astype(np.int32))
        self._table: npt.NDArray[np.int32] | None = None
        self._class_of: npt.NDArray[np.int64] | None = None
        self._initial = int(initial)
        self._accepting = _readonly(mask)
        self._hash: int | None = None
        self._minimal = False

    @classmethod
    def _make(
        cls,
        alphabet: Alphabet,
        delta: npt.NDArray[np.integer],
        initial: int,
        accepting: npt.NDArray[np.bool_],
        *,
        minimal: bool = False,
    ) -> DFA:
        """Build without validation (for tables produced by nmrl's own algorithms).

        ``minimal`` records that the tables are already minimal and canonical,
        so that :meth:`minimize` returns the DFA itself instead of redoing it.
        """
        full = _readonly(np.ascontiguousarray(delta, dtype=np.int32))
        return cls._assemble(alphabet, full, None, None, initial, accepting, minimal)

    @classmethod
    def _from_table(
        cls,
        alphabet: Alphabet,
        table: npt.NDArray[np.integer],
        class_of: npt.NDArray[np.integer],
        initial: int,
        accepting: npt.NDArray[np.bool_],
        *,
        minimal: bool = False,
    ) -> DFA:
        """Build from a table over classes whose columns are pairwise distinct."""
        compressed = _readonly(np.ascontiguousarray(table, dtype=np.int32))
        classes = _readonly(np.ascontiguousarray(class_of, dtype=np.int64))
        return cls._assemble(alphabet, None, compressed, classes, initial, accepting, minimal)

    @classmethod
    def _assemble(
        cls,
        alphabet: Alphabet,
        delta: npt.NDArray[np.int32] | None,
        table: npt.NDArray[np.int32] | None,
        class_of: npt.NDArray[np.int64] | None,
        initial: int,
        accepting: npt.NDArray[np.bool_],
        minimal: bool,
    ) -> DFA:
        """Set the fields of a new DFA (one of the two forms of the transitions given)."""
        self = object.__new__(cls)
        self._alphabet = alphabet
        self._delta = delta
        self._table = table
        self._class_of = class_of
        self._initial = int(initial)
        self._accepting = _readonly(np.ascontiguousarray(accepting, dtype=bool))
        self._hash = None
        self._minimal = minimal
        return self

    @classmethod
    def _from_classes(
        cls,
        alphabet: Alphabet,
        delta: npt.NDArray[np.integer],
        accepting: npt.NDArray[np.bool_],
        class_of: npt.NDArray[np.integer],
        *,
        initial: int = 0,
        minimize: bool = True,
        minimal: bool = False,
    ) -> DFA:
        """Build from a table over symbol classes, minimising by default.

        ``class_of[a]`` is the column of symbol ``a`` in ``delta``. Columns
        that are equal (after minimisation) are merged. ``minimal`` records
        that a table passed with ``minimize=False`` is minimal and canonical.
        """
        if minimize:
            delta, accepting, merged_of = _engine.minimal_compressed(delta, accepting, initial)
            initial = 0
            minimal = True
        else:
            merged_of, kept = _engine.symbol_classes(delta)
            if kept.size < delta.shape[1]:
                delta = np.asarray(delta)[:, kept]
        if merged_of[-1] + 1 < merged_of.size:  # some columns were merged
            class_of = merged_of[np.asarray(class_of)]
        return cls._from_table(alphabet, delta, class_of, initial, accepting, minimal=minimal)

    # -- constructors of simple languages ------------------------------------

    @classmethod
    def empty(cls, alphabet: Alphabet) -> DFA:
        """The DFA of the empty language.

        Examples
        --------
        >>> DFA.empty(Alphabet.events("ab")).is_empty()
        True
        """
        return cls._uniform(alphabet, [0], [False])

    @classmethod
    def universal(cls, alphabet: Alphabet) -> DFA:
        """The DFA of all words, the empty word included."""
        return cls._uniform(alphabet, [0], [True])

    @classmethod
    def epsilon(cls, alphabet: Alphabet) -> DFA:
        """The DFA of the language holding only the empty word."""
        return cls._uniform(alphabet, [1, 1], [True, False])

    @classmethod
    def _uniform(cls, alphabet: Alphabet, successors: list[int], accepting: list[bool]) -> DFA:
        """A minimal canonical DFA whose every symbol moves state ``q`` to ``successors[q]``."""
        table = np.array(successors, dtype=np.int32)[:, None]
        class_of = np.zeros(len(alphabet), dtype=np.int64)
        return cls._from_table(alphabet, table, class_of, 0, np.array(accepting), minimal=True)

    @classmethod
    def _by_kinds(
        cls,
        alphabet: Alphabet,
        kind_of: npt.ArrayLike,
        columns: list[list[int]],
        accepting: list[bool],
    ) -> DFA:
        """The minimal DFA moving state ``q`` to ``columns[k][q]`` on the symbols of kind ``k``.

        ``kind_of[a]`` is the kind of symbol ``a``; the initial state is 0. The
        table has one column per kind that occurs, so no full table is built.
        """
        kinds = np.asarray(kind_of, dtype=np.int64)
        fused = _engine.kinds_minimal(kinds, columns, accepting)
        if fused is not None:
            small, final, classes = fused
            return cls._from_table(alphabet, small, classes, 0, final, minimal=True)
        class_of, reps = _engine.label_classes(kinds)
        table = np.asarray(columns, dtype=np.int64)[kinds[reps]].T
        return cls._from_classes(alphabet, table, np.array(accepting), class_of)

    @classmethod
    def symbols(cls, alphabet: Alphabet, mask: npt.ArrayLike) -> DFA:
        """The DFA of the one-symbol words whose symbol is selected by ``mask``.

        Examples
        --------
        >>> ab = Alphabet.events("abc")
        >>> one = DFA.symbols(ab, [True, False, True])
        >>> one.accepts(("c",)), one.accepts(("b",)), one.accepts(("a", "a"))
        (True, False, False)
        """
        selected = np.asarray(mask, dtype=bool)
        if selected.shape != (len(alphabet),):
            raise AutomatonError(f"mask must have shape ({len(alphabet)},)")
        return cls._by_kinds(alphabet, selected, [[2, 2, 2], [1, 2, 2]], [False, True, False])

    # -- accessors -----------------------------------------------------------

    @property
    def alphabet(self) -> Alphabet:
        """The alphabet; column ``i`` of :attr:`delta` is its ``i``-th symbol."""
        return self._alphabet

    @property
    def delta(self) -> npt.NDArray[np.int32]:
        """The read-only transition table, shape ``(n_states, n_symbols)``."""
        if self._delta is None:
            table, class_of = self._compressed()
            self._delta = _readonly(table[:, class_of])
        return self._delta

    @property
    def initial(self) -> int:
        """The initial state."""
        return self._initial

    @property
    def accepting(self) -> npt.NDArray[np.bool_]:
        """The read-only mask of accepting states."""
        return self._accepting

    @property
    def accepting_states(self) -> tuple[int, ...]:
        """The accepting states, in increasing order."""
        return tuple(np.flatnonzero(self._accepting).tolist())

    @property
    def n_states(self) -> int:
        """The number of states."""
        return int(self._accepting.shape[0])

    @property
    def n_symbols(self) -> int:
        """The number of symbols of the alphabet."""
        return len(self._alphabet)

    def __len__(self) -> int:
        return self.n_states

    # -- running -------------------------------------------------------------

    def step(self, state: int, symbol: Symbol | Iterable[str]) -> int:
        """The successor of ``state`` on ``symbol``."""
        return int(self.delta[state, self._alphabet.index(symbol)])

    def run(self, word: Iterable[Symbol | Iterable[str]], state: int | None = None) -> int:
        """The state reached after reading ``word`` from ``state`` (default: initial)."""
        q = self._initial if state is None else int(state)
        delta = self.delta
        index = self._alphabet.index
        for symbol in word:
            q = int(delta[q, index(symbol)])
        return q

    def run_indices(self, indices: npt.ArrayLike, state: int | None = None) -> int:
        """Like :meth:`run`, for a word given by symbol indices."""
        q = self._initial if state is None else int(state)
        delta = self.delta
        for i in np.asarray(indices, dtype=np.int64).tolist():
            q = int(delta[q, i])
        return q

    def trace(self, word: Iterable[Symbol | Iterable[str]]) -> tuple[int, ...]:
        """The states visited while reading ``word``, the initial state first.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1]).trace("aab")
        (0, 1, 1, 0)
        """
        q = self._initial
        states = [q]
        for symbol in word:
            q = int(self.delta[q, self._alphabet.index(symbol)])
            states.append(q)
        return tuple(states)

    def accepts(self, word: Iterable[Symbol | Iterable[str]]) -> bool:
        """Whether the DFA accepts ``word`` (a tuple of symbols)."""
        return bool(self._accepting[self.run(word)])

    def accepts_indices(self, indices: npt.ArrayLike) -> bool:
        """Whether the DFA accepts the word given by symbol indices."""
        return bool(self._accepting[self.run_indices(indices)])

    # -- structure -----------------------------------------------------------

    def _compressed(self) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int64]]:
        """``(table, class_of)``: the transitions over symbol classes."""
        if self._table is None or self._class_of is None:
            assert self._delta is not None
            class_of, reps = _engine.symbol_classes(self._delta)
            self._table = _readonly(np.ascontiguousarray(self._delta[:, reps]))
            self._class_of = _readonly(class_of)
        return self._table, self._class_of

    def _parts(
        self, *, other: DFA | None = None
    ) -> tuple[npt.NDArray[np.int32], npt.NDArray[np.int64], npt.NDArray[np.bool_], int]:
        """``(table, class_of, accepting, initial)``, after checking ``other``'s alphabet."""
        if other is not None and other._alphabet != self._alphabet:
            raise AutomatonError(
                f"cannot combine DFAs over different alphabets: "
                f"{other._alphabet!r} and {self._alphabet!r}"
            )
        table, class_of = self._compressed()
        return table, class_of, self._accepting, self._initial

    def _classes(self, *others: DFA) -> tuple[_engine.IntArray, _engine.IntArray]:
        """The symbol classes common to this DFA and ``others``: ``(class_of, representatives)``.

        Symbols in one class have equal columns in every DFA given; each
        class is represented by its smallest symbol, and classes are numbered
        in that order. Read each DFA's table over them with :meth:`_columns`.
        """
        for other in others:
            if other._alphabet != self._alphabet:
                raise AutomatonError(
                    f"cannot combine DFAs over different alphabets: "
                    f"{self._alphabet!r} and {other._alphabet!r}"
                )
        forms = [d._compressed() for d in (self, *others)]
        # A DFA with one column constrains nothing.
        wide = [class_of for table, class_of in forms if table.shape[1] > 1]
        return _engine.joint_classes(wide or [forms[0][1]])

    def _columns(self, representatives: _engine.IntArray) -> npt.NDArray[np.int32]:
        """The table over classes given by their representative symbols (see :meth:`_classes`)."""
        table, class_of = self._compressed()
        columns = class_of[representatives]
        if columns.size == table.shape[1] and bool((columns == np.arange(columns.size)).all()):
            return table
        return table[:, columns]

    def minimize(self) -> DFA:
        """The minimal complete DFA of the same language, canonically numbered.

        Unreachable states are removed and equivalent states merged with
        Hopcroft's algorithm (O(n k log n)); states are then numbered
        breadth-first from the initial state, successors in alphabet order. Two
        DFAs have the same language iff their minimised forms are equal.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> dfa = DFA(alphabet=ab, delta=[[1, 2], [1, 2], [1, 2]], accepting=[1])
        >>> dfa.minimize().n_states
        2
        """
        if self._minimal:
            return self
        table, class_of = self._compressed()
        return DFA._from_classes(
            self._alphabet, table, self._accepting, class_of, initial=self._initial
        )

    def canonical(self) -> DFA:
        """The reachable part, numbered breadth-first (not merged: see :meth:`minimize`)."""
        table, class_of = self._compressed()
        delta, accepting = _engine.canonical_tables(table, self._accepting, self._initial)
        return DFA._from_classes(self._alphabet, delta, accepting, class_of, minimize=False)

    def preimage(self, alphabet: Alphabet, image: npt.ArrayLike) -> DFA:
        """The same language read through a letter-to-letter map from a finer alphabet.

        Symbol ``i`` of ``alphabet`` stands for symbol ``image[i]`` of this
        DFA's: the result accepts a word over ``alphabet`` iff this DFA
        accepts its image (the inverse homomorphic image of the language).
        Its size is this DFA's, whatever the size of ``alphabet``.

        Examples
        --------
        >>> coarse = DFA.symbols(Alphabet.events("ab"), [True, False])  # the word "a"
        >>> fine = Alphabet.events(["a1", "a2", "b1"])
        >>> lifted = coarse.preimage(fine, [0, 0, 1])
        >>> lifted.accepts(("a2",)), lifted.accepts(("b1",)), lifted.n_states
        (True, False, 3)
        """
        to = np.asarray(image, dtype=np.int64)
        if to.shape != (len(alphabet),):
            raise AutomatonError(f"image must have one entry per symbol: shape ({len(alphabet)},)")
        if to.size and not 0 <= to.min() <= to.max() < len(self._alphabet):
            raise AutomatonError(f"image entries must be symbols in 0..{len(self._alphabet) - 1}")
        table, class_of = self._compressed()
        classes = class_of[to]
        # The columns the map uses, numbered in the order of their first symbol.
        _, first = np.unique(classes, return_index=True)
        used = classes[np.sort(first)]
        number = np.zeros(table.shape[1], dtype=np.int64)
        number[used] = np.arange(used.size)
        return DFA._from_classes(
            alphabet, table[:, used], self._accepting, number[classes], initial=self._initial
        )

    def is_minimal(self) -> bool:
        """Whether this DFA is already minimal and canonically numbered.

        Always recomputed from the tables, whatever this DFA is known to be.
        """
        fresh = DFA._make(self._alphabet, self.delta, self._initial, self._accepting)
        return self == fresh.minimize()

    # -- language algebra ----------------------------------------------------

    def _product(self, other: DFA, op: str) -> DFA:
        fused = _engine.product_minimal(self._parts(), other._parts(other=self), op)
        if fused is not None:
            table, accepting, class_of = fused
            return DFA._from_table(self._alphabet, table, class_of, 0, accepting, minimal=True)
        class_of, reps = self._classes(other)
        a = self._columns(reps)
        b = other._columns(reps)
        codes, delta, _, _ = _engine.explore_product(a, b, self._initial, other._initial)
        fa = self._accepting[codes // other.n_states]
        fb = other._accepting[codes % other.n_states]
        if op == "and":
            acc = fa & fb
        elif op == "or":
            acc = fa | fb
        elif op == "xor":
            acc = fa ^ fb
        else:
            acc = fa & ~fb
        return DFA._from_classes(self._alphabet, delta, acc, class_of)

    def __and__(self, other: object) -> DFA:
        """Intersection."""
        if not isinstance(other, DFA):
            return NotImplemented
        return self._product(other, "and")

    def __or__(self, other: object) -> DFA:
        """Union."""
        if not isinstance(other, DFA):
            return NotImplemented
        return self._product(other, "or")

    def __xor__(self, other: object) -> DFA:
        """Symmetric difference."""
        if not isinstance(other, DFA):
            return NotImplemented
        return self._product(other, "xor")

    def __sub__(self, other: object) -> DFA:
        """Difference: the words of ``self`` that ``other`` rejects."""
        if not isinstance(other, DFA):
            return NotImplemented
        return self._product(other, "sub")

    def __invert__(self) -> DFA:
        """Complement with respect to all words (the empty word included)."""
        if self._minimal:
            # Flipping acceptance keeps a minimal DFA minimal, in the same numbering.
            table, class_of = self._compressed()
            flipped = DFA._from_table(
                self._alphabet, table, class_of, self._initial, ~self._accepting, minimal=True
            )
            flipped._delta = self._delta
            return flipped
        table, class_of = self._compressed()
        return DFA._from_classes(
            self._alphabet, table, ~self._accepting, class_of, initial=self._initial
        )

    def live_states(self) -> npt.NDArray[np.bool_]:
        """A mask of the states from which some word is accepted (the others are sinks).

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> DFA(alphabet=ab, delta=[[1, 2], [1, 1], [2, 2]], accepting=[1]).live_states().tolist()
        [True, True, False]
        """
        delta = np.asarray(self.delta)
        live = np.asarray(self._accepting, dtype=bool).copy()
        while True:  # backwards from the accepting states, one step a round
            grown: npt.NDArray[np.bool_] = live | live[delta].any(axis=1)
            if (grown == live).all():
                return grown
            live = grown

    def shortest_word(self) -> Word | None:
        """The shortest accepted word (the first in alphabet order), or None if empty.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1]).shortest_word()
        ('a',)
        """
        _, reps = self._classes()
        successors = np.asarray(self._columns(reps), dtype=np.int64)
        codes, _, parent, pclass = _engine.explore(
            self._initial,
            lambda c: successors[c],
            reps.size,
            self.n_states,
        )
        hits = np.flatnonzero(self._accepting[codes])
        if not hits.size:
            return None
        path = _engine.shortest_path(parent, pclass, int(hits[0]))
        return self._alphabet.decode(reps[path])

    def is_empty(self) -> bool:
        """Whether the language is empty."""
        number, _ = _engine.bfs_order(self._compressed()[0], self._initial)
        return not bool(self._accepting[number >= 0].any())

    def counterexample(self, other: DFA) -> Word | None:
        """A shortest word on which the two DFAs disagree, or None if equivalent.

        Among the shortest such words, the first in alphabet order is returned.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> a_first = DFA(alphabet=ab, delta=[[1, 2], [1, 1], [2, 2]], accepting=[1])
        >>> a_first.counterexample(DFA.symbols(ab, [True, False]))
        ('a', 'a')
        """
        _, reps = self._classes(other)
        a = self._columns(reps)
        b = other._columns(reps)
        codes, _, parent, pclass = _engine.explore_product(a, b, self._initial, other._initial)
        differ = (
            self._accepting[codes // other.n_states] != other._accepting[codes % other.n_states]
        )
        hits = np.flatnonzero(differ)
        if not hits.size:
            return None
        path = _engine.shortest_path(parent, pclass, int(hits[0]))
        return self._alphabet.decode(reps[path])

    def equivalent(self, other: DFA) -> bool:
        """Whether the two DFAs accept the same language."""
        return self.counterexample(other) is None

    # -- comparison and display ----------------------------------------------

    def __eq__(self, other: object) -> bool:
        """Structural equality: same alphabet, initial state and tables.

        For minimised DFAs this is language equality; use :meth:`equivalent`
        for DFAs in any form.
        """
        if not isinstance(other, DFA):
            return NotImplemented
        if not (
            self._alphabet == other._alphabet
            and self._initial == other._initial
            and bool(np.array_equal(self._accepting, other._accepting))
        ):
            return False
        # The compressed forms are canonical: equal iff the full tables are.
        table, class_of = self._compressed()
        other_table, other_class_of = other._compressed()
        return bool(np.array_equal(class_of, other_class_of) and np.array_equal(table, other_table))

    def __hash__(self) -> int:
        if self._hash is None:
            table, class_of = self._compressed()
            self._hash = hash(
                (
                    self._alphabet,
                    self._initial,
                    table.shape,
                    table.tobytes(),
                    class_of.tobytes(),
                    self._accepting.tobytes(),
                )
            )
        return self._hash

    def __repr__(self) -> str:
        return (
            f"<DFA {self.n_states} states over {len(self._alphabet)} symbols, "
            f"{int(self._accepting.sum())} accepting>"
        )

    def to_json(self) -> dict[str, Any]:
        """The JSON-ready dict: ``alphabet``, ``states``, ``initial``, ``accepting``, ``delta``.

        Examples
        --------
        >>> ab = Alphabet.events("ab")
        >>> data = DFA(alphabet=ab, delta=[[1, 0], [1, 0]], accepting=[1]).to_json()
        >>> data["states"], data["accepting"], data["delta"]
        (2, [1], [[1, 0], [1, 0]])
        """
        from nmrl.automata.io import dfa_to_json

        return dfa_to_json(self)

    @classmethod
    def from_json(cls, data: str | dict[str, Any]) -> DFA:
        """Rebuild a DFA from :meth:`to_json`'s dict, or its JSON text."""
        from nmrl.automata.io import dfa_from_json

        return dfa_from_json(data)

    def to_dot(self, *, name: str = "dfa") -> str:
        """Graphviz DOT text of the DFA (see :func:`nmrl.automata.io.dfa_to_dot`)."""
        from nmrl.automata.io import dfa_to_dot

        return dfa_to_dot(self, name=name)

    @classmethod
    def from_dot(cls, text: str, *, alphabet: Alphabet) -> DFA:
        """Read DOT text written by :meth:`to_dot` back."""
        from nmrl.automata.io import dfa_from_dot

        return dfa_from_dot(text, alphabet=alphabet)

    def to_networkx(self) -> Any:
        """A ``networkx.MultiDiGraph``: one edge per (state, symbol)."""
        from nmrl.automata.io import dfa_to_networkx

        return dfa_to_networkx(self)
