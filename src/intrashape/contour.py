"""Order-preserving correspondence of closed 2D contours and the 2D deformation built on it.

Sec. 5.1 of the paper registers butterfly silhouettes with a deformation guided by *local rigid
transformations* so that local structures survive, then takes nearest neighbours. Two things go
wrong when a general point-set method (coherent point drift) is used on a damaged outline
instead: where a cut is closed by a chord or a smooth refill, the Gaussian mixture pulls the
template's lost arc onto it (so the loss is never seen as null points); and nearest neighbours
on a contour with thin parts (antennae, legs, tails) jump between neighbouring parts.

This module uses what a contour has and a point cloud does not, its order:

``order_preserving_match``
    the cyclic, monotone correspondence of the template's points to the sample's outline:
    dynamic time warping with the truncated cost ``min(distance, null_cost)``, so that a
    stretch of either contour without a counterpart (a lost arc, a chord, an extra part) costs
    a fixed amount a point and its template points become null points. Gaps in the sample's
    outline (a 2D ``cut``) are kept empty. O(n m) time and memory.
``fit_contour``
    the deformation: a CPD start, then coarse-to-fine rounds of (order-preserving match of the
    deformed template; trusted matched pairs as control points; local rigid refinement of the
    control points; the affine moving-least-squares map of Eq. (9) with arc-length (geodesic)
    distances along the template contour in the weights). Unmatched template points and their
    rim take no part in the fit, so a lost arc moves with its neighbours instead of being
    zipped onto whatever closes the loss.

Both work in the normalised, rigidly aligned frame (Eq. 8, Sec. 3.2.1). Measured against CPD,
MLS and rigid matching in ``benchmarks/bench_correspondence_2d.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from intrashape import geodesic
from intrashape.deform import Deformation, MLSField, fit_cpd, mls_affine, refine_local_rigid
from intrashape.geodesic import signed_area
from intrashape.template import resample_contour, resample_outline

__all__ = ["fit_contour", "order_preserving_match"]


def _as_contour(points: Any, name: str) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be an ordered (n_points, 2) contour, got shape {arr.shape}")
    if len(arr) < 3:
        raise ValueError(f"{name} needs at least 3 points, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite coordinates")
    return arr


def _dtw_partners(dist: np.ndarray, null_cost: float, free: int) -> np.ndarray:
    """Column partner of every row along the cheapest monotone path through ``dist``.

    Dynamic time warping with steps (1, 1), (1, 0) and (0, 1) over the truncated cost
    ``min(dist, null_cost)``: every row and every column lies on the path, a stretch with no
    counterpart costs ``null_cost`` a point. The path starts in one of the first ``free``
    columns of row 0 and ends in one of the last ``free`` columns of the last row. Returns, for
    each row, the column of its cheapest cell on the path.
    """
    n, m = dist.shape
    cost = np.minimum(dist, null_cost)
    kidx = np.empty((n, m), dtype=np.int32)
    from_diag = np.zeros((n, m), dtype=bool)
    cols = np.arange(m, dtype=np.int32)
    upper = np.full(m, np.inf)
    upper[:free] = 0.0  # a virtual row above row 0: free start
    prev = None
    for i in range(n):
        if prev is not None:
            shifted = np.concatenate([[np.inf], prev[:-1]])
            from_diag[i] = shifted <= prev
            upper = np.minimum(shifted, prev)
        csum = np.cumsum(cost[i])
        key = upper - (csum - cost[i])
        run = np.minimum.accumulate(key)
        kidx[i] = np.maximum.accumulate(np.where(key <= run, cols, 0))
        prev = csum + run
    j = int(m - free + np.argmin(prev[m - free :]))
    partner = np.empty(n, dtype=np.int64)
    for i in range(n - 1, -1, -1):
        k = int(kidx[i, j])
        partner[i] = k + int(np.argmin(dist[i, k : j + 1]))
        j = k - 1 if from_diag[i, k] else k
        j = max(j, 0)
    return partner


def order_preserving_match(
    template: np.ndarray,
    sample: np.ndarray,
    *,
    null_cost: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cyclic order-preserving alignment of template points to a sample contour.

    Parameters
    ----------
    template : (n, 2) float array
        Ordered closed contour (e.g. the deformed template sampling points).
    sample : (m, 2) float array
        Ordered closed contour of the sample, in the same frame and at about the same scale.
    null_cost : float
        Cost per point of a stretch of either contour with no counterpart, in distance units
        (the truncation of the matching cost); template points whose partner is farther
        are null points.

    Returns
    -------
    points : (n, 2) float64 array
        Each template point's partner on the sample contour (null points: the template point).
    observed : (n,) bool array
        False for null points.
    distance : (n,) float64 array
        Distance from each template point to its partner.

    Notes
    -----
    The sample is resampled at the template's point spacing
    (:func:`intrashape.template.resample_outline`, which leaves gaps in the outline empty), the
    orientations are made to agree (the sample is traversed backwards when its signed area has
    the other sign), and the cycle is cut at the template point that fits best (smallest
    nearest-neighbour distances around it) and a little before its nearest sample point; the
    sample sequence is extended past the cut by the same margin and the path may start and end
    anywhere in that margin. Dynamic time warping with a truncated cost then gives the monotone
    correspondence in which every point of both contours takes part: unlike independent nearest
    neighbours, partners cannot jump between neighbouring thin parts or cross, and on a smooth
    stretch they spread along it in proportion instead of sliding. O(n m) time and memory.
    """
    tpl = _as_contour(template, "template")
    smp = _as_contour(sample, "sample")
    if not null_cost > 0:
        raise ValueError(f"null_cost must be positive, got {null_cost}")
    n = len(tpl)
    _, tpl_length = geodesic.contour_arclength(tpl)
    smp = resample_outline(smp, tpl_length / n)
    m = len(smp)
    if signed_area(tpl) * signed_area(smp) < 0:
        smp = smp[::-1]
    nn_dist, nn_idx = cKDTree(smp).query(tpl)
    window = max(1, n // 100)
    smooth = np.convolve(
        np.concatenate([nn_dist[-window:], nn_dist, nn_dist[:window]]),
        np.ones(2 * window + 1),
        mode="valid",
    )
    i0 = int(np.argmin(smooth))
    margin = max(2, m // 50)
    seq = np.roll(np.arange(m), -int((nn_idx[i0] - margin) % m))
    seq = np.concatenate([seq, seq[: 2 * margin]])
    t_order = np.roll(np.arange(n), -i0)
    diff = tpl[t_order][:, None, :] - smp[seq][None, :, :]
    dist = np.sqrt(np.einsum("ijk,ijk->ij", diff, diff))
    local = _dtw_partners(dist, float(null_cost), 2 * margin)
    points = np.empty_like(tpl)
    points[t_order] = smp[seq[local]]
    distance = np.linalg.norm(points - tpl, axis=1)
    observed = distance <= null_cost
    points[~observed] = tpl[~observed]
    return points, observed, distance


def fit_contour(
    source: np.ndarray,
    target: np.ndarray,
    *,
    null_cost: float = 0.05,
    levels: tuple[int, ...] = (12, 24, 48, 96),
    anneal: float = 2.0,
    rim: float = 4.0,
    init: str = "cpd",
    cpd_params: dict[str, Any] | None = None,
    rounds: int = 3,
    alpha: float = 1.0,
    regularization: float = 1e-3,
    refine_iter: int = 2,
    patch_radius: float = 2.0,
    n_fit: int = 600,
    seed: int = 0,
) -> Deformation:
    """Order-preserving, locally rigid 2D contour registration template -> sample (Sec. 5.1).

    Parameters
    ----------
    source : (M, 2) float array
        The template contour (ordered, closed), normalised and rigidly pre-aligned.
    target : (N, 2) float array
        The sample contour (ordered, closed) in the same frame.
    null_cost : float
        Distance beyond which a template point is left unmatched in the last level (the
        workflow passes ``match.max_distance``); level ``l`` of ``L`` uses
        ``null_cost * anneal ** ((L - 1 - l) / (L - 1))``, so early, coarse levels still find
        partners for parts the start leaves farther off.
    levels : tuple of int
        Numbers of MLS control points, coarse to fine (evenly spaced in arc length among the
        trusted matched template points).
    anneal : float
        Factor on ``null_cost`` at the coarsest level (1 disables the schedule).
    rim : float
        Matched points closer than ``rim * null_cost`` (arc length along the template) to an
        unmatched one are not used as control points: next to a lost arc their partners lie on
        whatever closes the gap (a chord), and fitting them would zip the arc shut round
        after round.
    init : {"cpd", "rigid"}
        Start of the first round: the template under a coherent-point-drift fit
        (:func:`intrashape.deform.fit_cpd`, ``sigma2`` 0.01 unless ``cpd_params`` says
        otherwise), which brings the global shape closer, or the rigid pre-alignment only.
    cpd_params : dict or None
        Keyword arguments of that CPD fit.
    rounds : int
        Match-and-fit rounds per level.
    alpha, regularization : float
        Of the MLS map (:func:`intrashape.deform.mls_affine`).
    refine_iter : int
        Local rigid refinements of the control points after each fit
        (:func:`intrashape.deform.refine_local_rigid`); 0 disables.
    patch_radius : float
        Their patch radius in control-point spacings.
    n_fit : int
        The template is resampled to this many points for the fit (the returned map applies to
        any points near the template).
    seed : int
        Seed of the CPD start.

    Returns
    -------
    Deformation
        ``method="contour"``: the final MLS map with arc-length weights along the template;
        ``details`` holds ``control_source``, ``control_target`` and ``matched_fraction`` (of the
        last round).

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, non-positive parameters, unknown ``init``.

    Notes
    -----
    Each round: :func:`order_preserving_match` of the deformed template to the sample with the
    level's null cost; the trusted matched points (outside the rim of unmatched stretches),
    thinned evenly in arc length to the level's number, become the control points p_i with
    their partners q_i; local rigid refinement of the q_i; the template is deformed by the MLS
    map of Eq. (9) with arc-length distances along the template contour in the weights. A lost
    arc takes no part in the fit and follows its neighbours. Benchmarked against CPD, MLS and
    rigid matching in ``benchmarks/bench_correspondence_2d.py``.
    """
    src = _as_contour(source, "source")
    tgt = _as_contour(target, "target")
    if not null_cost > 0:
        raise ValueError(f"null_cost must be positive, got {null_cost}")
    if not levels or min(levels) < 3:
        raise ValueError(f"levels must be numbers of control points >= 3, got {levels}")
    fit_src = resample_contour(src, min(int(n_fit), max(len(src), 3)))
    s, length = geodesic.contour_arclength(fit_src)
    if init == "cpd":
        start = fit_cpd(fit_src, tgt, seed=seed, **({"sigma2": 0.01} | (cpd_params or {})))
        deformed = start(fit_src)
    elif init == "rigid":
        deformed = fit_src.copy()
    else:
        raise ValueError(f"init must be 'rigid' or 'cpd', got {init!r}")
    p = q = None
    field_ = None
    matched_fraction = 0.0
    total_rounds = 0
    for level, k in enumerate(levels):
        cost = null_cost * anneal ** ((len(levels) - 1 - level) / max(len(levels) - 1, 1))
        for _ in range(int(rounds)):
            total_rounds += 1
            partners, matched, _ = order_preserving_match(deformed, tgt, null_cost=cost)
            matched_fraction = float(matched.mean())
            # next to an unmatched stretch the partners slide onto whatever closes the gap (a
            # chord): fitting them would zip the lost arc shut round after round.
            ok = np.flatnonzero(matched & (_arc_gap(s, length, ~matched) > rim * null_cost))
            if len(ok) < 3:
                break
            take = ok[_even_in_arclength(s[ok], min(int(k), len(ok)))]
            p = fit_src[take]
            q = partners[take]
            field_ = geodesic.SurfaceDistance.from_contour(fit_src, p)
            if refine_iter > 0:
                q, _ = refine_local_rigid(
                    fit_src,
                    tgt,
                    p,
                    q,
                    field_,
                    alpha,
                    regularization,
                    refine_iter,
                    patch_radius,
                )
            deformed = mls_affine(
                fit_src, p, q, field_(fit_src), alpha=alpha, regularization=regularization
            )
    if field_ is None:
        return Deformation(
            "contour",
            False,
            total_rounds,
            "contour matching found fewer than 3 partners; identity",
            2,
            lambda x: x.copy(),
        )
    apply = MLSField(field_, p, q, alpha, float(regularization))
    message = (
        f"order-preserving contour match + MLS (Eq. 9, arc-length weights): {len(p)} control "
        f"points, {total_rounds} rounds, {100 * matched_fraction:.1f}% of the template matched"
    )
    details = {"control_source": p, "control_target": q, "matched_fraction": matched_fraction}
    return Deformation("contour", True, total_rounds, message, 2, apply, details)


def _arc_gap(s: np.ndarray, length: float, null: np.ndarray) -> np.ndarray:
    """Arc-length distance from each contour point to the nearest null point (inf if none)."""
    if not null.any():
        return np.full(len(s), np.inf)
    sn = s[null]
    pos = np.searchsorted(sn, s)
    before = sn[(pos - 1) % len(sn)]
    after = sn[pos % len(sn)]
    d1 = (s - before) % length
    d2 = (after - s) % length
    return np.minimum(d1, d2)


def _even_in_arclength(s: np.ndarray, k: int) -> np.ndarray:
    """Indices into sorted-by-order ``s`` of ``k`` entries spread evenly in arc length."""
    if k >= len(s):
        return np.arange(len(s))
    targets = np.linspace(s[0], s[-1], k)
    return np.unique(np.clip(np.searchsorted(s, targets), 0, len(s) - 1))
