"""Cyclic, order-preserving, shape-respecting correspondence of closed 2D outlines (``"outline"``).

Sec. 5.1 of the paper registers silhouettes with a deformation guided by local rigid
transformations, so that local structures are kept, and takes partners from the registered
shape. For a group whose members differ by articulation (legs, fingers), rotation or
mirroring, a point-set deformation (CPD) started from a rigid alignment cannot get there, and
nearest neighbours jump between nearly touching parts. This model uses what an outline has:

1. **Coarse, transform-free.** Both outlines are resampled to about ``n_coarse`` points. Each
   point gets rotation-invariant descriptors (inner-distance shape context, for articulation,
   and a multi-scale turning angle); a cyclic dynamic programme over their cost
   (:func:`intrashape.cyclic.cyclic_dp`) finds the monotone cyclic map with the best start
   point, all starts at once, for the sample and for its mirror image.
2. **Fine, locally rigid.** Every template point gets a rigid motion fitted to the pairs near
   it along the template (robustly re-weighted, so pairs across a joint drop out); a banded
   cyclic programme around the coarse path minimises squared distance plus tangent and turning
   terms, over a few passes; partners are finally projected onto the sample's polyline.

Both programmes bound the step along the sample, so the map is onto: every stretch of a closed
sample keeps template points, and an intact sample's partners in template order trace its
outline (a simple polygon). A sample with gaps (missing arcs) gets one gap column per gap;
template points put there are null points, and a closed sample gets none. Corruptions of a
closed outline (a bite, a smooth refill) are matched, not nulled: the restoration's sparse
error absorbs them (Eq. 15). The similarity that maps the sample into the template frame (a
reflection included when the mirror image matched) is fitted to the pairs (Procrustes).

References
----------
.. [1] H. Ling, D. W. Jacobs, "Shape classification using the inner-distance", IEEE PAMI 29(2),
   2007.
.. [2] S. Belongie, J. Malik, J. Puzicha, "Shape matching and object recognition using shape
   contexts", IEEE PAMI 24(4), 2002.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from intrashape.cyclic import banded_cyclic_dp, cyclic_dp
from intrashape.deform.base import Deformation, DeformationModel, identity, register
from intrashape.deform.columns import (
    Columns,
    descriptor_cost,
    gap_lengths,
    local_motions,
    outline_columns,
)
from intrashape.geometry.curves import (
    contour_arclength,
    contour_gaps,
    points_at_arclength,
    project_to_contour,
    resample_contour,
    signed_area,
)
from intrashape.geometry.transforms import Similarity, fit_similarity
from intrashape.normalize import rms_radius
from intrashape.validate import check_contour

__all__ = ["Outline", "OutlineMatch", "match_outline"]


@dataclass(frozen=True)
class OutlineMatch:
    """Result of :func:`match_outline`; falsy when no admissible path was found.

    Attributes
    ----------
    points : (M, 2) float array
        For each template point, its partner on the sample's polyline, in the sample's
        coordinates. Null points hold the template point mapped into the sample's frame by
        ``transform.inverse()`` (finite placeholders, not measurements).
    observed : (M,) bool array
        False for null points (template points whose counterpart lies in a gap).
    parameter : (M,) float array
        Each partner's position along the sample polyline as a fraction of its length from its
        point 0 (gap chords counted); NaN for null points.
    transform : Similarity
        Maps the sample's coordinates into the template's (least squares over the observed
        pairs; with a reflection when ``reflected``).
    cost : float
        Mean fine cost per template point.
    reflected : bool
        The sample's mirror image matched better.
    details : dict
        ``coarse_cost``, ``coarse_cost_other`` (of the rejected mirror choice), ``method``,
        ``n_fine_columns``, ``message``.
    """

    points: np.ndarray
    observed: np.ndarray
    parameter: np.ndarray
    transform: Similarity
    cost: float
    reflected: bool
    details: dict = field(default_factory=dict)

    def __bool__(self) -> bool:
        return bool(np.isfinite(self.cost))


def _unit(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre and scale to unit RMS radius (Eq. 8); returns (points, centre, scale)."""
    centre = points.mean(axis=0)
    scale = rms_radius(points)
    return (points - centre) / scale, centre, scale


