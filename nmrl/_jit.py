"""One place that compiles nmrl's kernels with numba."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar, cast

from numba import njit

F = TypeVar("F", bound=Callable[..., Any])


def jit(function: F) -> F:
    """Compile ``function`` in nopython mode, cached on disk; typed as the function itself."""
    return cast(F, njit(cache=True)(function))
