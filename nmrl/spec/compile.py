"""Compilers from reward bodies to minimal canonical DFAs.

All three compilers work compositionally: each sub-expression is compiled to
its minimal DFA, and operators combine minimal DFAs and minimise the result,
so intermediate automata never grow past the minimal automaton of some
sub-expression.

* **Regular expressions** use products (``&``, ``|``, ``~``) and subset
  constructions (concatenation, star, repetition).
* **PPLTL** is deterministic by nature: the DFA of ``O φ``, ``Y φ``, ``φ S ψ``...
  is the product of its arguments' DFAs with one bit that tracks the
  operator's truth value.
* **LTLf** formulas are future-time. A language is held in two orientations,
  forward and reversed (the reversed language of ``φ U ψ`` is the past
  language of ``φ' S ψ'`` over the reversed word), and each side of a
  sub-formula is computed only when asked for. ``X`` and ``WX`` are built
  forward; ``U`` (and ``R``, ``W`` through it) reversed, where it is
  deterministic; ``F`` and ``G`` on either side (forward as ``Σ*·L``), and
  booleans on the side asked for. A side that has no construction of its own
  is obtained by determinising the reversed automaton of the other, which by
  Brzozowski's theorem yields the minimal DFA directly.

In both logics a propositional sub-formula (atoms, ``true``, ``false`` and
connectives) is a condition on one symbol: it is compiled as one step, not
connective by connective, and ``F``, ``G``, ``U`` (``O``, ``H``, ``S``) over
such conditions have direct constructions.

The DFA of a reward never accepts the empty word (a reward is paid at steps
t ≥ 1); :func:`compile_body` removes it from a regex's language.

Examples
--------
>>> from nmrl.automata import Alphabet
>>> from nmrl.spec.parser import parse_body
>>> ab = Alphabet.events(["a1", "a2", "a3", "a4"])
>>> compile_body(parse_body("any* a1{4} a3", "regex"), "regex", ab).n_states
6
>>> pq = Alphabet.propositions(["p", "q"])
>>> f = compile_body(parse_body("p U q", "ltlf"), "ltlf", pq)
>>> f.accepts([{"p"}, {"p"}, {"q"}]), f.accepts([{"p"}, set()])
(True, False)
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from functools import reduce
from typing import Generic, TypeVar

import numpy as np
import numpy.typing as npt

from nmrl.automata import DFA, Alphabet, _engine, max_states, state_limit
from nmrl.automata.operations import concatenate, power, reverse, without_empty_word
from nmrl.errors import SpecError, SpecLimitError, SpecSemanticError, StateLimitError
from nmrl.spec import ast

__all__ = [
    "Compilers",
    "compile_body",
    "compile_ltlf",
    "compile_ppltl",
    "compile_regex",
    "symbol_mask",
]

BoolArray = npt.NDArray[np.bool_]
T = TypeVar("T")

_BOOLEAN = (ast.Not, ast.And, ast.Or, ast.Implies, ast.Equiv)
_PROPOSITIONAL = (ast.Atom, ast.Truth, *_BOOLEAN)
_UNKNOWN = object()


def symbol_mask(formula: ast.Node, alphabet: Alphabet) -> BoolArray:
    """The symbols of ``alphabet`` that satisfy a propositional formula.

    Raises
    ------
    SpecSemanticError
        If the formula uses an atom the alphabet does not declare.

    Examples
    --------
    >>> from nmrl.automata import Alphabet
    >>> symbol_mask(ast.Or(ast.Atom("p"), ast.Not(ast.Atom("q"))),
    ...             Alphabet.propositions(["p", "q"])).tolist()
    [True, True, False, True]
    """
    if isinstance(formula, ast.Atom):
        if formula.name not in alphabet.names:
            raise _undeclared(formula, alphabet)
        return alphabet.holds(formula.name)
    if isinstance(formula, ast.Truth):
        return np.full(len(alphabet), formula.value, dtype=bool)
    if isinstance(formula, _BOOLEAN):
        return _connect(formula, [symbol_mask(c, alphabet) for c in ast.children(formula)])
    raise TypeError(f"{type(formula).__name__} is not a propositional formula")


def _connect(node: ast.Node, masks: list[BoolArray]) -> BoolArray:
    """The symbols that satisfy a boolean connective, given those of its arguments."""
    if isinstance(node, ast.Not):
        return ~masks[0]
    left, right = masks
    if isinstance(node, ast.And):
        return left & right
    if isinstance(node, ast.Or):
        return left | right
    if isinstance(node, ast.Implies):
        return ~left | right
    return np.asarray(left == right, dtype=bool)


def _too_large(node: ast.Node | None, err: StateLimitError) -> SpecError | StateLimitError:
    """The state limit's error located at ``node``, the innermost sub-expression passing it.

    A node without a position (one the compiler wrote, such as the ``U`` that
    ``R`` is rewritten to) leaves the error for an enclosing node to locate.
    """
    pos = getattr(node, "pos", None)
    return err if pos is None else _limit_error(err.limit, pos)


def _limit_error(limit: int, pos: ast.Position | None) -> SpecLimitError:
    return SpecLimitError(
        f"the expression that starts here needs an automaton of more than {limit:,} "
        "states, the state limit (raise it with --max-states, or max_states= in Python)",
        line=pos.line if pos else None,
        column=pos.column if pos else None,
    )


def _undeclared(atom: ast.Atom, alphabet: Alphabet) -> SpecSemanticError:
    hint = ""
    if len(atom.name) > 1 and atom.name[0] in "XFGYOH" and atom.name[1:] in alphabet.names:
        hint = f" (did you mean '{atom.name[0]} {atom.name[1:]}'?)"
    message = (
        f"atom {atom.name!r} is not declared in the alphabet {{{' '.join(alphabet.names)}}}{hint}"
    )
    pos = atom.pos
    return SpecSemanticError(
        message, line=pos.line if pos else None, column=pos.column if pos else None
    )


# -- regular expressions -------------------------------------------------------


#: Sub-expressions of a parsed body taller than this are cached by identity:
#: hashing a syntax tree recurses through it.
_HASHED_HEIGHT = 200


def _key(node: ast.Node) -> ast.Node | int:
    """The cache key of a node: itself (by structure), or its identity when tall."""
    return node if getattr(node, "_height", 0) <= _HASHED_HEIGHT else id(node)


def _factors(node: ast.Concat) -> list[ast.Node]:
    """The factors of a chain ``f1 f2 … fn`` of concatenations, left to right.

    The parser builds a chain left-deep; its left spine is walked without
    recursion. A concatenation on the right (a parenthesised group) stays one
    factor, compiled as a sub-expression, so that the state limit's error can
    point at it.
    """
    rights: list[ast.Node] = []
    current: ast.Node = node
    while isinstance(current, ast.Concat):
        rights.append(current.right)
        current = current.left
    return [current, *reversed(rights)]


def _word(alphabet: Alphabet, masks: list[BoolArray]) -> DFA:
    """The minimal DFA of the words of ``len(masks)`` steps, step i's symbol in ``masks[i]``.

    Built directly as a chain (states 0..n, then a sink), not by concatenation.
    """
    n = len(masks)
    if n == 1:
        return DFA.symbols(alphabet, masks[0])
    if n + 2 > max_states():
        raise StateLimitError(max_states())
    sink = n + 1
    delta = np.full((n + 2, len(alphabet)), sink, dtype=np.int64)
    if n:
        delta[:n] = np.where(np.stack(masks), np.arange(1, n + 1)[:, None], sink)
    return DFA(alphabet=alphabet, delta=delta, accepting=[n]).minimize()


class _Compiler(Generic[T]):
    """Compiles each distinct sub-expression once (nodes compare by structure)."""

    def __init__(self, alphabet: Alphabet) -> None:
        self.alphabet = alphabet
        self.cache: dict[ast.Node | int, T] = {}
        self.held: list[ast.Node] = []
        self.masks: dict[ast.Node, BoolArray | None] = {}

    def __call__(self, node: ast.Node) -> T:
        key = _key(node)
        cached = self.cache.get(key)
        if cached is None:
            try:
                cached = self.cache[key] = self._compile(node)
            except StateLimitError as err:
                raise _too_large(node, err) from None
            if key is not node:
                self.held.append(node)  # keeps id(node) from being reused
        return cached

    def _compile(self, node: ast.Node) -> T:
        raise NotImplementedError

    def propositional(self, node: ast.Node) -> BoolArray | None:
        """The symbols satisfying ``node`` if it is a propositional formula, else None.

        In the logics a propositional sub-formula is a condition on one symbol,
        so it is compiled as one step rather than connective by connective.
        """
        if not isinstance(node, _PROPOSITIONAL):
            return None
        known = self.masks.get(node, _UNKNOWN)
        if known is not _UNKNOWN:
            return known  # type: ignore[return-value]
        mask: BoolArray | None
        if isinstance(node, ast.Atom):
            mask = symbol_mask(node, self.alphabet)
        elif isinstance(node, ast.Truth):
            mask = np.full(len(self.alphabet), node.value, dtype=bool)
        else:
            parts = [self.propositional(c) for c in ast.children(node)]
            mask = None if any(p is None for p in parts) else _connect(node, parts)  # type: ignore[arg-type]
        self.masks[node] = mask
        return mask


class _RegexCompiler(_Compiler[DFA]):
    def _compile(self, node: ast.Node) -> DFA:
        ab = self.alphabet
        if isinstance(node, ast.Step):
            return DFA.symbols(ab, symbol_mask(node.formula, ab))
        if isinstance(node, ast.Epsilon):
            return DFA.epsilon(ab)
        if isinstance(node, ast.Empty):
            return DFA.empty(ab)
        if isinstance(node, ast.Concat):
            # A chain of concatenations, read as its factors (no recursion down
            # the chain); each run of single steps is one word automaton.
            parts: list[DFA] = []
            run: list[BoolArray] = []
            for factor in _factors(node):
                if isinstance(factor, ast.Step):
                    run.append(symbol_mask(factor.formula, ab))
                    continue
                if run:
                    parts.append(_word(ab, run))
                    run = []
                parts.append(self(factor))
            if run:
                parts.append(_word(ab, run))
            return reduce(concatenate, parts)
        if isinstance(node, ast.Union_):
            return self(node.left) | self(node.right)
        if isinstance(node, ast.Intersection):
            return self(node.left) & self(node.right)
        if isinstance(node, ast.Complement):
            return ~self(node.arg)
        if isinstance(node, ast.Repeat):
            return power(self(node.arg), node.low, node.high)
        raise TypeError(f"{type(node).__name__} is not a regex node")


def compile_regex(regex: ast.Node, alphabet: Alphabet) -> DFA:
    """The minimal DFA of a regex's language (which may contain the empty word)."""
    return _RegexCompiler(alphabet)(regex)


