"""Passive learning by state merging: blue-fringe EDSM and RPNI."""

from __future__ import annotations

import logging
from typing import Literal, NamedTuple

import numpy as np

from nmrl.automata import DFA, Alphabet, Word
from nmrl.errors import LearningError
from nmrl.learn import _merging
from nmrl.learn.sample import PrefixTree, Sample

__all__ = ["Unseen", "edsm", "rpni"]

log = logging.getLogger(__name__)

#: Where a transition that no sample word takes goes: a rejecting sink, or back to its state.
Unseen = Literal["sink", "self-loop"]


def edsm(
    sample: Sample | PrefixTree,
    *,
    max_hypothesis_states: int | None = None,
    retries: int = 0,
    unseen: Unseen = "sink",
    weighted: bool = True,
    search: int = 0,
    consistent_states: int | None = None,
) -> DFA:
    """Learn a DFA from a labelled sample by evidence-driven state merging.

    The prefix tree acceptor of the sample is folded by red/blue (blue-fringe)
    merging: the root is red, the children of red states that are not red are
    blue. Each round scores every blue state's merge with every red state; a
    merge whose folding would put a positive and a negative word in one state
    is invalid. If some blue state merges with no red one, it is promoted to
    red; otherwise the merge with the highest evidence is made. The evidence of
    a merge is the sum, over the pairs of states it folds together that are
    labelled alike, of the smaller of their counts (or 1 per pair when
    ``weighted`` is false: the classic Abbadingo score).

    The result accepts every positive and rejects every negative word of the
    sample. Ties are broken by the length-lexicographic order of the states'
    words, so the same sample always gives the same DFA.

    Parameters
    ----------
    sample : Sample or PrefixTree
        The labelled prefix tree (from a trace store, words or an Abbadingo
        file), or a trace store's :meth:`~nmrl.learn.TraceStore.prefix_tree`,
        read where it lies (no sample is built).
    max_hypothesis_states : int, optional
        Fail if more red states than this are needed (the rejecting sink for
        unseen transitions is not counted).
    retries : int
        On failure, halve the maximum length of the negative words kept and try
        again, at most this many times. ``max_hypothesis_states=20, retries=20`` is the
        policy of Gaon & Brafman's experiments.
    consistent_states : int, optional
        If a retry's DFA labels a left-out negative word wrongly, learn from
        every word again with up to this many states, and return that DFA
        instead if it is found (see :func:`merge_retrying`).
    unseen : {"sink", "self-loop"}
        Where transitions that no sample word takes go.
    weighted : bool
        Weigh the evidence by the counts of the merged states.
    search : int
        If positive, search beyond greedy EDSM: among the first ``search``
        merge decisions, try taking the second-best merge or promoting the
        blue state instead, keep the change that gives the fewest states, and
        repeat from there until no single change helps (hill climbing, at
        most ``search`` rounds). Every run is cut off once it needs as many
        states as the best so far. An early wrong merge is what makes greedy
        EDSM fail on sparse samples; this undoes some of them, at the cost of
        up to 2·search runs per round.

    Returns
    -------
    DFA
        The minimal DFA of the merged automaton.

    Raises
    ------
    LearningError
        If the sample labels a word both ways, or the bound is still exceeded
        after the retries.

    References
    ----------
    K. J. Lang, B. A. Pearlmutter and R. A. Price, "Results of the Abbadingo One
    DFA learning competition and a new evidence-driven state merging
    algorithm", ICGI 1998. Gaon & Brafman (2020), sections 2 and 4, Algorithm 1.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> ab = Alphabet.events("ab")
    >>> words = [((), 0), (("a",), 1), (("b",), 0), (("a", "a"), 0), (("a", "b"), 1),
    ...          (("b", "a"), 1), (("b", "b"), 0), (("a", "b", "a"), 0), (("b", "a", "b"), 1)]
    >>> dfa = edsm(Sample.from_words(ab, words))  # an odd number of a's
    >>> dfa.n_states, dfa.accepts(("b", "a", "b", "b"))
    (2, True)
    """
    if search < 0:
        raise LearningError(f"search must be >= 0, not {search}")
    return _learn(
        sample, _merging.EDSM, max_hypothesis_states, retries, unseen, weighted, search,
        consistent_states,
    )  # fmt: skip


def rpni(
    sample: Sample | PrefixTree,
    *,
    max_hypothesis_states: int | None = None,
    retries: int = 0,
    unseen: Unseen = "sink",
    consistent_states: int | None = None,
) -> DFA:
    """Learn a DFA from a labelled sample with RPNI.

    The same red/blue framework as :func:`edsm`, but in the order of RPNI: the
    first blue state (in length-lexicographic order of its word) merges with
    the first red state it is compatible with, or is promoted when there is
    none. Parameters, result and errors are those of :func:`edsm`.

    References
    ----------
    J. Oncina and P. García, "Inferring regular languages in polynomial updated
    time", 1992.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> ab = Alphabet.events("a")
    >>> dfa = rpni(Sample.from_words(ab, [((), 1), (("a",), 0), (("a", "a"), 1)]))
    >>> [dfa.accepts(("a",) * n) for n in range(5)]
    [True, False, True, False, True]
    """
    return _learn(
        sample, _merging.RPNI, max_hypothesis_states, retries, unseen, False, 0, consistent_states
    )


