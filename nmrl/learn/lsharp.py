"""L#: active learning by apartness on an observation tree (Vaandrager et al. 2022)."""

from __future__ import annotations

from collections import deque

import numpy as np

from nmrl.learn.active import ActiveLearner, Algorithm, IWord

__all__ = ["LSharp"]

#: A node's label not known yet.
_UNKNOWN = -1


class _Tree:
    """The observation tree: every word asked, as a trie of nodes with labels.

    Node 0 is the empty word. ``child[n * k + a]`` is the node of word(n)·a,
    or -1; ``label[n]`` is 1 (accepted), 0 (rejected) or -1 (not known: a
    prefix of an asked word that was never asked itself).
    """

    def __init__(self, k: int) -> None:
        self.k = k
        self.child: list[int] = [-1] * k
        self.parent: list[int] = [-1]
        self.symbol: list[int] = [-1]
        self.label: list[int] = [_UNKNOWN]

    def node(self, word: IWord) -> int:
        """The node of ``word``, made (with its prefixes) if not there."""
        k, child, n = self.k, self.child, 0
        for a in word:
            m = child[n * k + a]
            if m < 0:
                m = len(self.parent)
                child[n * k + a] = m
                child.extend([-1] * k)
                self.parent.append(n)
                self.symbol.append(a)
                self.label.append(_UNKNOWN)
            n = m
        return n

    def find(self, word: IWord, start: int = 0) -> int:
        """The node of ``word`` read from ``start`` (the root), or -1."""
        k, child, n = self.k, self.child, start
        for a in word:
            n = child[n * k + a]
            if n < 0:
                return -1
        return n

    def set_label(self, node: int, value: bool) -> bool:
        """Label ``node``; False if it was labelled (the learner's cache never
        labels a word both ways)."""
        if self.label[node] != _UNKNOWN:
            return False
        self.label[node] = int(value)
        return True

    def word(self, node: int) -> IWord:
        out = []
        while node > 0:
            out.append(self.symbol[node])
            node = self.parent[node]
        return tuple(reversed(out))

    def witness(self, p: int, q: int) -> IWord | None:
        """A shortest word w with p·w and q·w both labelled, and differently:
        the evidence that ``p`` and ``q`` are apart; None if there is none yet."""
        k, child, label = self.k, self.child, self.label
        pairs = [(p, q)]
        back = [(-1, -1)]
        at = 0
        while at < len(pairs):
            x, y = pairs[at]
            lx, ly = label[x], label[y]
            if lx != ly and lx != _UNKNOWN and ly != _UNKNOWN:
                out = []
                while at > 0:
                    at, a = back[at]
                    out.append(a)
                return tuple(reversed(out))
            bx, by = x * k, y * k
            for a in range(k):
                cx, cy = child[bx + a], child[by + a]
                if cx >= 0 and cy >= 0:
                    pairs.append((cx, cy))
                    back.append((at, a))
            at += 1
        return None


