"""Statistics for experiment results: bootstrap confidence intervals, running means, summaries.

Everything here is plain, vectorised NumPy and deterministic: every resampling function takes
a ``seed`` and draws from its own ``numpy.random.Generator(PCG64(seed))``, so the same data
and seed give bit-identical intervals in any process.

The confidence intervals are *percentile bootstrap* intervals over independent runs
(Efron & Tibshirani 1993, §13.3): resample the runs with replacement ``n_resamples`` times,
compute the mean of each resample, and take the ``(1 - confidence) / 2`` and
``(1 + confidence) / 2`` quantiles of those means. With a single run the interval is
degenerate (``[x, x]``): one run carries no information about the spread, and the summary
records ``n`` so a reader can tell.
"""

from __future__ import annotations

import math
from typing import Any, TypedDict, Unpack

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ibsr import _core

__all__ = [
    "DEFAULT_RESAMPLES",
    "BootstrapOptions",
    "bootstrap_ci",
    "bootstrap_curve_ci",
    "bootstrap_mean_ci",
    "running_mean",
    "summarize",
]

#: Bootstrap resamples used when the caller does not say otherwise.
DEFAULT_RESAMPLES = 4000

# Curves are resampled in column blocks so that the (resamples x columns) matrix of resampled
# means never needs more than about this many float64 values at once (~64 MiB).
_CURVE_BLOCK_VALUES = 8_000_000


def _check_confidence(confidence: float) -> None:
    if not (0.0 < confidence < 1.0):
        raise _core.InvalidParameterError(
            f"invalid parameter `confidence` = {confidence!r}: must lie strictly between 0 and 1"
        )


def _check_resamples(n_resamples: int) -> None:
    if int(n_resamples) < 1:
        raise _core.InvalidParameterError(
            f"invalid parameter `n_resamples` = {n_resamples!r}: must be at least 1"
        )


def _resample_weights(n: int, n_resamples: int, seed: int) -> NDArray[np.float64]:
    """Multinomial resampling counts, shape (n_resamples, n); each row sums to n.

    Drawing counts instead of index arrays lets the mean of every resample be one matrix
    product, which is what keeps the curve intervals cheap.
    """
    rng = np.random.Generator(np.random.PCG64(seed))
    return rng.multinomial(n, np.full(n, 1.0 / n), size=n_resamples).astype(np.float64)