# -- past-time constructions -----------------------------------------------------

# The state of an operator automaton is (states of the argument DFAs, t) where
# t = 0 / 1 is the operator's truth value at the current prefix and t = 2 marks
# the empty prefix.
_FALSE, _TRUE, _START = 0, 1, 2

# Each past operator's truth value after a step, from its value before (t),
# whether its first argument held before the step (was), and whether its
# arguments hold after it (now, now2).
BitRule = Callable[[int, bool, bool, bool], bool]
_BIT_RULES: dict[type[ast.Node], BitRule] = {
    ast.Yesterday: lambda t, was, now, now2: was,
    ast.WeakYesterday: lambda t, was, now, now2: was or t == _START,
    ast.Once: lambda t, was, now, now2: t == _TRUE or now,
    ast.Historically: lambda t, was, now, now2: t != _FALSE and now,
    ast.Since: lambda t, was, now, now2: now2 or (now and t == _TRUE),
}


def _with_bit(alphabet: Alphabet, args: list[DFA], rule: BitRule) -> DFA:
    """The DFA that runs one or two argument DFAs in parallel and tracks one truth bit.

    A state accepts iff its bit is true.
    """
    table = np.array(
        [rule(t, was, now, now2) for t in range(3) for was in (False, True)
         for now in (False, True) for now2 in (False, True)],
        dtype=bool,
    ).reshape(3, 2, 2, 2)  # fmt: skip
    class_of, reps = args[0]._classes(*args[1:])
    first = args[0]
    second = args[1] if len(args) > 1 else DFA.empty(alphabet)
    codes, delta = _engine.explore_with_bit(
        first._columns(reps), second._columns(reps), first.initial, second.initial,
        first.accepting, second.accepting, table,
    )  # fmt: skip
    return DFA._from_classes(alphabet, delta, codes % 3 == _TRUE, class_of)


