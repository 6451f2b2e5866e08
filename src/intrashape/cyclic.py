"""Monotone cyclic assignment by dynamic programming: the engine of outline correspondence.

Rows are template points in order around a closed outline, columns are positions on a sample
outline. A path gives every row one column; consecutive rows advance by 0 to ``max_step``
columns and the last row closes the lap back to the first. Bounding the step makes the map
onto (no run of more than ``max_step - 1`` columns is skipped), which is what keeps every part
of an intact sample represented.
"""

from __future__ import annotations

import numpy as np

__all__ = ["banded_cyclic_dp", "cyclic_dp"]


def cyclic_dp(
    cost: np.ndarray,
    *,
    max_step: int = 3,
    step_penalty: np.ndarray | None = None,
    starts: np.ndarray | None = None,
    no_stay: np.ndarray | None = None,
) -> tuple[np.ndarray, float, int]:
    """Cheapest monotone cyclic assignment of rows to columns, over many start columns at once.

    Parameters
    ----------
    cost : (n, m) float array
        Cost of row i at column j.
    max_step : int
        Largest advance in columns per row; ``max_step * n >= m`` is required.
    step_penalty : (max_step + 1,) float array, optional
        Cost of each step size.
    starts : (k,) int array, optional
        Columns of row 0 to try (default all m), solved together (batched).

    Returns
    -------
    cols : (n,) int array
        Unwrapped columns of the best path (``cols[0]`` is its start; take them mod m).
    total : float
        Its cost: ``sum_i cost[i, cols[i] % m] + step_penalty[cols[i + 1] - cols[i]]``, the
        closing step from the last row back to ``cols[0] + m`` included.
    start : int

    Raises
    ------
    ValueError
        If ``max_step * n < m`` (no path covers the columns).

    Notes
    -----
    O(k n m max_step) time and O(k n m) bytes of int8 back-pointers.
    """
    n, m = cost.shape
    k = int(max_step)
    if k * n < m:
        raise ValueError(f"max_step {k} x {n} rows cannot cover {m} columns")
    penalty = np.zeros(k + 1) if step_penalty is None else np.asarray(step_penalty, float)
    start_cols = np.arange(m) if starts is None else np.asarray(starts, int) % m
    batch = len(start_cols)
    absolute = (start_cols[:, None] + np.arange(m + 1)[None, :]) % m  # (batch, m + 1)
    value = np.full((batch, m + 1), np.inf)
    value[:, 0] = cost[0, start_cols]
    back = np.zeros((n, batch, m + 1), np.int8)
    stay = np.zeros((batch, m + 1)) if no_stay is None else np.where(no_stay[absolute], np.inf, 0.0)
    for i in range(1, n):
        best = value + penalty[0] + stay
        arg = np.zeros((batch, m + 1), np.int8)
        for d in range(1, k + 1):
            candidate = np.full((batch, m + 1), np.inf)
            candidate[:, d:] = value[:, :-d] + penalty[d]
            better = candidate < best
            best = np.where(better, candidate, best)
            arg[better] = d
        value = best + np.take(cost[i], absolute)
        back[i] = arg
    total = np.full(batch, np.inf)
    end = np.zeros(batch, int)
    for d in range(k + 1):  # the closing step back to relative column m (the next lap)
        if m - d < 0:
            continue
        closing = value[:, m - d] + penalty[d] + (stay[:, m] if d == 0 else 0.0)
        better = closing < total
        total = np.where(better, closing, total)
        end = np.where(better, m - d, end)
    b = int(np.argmin(total))
    r = int(end[b])
    rel = np.empty(n, int)
    for i in range(n - 1, -1, -1):
        rel[i] = r
        r -= int(back[i, b, r])
    return rel + int(start_cols[b]), float(total[b]), int(start_cols[b])


def banded_cyclic_dp(
    cost: np.ndarray,
    center: np.ndarray,
    m: int,
    *,
    max_step: int,
    step_penalty: np.ndarray,
    start_radius: int,
    no_stay: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """:func:`cyclic_dp` restricted to a band of columns around a predicted path.

    Parameters
    ----------
    cost : (n, w) float array
        ``cost[i, k]`` is the cost of row i at unwrapped column ``center[i] - h + k`` with
        ``w = 2 h + 1``.
    center : (n,) int array
        Predicted unwrapped column of every row, non-decreasing, ``center[-1] < center[0] + m``.
    m : int
        Columns in one lap.
    max_step : int
    step_penalty : (max_step + 1,) float array
    start_radius : int
        Start columns ``center[0] - start_radius .. center[0] + start_radius`` are tried.
    no_stay : (m,) bool array, optional
        As in :func:`cyclic_dp`.

    Returns
    -------
    cols : (n,) int array
        Unwrapped columns (``center`` itself when no path fits the band).
    total : float
        Its cost (inf when no path fits).
    """
    n, w = cost.shape
    h = (w - 1) // 2
    k_max = int(max_step)
    starts = np.arange(-start_radius, start_radius + 1)
    batch = len(starts)
    value = np.full((batch, w), np.inf)
    value[np.arange(batch), h + starts] = cost[0, h + starts]
    back = np.zeros((n, batch, w), np.int8)
    for i in range(1, n):
        shift = int(center[i] - center[i - 1])
        best = np.full((batch, w), np.inf)
        arg = np.zeros((batch, w), np.int8)
        if no_stay is not None:
            stay = np.where(no_stay[(center[i] - h + np.arange(w)) % m], np.inf, 0.0)
        for d in range(k_max + 1):
            offset = shift - d  # the predecessor of band index k is k + offset in row i - 1
            candidate = np.full((batch, w), np.inf)
            lo, hi = max(0, -offset), min(w, w - offset)
            if hi > lo:
                candidate[:, lo:hi] = value[:, lo + offset : hi + offset] + step_penalty[d]
                if d == 0 and no_stay is not None:
                    candidate += stay
            better = candidate < best
            best = np.where(better, candidate, best)
            arg[better] = d
        value = best + cost[i][None, :]
        back[i] = arg
    total = np.full(batch, np.inf)
    end = np.zeros(batch, int)
    last = center[-1] - h + np.arange(w)
    for b, s in enumerate(starts):  # the last row must reach the start column of the next lap
        d = center[0] + s + m - last
        ok = (d >= 0) & (d <= k_max)
        if ok.any():
            closing = np.where(ok, value[b] + step_penalty[np.clip(d, 0, k_max)], np.inf)
            end[b] = int(np.argmin(closing))
            total[b] = closing[end[b]]
    b = int(np.argmin(total))
    if not np.isfinite(total[b]):
        return np.asarray(center, int).copy(), float("inf")
    k = int(end[b])
    cols = np.empty(n, int)
    for i in range(n - 1, -1, -1):
        cols[i] = center[i] - h + k
        if i > 0:
            k = k + int(center[i] - center[i - 1]) - int(back[i, b, k])
    return cols, float(total[b])
