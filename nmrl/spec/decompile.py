"""A DFA read back as a regular expression in nmrl's syntax: to read what was learned.

:func:`dfa_regex` eliminates the states of a DFA's minimal automaton one at
a time (Brzozowski and McCluskey's state elimination), the state with the
fewest paths through it first, simplifying as it goes: steps that lead to
the same place are one step (``[!a1]``, ``any``), ``eps`` vanishes in
concatenations, ``r r*`` is ``r+``, a run of one factor is ``r{n}``, and a
union of a regex with itself is that regex. States from which nothing is
accepted are left out first. A language that is paid whenever its last
steps match (``any* C``) or on every step after a match (``C any*``) has
only its core C eliminated, and a pattern with gaps (``any* clean any*
clean any* pick``) is recognised as such. The result always compiles back
to the same DFA (tested on random DFAs). It reads like the spec for the
paper's bandit rewards and Robot World's rewards 1, 3 and 4 (below); for
automata with many cycles it grows large, as any regular expression of
them must.

Examples
--------
>>> from nmrl.spec import load_spec
>>> dfa = load_spec("bandit/reward3").rewards["three_three_two"].dfa
>>> dfa_regex(dfa)
'any* a3{2} a2'
>>> dfa_regex(load_spec("robot_world/reward3").rewards["pick_after_two_rights"].dfa)
'any* right noop* right noop* pick'
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from nmrl.automata import DFA, Alphabet
from nmrl.errors import AutomatonError
from nmrl.spec._edges import guard_text

__all__ = ["MAX_STATES", "dfa_ppltl", "dfa_regex"]

#: The most live states :func:`dfa_regex` eliminates (a random DFA of 17
#: states already gives a regex of about 34,000 characters).
MAX_STATES = 24


# A small regex algebra, kept simplified as it is built. Nodes are frozen
# and hashable, so unions deduplicate.


@dataclass(frozen=True)
class _Sym:
    symbols: frozenset[int]


@dataclass(frozen=True)
class _Eps:
    pass


@dataclass(frozen=True)
class _Cat:
    parts: tuple[_Re, ...]


@dataclass(frozen=True)
class _Alt:
    options: frozenset[_Re]


@dataclass(frozen=True)
class _Star:
    arg: _Re


_Re = _Sym | _Eps | _Cat | _Alt | _Star
_EPS = _Eps()


def _cat(*parts: _Re | None) -> _Re | None:
    """Concatenation (None: the empty language)."""
    out: list[_Re] = []
    for part in parts:
        if part is None:
            return None
        if isinstance(part, _Eps):
            continue
        out.extend(part.parts if isinstance(part, _Cat) else (part,))
    # x* x* is x*.
    merged: list[_Re] = []
    for part in out:
        if merged and isinstance(part, _Star) and merged[-1] == part:
            continue
        merged.append(part)
    if not merged:
        return _EPS
    return merged[0] if len(merged) == 1 else _Cat(tuple(merged))


def _alt(*options: _Re | None) -> _Re | None:
    """Union (None: the empty language)."""
    flat: set[_Re] = set()
    symbols: set[int] = set()
    for option in options:
        if option is None:
            continue
        for o in option.options if isinstance(option, _Alt) else (option,):
            if isinstance(o, _Sym):
                symbols |= o.symbols
            else:
                flat.add(o)
    if symbols:
        flat.add(_Sym(frozenset(symbols)))
    if _EPS in flat:
        # eps | x x* is x*; eps | x* is x*.
        for o in list(flat):
            if isinstance(o, _Star):
                flat.discard(_EPS)
                break
            if isinstance(o, _Cat) and len(o.parts) == 2 and o.parts[1] == _Star(o.parts[0]):
                flat.discard(_EPS)
                flat.discard(o)
                flat.add(o.parts[1])
                break
    if not flat:
        return None
    return next(iter(flat)) if len(flat) == 1 else _Alt(frozenset(flat))


def _star(arg: _Re | None) -> _Re:
    if arg is None or isinstance(arg, _Eps):
        return _EPS
    if isinstance(arg, _Star):
        return arg
    if isinstance(arg, _Alt) and _EPS in arg.options:
        rest = _alt(*(o for o in arg.options if o != _EPS))
        return _star(rest)
    return _Star(arg)


def _eliminated(dfa: DFA) -> _Re | None:
    delta = np.asarray(dfa.delta)
    n, k = delta.shape
    accepting = np.asarray(dfa.accepting, dtype=bool)
    alive = dfa.live_states()
    if not alive[dfa.initial]:
        return None
    if alive.sum() > MAX_STATES:
        raise AutomatonError(
            f"a DFA of {int(alive.sum())} live states is too large to write as a regular "
            f"expression (at most {MAX_STATES}): state elimination's result grows about "
            f"threefold with every three states"
        )
    start, final = n, n + 1
    edges: dict[int, dict[int, _Re | None]] = {q: {} for q in range(n + 2)}
    edges[start][dfa.initial] = _EPS
    for q in range(n):
        if not alive[q]:
            continue
        for a in range(k):
            t = int(delta[q, a])
            if alive[t]:
                edges[q][t] = _alt(edges[q].get(t), _Sym(frozenset((a,))))
        if accepting[q]:
            edges[q][final] = _alt(edges[q].get(final), _EPS)
    left = {q for q in range(n) if alive[q]}
    while left:
        # The state with the fewest paths through it (ties: the highest
        # number, so that the initial state's neighbours go last).
        def cost(q: int) -> tuple[int, int]:
            into = sum(1 for p in edges if p != q and q in edges[p])
            out = sum(1 for t in edges[q] if t != q)
            return into * out, -q

        q = min(left, key=cost)
        loop = _star(edges[q].get(q))
        for p in list(edges):
            if p == q or q not in edges[p]:
                continue
            into = edges[p].pop(q)
            for t, out in edges[q].items():
                if t == q:
                    continue
                edges[p][t] = _alt(edges[p].get(t), _cat(into, loop, out))
        del edges[q]
        left.discard(q)
    return edges[start].get(final)


# -- text ----------------------------------------------------------------------


def _step(symbols: frozenset[int], alphabet: Alphabet) -> str:
    """One step on ``symbols``: ``any``, a name, or ``[formula]``."""
    mask = np.zeros(len(alphabet), dtype=bool)
    mask[sorted(symbols)] = True
    text = guard_text(alphabet, mask, nothing=None, true="any", spaced=True)
    return text if text == "any" or text in alphabet.names else f"[{text}]"


def _text(re: _Re, alphabet: Alphabet, level: int = 0) -> str:
    """``level``: 0 anywhere, 1 inside a concatenation, 2 under a postfix operator."""
    if isinstance(re, _Eps):
        return "eps"
    if isinstance(re, _Sym):
        return _step(re.symbols, alphabet)
    if isinstance(re, _Star):
        return _text(re.arg, alphabet, 2) + "*"
    if isinstance(re, _Alt):
        texts = sorted(_text(o, alphabet, 0) for o in re.options if o != _EPS)
        body = " | ".join(texts)
        if _EPS in re.options:
            body = (f"({body})" if len(texts) > 1 else _text(_pick(re), alphabet, 2)) + "?"
            return body
        return f"({body})" if level > 0 else body
    # A concatenation: runs of one factor as x{n}, x x* as x+.
    pieces: list[str] = []
    parts: Sequence[_Re] = re.parts
    i = 0
    while i < len(parts):
        j = i
        while j + 1 < len(parts) and parts[j + 1] == parts[i]:
            j += 1
        factor = _text(parts[i], alphabet, 2)
        count = j - i + 1
        if j + 1 < len(parts) and parts[j + 1] == _Star(parts[i]):
            pieces.append(f"{factor}{{{count},}}" if count > 1 else f"{factor}+")
            i = j + 2
            continue
        pieces.append(f"{factor}{{{count}}}" if count > 1 else factor)
        i = j + 1
    text = " ".join(pieces)
    return f"({text})" if level > 1 else text


def _pick(alt: _Alt) -> _Re:
    return next(o for o in alt.options if o != _EPS)


def _shortest_steps(language: DFA) -> list[frozenset[int]] | None:
    """The steps of a shortest accepted word, each the symbols that move the
    DFA as that word's symbol does there (None: the language is empty or
    holds the empty word)."""
    word = language.shortest_word()
    if not word:
        return None
    alphabet = language.alphabet
    delta = np.asarray(language.delta)
    state, steps = language.initial, []
    for symbol in word:
        a = alphabet.index(symbol)
        row = delta[state]
        steps.append(frozenset(np.flatnonzero(row == row[a]).tolist()))
        state = int(row[a])
    return steps


def _gapped(language: DFA) -> str | None:
    """``any* s1 any* s2 ... any* sn`` (or with ``any*`` after it too), if that is
    the language, its steps those of a shortest accepted word. None if not."""
    from nmrl.spec import compile_regex, parse_body

    found = _shortest_steps(language)
    if found is None:
        return None
    alphabet = language.alphabet
    steps = [_step(step, alphabet) for step in found]
    core = "any* " + " any* ".join(steps)
    for text in (core, core + " any*"):
        if compile_regex(parse_body(text, "regex"), alphabet) == language:
            return text
    return None


def dfa_regex(dfa: DFA) -> str:
    """A regular expression, in nmrl's regex syntax, of the DFA's language.

    ``parse_body(dfa_regex(dfa), "regex")`` compiles to ``dfa``'s minimal
    DFA. The empty language is ``none``, the empty word alone ``eps``.

    A language of a pattern with gaps, ``any* s1 any* s2 ... any* sn`` (with
    or without ``any*`` after it), is written so, its steps read off a
    shortest accepted word. A reward paid whenever the last steps match a
    pattern (a language L with L = any* L) is written ``any* C``, C the words of L with no
    proper suffix in L; one paid on every step after a pattern (L = L
    any*), ``C any*``, C the words with no proper prefix in L. Then only C
    goes through state elimination.
    """
    from nmrl.automata import concatenate

    language = dfa.minimize()
    alphabet = language.alphabet
    gapped = _gapped(language)
    if gapped is not None:
        return gapped
    every = DFA.universal(alphabet)
    steps = every - DFA.epsilon(alphabet)  # one step or more
    before = after = ""
    if not language.is_empty() and concatenate(every, language) == language:
        language = language - concatenate(steps, language)
        before = "any* "
    if not language.is_empty() and concatenate(language, every) == language:
        language = language - concatenate(language, steps)
        after = " any*"
    re = _eliminated(language)
    if re is None:
        return "none"
    level = 1 if before or after else 0
    text = _text(re, alphabet, level)
    if text == "eps" and (before or after):
        return "any*"
    return before + text + after


def _condition(symbols: frozenset[int], alphabet: Alphabet) -> str:
    """A propositional formula, in nmrl's syntax, that holds on exactly ``symbols``."""
    text = _step(symbols, alphabet)
    if text == "any":
        return "true"
    return f"({text[1:-1]})" if text.startswith("[") else text


