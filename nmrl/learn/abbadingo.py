"""The Abbadingo file format, and Abbadingo-style learning problems."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from nmrl._files import read_input
from nmrl.automata import DFA, Alphabet, Seed, Word, max_states, random_dfa
from nmrl.errors import FormatError, LearningError, shorten
from nmrl.learn.sample import Sample

__all__ = [
    "MAX_ABBADINGO_SYMBOLS",
    "AbbadingoProblem",
    "abbadingo_alphabet",
    "abbadingo_problem",
    "abbadingo_sample",
    "read_abbadingo",
    "write_abbadingo",
]

#: A labelled word of an Abbadingo file: 1 accepted, 0 rejected, -1 unknown.
Row = tuple[Word, int]


#: The largest alphabet an Abbadingo header may declare.
MAX_ABBADINGO_SYMBOLS = 1 << 16


def abbadingo_alphabet(k: int) -> Alphabet:
    """The events alphabet ``0 … k-1`` that Abbadingo files use.

    Examples
    --------
    >>> abbadingo_alphabet(2).symbols
    ('0', '1')
    """
    if not 1 <= k <= MAX_ABBADINGO_SYMBOLS:
        raise FormatError(f"an alphabet has 1 to {MAX_ABBADINGO_SYMBOLS:,} symbols, not {k:,}")
    return Alphabet.events([str(i) for i in range(k)])


def read_abbadingo(source: str | Path, *, text: str | None = None) -> tuple[Alphabet, list[Row]]:
    """Read an Abbadingo file: a ``N K`` header, then ``label length s1 … sn`` lines.

    Parameters
    ----------
    source : str or Path
        The file to read, or only its name for messages when ``text`` is given.
    text : str, optional
        The file's content.

    Returns
    -------
    alphabet : Alphabet
        ``abbadingo_alphabet(K)``.
    rows : list of (word, label)
        Labels are 1, 0 or -1 (unknown).

    Raises
    ------
    FormatError
        Naming the file and line of what is malformed.

    Examples
    --------
    >>> ab, rows = read_abbadingo("train", text="2 2\\n1 3 0 1 1\\n0 0\\n")
    >>> rows
    [(('0', '1', '1'), 1), ((), 0)]
    """
    name = str(source)
    if text is None:
        text = read_input(source, what="sample file")
    lines = [(i, line.split()) for i, line in enumerate(text.splitlines(), 1) if line.strip()]
    if not lines:
        raise FormatError("empty file: expected a header 'N K'", where=name)
    head_line, head = lines[0]
    values = _ints(head, f"{name}:{head_line}", "the header 'N K'")
    if len(values) != 2 or values[0] < 0 or not 1 <= values[1] <= MAX_ABBADINGO_SYMBOLS:
        raise FormatError(
            f"the header must be 'N K' with N >= 0 and 1 <= K <= {MAX_ABBADINGO_SYMBOLS:,}, "
            f"not {shorten(' '.join(head))!r}",
            where=f"{name}:{head_line}",
        )
    n, k = values
    alphabet = abbadingo_alphabet(k)
    symbols = alphabet.symbols
    rows: list[Row] = []
    first_seen: dict[tuple[int, ...], tuple[int, int]] = {}
    for number, fields in lines[1:]:
        where = f"{name}:{number}"
        values = _ints(fields, where, "a line 'label length s1 ... sn'")
        if len(values) < 2:
            raise FormatError("a line needs a label and a length", where=where)
        label, length, word = values[0], values[1], values[2:]
        if label not in (-1, 0, 1):
            raise FormatError(f"the label must be 1, 0 or -1, not {label}", where=where)
        if length != len(word):
            raise FormatError(
                f"the length says {length} but {len(word)} symbols follow", where=where
            )
        bad = [s for s in word if not 0 <= s < k]
        if bad:
            raise FormatError(f"symbol {bad[0]} is not in 0..{k - 1}", where=where)
        if label != -1:
            key = tuple(word)
            seen = first_seen.setdefault(key, (label, number))
            if seen[0] != label:
                raise FormatError(
                    f"the word {shorten(' '.join(fields[2:]) or '(empty)')!r} is labelled {label} "
                    f"here and {seen[0]} at line {seen[1]}",
                    where=where,
                )
        rows.append((tuple(symbols[s] for s in word), label))
    if len(rows) != n:
        raise FormatError(
            f"the header announces {n} words but the file has {len(rows)}", where=name
        )
    return alphabet, rows


def _ints(fields: Sequence[str], where: str, what: str) -> list[int]:
    try:
        return [int(f) for f in fields]
    except ValueError:
        raise FormatError(
            f"expected integers in {what}, got {shorten(' '.join(fields))!r}", where=where
        ) from None


def write_abbadingo(alphabet: Alphabet, rows: Iterable[tuple[Word, int | bool]]) -> str:
    """The Abbadingo text of labelled words (labels 1, 0, -1; bools are 1 or 0).

    Examples
    --------
    >>> print(write_abbadingo(abbadingo_alphabet(2), [(("1", "0"), True), ((), -1)]), end="")
    2 2
    1 2 1 0
    -1 0
    """
    rows = list(rows)
    lines = [f"{len(rows)} {len(alphabet)}"]
    for word, label in rows:
        indices = alphabet.encode(word).tolist()
        lines.append(" ".join(map(str, [int(label), len(indices), *indices])))
    return "\n".join(lines) + "\n"


def abbadingo_sample(alphabet: Alphabet, rows: Iterable[tuple[Word, int]]) -> Sample:
    """The sample of the labelled rows (rows labelled -1 are left out)."""
    return Sample.from_words(alphabet, ((w, label == 1) for w, label in rows if label != -1))


@dataclass(frozen=True)
class AbbadingoProblem:
    """A target DFA with training and test sets drawn as in the Abbadingo One competition.

    Attributes
    ----------
    target : DFA
        The minimal target.
    train, test : list of (word, label)
        Disjoint sets of words labelled 1 or 0 by the target.
    """

    target: DFA
    train: list[Row]
    test: list[Row]

    @property
    def sample(self) -> Sample:
        """The training set as a sample."""
        return abbadingo_sample(self.target.alphabet, self.train)

    def accuracy(self, dfa: DFA) -> float:
        """The fraction of the test set that ``dfa`` labels as the target does."""
        right = sum(dfa.accepts(w) == bool(label) for w, label in self.test)
        return right / len(self.test) if self.test else 1.0


def abbadingo_problem(
    n: int, n_train: int, *, n_test: int = 1800, k: int = 2, seed: Seed = None
) -> AbbadingoProblem:
    """An Abbadingo-style problem with a target of about ``n`` states.

    As in the competition: a random DFA of ⌈4n/3⌉ states with random accepting
    states is minimised and kept only if its depth (the longest shortest path
    from the initial state) is exactly 2·log2(n) − 2; then training and test
    words are drawn uniformly, without replacement, from all words of length
    0 to 2·log2(n) + 3.

    Parameters
    ----------
    n : int
        The nominal target size (a power of 2 in the competition).
    n_train : int
        The number of training words.
    n_test : int
        The number of test words (1800 in the competition).
    k : int
        The alphabet size (2 in the competition).
    seed : int, Generator or None
        The source of randomness.

    References
    ----------
    Lang, Pearlmutter and Price (1998), section 2.

    Examples
    --------
    >>> problem = abbadingo_problem(16, 200, n_test=100, seed=1)
    >>> len(problem.train), len(problem.test), problem.accuracy(problem.target)
    (200, 100, 1.0)
    """
    if n < 2:
        raise LearningError(f"the target size must be at least 2, not {n}")
    if math.ceil(4 * n / 3) > max_states():
        raise LearningError(
            f"a target of about {n:,} states is drawn from {math.ceil(4 * n / 3):,}, more "
            f"than the state limit of {max_states():,}"
        )
    rng = np.random.default_rng(seed)
    alphabet = abbadingo_alphabet(k)
    depth = round(2 * math.log2(n)) - 2
    while True:
        target = random_dfa(alphabet, math.ceil(4 * n / 3), seed=rng, minimal=True)
        if _depth(target) == depth:
            break
    length = round(2 * math.log2(n)) + 3
    total = sum(k**i for i in range(length + 1))
    if n_train + n_test > total:
        raise LearningError(f"only {total} words are at most {length} long")
    chosen = rng.choice(total, size=n_train + n_test, replace=False)
    words = [_word(int(i), k, alphabet) for i in chosen]
    rows = [(w, int(target.accepts(w))) for w in words]
    return AbbadingoProblem(target, rows[:n_train], rows[n_train:])


def _depth(dfa: DFA) -> int:
    dist = np.full(dfa.n_states, -1)
    dist[dfa.initial] = 0
    frontier = [dfa.initial]
    while frontier:
        nxt = []
        for q in frontier:
            for t in dfa.delta[q].tolist():
                if dist[t] < 0:
                    dist[t] = dist[q] + 1
                    nxt.append(t)
        frontier = nxt
    return int(dist.max())


def _word(index: int, k: int, alphabet: Alphabet) -> Word:
    """The ``index``-th word in length-lexicographic order."""
    length = 0
    while index >= k**length:
        index -= k**length
        length += 1
    digits = []
    for _ in range(length):
        index, digit = divmod(index, k)
        digits.append(digit)
    return alphabet.decode(reversed(digits))
