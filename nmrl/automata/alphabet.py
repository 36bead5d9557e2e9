"""Finite, ordered alphabets of symbols.

A symbol is the set of atomic propositions true at one step. Two kinds exist:

* an *events* alphabet, where each step emits exactly one event: its symbols are
  the event names (a symbol ``"a1"`` is the proposition set ``{"a1"}``);
* a *propositions* alphabet over ``p1 ... pn``: its symbols are all ``2**n``
  subsets, ordered by binary counting in declaration order (bit ``i`` is the
  ``i``-th proposition; the empty set first).

DFAs index symbols by their position in the alphabet.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Literal

import numpy as np
import numpy.typing as npt

from nmrl.errors import AlphabetError, shorten

__all__ = ["MAX_PROPOSITIONS", "Alphabet", "Symbol"]

#: A symbol as users write it: an event name, or a set of true propositions.
Symbol = str | frozenset[str]

#: The largest number of propositions of a propositions alphabet (2**16 symbols).
MAX_PROPOSITIONS = 16

Kind = Literal["events", "propositions"]


class Alphabet:
    """A finite, ordered set of symbols.

    Build one with :meth:`events` or :meth:`propositions`.

    Parameters
    ----------
    kind : {"events", "propositions"}
        What a step emits: exactly one event, or a set of true propositions.
    names : sequence of str
        The event names, or the proposition names, in declaration order.

    Raises
    ------
    AlphabetError
        If there are no names, a name repeats, or is empty.

    Examples
    --------
    >>> ab = Alphabet.events(["a1", "a2", "a3"])
    >>> len(ab), ab[1], ab.index("a3")
    (3, 'a2', 2)
    >>> pq = Alphabet.propositions(["p", "q"])
    >>> [pq.display(i) for i in range(len(pq))]
    ['{}', '{p}', '{q}', '{p,q}']
    >>> pq.index({"q", "p"})
    3
    >>> pq.holds("q").tolist()
    [False, False, True, True]
    """

    __slots__ = ("_hash", "_index", "_kind", "_names", "_symbols")

    def __init__(self, *, kind: Kind, names: Sequence[str]) -> None:
        if kind not in ("events", "propositions"):
            raise AlphabetError(f"alphabet kind must be 'events' or 'propositions', not {kind!r}")
        names = tuple(names)
        if not names:
            raise AlphabetError("an alphabet needs at least one name")
        for name in names:
            if not isinstance(name, str) or not name:
                raise AlphabetError(f"alphabet names must be non-empty strings, not {name!r}")
        seen: set[str] = set()
        for name in names:
            if name in seen:
                raise AlphabetError(f"name {name!r} is declared twice in the alphabet")
            seen.add(name)
        if kind == "propositions" and len(names) > MAX_PROPOSITIONS:
            raise AlphabetError(
                f"a propositions alphabet has at most {MAX_PROPOSITIONS} propositions "
                f"(2**{MAX_PROPOSITIONS} symbols), not {len(names)}"
            )
        self._kind: Kind = kind
        self._names = names
        symbols: tuple[Symbol, ...]
        if kind == "events":
            symbols = names
        else:
            symbols = tuple(
                frozenset(p for bit, p in enumerate(names) if code >> bit & 1)
                for code in range(1 << len(names))
            )
        self._symbols = symbols
        self._index: dict[Symbol, int] = {s: i for i, s in enumerate(symbols)}
        self._hash = hash((kind, names))

    @classmethod
    def events(cls, names: Iterable[str]) -> Alphabet:
        """The alphabet whose symbols are the given events, in order.

        Examples
        --------
        >>> Alphabet.events("abc").symbols
        ('a', 'b', 'c')
        """
        return cls(kind="events", names=tuple(names))

    @classmethod
    def propositions(cls, names: Iterable[str]) -> Alphabet:
        """The alphabet of all subsets of the given propositions.

        Examples
        --------
        >>> len(Alphabet.propositions(["p", "q", "r"]))
        8
        """
        return cls(kind="propositions", names=tuple(names))

    @property
    def kind(self) -> Kind:
        """``"events"`` or ``"propositions"``."""
        return self._kind

    @property
    def names(self) -> tuple[str, ...]:
        """The declared names (events or propositions), in declaration order."""
        return self._names

    @property
    def atoms(self) -> tuple[str, ...]:
        """The atomic propositions a formula may use (the same as :attr:`names`)."""
        return self._names

    @property
    def symbols(self) -> tuple[Symbol, ...]:
        """All symbols in order: event names, or frozensets of true propositions."""
        return self._symbols

    def __len__(self) -> int:
        return len(self._symbols)

    def __iter__(self) -> Iterator[Symbol]:
        return iter(self._symbols)

    def __getitem__(self, i: int) -> Symbol:
        return self._symbols[i]

    def __contains__(self, symbol: object) -> bool:
        try:
            self.index(symbol)  # type: ignore[arg-type]
        except AlphabetError:
            return False
        return True

    def index(self, symbol: Symbol | Iterable[str]) -> int:
        """The position of a symbol.

        For an events alphabet the symbol is an event name (or the one-element
        set of it); for a propositions alphabet it is any iterable of the true
        propositions.

        Raises
        ------
        AlphabetError
            If the symbol is not in the alphabet.
        """
        try:
            return self._index[symbol]  # type: ignore[index]
        except (KeyError, TypeError):
            pass
        if self._kind == "events":
            if not isinstance(symbol, str):
                try:
                    items = list(symbol)
                except TypeError:
                    items = []
                if len(items) == 1 and items[0] in self._index:
                    return self._index[items[0]]
            raise AlphabetError(
                f"{symbol!r} is not an event of the alphabet {{{' '.join(self._names)}}}"
            )
        if isinstance(symbol, str):
            raise AlphabetError(
                f"a symbol of a propositions alphabet is a set of propositions, not {symbol!r}"
            )
        try:
            props = frozenset(symbol)
        except TypeError:
            raise AlphabetError(f"{symbol!r} is not a set of propositions") from None
        try:
            return self._index[props]
        except KeyError:
            unknown = sorted(props - set(self._names))
            raise AlphabetError(
                f"unknown propositions {unknown} (declared: {' '.join(self._names)})"
            ) from None

    def encode(self, word: Iterable[Symbol | Iterable[str]]) -> npt.NDArray[np.int32]:
        """The symbol indices of a word, as an ``int32`` array.

        Examples
        --------
        >>> Alphabet.events(["x", "y"]).encode(("y", "x", "y")).tolist()
        [1, 0, 1]
        """
        return np.fromiter((self.index(s) for s in word), dtype=np.int32)

    def decode(self, indices: Iterable[int]) -> tuple[Symbol, ...]:
        """The word whose symbol indices are given.

        Examples
        --------
        >>> Alphabet.events(["x", "y"]).decode([1, 1, 0])
        ('y', 'y', 'x')
        """
        return tuple(map(self._symbols.__getitem__, map(int, indices)))

    def propositions_of(self, i: int) -> frozenset[str]:
        """The set of propositions true in the ``i``-th symbol.

        Examples
        --------
        >>> Alphabet.events(["x", "y"]).propositions_of(1)
        frozenset({'y'})
        """
        symbol = self._symbols[i]
        return frozenset((symbol,)) if isinstance(symbol, str) else symbol

    def holds(self, atom: str) -> npt.NDArray[np.bool_]:
        """A boolean mask over the symbols: where ``atom`` holds.

        Raises
        ------
        AlphabetError
            If ``atom`` is not declared.
        """
        if atom not in self._names:
            raise AlphabetError(f"{atom!r} is not declared in the alphabet")
        bit = self._names.index(atom)
        if self._kind == "events":
            mask = np.zeros(len(self), dtype=bool)
            mask[bit] = True
            return mask
        codes = np.arange(len(self))
        return (codes >> bit & 1).astype(bool)

    def display(self, i: int) -> str:
        """A short human-readable name of the ``i``-th symbol (``a1``, ``{p,q}``)."""
        symbol = self._symbols[i]
        if isinstance(symbol, str):
            return symbol
        return "{" + ",".join(p for p in self._names if p in symbol) + "}"

    def to_json(self) -> list[str] | list[list[str]]:
        """The JSON form: event names, or each symbol as its sorted propositions.

        Examples
        --------
        >>> Alphabet.propositions(["q", "p"]).to_json()
        [[], ['q'], ['p'], ['p', 'q']]
        """
        if self._kind == "events":
            return list(self._names)
        return [sorted(s) for s in self._symbols]  # type: ignore[arg-type]

    @classmethod
    def from_json(cls, data: object) -> Alphabet:
        """Rebuild an alphabet from :meth:`to_json`'s form.

        Raises
        ------
        FormatError
            If ``data`` is not such a list.
        """
        from nmrl.errors import FormatError

        if not isinstance(data, list) or not data:
            raise FormatError("an alphabet is a non-empty list", where="alphabet")
        if all(isinstance(s, str) for s in data):
            try:
                return cls.events(data)
            except AlphabetError as exc:
                raise FormatError(str(exc), where="alphabet") from None
        if not all(isinstance(s, list) and all(isinstance(p, str) for p in s) for s in data):
            raise FormatError(
                "alphabet entries are all event names or all lists of propositions",
                where="alphabet",
            )
        n = len(data).bit_length() - 1
        if len(data) != 1 << n or n == 0:
            raise FormatError(
                f"a propositions alphabet has 2**n symbols, not {len(data)}", where="alphabet"
            )
        names = []
        for bit in range(n):
            single = data[1 << bit]
            if len(single) != 1:
                raise FormatError(
                    f"symbol {1 << bit} must be the single proposition of bit {bit}",
                    where="alphabet",
                )
            names.append(single[0])
        try:
            alphabet = cls.propositions(names)
        except AlphabetError as exc:
            raise FormatError(str(exc), where="alphabet") from None
        if alphabet.to_json() != [sorted(s) for s in data]:
            raise FormatError(
                "the symbols of a propositions alphabet must be listed in binary counting order",
                where="alphabet",
            )
        return alphabet

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Alphabet):
            return NotImplemented
        return self._kind == other._kind and self._names == other._names

    def __hash__(self) -> int:
        return self._hash

    def describe(self, width: int = 80) -> str:
        """The kind and the names, as a spec declares them, cut to about ``width`` characters.

        Examples
        --------
        >>> Alphabet.events(["a", "b"]).describe()
        'events {a b}'
        """
        return f"{self._kind} {{{shorten(' '.join(self._names), width)}}}"

    def __repr__(self) -> str:
        return f"Alphabet.{self._kind}({list(self._names)!r})"
