"""The timing rule every tool in the compile benchmark is measured by.

Imported by ``benchmarks/compile.py`` and by the competitor scripts, which
run in their own virtual environments (so this file uses nothing beyond the
standard library).
"""

from __future__ import annotations

import time
from collections.abc import Callable

#: Runs are repeated while their total stays under this many seconds.
BUDGET = 0.5


def best_time(run: Callable[[], object], repeat: int) -> float:
    """The best time of at least ``repeat`` runs of ``run``.

    Runs continue while their total time stays under :data:`BUDGET`, so
    sub-millisecond runs are timed hundreds of times and the minimum is not
    at the mercy of one slow run. A run past a second ends the timing.
    """
    best = float("inf")
    total = 0.0
    count = 0
    while count < repeat or total < BUDGET:
        start = time.perf_counter()
        run()
        elapsed = time.perf_counter() - start
        best = min(best, elapsed)
        total += elapsed
        count += 1
        if best > 1.0:
            break
    return best