def _learn(
    sample: Sample | PrefixTree,
    order: int,
    max_hypothesis_states: int | None,
    retries: int,
    unseen: Unseen,
    weighted: bool,
    search: int,
    consistent_states: int | None,
) -> DFA:
    if unseen not in ("sink", "self-loop"):
        raise LearningError(f"unseen must be 'sink' or 'self-loop', not {unseen!r}")
    if max_hypothesis_states is not None and max_hypothesis_states < 1:
        raise LearningError(
            f"max_hypothesis_states must be at least 1, not {max_hypothesis_states}"
        )
    if retries < 0:
        raise LearningError(f"retries must be >= 0, not {retries}")
    if consistent_states is not None and consistent_states < 1:
        raise LearningError(f"consistent_states must be at least 1, not {consistent_states}")
    tree = sample.prefix_tree() if isinstance(sample, Sample) else sample
    learned = merge_retrying(
        tree, order, max_hypothesis_states, retries, unseen, weighted, search,
        consistent_states=consistent_states,
    )  # fmt: skip
    if learned is None:
        raise LearningError(
            f"state merging needed more than max_hypothesis_states={max_hypothesis_states} states"
            + (f" after {retries} retries" if retries else "")
        )
    return learned[0]


def merge_retrying(
    tree: PrefixTree,
    order: int,
    max_hypothesis_states: int | None,
    retries: int,
    unseen: Unseen,
    weighted: bool,
    search: int,
    *,
    conflicts_retry: bool = False,
    consistent_states: int | None = None,
) -> tuple[DFA, int | None] | None:
    """State merging with the retry policy of Gaon & Brafman's experiments:
    on needing more than ``max_hypothesis_states`` states, try again with
    negatives only up to half the length of the longest (then half that),
    up to ``retries`` times. The DFA and the bound on negatives it was
    learned with (None: all of them), or None if every attempt failed.

    A DFA learned with negatives left out may accept some of them. With
    ``consistent_states``, such a DFA gives way to the one state merging
    learns from the whole tree with up to ``consistent_states`` states, if
    that many do: a larger automaton that fits every word rather than a
    smaller one the tree refutes. That run stops, as a failure, once it has
    folded as many pairs of nodes as the attempts before it together, so
    it at most doubles the cost.

    Raises
    ------
    LearningError
        If the tree labels a word both ways, unless ``conflicts_retry``:
        then that attempt fails like one that needed too many states (a
        shorter bound on negatives may leave one of the labels out).
    """
    negative_length: int | None = None
    consistent = consistent_states is not None
    spent = 0  # pairs of nodes folded
    for attempt in range(retries + 1):
        learned, longest, conflict, work = attempt_merging(
            tree, order, max_hypothesis_states, unseen, weighted, search, negative_length
        )
        spent += work
        if conflict is not None:
            message = f"the sample labels the word {conflict!r} both ways"
            if not conflicts_retry:
                raise LearningError(message)
            log.info("state merging, attempt %d of %d: %s", attempt + 1, retries + 1, message)
            consistent &= negative_length is not None  # no DFA fits a word labelled both ways
        elif learned is not None:
            if consistent and negative_length is not None and tree.first_wrong(learned) >= 0:
                fits = attempt_merging(
                    tree, order, consistent_states, unseen, weighted, search, max_work=spent
                ).dfa
                if fits is not None:
                    log.info("state merging: %d states fit every word", fits.n_states)
                    return fits, None
                log.info("state merging: no DFA fits every word within the bounds")
            return learned, negative_length
        else:
            log.info(
                "state merging needed more than %s states (attempt %d of %d)",
                max_hypothesis_states,
                attempt + 1,
                retries + 1,
            )
        negative_length = (longest if negative_length is None else negative_length) // 2
    return None


class Attempt(NamedTuple):
    """What one run of state merging gives (:func:`attempt_merging`)."""

    #: The DFA, or None if the run failed.
    dfa: DFA | None
    #: The length of the tree's longest negative word, for a retry to halve.
    longest: int
    #: A word the tree labels both ways (then no run was made), or None.
    conflict: Word | None
    #: The pairs of nodes the run folded (its cost).
    work: int


