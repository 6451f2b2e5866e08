"""Positions on a sample outline for the outline correspondence's dynamic programmes.

A sample outline (ordered, closed, possibly with gaps: missing arcs, see
:func:`intrashape.geometry.curves.contour_gaps`) is resampled at an even spacing along its real
segments; every gap becomes one *gap column*. Template points that the dynamic programme puts
on a gap column are null points. Also the coarse descriptor cost and the local rigid motions
of the fine stage.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intrashape.descriptors import (
    chi2_cost,
    inner_distance_shape_context,
    shape_context,
    turning_descriptor,
)

__all__ = ["Columns", "descriptor_cost", "gap_lengths", "local_motions", "outline_columns"]

#: Half-window lengths (fractions of the template's point count) of the turning descriptor.
TURN_SCALES = (0.01, 0.02, 0.04, 0.08, 0.16)


@dataclass
class Columns:
    """Columns of a sample outline, in traversal order.

    Attributes
    ----------
    pos : (m, 2) float array
        Positions in the working frame (a gap column: its chord's midpoint).
    u : (m,) float array
        Arc length along the original polyline (gap chords counted).
    gap : (m,) bool array
        Gap columns.
    key : (m,) float array
        Arc length in traversal direction from the polyline's point 0.
    length : float
        Polyline length, gap chords included.
    """

    pos: np.ndarray
    u: np.ndarray
    gap: np.ndarray
    key: np.ndarray
    length: float


def gap_lengths(
    points: np.ndarray, gaps: np.ndarray, template_length: float, max_ratio: float = 3.0
) -> np.ndarray:
    """Expected length of the outline lost in each gap of a sample.

    A lost arc is at least as long as its chord, and together the arcs make up what the
    sample's real outline lacks against the template's length: each gap gets its share (by
    chord) of that shortfall, between one and ``max_ratio`` chords (a shortfall is also what
    any shorter member of the group shows, so it is not trusted beyond that).

    Parameters
    ----------
    points : (n, 2) float array
        The sample outline, in a frame of about the template's scale.
    gaps : (n,) bool array
    template_length : float
        The template's perimeter in the same frame.
    max_ratio : float

    Returns
    -------
    (n,) float array
        Expected lost length for gap segments, 0 elsewhere.
    """
    seg = np.linalg.norm(np.roll(points, -1, axis=0) - points, axis=1)
    chord = np.where(gaps, seg, 0.0)
    shortfall = template_length - float(seg[~gaps].sum())
    if not gaps.any() or shortfall <= chord.sum():
        return chord
    return chord * float(np.clip(shortfall / chord.sum(), 1.0, max_ratio))


def outline_columns(
    points: np.ndarray,
    gaps: np.ndarray,
    spacing: float,
    reverse: bool,
    lost: np.ndarray | None = None,
) -> Columns:
    """Resample a sample outline at ``spacing`` along its real segments; gaps get gap columns.

    Parameters
    ----------
    points : (n, 2) float array
        The outline in the working frame.
    gaps : (n,) bool array
        Gap segments (segment i runs from point i to point i + 1 mod n).
    spacing : float
    reverse : bool
        Traverse the outline backwards (to agree with the template's orientation).
    lost : (n,) float array, optional
        Expected length lost in each gap (:func:`gap_lengths`): a gap gets one column per
        ``spacing`` of it (at least one), spread along its chord. Since a programme step
        crosses a bounded number of columns, the template points of a lost arc must then
        cross the gap instead of being squeezed onto its neighbours. Default: one column.

    Returns
    -------
    Columns
    """
    n = len(points)
    nxt = np.roll(points, -1, axis=0)
    seg = np.linalg.norm(nxt - points, axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    rcum = np.concatenate([[0.0], np.cumsum(np.where(gaps, 0.0, seg))])
    real = float(rcum[-1])
    k = max(8, int(round(real / spacing)))
    first = int(np.flatnonzero(gaps)[0]) if gaps.any() else -1
    r = (np.arange(k) + 0.5) * (real / k)
    if gaps.any():  # start just after the first gap so that the stretches are contiguous
        r = (rcum[first + 1] + r) % real
    segi = np.clip(np.searchsorted(rcum, r, side="right") - 1, 0, n - 1)
    on_gap = gaps[segi]
    while on_gap.any():  # a point exactly at a run of gap segments moves to the next real one
        segi[on_gap] = (segi[on_gap] + 1) % n
        on_gap = gaps[segi]
    f = np.clip((r - rcum[segi]) / np.maximum(seg[segi], 1e-300), 0, 1)
    pos = points[segi] + f[:, None] * (nxt[segi] - points[segi])
    u = cum[segi] + f * seg[segi]
    gap = np.zeros(k, bool)
    if gaps.any():
        offset = cum[first + 1]
        along = (u - offset) % cum[-1]
        order = np.argsort(along, kind="stable")
        pos, u, along = pos[order], u[order], along[order]
        gap_idx = np.flatnonzero(gaps)
        count = np.ones(len(gap_idx), dtype=int)
        if lost is not None:
            count = np.maximum(1, np.round(np.asarray(lost)[gap_idx] / spacing).astype(int))
        frac = np.concatenate([(np.arange(c) + 0.5) / c for c in count])
        owner = np.repeat(gap_idx, count)
        gap_u = cum[owner] + frac * seg[owner]
        gap_pos = points[owner] + frac[:, None] * (nxt[owner] - points[owner])
        gap_along = (gap_u - offset) % cum[-1]
        g_order = np.argsort(gap_along, kind="stable")
        at = np.searchsorted(along, gap_along[g_order], side="right")
        pos = np.insert(pos, at, gap_pos[g_order], axis=0)
        u = np.insert(u, at, gap_u[g_order])
        gap = np.insert(gap, at, True)
    if reverse:
        pos, u, gap = pos[::-1].copy(), u[::-1].copy(), gap[::-1].copy()
    length = float(cum[-1])
    key = np.mod(-u, length) if reverse else np.mod(u, length)
    return Columns(pos, u, gap, key, length)


def descriptor_cost(method: str, template: np.ndarray, cols: Columns, turn_weight: float):
    """(n, m) coarse descriptor cost of template points against the real sample columns.

    Parameters
    ----------
    method : str
        ``"idsc"``, ``"sc"``, ``"turn"`` or a combination joined by ``"+"``: histogram costs
        (chi-square, in [0, 1]) are averaged; the turning cost is added with ``turn_weight``.
    template : (n, 2) float array
        Evenly resampled template outline.
    cols : Columns
        The coarse sample columns; gap columns get a cost of 0 here (the caller sets theirs).
    turn_weight : float

    Returns
    -------
    (n, m) float array
    """
    parts = [p.strip() for p in method.split("+")]
    real = ~cols.gap
    smp = cols.pos[real]
    total = np.zeros((len(template), len(cols.pos)))
    histograms = {"sc": shape_context, "idsc": inner_distance_shape_context}
    for part in parts:
        if part in histograms:
            ht = histograms[part](template)
            hs = np.zeros((len(cols.pos), ht.shape[1]))
            # inner distances of a gapped sample are taken inside its chord-closed outline
            hs[real] = histograms[part](smp)
            total += chi2_cost(ht, hs) / len(parts)
        elif part == "turn":
            ft = turning_descriptor(template, TURN_SCALES)
            fs = np.zeros((len(cols.pos), ft.shape[1]))
            fs[real] = turning_descriptor(smp, TURN_SCALES, n_ref=len(template))
            c = np.sum((ft[:, None, :] - fs[None, :, :]) ** 2, axis=2) / (2 * ft.shape[1])
            if not real.all():
                # windows that reach across a gap see the chord, not the outline: no evidence
                idx = np.flatnonzero(real)
                reach = max(1, int(round(max(TURN_SCALES) * len(template))))
                k = np.arange(len(idx))
                dist = np.full(len(idx), np.inf)
                for g in np.searchsorted(idx, np.flatnonzero(~real)):
                    d = np.abs(k - g + 0.5)
                    dist = np.minimum(dist, np.minimum(d, len(idx) - d))
                c[:, idx[dist < reach]] = np.median(c[:, idx])
            total += turn_weight * c
        else:
            raise ValueError(f"unknown descriptor {part!r} in method {method!r}")
    return total


def local_motions(t_query, t_pairs, length, src, dst, sigma, scale, robust_tau=None, robust_iter=2):
    """Local rigid motions along the template: weighted 2D Procrustes at a fixed scale.

    Parameters
    ----------
    t_query : (q,) float array
        Template arc lengths where a motion is wanted.
    t_pairs : (p,) float array
        Template arc lengths of the pairs.
    length : float
        Template perimeter (arc distances are cyclic).
    src, dst : (p, 2) float arrays
        Sample and template points of the pairs.
    sigma : float
        Gaussian width of the weights, in template arc length.
    scale : float
        The fixed (global) scale.
    robust_tau : float or None
        With a value, ``robust_iter`` re-weightings by ``exp(-r^2 / (2 tau^2))`` of each pair's
        residual: pairs across a joint (another part's motion) drop out, so an articulated
        part is aligned by its own rotation.
    robust_iter : int

    Returns
    -------
    angle : (q,) float array
    translation : (q, 2) float array
        ``dst ~ scale * R(angle) src + translation`` near each query point.
    """
    dt = np.abs(t_query[:, None] - t_pairs[None, :])
    w0 = np.exp(-0.5 * (np.minimum(dt, length - dt) / sigma) ** 2)
    w = w0
    n_iter = 1 + (int(robust_iter) if robust_tau else 0)
    for it in range(n_iter):
        wn = w / np.maximum(w.sum(1, keepdims=True), 1e-300)
        ms, md = wn @ src, wn @ dst
        sx, sy = wn * src[None, :, 0], wn * src[None, :, 1]
        a = sx @ dst[:, 0] + sy @ dst[:, 1] - np.sum(ms * md, axis=1)
        b = sx @ dst[:, 1] - sy @ dst[:, 0] - (ms[:, 0] * md[:, 1] - ms[:, 1] * md[:, 0])
        angle = np.arctan2(b, a)
        c, s = np.cos(angle), np.sin(angle)
        t = md - scale * np.column_stack([c * ms[:, 0] - s * ms[:, 1], s * ms[:, 0] + c * ms[:, 1]])
        if it < n_iter - 1:
            px = scale * (c[:, None] * src[None, :, 0] - s[:, None] * src[None, :, 1]) + t[:, 0:1]
            py = scale * (s[:, None] * src[None, :, 0] + c[:, None] * src[None, :, 1]) + t[:, 1:2]
            r2 = (px - dst[None, :, 0]) ** 2 + (py - dst[None, :, 1]) ** 2
            w = w0 * np.exp(-0.5 * r2 / robust_tau**2)
    return angle, t
