"""One place that compiles nmrl's kernels with numba."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


def jit(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk; typed as the function itself."""
    return cast(F, njit(cache=True)(function))


def inline_jit(function: F) -> F:
    """Like :func:`jit`, but inlined into its compiled callers.

    For small helpers called once per cell from a kernel's inner loop: a
    call that is not inlined passes every array argument with a reference
    count increment and decrement, which costs more than the helper's work.
    """
    return cast(F, njit(cache=True, inline="always")(function))
