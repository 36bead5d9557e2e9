"""Statistics of learning curves: steps to a level, IQM and its bootstrap interval.

The interquartile mean (IQM, the mean of the middle 50 % of the runs) and its
stratified bootstrap interval follow Agarwal et al., "Deep Reinforcement
Learning at the Edge of the Statistical Precipice" (NeurIPS 2021): robust to
the odd failed run, and more precise than the median over few runs. The
bootstrap is :func:`scipy.stats.bootstrap`, which resamples each task's runs
separately when given one sample per task: that is the stratified bootstrap.

References
----------
.. [1] R. Agarwal, M. Schwarzer, P. S. Castro, A. Courville, M. G. Bellemare,
   "Deep Reinforcement Learning at the Edge of the Statistical Precipice",
   NeurIPS 2021.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["interquartile_mean", "iqm_interval", "iqm_intervals", "steps_quantiles", "steps_to"]

FloatArray = npt.NDArray[np.float64]


def steps_to(curve: Sequence[tuple[int, float]], level: float = 0.95) -> float:
    """The first checkpoint from which the value stays at or above ``level``.

    Parameters
    ----------
    curve : sequence of (int, float)
        (steps, value) at each checkpoint, in order.
    level : float

    Returns
    -------
    float
        The steps, or ``inf`` if the last checkpoint is below ``level``.

    Examples
    --------
    >>> steps_to([(1, 0.2), (2, 0.97), (3, 0.9), (4, 0.96), (5, 1.0)])
    4
    >>> steps_to([(1, 1.0), (2, 0.5)])
    inf
    """
    reached: float = math.inf
    for steps, value in reversed(curve):
        if not value >= level:
            break
        reached = steps
    return reached


def steps_quantiles(steps: Sequence[float]) -> tuple[float, float, float]:
    """Median, 25th and 75th percentile of steps-to-a-level over runs.

    Runs that never got there (``inf``) rank last, so a median is finite
    only if more than half of the runs got there.

    Examples
    --------
    >>> steps_quantiles([3, 1, 2, math.inf, math.inf])
    (3.0, 2.0, inf)
    """
    values = np.asarray(steps, dtype=float)
    median, low, high = (float(np.percentile(values, p, method="nearest")) for p in (50, 25, 75))
    return median, low, high


def interquartile_mean(values: npt.ArrayLike, axis: int = -1) -> FloatArray | float:
    """The mean of the middle 50 % of ``values`` along ``axis`` (25 % trimmed each side).

    Examples
    --------
    >>> interquartile_mean([0.0, 1.0, 2.0, 3.0, 100.0, -50.0, 4.0, 5.0])
    2.5
    """
    from scipy.stats import trim_mean

    result = trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)
    return float(result) if np.ndim(result) == 0 else np.asarray(result, dtype=float)


def iqm_interval(
    samples: Sequence[npt.ArrayLike],
    *,
    confidence: float = 0.95,
    resamples: int = 2000,
    seed: int | np.random.Generator | None = 0,
) -> tuple[float, float, float]:
    """The IQM of all runs of all tasks, with a stratified bootstrap interval.

    Parameters
    ----------
    samples : sequence of array_like
        One array of run scores per task (one task: a plain bootstrap).
    confidence : float
    resamples : int
    seed : int, Generator or None

    Returns
    -------
    (float, float, float)
        The IQM and the interval's low and high ends (``nan`` when some task
        has fewer than two runs: no interval).

    Examples
    --------
    >>> iqm, low, high = iqm_interval([[0.9, 1.0, 0.95, 0.2], [0.5, 0.6, 0.55, 0.5]])
    >>> low <= iqm <= high
    True
    """
    arrays = [np.asarray(s, dtype=float).reshape(-1, 1) for s in samples]
    iqm, low, high = iqm_intervals(arrays, confidence=confidence, resamples=resamples, seed=seed)
    return float(iqm[0]), float(low[0]), float(high[0])


def iqm_intervals(
    curves: Sequence[npt.ArrayLike],
    *,
    confidence: float = 0.95,
    resamples: int = 2000,
    seed: int | np.random.Generator | None = 0,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`iqm_interval` at every checkpoint of learning curves, in one bootstrap.

    Parameters
    ----------
    curves : sequence of array_like
        One array per task, of shape (runs, checkpoints); every task has the
        same checkpoints.
    confidence, resamples, seed
        As for :func:`iqm_interval`. Each resample draws one set of runs
        per task for all checkpoints.

    Returns
    -------
    (ndarray, ndarray, ndarray)
        The IQM at each checkpoint, and the interval's low and high ends
        (``nan`` when some task has fewer than two runs).

    Examples
    --------
    >>> curves = [[[0.1, 0.9], [0.2, 1.0], [0.0, 0.8], [0.1, 0.9]]]
    >>> iqm, low, high = iqm_intervals(curves)
    >>> iqm.round(2).tolist(), bool((low <= iqm).all() and (iqm <= high).all())
    ([0.1, 0.9], True)
    """
    from scipy import stats

    bootstrap: Any = stats.bootstrap  # its stubs do not cover several samples
    # Checkpoints first, runs last: the axis the bootstrap resamples.
    arrays = [np.atleast_2d(np.asarray(c, dtype=float)).T for c in curves]
    iqm = np.asarray(interquartile_mean(np.concatenate(arrays, axis=-1)), dtype=float)
    iqm = iqm.reshape(-1)
    if any(a.shape[-1] < 2 for a in arrays):
        nan = np.full_like(iqm, math.nan)
        return iqm, nan, nan.copy()

    def statistic(*xs: FloatArray, axis: int = -1) -> FloatArray | float:
        return interquartile_mean(np.concatenate(xs, axis=axis), axis=axis)

    result = bootstrap(
        tuple(arrays),
        statistic,
        n_resamples=resamples,
        confidence_level=confidence,
        method="percentile",
        vectorized=True,
        axis=-1,
        random_state=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    low = np.asarray(interval.low, dtype=float).reshape(-1)
    high = np.asarray(interval.high, dtype=float).reshape(-1)
    return iqm, low, high