def _last_symbol(alphabet: Alphabet, mask: BoolArray) -> DFA:
    """Non-empty words whose last symbol is selected by ``mask``."""
    return DFA._by_kinds(alphabet, mask, [[0, 0], [1, 1]], [False, True])


def _first_symbol(alphabet: Alphabet, mask: BoolArray) -> DFA:
    """Non-empty words whose first symbol is selected by ``mask``."""
    return DFA._by_kinds(alphabet, mask, [[2, 1, 2], [1, 1, 2]], [False, True, False])


def _some_symbol(alphabet: Alphabet, mask: BoolArray) -> DFA:
    """Words with a symbol selected by ``mask`` (``F φ`` and ``O φ`` for propositional φ)."""
    return DFA._by_kinds(alphabet, mask, [[0, 1], [1, 1]], [False, True])


def _every_symbol(alphabet: Alphabet, mask: BoolArray) -> DFA:
    """Non-empty words whose every symbol is selected by ``mask`` (``G φ``, ``H φ``)."""
    return DFA._by_kinds(alphabet, mask, [[2, 2, 2], [1, 1, 2]], [False, True, False])


def _until_symbols(alphabet: Alphabet, hold: BoolArray, goal: BoolArray) -> DFA:
    """``φ U ψ`` forward for propositional φ and ψ: φ-symbols, then a ψ-symbol."""
    kind_of = np.where(goal, 2, np.where(hold, 1, 0))
    return DFA._by_kinds(alphabet, kind_of, [[2, 1, 2], [0, 1, 2], [1, 1, 2]], [False, True, False])