def attempt_merging(
    tree: PrefixTree,
    order: int,
    max_hypothesis_states: int | None,
    unseen: Unseen,
    weighted: bool,
    search: int,
    max_negative_length: int | None = None,
    *,
    max_work: int | None = None,
) -> Attempt:
    """One run of state merging on ``tree`` (negatives on words longer than
    ``max_negative_length`` left out). It fails if more than
    ``max_hypothesis_states`` states are needed, if a word is labelled both
    ways, or once it has folded more than ``max_work`` pairs of nodes."""
    count, absent, conflict, longest = tree.counts(max_negative_length)
    if conflict >= 0:
        return Attempt(None, longest, tree.word(conflict), 0)
    bound = tree.n_nodes if max_hypothesis_states is None else max_hypothesis_states
    delta, positive, work = _run(
        tree,
        order,
        weighted,
        bound,
        _merging.GREEDY,
        counts=(count, absent),
        max_work=-1 if max_work is None else max_work,
    )  # fmt: skip  (the run takes the counts over)
    del count
    if not positive.size:
        return Attempt(None, longest, None, work)
    if search:
        delta, positive, more = _search(
            tree, weighted, search, delta, positive, max_negative_length
        )
        work += more
    return Attempt(_automaton(tree.alphabet, delta, positive, unseen), longest, None, work)


def _run(
    sample: Sample | PrefixTree,
    order: int,
    weighted: bool,
    bound: int,
    plan: np.ndarray,
    check: bool = False,
    most_deps: int = _merging.MOST_DEPS,
    room: int = _merging.FIRST_ROOM,
    max_negative_length: int | None = None,
    counts: tuple[np.ndarray, int] | None = None,
    max_work: int = -1,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The red states' transitions (red indices, -1 where none) and positive
    counts, in promotion order, empty arrays if ``bound`` states do not do;
    and the pairs of nodes folded. The sample must have no conflicts (the
    kernel keeps one signed count a node). ``counts``: those of
    :meth:`PrefixTree.counts`, if already made (the run changes them).
    ``check``, ``most_deps``, ``room`` and ``max_work``: see
    :func:`~nmrl.learn._merging.blue_fringe`."""
    tree = sample.prefix_tree() if isinstance(sample, Sample) else sample
    if counts is None:
        count, absent = tree.counts(max_negative_length)[:2]
    else:
        count, absent = counts
    _, delta, positive, work = _merging.blue_fringe(
        tree.parent,
        tree.first,
        tree.after,
        tree.symbol,
        count,
        absent,
        len(tree.alphabet),
        order,
        weighted,
        bound,
        plan,
        check,
        most_deps,
        room,
        max_work,
    )
    return delta, positive, int(work)


def warm_up(symbols: int = 2) -> None:
    """Compile the merging kernels (or load them from numba's cache) on tiny
    samples over ``symbols`` symbols, through the calls :func:`edsm` makes:
    numba compiles one version per type signature (a sample's symbols are
    int8 up to 127 symbols, int16 up to 32,767), and a call that left out a
    default argument would compile a version no later call uses.

    Examples
    --------
    >>> warm_up()
    """
    from nmrl.learn.trace_store import TraceStore

    alphabet = Alphabet.events([f"s{i}" for i in range(max(symbols, 2))])
    a, b = alphabet.symbols[:2]
    sample = Sample.from_words(alphabet, [((a,), True), ((b,), False)])
    _run(sample, _merging.EDSM, True, 10, _merging.GREEDY)
    store = TraceStore(alphabet)  # (its symbols and counts are a sample's types)
    store.add((a, b), [None, "r"])
    _run(store.prefix_tree("r"), _merging.EDSM, True, 10, _merging.GREEDY)


def _search(
    tree: PrefixTree,
    weighted: bool,
    depth: int,
    delta: np.ndarray,
    positive: np.ndarray,
    max_negative_length: int | None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """Hill climbing over plans that divert some of the first merge
    decisions; the best transitions and counts, and the pairs folded."""
    plan = np.zeros(depth, dtype=np.int8)
    best = (delta, positive)
    work = 0
    for _ in range(depth):
        improved: tuple[np.ndarray, tuple[np.ndarray, np.ndarray]] | None = None
        for decision in np.flatnonzero(plan == 0):
            for move in (1, 2):
                candidate = plan.copy()
                candidate[decision] = move
                bound = (improved[1] if improved else best)[1].size - 1
                tried, counts, folded = _run(
                    tree, _merging.EDSM, weighted, bound, candidate,
                    max_negative_length=max_negative_length,
                )  # fmt: skip
                work += folded
                if counts.size:
                    improved = (candidate, (tried, counts))
        if improved is None:
            break
        plan, best = improved
        log.info("EDSM search: %d states with plan %s", best[1].size, plan.tolist())
    return best[0], best[1], work


def _automaton(alphabet: Alphabet, delta: np.ndarray, positive: np.ndarray, unseen: Unseen) -> DFA:
    n_red, k = delta.shape
    missing = delta < 0
    accepting = positive > 0
    if missing.any():
        if unseen == "sink":
            delta = np.vstack([np.where(missing, n_red, delta), np.full((1, k), n_red)])
            accepting = np.append(accepting, False)
        else:
            delta = np.where(missing, np.arange(n_red)[:, None], delta)
    return DFA._make(alphabet, delta, 0, accepting).minimize()
