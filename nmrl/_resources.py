"""Where the grammars and the shipped specs live, in a wheel and in a source tree.

The top-level ``grammars/`` and ``specs/`` folders of the repository are copied
into the wheel as ``nmrl/grammars`` and ``nmrl/specs``; an editable install (or
a checkout on ``sys.path``) finds them beside the package instead. This module
is the one place that knows both locations.
"""

from __future__ import annotations

import sys
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import lark

__all__ = ["data_dir", "grammar_path", "lalr_parser"]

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


def lalr_parser(name: str, **options: Any) -> lark.Lark:
    """Lark's LALR parser of grammar ``name``, its analysis cached beside the grammar.

    Building the tables takes longer than parsing a spec does (about 70 ms
    for the spec grammars), so lark's own cache keeps them in the grammars'
    ``__pycache__`` folder, as Python does bytecode and numba its kernels. Lark
    checks the grammar's and options' hash before it uses the file, and
    builds the tables afresh when the file is missing, stale or unreadable;
    where the folder cannot be written, every process builds them. The file
    keeps the grammar too, which hypothesis's ``from_lark`` reads.
    """
    import lark

    path = grammar_path(name)
    folder = path.parent / "__pycache__"
    cache_file: str | bool = False
    try:
        folder.mkdir(exist_ok=True)
        version = f"{sys.version_info.major}{sys.version_info.minor}"
        cache_file = str(folder / f"{name}.lark-{lark.__version__}.py{version}.cache")
    except OSError:
        pass
    return lark.Lark.open(
        str(path), parser="lalr", cache=cache_file, cache_grammar=bool(cache_file), **options
    )