def _since_symbols(alphabet: Alphabet, hold: BoolArray, goal: BoolArray) -> DFA:
    """``φ S ψ`` for propositional φ and ψ: a ψ-symbol, then φ-symbols."""
    kind_of = np.where(goal, 2, np.where(hold, 1, 0))
    return DFA._by_kinds(alphabet, kind_of, [[0, 0], [0, 1], [1, 1]], [False, True])


def _single_step(alphabet: Alphabet) -> DFA:
    return DFA._uniform(alphabet, [1, 2, 2], [False, True, False])


def _past(alphabet: Alphabet, node: ast.Node, args: list[DFA]) -> DFA:
    """The past operator of ``node`` applied to argument DFAs (prefix languages)."""
    rule = _BIT_RULES.get(type(node))
    if rule is None:
        raise TypeError(f"{type(node).__name__} is not a past operator")
    return _with_bit(alphabet, args, rule)


def _boolean(alphabet: Alphabet, node: ast.Node, args: list[DFA]) -> DFA:
    """Boolean connectives on languages of non-empty words."""
    if isinstance(node, ast.Not):
        return without_empty_word(~args[0])
    left, right = args
    if isinstance(node, ast.And):
        return left & right
    if isinstance(node, ast.Or):
        return left | right
    if isinstance(node, ast.Implies):
        return without_empty_word(right | ~left)
    if isinstance(node, ast.Equiv):
        return without_empty_word(~(left ^ right))
    raise TypeError(f"{type(node).__name__} is not a boolean connective")


_PAST = (ast.Yesterday, ast.WeakYesterday, ast.Once, ast.Historically, ast.Since)


class _PpltlCompiler(_Compiler[DFA]):
    def _compile(self, node: ast.Node) -> DFA:
        ab = self.alphabet
        mask = self.propositional(node)
        if mask is not None:
            return _last_symbol(ab, mask)
        if isinstance(node, ast.First):
            return _single_step(ab)
        if isinstance(node, _BOOLEAN):
            return _boolean(ab, node, [self(c) for c in ast.children(node)])
        if isinstance(node, _PAST):
            children = ast.children(node)
            masks = [self.propositional(c) for c in children]
            if isinstance(node, (ast.Once, ast.Historically)) and masks[0] is not None:
                return (_some_symbol if isinstance(node, ast.Once) else _every_symbol)(ab, masks[0])
            if isinstance(node, ast.Since) and masks[0] is not None and masks[1] is not None:
                return _since_symbols(ab, masks[0], masks[1])
            return _past(ab, node, [self(c) for c in children])
        raise _unsupported(node, "PPLTL")


