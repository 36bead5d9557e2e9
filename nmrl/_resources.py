"""Where the grammars and the shipped specs live, in a wheel and in a source tree.

The top-level ``grammars/`` and ``specs/`` folders of the repository are copied
into the wheel as ``nmrl/grammars`` and ``nmrl/specs``; an editable install (or
a checkout on ``sys.path``) finds them beside the package instead. This module
is the one place that knows both locations.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path

__all__ = ["data_dir", "grammar_path"]

_PACKAGE = Path(__file__).resolve().parent


@cache
def data_dir(name: str) -> Path:
    """The folder ``name`` (``"grammars"`` or ``"specs"``) of the installed package.

    Raises
    ------
    FileNotFoundError
        If neither the wheel location nor the source-tree location exists.
    """
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(
        f"nmrl's {name}/ folder is missing: "
        f"looked in {_PACKAGE / name} and {_PACKAGE.parent / name}"
    )


def grammar_path(name: str) -> Path:
    """The path of grammar ``name`` (for example ``"spec"`` for ``spec.lark``)."""
    return data_dir("grammars") / f"{name}.lark"