def _row_quantiles(
    rows: NDArray[np.float64], qs: tuple[float, float]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The ``qs`` quantiles of every row, as ``numpy.quantile``'s default ("linear") method.

    A full sort per row is not needed for two quantiles: one ``numpy.partition`` places the
    (at most four) order statistics that the linear interpolation reads, which is several
    times faster on the (steps x resamples) matrices of the curve bands.
    """
    m = rows.shape[1]
    positions = [q * (m - 1) for q in qs]
    kth = sorted({math.floor(p) for p in positions} | {math.ceil(p) for p in positions})
    part = np.partition(rows, kth, axis=1)
    out = []
    for p in positions:
        f, c = math.floor(p), math.ceil(p)
        frac = p - f
        out.append(part[:, f] + (part[:, c] - part[:, f]) * frac)
    return out[0], out[1]


def bootstrap_mean_ci(
    values: ArrayLike,
    *,
    confidence: float = 0.95,
    n_resamples: int = DEFAULT_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of the mean of a 1-D sample.

    Non-finite values are rejected (a NaN would silently poison every resample); filter
    them out before calling. An empty sample has no interval and raises
    ``ibsr.InvalidParameterError`` (a ``ValueError``).

    >>> lo, hi = bootstrap_mean_ci([1.0, 2.0, 3.0, 4.0], seed=1)
    >>> 1.0 <= lo <= 2.5 <= hi <= 4.0
    True
    """
    _check_confidence(confidence)
    _check_resamples(n_resamples)
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        raise _core.InvalidParameterError("cannot bootstrap an empty sample")
    if not np.all(np.isfinite(x)):
        raise _core.InvalidParameterError("sample contains NaN or infinite values")
    lo, hi = bootstrap_curve_ci(
        x[:, None], confidence=confidence, n_resamples=n_resamples, seed=seed
    )
    return float(lo[0]), float(hi[0])


#: Alias of :func:`bootstrap_mean_ci` (the mean is the only statistic the results use).
bootstrap_ci = bootstrap_mean_ci


def bootstrap_curve_ci(
    curves: ArrayLike,
    *,
    confidence: float = 0.95,
    n_resamples: int = 1000,
    seed: int = 0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Pointwise percentile bootstrap CI of the mean curve over runs.

    ``curves`` has shape (n_runs, ...): one curve (of any trailing shape) per run. The same
    resampled sets of runs are used at every point, so neighbouring points of the band are
    consistent with each other. Returns ``(lo, hi)``, each of the trailing shape.
    """
    _check_confidence(confidence)
    _check_resamples(n_resamples)
    c = np.asarray(curves, dtype=np.float64)
    if c.ndim < 1 or c.shape[0] == 0:
        raise _core.ShapeMismatchError("curves must have at least one run along axis 0")
    tail = c.shape[1:]
    flat = c.reshape(c.shape[0], -1)
    n, width = flat.shape
    weights = _resample_weights(n, n_resamples, seed) / n
    q = ((1.0 - confidence) / 2.0, (1.0 + confidence) / 2.0)
    lo = np.empty(width)
    hi = np.empty(width)
    block = max(1, _CURVE_BLOCK_VALUES // n_resamples)
    for start in range(0, width, block):
        stop = min(width, start + block)
        # (columns, resamples), each row contiguous for the selection below.
        means = np.ascontiguousarray((weights @ flat[:, start:stop]).T)
        lo[start:stop], hi[start:stop] = _row_quantiles(means, q)
    # A constant column gives resample means that differ from the constant by a rounding
    # error of the weighted sum; clamp the band into the data's range so constant data has
    # an exactly zero-width interval, as it must.
    lo = np.maximum(lo, flat.min(axis=0))
    hi = np.minimum(hi, flat.max(axis=0))
    return lo.reshape(tail), hi.reshape(tail)


def running_mean(values: ArrayLike, axis: int = -1) -> NDArray[np.float64]:
    """Running mean along ``axis``: element t is the mean of elements 0..=t.

    This is the paper's "average reward" curve when applied to the rewards of one episode.

    >>> running_mean([2.0, 4.0, 0.0]).tolist()
    [2.0, 3.0, 2.0]
    """
    x = np.asarray(values, dtype=np.float64)
    if x.ndim == 0:
        raise _core.ShapeMismatchError("running_mean needs at least one dimension")
    counts = np.arange(1, x.shape[axis] + 1, dtype=np.float64)
    shape = [1] * x.ndim
    shape[axis] = -1
    return np.cumsum(x, axis=axis) / counts.reshape(shape)


class BootstrapOptions(TypedDict, total=False):
    """The resampling options of :func:`bootstrap_mean_ci`, which :func:`summarize` passes on
    (each optional, with :func:`bootstrap_mean_ci`'s defaults)."""

    confidence: float
    n_resamples: int
    seed: int


def summarize(values: ArrayLike, **options: Unpack[BootstrapOptions]) -> dict[str, Any]:
    """``{"mean": m, "ci95": [lo, hi], "n": n}`` of the finite values of a sample, JSON-ready.

    Non-finite values (e.g. the first-goal step of runs that never reached the goal, encoded
    as NaN) are left out and ``n`` counts only the values used. An empty sample gives
    ``{"mean": None, "ci95": [None, None], "n": 0}``. ``options`` (``confidence``,
    ``n_resamples``, ``seed``) go to :func:`bootstrap_mean_ci`.
    """
    x = np.asarray(values, dtype=np.float64).ravel()
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": None, "ci95": [None, None], "n": 0}
    lo, hi = bootstrap_mean_ci(x, **options)
    return {"mean": float(x.mean()), "ci95": [lo, hi], "n": int(x.size)}