def compile_ppltl(formula: ast.Node, alphabet: Alphabet) -> DFA:
    """The minimal DFA of the non-empty words at whose last position ``formula`` holds."""
    return _PpltlCompiler(alphabet)(formula)


def _unsupported(node: ast.Node, language: str) -> SpecSemanticError:
    pos = getattr(node, "pos", None)
    return SpecSemanticError(
        f"{type(node).__name__} is not a {language} operator",
        line=pos.line if pos else None,
        column=pos.column if pos else None,
    )


# -- LTLf ----------------------------------------------------------------------


Side = str  # "forward" or "reversed"


class _Oriented:
    """A language available forward, reversed, or both, each side computed once.

    ``build(side)`` computes a side natively (or returns None if the operator
    has no native construction on that side); a side that cannot be built
    natively is obtained by reversing the other one.
    """

    __slots__ = ("_build", "_sides", "mask", "node", "prefers")

    def __init__(
        self,
        build: Callable[[Side], DFA | None] | None = None,
        *,
        forward: DFA | None = None,
        reversed_: DFA | None = None,
        prefers: Side | None = None,
        mask: BoolArray | None = None,
    ) -> None:
        self.prefers = prefers
        self.mask = mask
        self._sides: dict[Side, DFA] = {}
        if forward is not None:
            self._sides["forward"] = forward
        if reversed_ is not None:
            self._sides["reversed"] = reversed_
        self._build = build
        self.node: ast.Node | None = None  # the sub-formula, to locate errors of lazy builds

    def get(self, side: Side) -> DFA:
        found = self._sides.get(side)
        if found is None:
            try:
                if self._build is not None:
                    found = self._build(side)
                if found is None:
                    other = "reversed" if side == "forward" else "forward"
                    found = reverse(self.get(other))
            except StateLimitError as err:
                raise _too_large(self.node, err) from None
            self._sides[side] = found
        return found