class LSharp(ActiveLearner):
    """L#, driven from outside: states are told apart by what the tree of asked words shows.

    The learner keeps every answer in an observation tree. Its *basis* is a set
    of tree nodes pairwise *apart* (some suffix takes them to labelled nodes
    labelled differently), its *frontier* the basis nodes' children outside
    it. It promotes a frontier node apart from the whole basis, asks the
    basis's missing children, and asks each frontier node that could still be
    two or more basis nodes a suffix that tells them apart. When every frontier
    node has one candidate, the basis and that identification are the
    hypothesis. It is checked against the whole tree first, and conjectured
    only if it agrees; a word it gets wrong, from the tree or from the
    teacher, is cut by the paper's binary search down to one frontier node
    shown apart from the state it was taken for. No row is ever queried on
    every suffix, as in an observation table, and nothing told is discarded,
    as in a discrimination tree.

    Which suffix a frontier node is asked depends on what an answer labels.
    Alone, the answer labels the word: the suffix is the witness of two
    candidates that splits all of them most evenly. With a trace store whose
    answers label every prefix (an episode that acts the word out, a
    :class:`~nmrl.learn.DFATeacher` given the store), the suffix is built a
    symbol at a time so that its prefixes' labels split the candidates as far
    as the tree shows them, so one query does the work of an adaptive
    distinguishing sequence; and a new frontier node is asked, in the same
    query, the suffix that best splits the whole basis. A frontier node that
    such a query shows apart from every candidate is a new state found without
    an equivalence query.

    The interface, the trace-store option and the guarantees on equivalence
    queries are those of :class:`~nmrl.learn.LStar`; all queries of a step
    (the missing children, one separating word per unidentified frontier
    node, a search step) are handed out together, so answers may come in any
    order. With a trace store, the labels of an asked word's prefixes found
    in the store go into the tree too.

    Parameters
    ----------
    alphabet : Alphabet
        The symbols of the target language.
    store : TraceStore, optional
        A trace store consulted before each membership query is handed out.
    reward : str, optional
        The reward type learned from ``store``.

    References
    ----------
    F. Vaandrager, B. Garhewal, J. Rot and T. Wißmann, "A new approach for
    active automata learning based on apartness", TACAS 2022.

    Examples
    --------
    >>> from nmrl.automata import Alphabet, DFA
    >>> from nmrl.learn import DFATeacher, learn
    >>> ab = Alphabet.events("ab")
    >>> target = DFA(alphabet=ab, delta=[[1, 0], [2, 0], [2, 2]], accepting=[2])
    >>> learner = LSharp(ab)
    >>> learn(learner, DFATeacher(target)) == target.minimize()
    True
    >>> learner.stats.membership_queries, learner.stats.equivalence_queries
    (8, 2)
    """

    def _run(self) -> Algorithm:
        k = self._k
        tree = _Tree(k)
        basis: list[int] = [0]
        is_basis: dict[int, int] = {0: 0}  # node -> basis index
        access: list[IWord] = [()]
        # Per frontier node: the basis indices it is not (yet) apart from, and
        # how many basis nodes it has been compared with; per basis index, the
        # frontier nodes that have it as a candidate. A pair is compared whole
        # once; after that, each new label is checked against the pairs it
        # could make apart (apartness lasts).
        candidates: dict[int, list[int]] = {}
        compared: dict[int, int] = {}
        holders: dict[int, set[int]] = {0: set()}
        # Known witnesses between basis nodes (they stay apart for good).
        witnesses: dict[tuple[int, int], IWord] = {}

        def labelled(node: int, value: bool) -> None:
            """Label ``node`` and drop the candidates the label shows apart:
            for each ancestor a with node = a·w, a frontier node's candidates
            b with b·w labelled otherwise, or a basis node's holders f with
            f·w labelled otherwise."""
            if not tree.set_label(node, value):
                return
            label, parent, symbol = tree.label, tree.parent, tree.symbol
            other = 1 - int(value)

            def differs(start: int, w: IWord) -> bool:
                m = tree.find(w, start)
                return m >= 0 and label[m] == other

            path: list[int] = []
            a = node
            while True:
                cands = candidates.get(a)
                if cands:
                    w = tuple(reversed(path))
                    for c in [c for c in cands if differs(basis[c], w)]:
                        cands.remove(c)
                        holders[c].discard(a)
                b = is_basis.get(a)
                if b is not None and holders[b]:
                    w = tuple(reversed(path))
                    for f in [f for f in holders[b] if differs(f, w)]:
                        candidates[f].remove(b)
                        holders[b].discard(f)
                if a == 0:
                    return
                path.append(symbol[a])
                a = parent[a]

        def add(words: tuple[IWord, ...]) -> None:
            for word in words:
                node = tree.node(word)
                labelled(node, self._cache[word])
                if self._store is not None:  # prefixes the store labels come free
                    n = tree.parent[node]
                    for length in range(len(word) - 1, -1, -1):
                        if tree.label[n] == _UNKNOWN and self._known(word[:length]):
                            labelled(n, self._cache[word[:length]])
                        n = tree.parent[n]

        def refresh() -> None:
            """New frontier nodes, and new basis nodes, compared whole."""
            for b_node in basis:
                base = b_node * k
                for a in range(k):
                    f = tree.child[base + a]
                    if f >= 0 and f not in is_basis and f not in candidates:
                        candidates[f] = []
                        compared[f] = 0
            for f, cands in candidates.items():
                for b in range(compared[f], len(basis)):
                    if tree.witness(f, basis[b]) is None:
                        cands.append(b)
                        holders[b].add(f)
                compared[f] = len(basis)

        def witness(b1: int, b2: int) -> IWord:
            key = (min(b1, b2), max(b1, b2))
            w = witnesses.get(key)
            if w is None:
                w = tree.witness(basis[b1], basis[b2])
                assert w is not None, "basis nodes are apart"
                witnesses[key] = w
            return w

        best_for_basis: dict[int, IWord] = {}

        def separating(cands: list[int]) -> IWord:
            """Of the witnesses between some of ``cands``, the one whose labels
            after them split ``cands`` most evenly (ties: the shortest)."""
            if len(cands) == len(basis) and len(basis) in best_for_basis:
                return best_for_basis[len(basis)]
            best: IWord = ()
            best_score = (len(cands) + 1, 0)
            pool = cands[:8]
            for i, b1 in enumerate(pool):
                for b2 in pool[i + 1 :]:
                    w = witness(b1, b2)
                    groups = [0, 0, 0]
                    for b in cands:
                        n = tree.find(access[b] + w)
                        groups[tree.label[n] if n >= 0 else _UNKNOWN] += 1
                    score = (max(groups[0], groups[1]) + groups[2], len(w))
                    if score < best_score:
                        best, best_score = w, score
            if len(cands) == len(basis):
                best_for_basis[len(basis)] = best
            return best

        def preset(cands: list[int]) -> IWord:
            """A word whose prefixes' labels tell ``cands`` apart as far as the
            tree shows them: one symbol at a time, the symbol after which the
            known labels split the candidates left alike most, or, where no
            symbol does, a witness of two of them. (With prefix labels, one
            query of it is an adaptive distinguishing sequence run to its end.)"""
            child, label = tree.child, tree.label
            at = {c: basis[c] for c in cands}
            classes = [list(cands)]
            word: list[int] = []
            limit = 4 * len(basis) + 4
            while len(word) < limit:
                classes = [cl for cl in classes if len(cl) > 1]
                if not classes:
                    break
                best_a, best_split = -1, 0
                for a in range(k):
                    split = 0
                    for cl in classes:
                        g = [0, 0]
                        for c in cl:
                            n = at[c]
                            if n >= 0:
                                m = child[n * k + a]
                                if m >= 0 and label[m] >= 0:
                                    g[label[m]] += 1
                        split += min(g)
                    if split > best_split:
                        best_a, best_split = a, split
                if best_a >= 0:
                    step: IWord = (best_a,)
                else:
                    step = ()
                    for cl in classes:
                        xs = [c for c in cl if at[c] >= 0]
                        for i, x in enumerate(xs):
                            for y in xs[i + 1 :]:
                                w = tree.witness(at[x], at[y])
                                if w and (not step or len(w) < len(step)):
                                    step = w
                    if not step:
                        break
                for a in step:
                    word.append(a)
                    new: list[list[int]] = []
                    for cl in classes:
                        parts: list[list[int]] = [[], [], []]
                        for c in cl:
                            n = at[c]
                            m = child[n * k + a] if n >= 0 else -1
                            at[c] = m
                            parts[label[m] if m >= 0 else 2].append(c)
                        new.extend(x for x in parts if x)
                    classes = new
            return tuple(word)

        def hypothesis() -> tuple[list[list[int]], list[bool]]:
            delta = []
            for b_node in basis:
                row = []
                for a in range(k):
                    f = tree.child[b_node * k + a]
                    row.append(is_basis[f] if f in is_basis else candidates[f][0])
                delta.append(row)
            return delta, [tree.label[b] == 1 for b in basis]

        def conflict(delta: list[list[int]], accepting: list[bool]) -> IWord | None:
            """A shortest tree word the hypothesis labels otherwise than the tree."""
            queue = deque([(0, 0)])
            while queue:
                n, q = queue.popleft()
                if tree.label[n] != _UNKNOWN and (tree.label[n] == 1) != accepting[q]:
                    return tree.word(n)
                base, row = n * k, delta[q]
                for a in range(k):
                    c = tree.child[base + a]
                    if c >= 0:
                        queue.append((c, row[a]))
            return None

        def run(delta: list[list[int]], word: IWord) -> int:
            q = 0
            for a in word:
                q = delta[q][a]
            return q

        # With a store, an answer labels its word's prefixes too (an episode,
        # a teacher given the store): a word is then chosen for what all its
        # prefixes tell; without, for what its own label tells.
        tell = preset if self._store is not None else separating

        yield ((),)
        add(((),))
        while True:
            refresh()
            # Promotion: a frontier node apart from the whole basis joins it.
            new = [f for f, cands in candidates.items() if not cands]
            if new:
                _, word, f = min((len(w), w, n) for n in new for w in (tree.word(n),))
                if tree.label[f] == _UNKNOWN:  # told apart by its suffixes alone
                    yield (word,)
                    add((word,))
                is_basis[f] = len(basis)
                holders[len(basis)] = set()
                basis.append(f)
                access.append(word)
                del candidates[f], compared[f]
                continue
            # Extension: the basis nodes' missing children are asked, each
            # with the suffix that best tells the basis apart.
            missing = [
                (b, a)
                for b, node in enumerate(basis)
                for a in range(k)
                if tree.child[node * k + a] < 0
            ]
            if missing:
                suffix = tell(list(range(len(basis)))) if len(basis) > 1 else ()
                words = tuple(access[b] + (a,) + suffix for b, a in missing)
                yield words
                add(words)
                continue
            # Separation: each frontier node with two or more candidates is
            # asked a suffix that tells some of them apart.
            open_ = [(f, cands) for f, cands in candidates.items() if len(cands) > 1]
            if open_:
                words = tuple(tree.word(f) + tell(cands) for f, cands in open_)
                yield words
                add(words)
                continue
            delta, accepting = hypothesis()
            found = conflict(delta, accepting)
            if found is None:
                dfa = self._minimal(np.array(delta, dtype=np.int64), np.array(accepting))
                reply = yield self._conjecture(dfa)
                if reply is None:
                    return
                add((reply,))
                found = conflict(delta, accepting)
                assert found is not None, "the counterexample itself is labelled otherwise"
            word = found
            # Cut the word down to a frontier node shown apart from its state
            # (the paper's binary search on apartness). Invariant: the word's
            # node is apart from the basis node of the state it reaches.
            while True:
                node = tree.find(word)
                if tree.parent[node] in is_basis and node not in is_basis:
                    break
                cut, n = 0, 0
                while n in is_basis:  # word[:cut] is the first prefix outside the basis
                    n = tree.child[n * k + word[cut]]
                    cut += 1
                half = (cut + len(word)) // 2
                first, rest = word[:half], word[half:]
                q = run(delta, first)
                w = tree.witness(node, basis[run(delta, word)])
                assert w is not None
                query = access[q] + rest + w
                if query not in self._cache:
                    yield (query,)
                add((query,))
                if tree.witness(tree.find(first), basis[q]) is not None:
                    word = first
                else:
                    word = access[q] + rest