def _closed_arclength(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Arc length of every vertex and of the closing point (n + 1 values), and the perimeter."""
    s, length = contour_arclength(points)
    return np.concatenate([s, [length]]), length


def _coarse_path(method, tpl_c, cols: Columns, max_step, step_penalty, null_cost, turn_weight):
    """Coarse cyclic programme: unwrapped column per coarse template point, cost per point."""
    n = len(tpl_c)
    real = ~cols.gap
    cost = descriptor_cost(method, tpl_c, cols, turn_weight)
    cost /= max(float(np.median(cost[:, real])), 1e-12)
    # a gap column costs what a typical good match costs (null_cost: a factor on it), so that
    # the rows sent across a gap follow from its expected length, not from how poorly the
    # rest of the outline matches
    cost[:, cols.gap] = null_cost * float(np.median(cost[:, real].min(axis=1)))
    penalty = step_penalty * (np.arange(max_step + 1) - real.sum() / n) ** 2
    path, total, _ = cyclic_dp(cost, max_step=max_step, step_penalty=penalty, no_stay=cols.gap)
    return path, total / n


def _coarse_to_fine(path: np.ndarray, cols_c: Columns, cols: Columns) -> np.ndarray:
    """Unwrapped (float) fine column of each coarse path column (same polyline, same way)."""
    length, mf = cols.length, len(cols.pos)
    ref = cols.key[0]
    kf = np.maximum.accumulate(np.mod(cols.key - ref, length))
    kc = np.mod(cols_c.key[path % len(cols_c.pos)] - ref, length)
    laps = np.concatenate([[0], np.cumsum(np.diff(kc) < -0.5 * length)])
    return np.interp(kc, np.concatenate([kf, [length]]), np.arange(mf + 1)) + laps * mf


def _tangent(points, arc, length, h):
    """Tangent angle at each vertex from the chord between arc positions s - h and s + h."""
    d = points_at_arclength(points, arc[:-1] + h) - points_at_arclength(points, arc[:-1] - h)
    return np.arctan2(d[:, 1], d[:, 0])


def _turning(points, arc, scales) -> np.ndarray:
    """(cos, sin) of the turning angle across half-windows ``scales`` (arc length), per vertex."""
    s = arc[:-1]
    p = points_at_arclength(points, s)
    out = []
    for h in scales:
        d1 = p - points_at_arclength(points, s - h)
        d2 = points_at_arclength(points, s + h) - p
        a = np.arctan2(d2[:, 1], d2[:, 0]) - np.arctan2(d1[:, 1], d1[:, 0])
        out += [np.cos(a), np.sin(a)]
    return np.column_stack(out)


def _moved(cols: Columns, idx, angle, trans, scale) -> np.ndarray:
    """Sample columns ``idx`` (one per template point) under each point's local motion."""
    p = cols.pos[idx % len(cols.pos)]
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack(
        [
            scale * (c * p[:, 0] - s * p[:, 1]) + trans[:, 0],
            scale * (s * p[:, 0] + c * p[:, 1]) + trans[:, 1],
        ]
    )


def _subcolumn(tpl, cols: Columns, path, angle, trans, scale) -> np.ndarray:
    """Fractional unwrapped column of each template point (strictly increasing).

    The template point's projection onto the locally aligned sample polyline beside its column.
    """
    mf = len(cols.pos)
    q0, q1, q2 = (_moved(cols, path + k, angle, trans, scale) for k in (-1, 0, 1))

    def project(a, b):
        d = b - a
        t = np.clip(np.sum((tpl - a) * d, 1) / np.maximum(np.sum(d * d, 1), 1e-300), 0, 1)
        return t, np.linalg.norm(a + t[:, None] * d - tpl, axis=1)

    t1, d1 = project(q0, q1)
    t2, d2 = project(q1, q2)
    gap = cols.gap
    d1 = np.where(gap[(path - 1) % mf] | gap[path % mf], np.inf, d1)
    d2 = np.where(gap[(path + 1) % mf] | gap[path % mf], np.inf, d2)
    f = np.where(d1 < d2, path - 1 + t1, path + t2)
    f = np.where(np.isfinite(np.minimum(d1, d2)) & ~gap[path % mf], f, path.astype(float))
    eps = 1e-3 * np.arange(len(f))
    f = np.maximum.accumulate(f - eps) + eps
    return np.minimum(f, f[0] + mf - 1e-3) if f[-1] >= f[0] + mf else f


def _arc_of(frac, cols: Columns, reverse: bool) -> np.ndarray:
    """Arc length on the original polyline of fractional unwrapped column positions."""
    mf, length = len(cols.pos), cols.length
    ref = cols.key[0]
    kf = np.maximum.accumulate(np.mod(cols.key - ref, length))
    key = np.interp(np.mod(frac, mf), np.arange(mf + 1), np.concatenate([kf, [length]]))
    return np.mod(-(ref + key), length) if reverse else np.mod(ref + key, length)


def _fine(tpl, arc, length, work, gaps, reverse, tpl_c, s_c, cols_c, path, opt):
    """The fine, locally rigid stage for one mirror choice; (columns, positions, cost) or None."""
    M, mc = len(tpl), len(cols_c.pos)
    ok = ~cols_c.gap[path % mc]
    if ok.sum() < 3:
        return None
    scale = fit_similarity(cols_c.pos[path[ok] % mc], tpl_c[ok], estimate_scale=True).scale
    lost = gap_lengths(work, gaps, length / scale)
    cols = outline_columns(work, gaps, length / (M * opt["fine_ratio"]), reverse, lost)
    mf = len(cols.pos)
    # the coarse path, carried to the fine columns and to every template point
    coarse = np.maximum.accumulate(_coarse_to_fine(path, cols_c, cols))
    knots = np.concatenate([s_c, [length + s_c[0]]])
    values = np.concatenate([coarse, [coarse[0] + mf]])
    t = arc[:-1]
    center = np.interp(np.where(t < s_c[0], t + length, t), knots, values)
    center[t < s_c[0]] -= mf
    center = np.maximum.accumulate(np.round(center).astype(int))
    if center[-1] >= center[0] + mf:
        center = np.minimum(center, center[0] + mf - 1)
    k_max = opt["fine_max_step"] or int(np.ceil(3 * opt["fine_ratio"]))
    rho = (mf - cols.gap.sum()) / M
    h_t = length / M
    penalty = opt["fine_step_penalty"] * (h_t / rho) ** 2 * (np.arange(k_max + 1) - rho) ** 2
    half = max(k_max + 2, int(round(opt["band"] * mf)))
    t_tan = _tangent(tpl, arc, length, 0.004 * length)
    d = np.roll(cols.pos, -3, axis=0) - np.roll(cols.pos, 3, axis=0)
    s_tan = np.arctan2(d[:, 1], d[:, 0])
    scales = opt["fine_turn_scales"]
    t_turn = _turning(tpl, arc, scales)
    s_turn = _turning(cols.pos, _closed_arclength(cols.pos)[0], scales)
    src, dst, t_pairs = cols_c.pos[path[ok] % mc], tpl_c[ok], s_c[ok]
    cols_f, cost_f, sigma = center, np.inf, opt["motion_sigma"]
    for _ in range(opt["fine_passes"]):
        angle, trans = local_motions(t, t_pairs, length, src, dst, sigma, scale, opt["robust_tau"])
        j = (center[:, None] + np.arange(-half, half + 1)[None, :]) % mf
        S = cols.pos[j]
        c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
        x = scale * (c * S[..., 0] - s * S[..., 1]) + trans[:, 0:1]
        y = scale * (s * S[..., 0] + c * S[..., 1]) + trans[:, 1:2]
        cost = (x - tpl[:, 0:1]) ** 2 + (y - tpl[:, 1:2]) ** 2
        cost += opt["tangent_weight"] * (1 - np.cos(t_tan[:, None] - (s_tan[j] + angle[:, None])))
        cost += opt["fine_turn_weight"] * np.sum((t_turn[:, None, :] - s_turn[j]) ** 2, axis=2)
        real = ~cols.gap[j]
        typical = float(np.median(np.min(np.where(real, cost, np.inf), axis=1)))
        cost = np.where(
            cols.gap[j], min(opt["null_distance"] ** 2, typical * opt["gap_factor"]), cost
        )
        cols_f, cost_f = banded_cyclic_dp(
            cost,
            center,
            mf,
            max_step=k_max,
            step_penalty=penalty,
            start_radius=min(half, max(2, k_max)),
            no_stay=cols.gap,
        )
        if not np.isfinite(cost_f):
            return None
        keep = np.flatnonzero(~cols.gap[cols_f % mf])[:: max(1, M // 400)]
        src, dst, t_pairs = cols.pos[cols_f[keep] % mf], tpl[keep], t[keep]
        center = cols_f
        half = max(k_max + 2, half // 2)
    angle, trans = local_motions(t, t_pairs, length, src, dst, sigma, scale, opt["robust_tau"])
    return cols, _subcolumn(tpl, cols, cols_f, angle, trans, scale), cost_f


def match_outline(
    template: np.ndarray,
    sample: np.ndarray,
    *,
    sample_gaps: np.ndarray | None = None,
    method: str = "idsc+turn",
    allow_reflection: bool = True,
    n_coarse: int = 160,
    coarse_max_step: int = 3,
    coarse_step_penalty: float = 0.05,
    coarse_null_cost: float = 1.0,
    turn_weight: float = 1.0,
    reflection_ratio: float = 1.5,
    fine_ratio: float = 2.0,
    fine_max_step: int | None = None,
    fine_step_penalty: float = 0.2,
    band: float = 0.02,
    tangent_weight: float = 0.01,
    fine_turn_weight: float = 0.003,
    fine_turn_scales: tuple[float, ...] = (0.03, 0.06, 0.12),
    null_distance: float = 0.05,
    gap_factor: float = 1.0,
    motion_sigma: float = 0.4,
    robust_tau: float | None = 0.05,
    fine_passes: int = 4,
) -> OutlineMatch:
    """Cyclic order-preserving correspondence of template points to a sample outline.

    Parameters
    ----------
    template : (M, 2) float array
        Ordered closed template outline; every row gets a partner. Any scale and position.
    sample : (n, 2) float array
        Ordered closed sample outline: any rotation, mirror image, start point, density.
    sample_gaps : (n,) bool array, optional
        Gap segments of the sample (segment i runs from point i to point i + 1 mod n); default
        :func:`intrashape.geometry.curves.contour_gaps`.
    method : str
        Coarse descriptors: ``"idsc+turn"`` (default), ``"idsc"``, ``"sc"``, ``"turn"``,
        ``"sc+turn"`` (see :func:`intrashape.deform.columns.descriptor_cost`).
    allow_reflection : bool
        Also match the sample's mirror image; the cheaper is kept.
    n_coarse : int
        Coarse points on the template (the sample gets as many per unit length).
    coarse_max_step, fine_max_step : int
        Largest advance in sample columns per template point (fine default
        ``ceil(3 fine_ratio)``): how much of the sample one template step may skip.
    coarse_step_penalty, fine_step_penalty : float
        Weights of ``(step - mean step)^2``, in units of the median descriptor cost (coarse)
        and of the squared template spacing (fine).
    coarse_null_cost : float
        Coarse cost of a template point on a gap column (median descriptor cost units).
    turn_weight : float
        Weight of the turning cost in the coarse descriptors.
    reflection_ratio : float
        When the other mirror choice's coarse cost is within this factor, both go through the
        fine stage and the cheaper fine cost wins (symmetric shapes).
    fine_ratio : float
        Sample columns per template point in the fine stage.
    band : float
        Half-width of the fine band around the coarse path, as a fraction of the columns.
    tangent_weight, fine_turn_weight : float
        Fine costs of ``1 - cos`` of the tangent angle difference and of the turning-angle
        difference, in squared RMS-radius units.
    fine_turn_scales : tuple of float
        Half-windows (RMS-radius arc length) of the fine turning term.
    null_distance : float
        A gap column costs ``null_distance ** 2``: a template point farther than about this
        from the locally aligned sample goes to the gap (RMS radii).
    motion_sigma : float
        Width (template arc length, RMS radii) of the local rigid motions.
    robust_tau : float or None
        Residual scale of their robust re-weighting (None: plain weights).
    fine_passes : int
        Fine passes, each re-estimating the motions from the previous pass's pairs.

    Returns
    -------
    OutlineMatch

    Raises
    ------
    ValueError
        Bad shapes, non-finite values, an unknown method, a sample that is all gaps.

    Notes
    -----
    Both outlines are centred and scaled to unit RMS radius internally; the template is taken
    counter-clockwise and the sample is traversed so that it agrees.
    """
    tpl_in = check_contour(template, "template", min_points=4)
    smp_in = check_contour(sample, "sample", min_points=4)
    gaps = contour_gaps(smp_in) if sample_gaps is None else np.asarray(sample_gaps, bool)
    if gaps.shape != (len(smp_in),):
        raise ValueError(f"sample_gaps must have shape ({len(smp_in)},), got {gaps.shape}")
    if gaps.all():
        raise ValueError("every segment of the sample is a gap")
    M = len(tpl_in)
    tpl, _, _ = _unit(tpl_in)
    order = np.arange(M) if signed_area(tpl) > 0 else np.arange(M)[::-1]
    tpl = tpl[order]
    arc, length = _closed_arclength(tpl)
    _, centre, scale = _unit(smp_in[~gaps | np.roll(~gaps, 1)])  # the real points' frame
    smp = (smp_in - centre) / scale
    tpl_c = resample_contour(tpl, int(n_coarse))
    s_c = np.arange(int(n_coarse)) * (length / int(n_coarse))
    area = signed_area(smp)
    variants = []
    for mirror in [False, True] if allow_reflection else [False]:
        work = smp * np.array([-1.0, 1.0]) if mirror else smp
        reverse = (area > 0) == mirror  # a reflection flips the orientation
        lost = gap_lengths(work, gaps, length)
        cols_c = outline_columns(work, gaps, length / int(n_coarse), reverse, lost)
        path, cost = _coarse_path(
            method,
            tpl_c,
            cols_c,
            int(coarse_max_step),
            coarse_step_penalty,
            coarse_null_cost,
            turn_weight,
        )
        variants.append((cost, mirror, reverse, work, cols_c, path))
    variants.sort(key=lambda v: v[0])
    opt = dict(
        fine_ratio=float(fine_ratio),
        fine_max_step=fine_max_step,
        band=band,
        fine_step_penalty=fine_step_penalty,
        tangent_weight=tangent_weight,
        fine_turn_weight=fine_turn_weight,
        fine_turn_scales=tuple(fine_turn_scales),
        null_distance=null_distance,
        gap_factor=gap_factor,
        motion_sigma=motion_sigma,
        robust_tau=robust_tau,
        fine_passes=int(fine_passes),
    )
    tried = []
    for k, (cost, _mirror, reverse, work, cols_c, path) in enumerate(variants):
        if k > 0 and not cost <= reflection_ratio * variants[0][0]:
            break
        out = _fine(tpl, arc, length, work, gaps, reverse, tpl_c, s_c, cols_c, path, opt)
        if out is not None:
            tried.append((out[2], k, out))
    if not tried:
        return _failed(M, "no admissible correspondence path")
    fine_cost, k, (cols, frac, _) = min(tried, key=lambda item: item[0])
    coarse_cost, mirror, reverse = variants[k][:3]
    observed_w = ~cols.gap[np.floor(frac).astype(int) % len(cols.pos)]
    s_arc, s_len = _closed_arclength(smp_in)
    u = _arc_of(frac, cols, reverse)
    observed = np.empty(M, bool)
    parameter = np.empty(M)
    observed[order] = observed_w
    parameter[order] = np.where(observed_w, np.mod(u / cols.length, 1.0), np.nan)
    points = points_at_arclength(smp_in, np.nan_to_num(parameter) * s_len)
    transform = fit_similarity(
        points[observed], tpl_in[observed], estimate_scale=True, reflection=bool(mirror)
    )
    points[~observed] = transform.inverse().apply(tpl_in[~observed])
    details = {
        "method": method,
        "coarse_cost": float(coarse_cost),
        "coarse_cost_other": float(variants[1 - k][0]) if len(variants) > 1 else float("nan"),
        "n_fine_columns": len(cols.pos),
        "message": f"{int(observed.sum())} of {M} template points matched"
        + (" (mirror image)" if mirror else ""),
    }
    return OutlineMatch(
        points, observed, parameter, transform, fine_cost / M, bool(mirror), details
    )


def _failed(M: int, message: str) -> OutlineMatch:
    return OutlineMatch(
        np.full((M, 2), np.nan),
        np.zeros(M, bool),
        np.full(M, np.nan),
        Similarity.identity(2),
        float("inf"),
        False,
        {"message": message},
    )


class _ArcMap:
    """Partners of any points on the template outline by the matched arc-length map.

    ``parameter[k]`` (fraction of the sample polyline, NaN for null rows) is known at the
    template rows; a query point is projected onto the template outline and its parameter
    interpolated between the observed rows around it (picklable: no closures).
    """

    def __init__(self, template, sample, parameter, transform):
        self.template = template
        self.sample = transform.apply(sample)
        self.s, self.length = contour_arclength(template)
        self.observed = np.isfinite(parameter)
        rows = np.flatnonzero(self.observed)
        u = parameter[rows]
        step = np.mod(np.diff(u, append=u[:1]) + 0.5, 1.0) - 0.5  # cyclic, either direction
        self.rows_s = self.s[rows]
        self.rows_u = u[0] + np.concatenate([[0.0], np.cumsum(step)[:-1]])
        self.lap = float(np.sum(step))

    def __call__(self, points):
        return self.partners(points)[0]

    def partners(self, points):
        """(positions on the sample, observed) of (k, 2) points near the template outline."""
        t = project_to_contour(self.template, points)
        knots = np.concatenate([self.rows_s, [self.rows_s[0] + self.length]])
        values = np.concatenate([self.rows_u, [self.rows_u[0] + self.lap]])
        t = np.where(t < self.rows_s[0], t + self.length, t)
        u = np.mod(np.interp(t, knots, values), 1.0)
        positions = points_at_arclength(self.sample, u * contour_arclength(self.sample)[1])
        i = np.searchsorted(self.s, np.mod(t, self.length), side="right") - 1
        n = len(self.s)
        return positions, self.observed[i % n] & self.observed[(i + 1) % n]


@register
class Outline(DeformationModel):
    """Cyclic order-preserving outline correspondence; parameters as :func:`match_outline`.

    ``n_rows`` (default 1000): the template outline is resampled to this many rows for the
    match; partners of other template points follow the matched arc-length map.
    """

    name = "outline"
    dims = (2,)
    dim_message = "method 'outline' matches closed 2D outlines; use 'cpd' or 'mls' for 3D"

    def fit(self, source, target, *, source_faces=None, landmarks=None, seed=0) -> Deformation:
        """Match ``target`` (a sample outline) to ``source`` (the template outline)."""
        params = dict(self.params)
        rows = resample_contour(source, int(params.pop("n_rows", 1000)))
        result = match_outline(rows, target, **params)
        if not result:
            return Deformation("outline", False, 0, result.details["message"], 2, identity)
        arc_map = _ArcMap(rows, target, result.parameter, result.transform)
        return Deformation(
            "outline",
            True,
            0,
            "outline correspondence: " + result.details["message"],
            2,
            arc_map,
            details={**result.details, "cost": result.cost, "reflected": result.reflected},
            transform=result.transform,
            partners=arc_map.partners,
        )