class _LtlfCompiler(_Compiler["_Oriented"]):
    def _compile(self, node: ast.Node) -> _Oriented:
        oriented = self._orient(node)
        if oriented.node is None:
            oriented.node = node
        return oriented

    def _orient(self, node: ast.Node) -> _Oriented:
        ab = self.alphabet
        mask = self.propositional(node)
        if mask is not None:
            # A condition on the first symbol; its reversal, on the last one.
            found = mask
            return _Oriented(
                lambda side: (_first_symbol if side == "forward" else _last_symbol)(ab, found),
                mask=mask,
            )
        if isinstance(node, ast.Last):
            dfa = _single_step(ab)
            return _Oriented(forward=dfa, reversed_=dfa)
        if isinstance(node, _BOOLEAN):
            # Built on whichever side is asked for; it leans the way its arguments do.
            parts = [self(c) for c in ast.children(node)]
            leanings = {p.prefers for p in parts} - {None}
            return _Oriented(
                lambda side: _boolean(ab, node, [p.get(side) for p in parts]),
                prefers=leanings.pop() if len(leanings) == 1 else None,
            )
        if isinstance(node, (ast.Next, ast.WeakNext)):
            arg = self(node.arg)
            weak = isinstance(node, ast.WeakNext)
            return _Oriented(
                lambda side: self._next(arg, weak) if side == "forward" else None,
                prefers="forward",
            )
        if isinstance(node, (ast.Eventually, ast.Always)):
            # Forward, F φ is Σ*·L(φ): a subset construction, cheap when φ looks
            # ahead a fixed distance (X), exponential for nested eventualities.
            # Reversed, it is the deterministic O φ'. Use the forward side only
            # when the argument leans forward.
            arg = self(node.arg)
            always = isinstance(node, ast.Always)
            if arg.mask is not None:
                # Some symbol (every symbol) satisfies φ: a language closed under reversal.
                dfa = (_every_symbol if always else _some_symbol)(ab, arg.mask)
                return _Oriented(forward=dfa, reversed_=dfa)
            past: ast.Node = (
                ast.Once(node.arg) if isinstance(node, ast.Eventually) else
                ast.Historically(node.arg)
            )  # fmt: skip
            native = "forward" if arg.prefers == "forward" else "reversed"

            def build_eventually(side: Side) -> DFA | None:
                if side != native:
                    return None
                if side == "forward":
                    return self._eventually(arg, always)
                return _past(ab, past, [arg.get("reversed")])

            return _Oriented(build_eventually, prefers=native)
        if isinstance(node, ast.Until):
            left, right = self(node.left), self(node.right)
            since = ast.Since(node.left, node.right)
            hold, goal = left.mask, right.mask
            direct = hold is not None and goal is not None

            def build_until(side: Side) -> DFA | None:
                if side == "reversed":
                    return _past(ab, since, [left.get("reversed"), right.get("reversed")])
                if hold is not None and goal is not None:
                    return _until_symbols(ab, hold, goal)
                return None

            return _Oriented(build_until, prefers=None if direct else "reversed")
        if isinstance(node, ast.Release):
            return self(ast.Not(ast.Until(ast.Not(node.left), ast.Not(node.right))))
        if isinstance(node, ast.WeakUntil):
            return self(ast.Or(ast.Until(node.left, node.right), ast.Always(node.left)))
        raise _unsupported(node, "LTLf")

    def _next(self, arg: _Oriented, weak: bool) -> DFA:
        """``X φ`` (or ``WX φ``) forward: one step, then φ (or the end of the trace).

        Deterministic: a fresh initial state moves to φ's initial state on
        every symbol (for ``WX``, to an accepting copy of it).
        """
        tail = arg.get("forward")
        columns, class_of = tail._compressed()
        table = np.asarray(columns, dtype=np.int64)
        n = tail.n_states
        start = np.full((1, table.shape[1]), tail.initial, dtype=np.int64)
        accepting = np.asarray(tail.accepting, dtype=bool)
        if weak:
            start[:] = n + 1
            rows = [table, start, table[tail.initial][None, :]]
            accepting = np.concatenate([accepting, [False, True]])
        else:
            rows = [table, start]
            accepting = np.concatenate([accepting, [False]])
        return DFA._from_classes(
            self.alphabet, np.concatenate(rows), accepting, class_of, initial=n
        )

    def _eventually(self, arg: _Oriented, always: bool) -> DFA:
        """``F φ`` (``G φ``) forward: φ's DFA run from every position, by subset construction.

        The word w1…wt satisfies ``F φ`` iff some suffix wi…wt is in L(φ),
        and ``G φ`` iff every one is: a set holds the states of the runs
        started so far, one run starts at each step, and the set accepts if
        one of them accepts (for ``G``, if none rejects). Two copies of φ's
        initial state, which no transition enters, mark the first run and
        the later ones, so that the initial set (the empty word, which ``G``
        must reject) never comes back.
        """
        inner = arg.get("forward")
        table, class_of = inner._compressed()
        n = inner.n_states
        first_row = table[inner.initial][None, :]
        runs = np.concatenate([table, first_row, first_row])
        final = np.zeros(n + 2, dtype=bool)
        if always:
            final[:n] = ~inner.accepting
            final[n] = True
        else:
            final[:n] = inner.accepting
        every_step = np.ones(n + 2, dtype=bool)
        delta, meets = _engine.image_subsets(
            runs, (every_step, n + 1), np.array([n], dtype=np.int64), final
        )
        return DFA._from_classes(self.alphabet, delta, ~meets if always else meets, class_of)


def compile_ltlf(formula: ast.Node, alphabet: Alphabet) -> DFA:
    """The minimal DFA of the non-empty words at whose first position ``formula`` holds."""
    return _LtlfCompiler(alphabet)(formula).get("forward")


