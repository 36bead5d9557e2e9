"""The exception hierarchy of nmrl.

Every error that nmrl raises on bad input derives from :class:`NmrlError`, so a
caller (and the ``nmrl`` command) can catch one type. Errors in spec text carry
the file name, the line and column, and render an excerpt with a caret.

Examples
--------
>>> err = SpecError("unknown atom 'q'", source="reward r = 1 regex { q }",
...                 filename="r.nmr", line=1, column=22)
>>> print(err)
r.nmr:1:22: error: unknown atom 'q'
  reward r = 1 regex { q }
                       ^
"""

from __future__ import annotations

__all__ = [
    "AlphabetError",
    "AutomatonError",
    "ConfigError",
    "FormatError",
    "LearningError",
    "NmrlError",
    "NmrlTypeError",
    "NmrlWarning",
    "OptionError",
    "SpecError",
    "SpecFileError",
    "SpecLimitError",
    "SpecSemanticError",
    "SpecSyntaxError",
    "SpecWarning",
    "StateLimitError",
    "shorten",
]


class NmrlError(Exception):
    """Base class of every error nmrl raises on bad input."""


class NmrlTypeError(NmrlError, TypeError):
    """An argument of the wrong type: a spec text that is not a str, say."""


class NmrlWarning(UserWarning):
    """Something works, but not as well as it could (a fallback to a slower path, say)."""


