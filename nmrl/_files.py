"""Reading the user's files within bounds; writing files that no reader sees half of.

Every file nmrl reads on a user's behalf (spec files, configs, DFA JSON,
Abbadingo samples, results) goes through :func:`read_input`: it refuses what
is not a regular file (``/dev/zero``, a FIFO, a folder), refuses a file larger
than the input limit before reading it, and reports text that is not UTF-8 at
its line and column. The limit, 64 MiB unless :func:`input_limit` sets
another, holds for the current thread or task (a :class:`contextvars.ContextVar`).

Examples
--------
>>> with input_limit(10):
...     max_input_bytes()
10
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from pathlib import Path
from typing import Any

from nmrl.errors import FormatError

__all__ = [
    "DEFAULT_MAX_INPUT_BYTES",
    "InputError",
    "input_limit",
    "max_input_bytes",
    "parse_json",
    "parse_size",
    "read_input",
    "write_atomically",
]

#: The input limit unless :func:`input_limit` sets another: 64 MiB.
DEFAULT_MAX_INPUT_BYTES = 64 << 20

_MAX_INPUT: ContextVar[int] = ContextVar("nmrl_max_input_bytes", default=DEFAULT_MAX_INPUT_BYTES)

_UNITS = {"": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


class InputError(FormatError):
    """A file cannot be read as input: missing, not a regular file, too large, not UTF-8.

    Parameters
    ----------
    message : str
        What is wrong.
    path : str
        The file.
    line, column : int, optional
        Where in the file (1-based), for text that is not UTF-8.
    text : str, optional
        Then the file's text, bad bytes replaced (for an excerpt).
    """

    def __init__(
        self,
        message: str,
        *,
        path: str,
        line: int | None = None,
        column: int | None = None,
        text: str | None = None,
    ) -> None:
        self.path = path
        self.line = line
        self.column = column
        self.text = text
        where = path if line is None else f"{path}:{line}:{column}"
        super().__init__(message, where=where)


def max_input_bytes() -> int:
    """The largest file, in bytes, that nmrl reads here.

    Examples
    --------
    >>> max_input_bytes() == DEFAULT_MAX_INPUT_BYTES
    True
    """
    return _MAX_INPUT.get()


@contextmanager
def input_limit(limit: int | None) -> Iterator[int]:
    """Set the input limit (bytes) for the ``with`` block; ``None`` keeps the current one.

    Raises
    ------
    FormatError
        If ``limit`` is not a positive integer.

    Examples
    --------
    >>> with input_limit(1 << 30) as limit:
    ...     limit == max_input_bytes()
    True
    """
    if limit is None:
        yield _MAX_INPUT.get()
        return
    if isinstance(limit, bool) or not isinstance(limit, int) or limit < 1:
        raise FormatError(f"the input limit must be a positive number of bytes, not {limit!r}")
    token = _MAX_INPUT.set(limit)
    try:
        yield limit
    finally:
        _MAX_INPUT.reset(token)


def parse_size(text: str) -> int:
    """Bytes from a size such as ``"200M"``, ``"1.5G"``, ``"4096"`` (binary units).

    Raises
    ------
    FormatError
        If the text is not a positive size.

    Examples
    --------
    >>> parse_size("200M"), parse_size("1k"), parse_size("4096")
    (209715200, 1024, 4096)
    """
    stripped = text.strip().upper().removesuffix("B").removesuffix("I")
    unit = stripped[-1:] if stripped[-1:] in _UNITS else ""
    number = stripped[: len(stripped) - len(unit)]
    try:
        value = float(number)
    except ValueError:
        value = -1.0
    if not (value > 0 and value * _UNITS[unit] < 1 << 62):
        raise FormatError(f"a size is a positive number with K, M, G or T, not {text!r}")
    return max(1, int(value * _UNITS[unit]))


def _size(n: int) -> str:
    for unit in ("T", "G", "M", "K"):
        if n >= _UNITS[unit]:
            return f"{n / _UNITS[unit]:.3g} {unit}iB"
    return f"{n} bytes"


def read_input(path: str | Path, *, what: str = "file") -> str:
    """The text of a user's file, read within the input limit.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for messages ("spec file", "config"...).

    Raises
    ------
    InputError
        If the path is empty, the file is missing or unreadable, is not a
        regular file, is larger than :func:`max_input_bytes`, or is not UTF-8
        (then with the line and column of the first bad byte).

    Examples
    --------
    >>> read_input("/dev/null")
    Traceback (most recent call last):
        ...
    nmrl._files.InputError: /dev/null: the file is not a regular file (a character device)
    """
    name = str(path)
    if name == "":
        raise InputError(f"the {what} path is empty", path="''")
    limit = max_input_bytes()
    try:
        # Non-blocking, so that opening a pipe with no writer does not wait.
        with os.fdopen(os.open(path, os.O_RDONLY | os.O_NONBLOCK), "rb") as handle:
            mode = os.fstat(handle.fileno()).st_mode
            if not stat.S_ISREG(mode):
                raise InputError(f"the {what} is not a regular file ({_kind(mode)})", path=name)
            data = handle.read(limit + 1)
    except IsADirectoryError:
        raise InputError(f"the {what} is not a regular file (a folder)", path=name) from None
    except OSError as err:
        raise InputError(f"cannot read the {what}: {err.strerror}", path=name) from None
    if len(data) > limit:
        raise InputError(
            f"the {what} is larger than the input limit of {_size(limit)} (raise it with "
            "--max-input-size, or nmrl.input_limit() in Python)",
            path=name,
        )
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        before = data[: exc.start]
        line = before.count(b"\n") + 1
        column = len(before[before.rfind(b"\n") + 1 :].decode("utf-8", errors="replace")) + 1
        raise InputError(
            f"the {what} is not UTF-8 text (byte 0x{data[exc.start]:02x})",
            path=name,
            line=line,
            column=column,
            text=data.decode("utf-8", errors="replace"),
        ) from None


def _kind(mode: int) -> str:
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISDIR(mode):
        return "a folder"
    return "not a file"


def parse_json(text: str, *, where: str) -> Any:
    """Parse JSON text; every failure (syntax, nesting too deep) is a located FormatError.

    Examples
    --------
    >>> parse_json('{"a": [1, 2]}', where="x.json")
    {'a': [1, 2]}
    >>> parse_json("[" * 100000, where="x.json")
    Traceback (most recent call last):
        ...
    nmrl.errors.FormatError: x.json: not JSON: nested too deep
    """
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise FormatError(
            f"not JSON: {err.msg}", where=f"{where}:{err.lineno}:{err.colno}"
        ) from None
    except RecursionError:
        raise FormatError("not JSON: nested too deep", where=where) from None


def write_atomically(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and a rename.

    The file is either the old one or the whole new one, even if the process
    is killed midway. Missing parent folders are created.

    Raises
    ------
    FormatError
        If the folder cannot be written.
    """
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".nmrl-", suffix=".tmp")
    except OSError as err:
        raise FormatError(f"cannot write the file: {err.strerror}", where=str(path)) from None
    try:
        with os.fdopen(fd, "w") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