def dfa_ppltl(dfa: DFA) -> str | None:
    """A pure-past LTL formula, in nmrl's syntax, paid exactly where the DFA accepts,
    or None if none of the shapes tried is.

    Tried, with the steps ``s1 .. sn`` of a shortest accepted word: the last
    steps are the pattern (``sn & Y (... & Y s1)``), the pattern with gaps
    (``sn & Y O (... & Y O s1)``), and each of them at some step so far
    (``O (...)``). Each is compiled and compared with the DFA; a DFA that
    accepts the empty word has none (a formula is read at steps 1, 2, ...).

    Examples
    --------
    >>> from nmrl.spec import load_spec
    >>> dfa_ppltl(load_spec("bandit/reward3").rewards["three_three_two"].dfa)
    'a2 & Y (a3 & Y a3)'
    >>> dfa_ppltl(load_spec("robot_world/reward1").rewards["pick_after_cleaning"].dfa)
    'pick & Y O (clean & Y O clean)'
    """
    from nmrl.spec import compile_body, parse_body

    language = dfa.minimize()
    found = _shortest_steps(language)
    if found is None:
        return None
    conditions = [_condition(step, language.alphabet) for step in found]
    candidates = []
    for link in ("Y", "Y O"):
        formula = conditions[0]
        for condition in conditions[1:]:
            inner = formula if " " not in formula or formula.startswith("(") else f"({formula})"
            formula = f"{condition} & {link} {inner}"
        candidates += [formula, f"O ({formula})"]
    for text in candidates:
        if compile_body(parse_body(text, "ppltl"), "ppltl", language.alphabet) == language:
            return text
    return None