class SpecWarning(NmrlWarning):
    """A spec text that compiles but is likely wrong (a reward that can never be paid).

    Located and rendered as :class:`SpecError` is.

    Examples
    --------
    >>> print(SpecWarning("never paid", source="reward r = 1 regex { none }",
    ...                   filename="r.nmr", line=1, column=8))
    r.nmr:1:8: warning: never paid
      reward r = 1 regex { none }
             ^
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        filename: str = "<string>",
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.filename = filename
        self.line = line
        self.column = column
        super().__init__(message)

    def __str__(self) -> str:
        return _render("warning", self.message, self.source, self.filename, self.line, self.column)


class AlphabetError(NmrlError, ValueError):
    """An alphabet is malformed, or a symbol is not in it."""


class AutomatonError(NmrlError, ValueError):
    """A DFA is malformed, or two DFAs cannot be combined."""


class StateLimitError(AutomatonError):
    """An automaton under construction passed the state limit.

    The limit is :func:`nmrl.automata.max_states`; :func:`nmrl.automata.state_limit`
    raises it.

    Parameters
    ----------
    limit : int
        The limit that was passed.

    Examples
    --------
    >>> print(StateLimitError(1000))
    an automaton under construction passed the limit of 1,000 states
    """

    def __init__(self, limit: int) -> None:
        self.limit = limit
        super().__init__(f"an automaton under construction passed the limit of {limit:,} states")


class ConfigError(NmrlError, ValueError):
    """An experiment config is malformed: a bad TOML text, a missing or wrong key.

    Parameters
    ----------
    message : str
        What is wrong.
    filename : str, optional
        The config file.
    key : str, optional
        The dotted path of the offending key, such as ``quick.steps``.

    Examples
    --------
    >>> print(ConfigError("must be a positive integer, not -5", filename="b.toml", key="steps"))
    b.toml: steps: must be a positive integer, not -5
    """

    def __init__(self, message: str, *, filename: str | None = None, key: str | None = None):
        self.message = message
        self.filename = filename
        self.key = key
        where = ": ".join(part for part in (filename, key) if part)
        super().__init__(f"{where}: {message}" if where else message)


class OptionError(NmrlError, ValueError):
    """An agent's option is unknown or has a bad value.

    Parameters
    ----------
    message : str
        What is wrong.
    option : str
        The option's name.

    Examples
    --------
    >>> print(OptionError("must be at least 1, not 0", option="known_threshold"))
    known_threshold: must be at least 1, not 0
    """

    def __init__(self, message: str, *, option: str) -> None:
        self.message = message
        self.option = option
        super().__init__(f"{option}: {message}")


class LearningError(NmrlError, ValueError):
    """A learner was misused, or could not learn within its bounds.

    Raised, for example, when an answer is given to a query that was not asked,
    when a sample contradicts itself, or when EDSM needs more states than
    ``max_states`` allows after all its retries.
    """


class FormatError(NmrlError, ValueError):
    """A serialised object (JSON, DOT, a trace) cannot be read.

    Parameters
    ----------
    message : str
        What is wrong.
    where : str, optional
        Where it is wrong: a file name, a JSON key path, a line number.
    """

    def __init__(self, message: str, *, where: str | None = None) -> None:
        self.message = message
        self.where = where
        super().__init__(f"{where}: {message}" if where else message)


def shorten(text: str, width: int = 60) -> str:
    """``text`` cut to ``width`` characters with ``...``, for quoting input in a message.

    Examples
    --------
    >>> shorten("a" * 100, 10)
    'aaaaaaa...'
    """
    return text if len(text) <= width else text[: width - 3] + "..."


#: The most characters of a line that an error's excerpt shows.
_EXCERPT = 76


def _source_line(source: str | None, line: int | None) -> str | None:
    if source is None or line is None:
        return None
    lines = source.splitlines()
    return lines[line - 1] if 1 <= line <= len(lines) else ""


def _render(
    severity: str,
    message: str,
    source: str | None,
    filename: str,
    line: int | None,
    column: int | None,
) -> str:
    """``file:line:column: severity: message``, then the line with a caret under the column."""
    where = filename
    if line is not None:
        where += f":{line}"
        if column is not None:
            where += f":{column}"
    text = f"{where}: {severity}: {message}"
    excerpt = _source_line(source, line)
    if excerpt is not None:
        excerpt = excerpt.expandtabs(1)
        caret = (column or 1) - 1
        if len(excerpt) > _EXCERPT:
            # A window of the line around the column, so that a long line
            # is not echoed whole.
            start = min(max(0, caret - _EXCERPT // 2), len(excerpt) - _EXCERPT)
            window = excerpt[start : start + _EXCERPT]
            left = "..." if start > 0 else ""
            right = "..." if start + _EXCERPT < len(excerpt) else ""
            excerpt = left + window + right
            caret = caret - start + len(left)
        text += f"\n  {excerpt}"
        if column is not None:
            text += "\n  " + " " * caret + "^"
    return text


class SpecError(NmrlError, ValueError):
    """An error in a spec text, located by file, line and column.

    Parameters
    ----------
    message : str
        What is wrong, in one sentence.
    source : str, optional
        The whole text the position refers to (used for the excerpt).
    filename : str, optional
        The file the text came from; ``"<string>"`` when parsed from a string.
    line, column : int, optional
        1-based position of the offending character.
    """

    def __init__(
        self,
        message: str,
        *,
        source: str | None = None,
        filename: str | None = None,
        line: int | None = None,
        column: int | None = None,
    ) -> None:
        self.message = message
        self.source = source
        self.filename = filename if filename is not None else "<string>"
        self.line = line
        self.column = column
        super().__init__(self._render())

    def located(self, source: str, filename: str) -> SpecError:
        """The same error (same type, message and position) in ``source``, read from ``filename``.

        Examples
        --------
        >>> err = SpecSemanticError("bad", line=1, column=3).located("a b c", "x.nmr")
        >>> print(err)
        x.nmr:1:3: error: bad
          a b c
            ^
        """
        return type(self)(
            self.message, source=source, filename=filename, line=self.line, column=self.column
        )

    @property
    def source_line(self) -> str | None:
        """The offending line of the source, or None if unknown."""
        return _source_line(self.source, self.line)

    def _render(self) -> str:
        return _render("error", self.message, self.source, self.filename, self.line, self.column)

    def __str__(self) -> str:
        return self._render()


class SpecSyntaxError(SpecError):
    """The spec text does not follow the grammar."""


class SpecSemanticError(SpecError):
    """The spec text parses but means nothing (an undeclared atom, a duplicate name...)."""


class SpecLimitError(SpecError):
    """Compiling a reward body would build an automaton past the state limit."""


class SpecFileError(SpecError):
    """A spec file cannot be read (missing, unreadable, not UTF-8)."""