class Compilers:
    """The compilers of one alphabet, which share what they compiled across bodies.

    A spec's rewards often repeat sub-expressions (``any*``, a step, a whole
    body); :func:`~nmrl.spec.parse_spec` compiles all of a spec's bodies with
    one ``Compilers``, so each distinct sub-expression is compiled once.

    Examples
    --------
    >>> from nmrl.spec.parser import parse_body
    >>> ab = Alphabet.events(["a", "b"])
    >>> shared = Compilers(ab)
    >>> first = compile_body(parse_body("any* a b", "regex"), "regex", ab, compilers=shared)
    >>> again = compile_body(parse_body("any* a b", "regex"), "regex", ab, compilers=shared)
    >>> first is again
    True
    """

    def __init__(self, alphabet: Alphabet) -> None:
        self.alphabet = alphabet
        self._regex = _RegexCompiler(alphabet)
        self._ltlf = _LtlfCompiler(alphabet)
        self._ppltl = _PpltlCompiler(alphabet)
        self._bodies: dict[tuple[str, ast.Node | int], DFA] = {}
        self._held: list[ast.Node] = []  # keeps the ids of bodies keyed by identity

    def body(self, body: ast.Node, language: ast.Language) -> DFA:
        """The DFA of a body (see :func:`compile_body`), from the cache if compiled before."""
        key = (language, _key(body))
        found = self._bodies.get(key)
        if found is None:
            if language == "regex":
                found = without_empty_word(self._regex(body))
            elif language == "ltlf":
                found = self._ltlf(body).get("forward")
            else:
                found = self._ppltl(body)
            self._bodies[key] = found
            if key[1] is not body:
                self._held.append(body)
        return found


def compile_body(
    body: ast.Node,
    language: ast.Language,
    alphabet: Alphabet,
    *,
    max_states: int | None = None,
    compilers: Compilers | None = None,
) -> DFA:
    """The DFA of a reward body: its language's non-empty words, minimal and canonical.

    Parameters
    ----------
    body : ast.Node
    language : {"regex", "ltlf", "ppltl"}
    alphabet : Alphabet
    max_states : int, optional
        The state limit of every automaton built on the way (by default the
        one in force, :func:`nmrl.automata.max_states`).
    compilers : Compilers, optional
        Compilers over ``alphabet`` to share with other bodies.

    Raises
    ------
    SpecSemanticError
        If the body uses an undeclared atom, or nests its operators too deeply
        to compile within Python's recursion limit.
    SpecLimitError
        If an automaton built on the way passes the state limit; it points at
        the innermost sub-expression whose automaton does.

    Examples
    --------
    >>> from nmrl.spec.parser import parse_body
    >>> ab = Alphabet.propositions(["a", "b"])
    >>> body = parse_body("F (a & X X X X X X b)", "ltlf")
    >>> compile_body(body, "ltlf", ab).n_states
    65
    >>> compile_body(body, "ltlf", ab, max_states=20)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
        ...
    nmrl.errors.SpecLimitError: <string>:1:1: error: the expression that starts here needs ...
    """
    if language not in ast.LANGUAGES:
        raise ValueError(f"unknown language {language!r}")
    if compilers is None:
        compilers = Compilers(alphabet)
    elif compilers.alphabet != alphabet:
        raise ValueError("the compilers are over another alphabet")
    try:
        with state_limit(max_states):
            return compilers.body(body, language)
    except StateLimitError as err:
        # Not located deeper (the body was written by a program, without positions).
        raise _limit_error(err.limit, getattr(body, "pos", None)) from None
    except RecursionError:
        # The compilers recurse on the syntax tree, one Python frame or more a level.
        raise too_deep(str(_depth(body)), getattr(body, "pos", None)) from None


def too_deep(depth: str, pos: ast.Position | None) -> SpecSemanticError:
    """The error of a body nested ``depth`` deep, past what the compilers can recurse."""
    return SpecSemanticError(
        f"the body nests operators {depth} deep, too deep to compile within Python's "
        f"recursion limit ({sys.getrecursionlimit()}); for a long sequence of steps, a "
        "repetition such as 'any{500}' nests one level",
        line=pos.line if pos else None,
        column=pos.column if pos else None,
    )


def _depth(node: ast.Node) -> int:
    """The height of a syntax tree (counted without recursion)."""
    deepest = 0
    stack = [(node, 1)]
    while stack:
        current, level = stack.pop()
        deepest = max(deepest, level)
        stack.extend((child, level + 1) for child in ast.children(current))
    return deepest
