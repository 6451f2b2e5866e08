"""Repair of a sample's damaged regions, each by the fill that validates best (Secs. 3.3, 4.1.2).

After the refinement (Eq. 15 on a cluster), every sample has *damaged regions*: connected sets
of template points that are missing (Omega's complement) or that do not fit the group
(corruptions, :func:`intrashape.restore.screen_group`). The paper replaces them by the
low-rank estimate A. On a group that is far from low-rank in coordinates (articulated legs,
outlines that differ in their parts) that estimate can be worse than the damaged input. So
each region gets three candidate fills and keeps the one that restores the same region best
when it is held out of the group's intact samples:

``"group"``
    the low-rank estimate (the column of A) shifted to meet the kept measurement
    (:func:`intrashape.merge.blend`): the paper's restoration;
``"local"``
    the other samples rigidly aligned (with scale) to this one on the region's rim, their
    points in the region averaged with weights by how well their rims fit: a locally
    aligned, articulation-tolerant estimate from the same group;
``"smooth"``
    the harmonic (graph-Laplace) interpolation from the rim: what a hole-filling method
    without the group would do (on a piece of the template graph with no measured point,
    such as a floating triangle of a remeshed scan, there is no rim: the group's estimate).

The held-out copies of all the targets' regions are validated together: one restoration of
the group hides a region in each of many samples at once (a sample holds out one region, and no
point is hidden in more than a quarter of the group), so the number of restorations grows with
the regions a sample must validate, not with the regions of the group.

A corrupted region of more than a quarter of the template points (``largest``) is kept as
measured: Eq. 15's corruption E is sparse, and a sample that departs from the group over so
much of its shape is another shape or a failed match, not a local damage (on the
generalization benchmark the one such region that was replaced, a Kimia face's bite grown to
40 % of its outline, came out 2.7 times farther from the truth than the damaged input).
Any other corrupted region is replaced only when the group agrees on what belongs there and
the measurement is reliably far from it: its deviation from the best fill must exceed
``keep_factor`` times both the fill's largest validated error and the spread of the locally
aligned samples over the region; otherwise the measurement is kept. It is kept too when
another sample of the group holds a shape like it: when some other sample that measured the
region, aligned on the rim, is ``keep_factor`` times closer to the measurement than the fill
is (a variant of the class that a few samples share, such as a bent bone or a concave rim,
which screening doubts in each of them because the group model follows the others; a bite or
a refill is a shape of its own). The measured points of a
region that also holds missing points (the flanks of a gap, which screening often doubts
because of the gap beside them or a correspondence slid along it) are kept: only the missing
points are filled, by the same kind of fill rebuilt to meet them. A region whose missing
points are few against its measured ones (at most ``hole_share``, a tenth, of them) is not a
gap but a corruption with holes (a refilled or bitten patch of a scan in which a few
partners were lost): it is judged as a corruption on its measured points (grown over a rim
that does not fit, below; replaced as a whole when far from the fill) and otherwise kept as
measured with only its holes filled to meet it (on the generalization benchmark a refilled
face mesh whose region had been taken for a gap kept its damage, 1.13 times the damaged
input's error and flagged; so judged, its region grows over the refill's rim and is replaced,
0.41).

Every region is validated on the sample itself too (its *own check*): the sample's measured
rim around what would be filled (for a gap: its missing points, the kept flanks being part of
the rim) is hidden with it, and each fill is scored on that rim. The other samples' copies
tell how well a fill restores the group's shape there; the own check tells whether the
group's shape there is this sample's shape (a shorter end, another pose, a bend that no other
sample has). A group-based fill of a missing part that predicts the own rim worse than the
smooth fill is not used, unless it predicts the same rim of the samples that validated the
part about as badly: the same span is hidden in each of them and scored on the same rim
points, and the fill is still used while the ratio of its error to the smooth fill's error on
the sample's own rim is within ``keep_factor`` times the validation samples' median ratio (a
straight stretch beside a gap, which a chord meets exactly on every sample, says nothing about
this one). The part then filled smoothly makes the sample not reliably restored
(``"unlike_group"``) unless it is a spot no wider than half the rim width. A corrupted region
is replaced only when the fill knows the sample there: its error on the own rim must stay
within the bound that the measurement's deviation must exceed (``keep_factor`` times the
fill's largest validated error and the local spread, ``grown_factor`` times more for a
grown region). A fill that does not predict this sample's own outline around the region is
no evidence against its measurement there. Measured on the generalization benchmark (issue
8): a gap fill grafted a turtle's back into its body (1-IoU 0.013 damaged, 0.26 restored), an
intact bent bone had its bend replaced by a chord (IoU 0.85 against its input); the own check
catches both. Nor does a group-based fill replace a measurement when it validated less than
``keep_factor`` times closer to the truth than the smooth fill of the same span: there the
group knows little more of the shape than a bridge of its rim does, and the measurement,
however far from the fill, is kept. In the benchmark's table of 2026-12-22, 13 replaced
corrupted regions had validated at 0.53-0.99 times the smooth fill's error: none of their 12
samples came out better than its input, the 6 intact ones lost IoU (down to 0.90) and a
bone's and a jar's bite came out 2.2 times as far from the truth as before.

A corrupted region whose rim fits the
aligned group much worse than the validation samples' rims do (around a bite, screening finds
the change in pieces and the partners beside it have slid along the outline) is first grown
over its rim until the rim fits, within limits (:func:`_grown`); a region so grown reaches
beyond what screening found, and is replaced only on ``grown_factor`` times the evidence.
Where the sample's own rim still fits the aligned group much worse than the validation
samples' rims do, its correspondence there is doubtful: the region's measured points are
then kept, only its missing points are filled smoothly, and the sample is reported as not
reliably restored unless they form a spot no wider than half the rim width (a smooth fill
there is as good as any; a region that is only kept as measured restores nothing that could
be wrong). A repair that would make a 2D outline self-intersect is refused (the next best fill
is tried; a corrupted region is then kept, a missing one bridged smoothly and, unless it is
such a spot, the sample reported as not reliably restored); the outline whose simplicity
counts is the sample's with its missing points bridged smoothly. A region that no other
sample of the group holds as a trusted measurement (nothing to validate a fill on) gets the
smooth fill: the group's estimate there is a guess, and a guess is not exported as a
restoration. The validated error is reported: a sample whose missing part the group predicts
no better than a smooth fill, or could not be validated on, or one of whose fills validated
with an error above ``max_error`` (a tenth of the RMS radius by default: the fill is a guess
of that size, however much better than a smooth fill it is), is flagged as not reliably
restored. A sample so flagged keeps all its measured points: it is repaired again with its
corrupted regions kept as measured (its missing points filled as before). The evidence
that would overrule a measurement (screening against the group, fills validated on other
samples) rests on the correspondence that the flag doubts; measured on the
generalization benchmark and the demos, six of the seven flagged samples whose measured
points had been replaced came out worse than their damaged inputs (1.04-5.1 times).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components, dijkstra
from scipy.spatial import cKDTree

from intrashape.geometry.curves import contour_arclength
from intrashape.geometry.meshes import harmonic_extension
from intrashape.geometry.polygons import is_simple_polygon
from intrashape.geometry.transforms import fit_similarity
from intrashape.merge import blend
from intrashape.validate import check_points

__all__ = [
    "FILLS",
    "UNRELIABLE",
    "RegionRepair",
    "SampleRepair",
    "repair_samples",
    "template_distances",
]

#: Candidate fills, in the order of the ``method`` codes of :class:`SampleRepair` (0 = kept).
FILLS = ("group", "local", "smooth")


def template_distances(points: np.ndarray, *, ordered: bool, radius: float) -> sp.csr_matrix:
    """Distances between template points up to ``radius`` (sparse, zeros kept as 1e-15).

    Parameters
    ----------
    points : (M, dim) float array
        Template sampling points.
    ordered : bool
        True for a closed 2D outline: distance along the outline (arc length), so that parts
        that nearly touch are not neighbours; False: Euclidean distance.
    radius : float

    Returns
    -------
    (M, M) scipy.sparse.csr_matrix
    """
    pts = check_points(points, "points")
    m = len(pts)
    if ordered:
        s, length = contour_arclength(pts)
        d = np.abs(s[:, None] - s[None, :])
        d = np.minimum(d, length - d)
        rows, cols = np.nonzero(d <= radius)
        values = d[rows, cols]
    else:
        tree = cKDTree(pts)
        coo = tree.sparse_distance_matrix(tree, radius, output_type="coo_matrix")
        rows = np.concatenate([coo.row, np.arange(m)])
        cols = np.concatenate([coo.col, np.arange(m)])
        values = np.concatenate([coo.data, np.zeros(m)])
    return sp.csr_matrix((values + 1e-15, (rows, cols)), shape=(m, m))


@dataclass(frozen=True)
class RegionRepair:
    """How one damaged region of a sample was repaired.

    Attributes
    ----------
    points : (k,) int array
        Template points of the region.
    missing : bool
        The region holds missing points (else only corrupted ones).
    fill : str
        The chosen fill (one of ``FILLS``), or ``"kept"`` for a corruption left as measured.
    errors : dict of str to float
        Median held-out error of every candidate (NaN when it could not be validated).
    worst : dict of str to float
        Largest held-out error of every candidate.
    deviation : float
        Mean distance between the measurement and the chosen fill over the region (NaN for
        missing regions).
    """

    points: np.ndarray
    missing: bool
    fill: str
    errors: dict
    worst: dict
    deviation: float

    @property
    def error(self) -> float:
        """Validated error of the chosen fill (0 for a kept region)."""
        return 0.0 if self.fill == "kept" else float(self.errors.get(self.fill, np.nan))


#: Why a sample is not reliably restored (:attr:`SampleRepair.reasons`), in words for logs.
UNRELIABLE = {
    "doubtful_rim": "its outline around a missing part was matched doubtfully, so the part "
    "was filled smoothly",
    "bridged": "no fill kept the outline simple, so a missing part was bridged smoothly",
    "no_better_than_smooth": "the group predicts a missing part no better than a smooth fill",
    "max_error": "a fill validated farther from the truth than restore.max_predicted_error",
    "unlike_group": "the group's fills predict the sample's own outline beside a missing part "
    "worse than a smooth fill, so the part was filled smoothly",
}


@dataclass(frozen=True)
class SampleRepair:
    """A sample's repaired shape in the template frame.

    Attributes
    ----------
    points : (M, dim) float array
    confidence : (M,) float array in [0, 1]
        1 where the repair replaced the measurement, else the screening confidence below 0.5.
    method : (M,) int array
        0: measured (kept), 1 + index into ``FILLS`` for repaired points.
    regions : list of RegionRepair
    predicted_error : float
        Largest validated error over the repaired regions (units of the points; 0 if none).
    reasons : tuple of str
        Why the sample is not reliably restored (empty when it is), keys of ``UNRELIABLE``:
        ``"doubtful_rim"``, missing points filled smoothly because the sample's rim around
        them was doubtful, and ``"bridged"``, because no fill kept a 2D outline simple (either
        unless they form a spot no wider than half the rim width); ``"no_better_than_smooth"``,
        a missing region's best group-based fill validated no better than a smooth fill or
        could not be validated; ``"max_error"``, a group-based fill validated farther from the
        truth than ``max_error`` of :func:`repair_samples` (and was not used) or
        ``predicted_error`` exceeds it; ``"unlike_group"``, missing points filled smoothly
        because the group's fills predicted the sample's own rim around them worse than a
        smooth fill (unless they form such a spot). A sample with a reason has every
        measured point kept (``method`` 0 wherever it was observed).
    """

    points: np.ndarray
    confidence: np.ndarray
    method: np.ndarray
    regions: list
    predicted_error: float
    reasons: tuple = ()

    @property
    def reliable(self) -> bool:
        """True when there is no reason to doubt the restoration (``reasons`` is empty)."""
        return not self.reasons


def _regions(mask: np.ndarray, graph) -> list[np.ndarray]:
    idx = np.flatnonzero(mask)
    if len(idx) == 0:
        return []
    _, label = connected_components(graph[idx][:, idx], directed=False)
    return [idx[label == k] for k in range(label.max() + 1)]


def _ring(region, trusted, distances, width) -> np.ndarray:
    reach = dijkstra(distances, directed=False, indices=region, limit=width, min_only=True)
    ring = np.isfinite(reach) & trusted
    ring[region] = False
    return np.flatnonzero(ring)


def _aligned(P, available, j, region, ring) -> tuple[np.ndarray, np.ndarray]:
    """The other samples' region, each rigidly aligned (with scale) to sample j on the ring.

    A sample takes part when ``available`` holds at least 95 % of the region and enough of
    the ring. Returns the (k, len(region), dim) aligned regions and the k RMS residuals of
    their ring fits.
    """
    dim = P.shape[2]
    fills, errs = [], []
    for k in range(len(P)):
        ok = available[k, ring]
        if k == j or ok.sum() < dim + 2 or available[k, region].mean() < 0.95:
            continue
        t = fit_similarity(P[k, ring[ok]], P[j, ring[ok]], estimate_scale=True)
        errs.append(
            float(np.sqrt(np.mean(np.sum((t.apply(P[k, ring[ok]]) - P[j, ring[ok]]) ** 2, 1))))
        )
        fills.append(t.apply(P[k, region]))
    return np.asarray(fills).reshape(-1, len(region), dim), np.asarray(errs)


def _local_fill(P, trusted, j, region, ring) -> tuple[np.ndarray, float, float] | None:
    """Weighted mean of the other samples' region, each aligned to sample j on the ring.

    Returns the (k, dim) fill, the spread of the aligned regions about it (weighted RMS point
    distance: how much the group agrees on what belongs there) and the median RMS residual
    of the ring fits (how well sample j's rim corresponds to the others').
    """
    fills, errs = _aligned(P, trusted, j, region, ring)
    if not len(fills):
        return None
    w = np.exp(-0.5 * (errs / max(float(np.median(errs)), 1e-12)) ** 2)
    w /= w.sum()
    mean = np.einsum("k,kmd->md", w, fills)
    spread = float(np.sqrt(np.einsum("k,km->", w, np.sum((fills - mean) ** 2, axis=2)) / len(mean)))
    return mean, spread, float(np.median(errs))


def _nearest_sample(P, observed, j, region, ring) -> float:
    """Smallest mean distance of sample j's ``region`` to another sample's copy of it.

    Every other sample that measured the region (screened as corrupt there or not: a shape
    that a few samples share is doubted in each of them) is aligned to sample j on the ring
    (:func:`_aligned`); inf when there is none.
    """
    fills, _ = _aligned(P, observed, j, region, ring)
    if not len(fills):
        return float("inf")
    return float(np.linalg.norm(fills - P[j, region], axis=2).mean(axis=1).min())


def _candidates(P, A, trusted, j, region, ring, graph):
    """Every fill of sample j's region as (M, dim) points (kept points unchanged).

    Returns the dict of fills, and the spread and ring residual of :func:`_local_fill` (inf
    when there is no local fill).
    """
    known = trusted[j].copy()
    known[region] = False
    replace = (~known).astype(float)
    group = blend(P[j], A[j], replace, graph)
    out = {
        "group": group,
        "smooth": np.where(known[:, None], P[j], harmonic_extension(P[j], known, graph, group)),
    }
    local = _local_fill(P, trusted, j, region, ring)
    spread = ring_error = float("inf")
    if local is not None:
        restored = P[j].copy()
        restored[region], spread, ring_error = local
        out["local"] = blend(P[j], restored, replace, graph)
    return out, spread, ring_error


def repair_samples(
    P: np.ndarray,
    A: np.ndarray,
    observed: np.ndarray,
    confidence: np.ndarray,
    targets,
    *,
    graph,
    distances,
    restore,
    ring_width: float,
    n_validation: int = 5,
    keep_factor: float = 2.0,
    ring_factor: float = 2.0,
    grown_factor: float = 2.0,
    min_region: int = 3,
    largest: float = 0.25,
    hole_share: float = 0.1,
    max_error: float = 0.1,
    seed: int = 0,
) -> dict[int, SampleRepair]:
    """Repair the damaged regions of the ``targets`` samples of a group (see the module doc).

    Parameters
    ----------
    P : (n, M, dim) float array
        The group's corresponded points (template frame; null points substituted).
    A : (n, M, dim) float array
        The group's low-rank estimate (the refinement, corruptions left out of Omega).
    observed : (n, M) bool array
        Omega per point.
    confidence : (n, M) float array
        Screening confidence (:func:`intrashape.restore.screen_group`); >= 0.5 is corrupt.
    targets : iterable of int
        The samples to repair.
    graph : (M, M) sparse matrix
        Template neighbour graph (regions are its connected components; seamless offsets).
    distances : (M, M) sparse matrix
        :func:`template_distances` up to at least ``ring_width``.
    restore : callable
        ``restore(P, trusted) -> A``: the group model with other points hidden, for the
        held-out validation of the ``"group"`` fill.
    ring_width : float
        Width of the rim around a region that aligns the other samples (template units).
    n_validation : int
        Intact samples whose copy of the region is held out to validate the fills.
    keep_factor : float
        A corrupted region is kept as measured unless its deviation from the best fill
        exceeds this many times that fill's largest validated error and the local spread
        while the fill's error on the sample's own rim does not, and no other sample
        (aligned on the rim) is this many times closer to it than the fill is. A
        group-based fill of a missing part that predicts the sample's own rim worse than the
        smooth fill is not used when its error ratio to the smooth fill there exceeds this
        many times the validation samples' median ratio on the same rim. Nor does a
        group-based fill replace a measurement unless it validated this many times closer
        to the truth than the smooth fill.
    ring_factor : float
        The sample's rim is doubtful when its ring residual exceeds this many times the
        validation samples' median ring residual.
    grown_factor : float
        A corrupted region grown over a doubtful rim (:func:`_grown`) is replaced only when
        its deviation exceeds ``grown_factor * keep_factor`` times the fill's largest
        validated error and the local spread: it reaches beyond what screening found.
    min_region : int
        Corrupted (not missing) regions of fewer points are kept as measured without
        validation.
    largest : float
        Corrupted (not missing) regions of more than this share of the template points are
        kept as measured without validation: Eq. 15's corruption E is sparse, and a sample
        that departs from the group over so much of its shape is another shape or a failed
        match, not a local damage. The same share bounds the growth of corrupted regions.
    hole_share : float
        A region whose missing points number at most this share of its measured points is a
        corruption with holes, not a gap: judged as a corruption (replaced as a whole when
        reliably far from the fill, else kept as measured with only its missing points
        filled to meet it). On the generalization benchmark the missing points of the gaps
        whose flanks were kept numbered 0.19-120 times those flanks (31 gaps,
        ``benchmarks/gap_shares.py``); the corrupted regions of a refilled and a bitten face
        mesh held a few missing points (0.074 and 0.025 times).
    max_error : float
        A group-based fill (``"group"`` or ``"local"``) that validated with a larger error
        (units of the points: template RMS radii; ``restore.max_predicted_error``) is not
        used: the region is kept as measured if corrupted and filled smoothly if missing. A
        sample with such a region, or whose largest validated error of the fills used
        (``predicted_error``) exceeds this, is not reliably restored.
    seed : int

    Returns
    -------
    dict of int to SampleRepair
    """
    rng = np.random.default_rng(seed)
    n, m, _ = P.shape
    trusted = observed & (confidence < 0.5)
    targets = [int(j) for j in targets]
    # every region of every target, with its rim and the samples that validate its fills
    # (drawn in this order, so the choice does not depend on how the validation is batched)
    plans, own = {}, {}
    for j in targets:
        plans[j] = []
        # sample j's trusted points less those its corrupted regions grew over (a rim of
        # partners slid along the outline beside a bite)
        own[j] = ~_grown(
            P,
            trusted,
            observed,
            j,
            graph,
            distances,
            ring_width,
            ring_factor,
            n_validation,
            min_region,
            np.random.default_rng([seed, j]),
            largest=largest,
            hole_share=hole_share,
        )
        for region in _regions(~own[j], graph):
            # a gap (its measured points are its flanks), else a corruption, perhaps with holes
            missing = _is_gap(observed[j, region], hole_share)
            if observed[j, region].all() and not min_region <= len(region) <= largest * m:
                plans[j].append((region, missing, None, []))
                continue
            ring = _ring(region, own[j], distances, ring_width)
            validators = _validators(trusted, j, region, ring, n_validation, rng)
            plans[j].append((region, missing, ring, validators))
    checks = [(j, r, v) for j in targets for r, plan in enumerate(plans[j]) for v in plan[3]]
    scores = _validate(
        P,
        trusted,
        [plans[j][r][0] for j, r, _ in checks],
        [v for _, _, v in checks],
        graph,
        distances,
        ring_width,
        restore,
    )
    held_out = {}
    for (j, r, _), score in zip(checks, scores, strict=True):
        held_out.setdefault((j, r), []).append(score)
    # Every region's own check: the sample's own rim around what would be filled hidden with
    # it, and each fill scored on that rim, the sample's measured outline beside the damage
    # (in restorations of their own, so that the other checks do not depend on these). A
    # gap's flanks are kept as measured (only its missing points are filled), so they are
    # part of the rim that checks the fill of the missing points.
    trust_own = trusted.copy()
    selfs = []
    for j in targets:
        flanks = [region for region, missing, _, _ in plans[j] if missing]
        trust_own[j] = own[j]
        if flanks:
            flanks = np.concatenate(flanks)
            trust_own[j, flanks] |= observed[j, flanks]
        for r, (region, missing, ring, _) in enumerate(plans[j]):
            if ring is None:
                continue
            if missing:
                region = region[~observed[j, region]]
                ring = _ring(region, trust_own[j], distances, ring_width)
            if len(ring):
                selfs.append((j, r, np.union1d(region, ring), ring))
    self_scores = _validate(
        P,
        trust_own,
        [span for _, _, span, _ in selfs],
        [j for j, _, _, _ in selfs],
        graph,
        distances,
        ring_width,
        restore,
    )
    on_own = {(j, r): score[0] for (j, r, *_), score in zip(selfs, self_scores, strict=True)}
    # A missing part's own rim that a group-based fill predicts worse than the smooth fill
    # is checked the same way on the samples that validated the part: the same span hidden
    # in each of them and scored on the same rim points. Where the group predicts the rim
    # worse than a chord on them too (a straight edge beside the gap, which a chord meets
    # exactly), the sample's own result says nothing about the sample (in restorations of
    # their own, so that the other checks do not depend on these).
    rim_checks = [
        (j, r, v, span, ring)
        for j, r, span, ring in selfs
        if plans[j][r][1]
        and any(on_own[(j, r)].get(k, np.nan) > on_own[(j, r)]["smooth"] for k in FILLS[:2])
        for v in plans[j][r][3]
    ]
    rim_scores = _validate(
        P,
        trusted,
        [span for *_, span, _ in rim_checks],
        [v for _, _, v, _, _ in rim_checks],
        graph,
        distances,
        ring_width,
        restore,
        scored=[ring for *_, ring in rim_checks],
    )
    on_rims = {}
    for (j, r, *_), score in zip(rim_checks, rim_scores, strict=True):
        on_rims.setdefault((j, r), []).append(score[0])

    def repaired(j: int, keep_measured: bool) -> SampleRepair:
        """Sample j repaired; with ``keep_measured`` no measured point is replaced."""
        mine = trusted.copy()  # the group's trust with sample j's own
        mine[j] = own[j]
        points = P[j].copy()
        conf = np.where(own[j], np.minimum(confidence[j], 0.49), 1.0)
        method = np.zeros(m, dtype=np.int64)
        repairs = []
        reasons = set()
        if P.shape[2] == 2 and not observed[j].all():
            # the outline to keep simple: missing points bridged smoothly until repaired (the
            # substituted values of a gap say nothing)
            points = np.where(
                observed[j][:, None], points, harmonic_extension(points, observed[j], graph, A[j])
            )
        simple = P.shape[2] == 2 and is_simple_polygon(points)

        def bridged_from_measured(region, lost, errors, worst) -> None:
            # the region's measured points kept, its missing ones bridged smoothly from them;
            # unless they form a small spot the sample is not reliably restored
            if not _is_spot(lost, distances, ring_width):
                reasons.add("bridged")
            held = region[observed[j, region]]
            if len(held):
                repairs.append(RegionRepair(held, False, "kept", errors, worst, np.nan))
                conf[held] = 0.0
            _bridge(points, conf, method, lost, graph, A[j])
            repairs.append(RegionRepair(lost, True, "smooth", errors, worst, np.nan))

        for r, (region, missing, ring, _) in enumerate(plans[j]):
            if ring is None:
                # a doubtful point or two is no region to judge, nor is most of the shape:
                # kept as measured
                repairs.append(RegionRepair(region, False, "kept", {}, {}, float("nan")))
                conf[region] = 0.0
                continue
            errors, worst, ring_typical = _summarise(held_out.get((j, r), []))
            lost = region[~observed[j, region]]
            holed = not missing and len(lost) > 0  # a corruption with holes
            if keep_measured and not missing and not holed:
                repairs.append(RegionRepair(region, False, "kept", errors, worst, np.nan))
                conf[region] = 0.0
                continue
            candidates, spread, ring_error = _candidates(P, A, mine, j, region, ring, graph)
            valid = [k for k in candidates if np.isfinite(errors.get(k, np.nan))]
            order = sorted(valid, key=errors.get) or ["smooth"]  # nothing to validate on
            # A group-based fill of a missing part must also fit the sample itself: not
            # predict its own rim around the part (hidden with it) worse than the smooth
            # fill does (the group can restore the others' copies well and this one badly
            # where it differs from them: a shorter end, another pose). A corrupted region's
            # fill is checked against its own rim when it would replace the measurement.
            own_errors = on_own.get((j, r), {})
            smooth_own = own_errors.get("smooth", np.nan)
            fits = [
                k
                for k in order
                if not missing
                or k == "smooth"
                or not own_errors.get(k, np.nan) > smooth_own
                or _like_rims(own_errors, on_rims.get((j, r), []), k, keep_factor)
            ]
            unlike = fits[0] == "smooth" != order[0]
            order = fits
            if np.isfinite(ring_typical) and not ring_error <= ring_factor * ring_typical:
                # This sample's correspondence around the region is doubtful: its measured
                # points are kept, its missing ones filled smoothly from everything else, and
                # the sample is not reliably restored.
                conf[region] = 0.0
                # only a fill can be unreliable, and a smooth fill of a spot no wider than
                # half the rim width is as good as a fill gets there
                if not _is_spot(lost, distances, ring_width):
                    reasons.add("doubtful_rim")
                if len(lost):
                    _bridge(points, conf, method, lost, graph, A[j])
                    repairs.append(RegionRepair(lost, True, "smooth", errors, worst, np.nan))
                else:
                    repairs.append(RegionRepair(region, False, "kept", errors, worst, np.nan))
                continue
            chosen = None
            for best in order:
                trial = points.copy()
                trial[region] = candidates[best][region]
                if not simple or is_simple_polygon(trial):
                    chosen = best
                    break
            # A group-based fill that validated farther from the truth than max_error is a
            # guess of that size: not used (no invention). A corruption it would replace is
            # kept as measured, a missing part filled smoothly from its rim; either way the
            # sample is not reliably restored.
            guess = chosen in ("group", "local") and not errors[chosen] <= max_error
            if guess and missing:
                reasons.add("max_error")
                chosen = "smooth"
            if (
                missing
                and chosen == "smooth"
                and unlike
                and not _is_spot(lost, distances, ring_width)
            ):
                # the group's fills, however well they restore the others, predict this
                # sample's own outline beside the missing part worse than a smooth fill
                reasons.add("unlike_group")
            deviation, far = float("nan"), False
            if chosen is not None and not missing:
                # replaced only when the group agrees on what belongs there and the
                # measurement (its measured points) is far from it
                grown = bool(trusted[j, region].any())  # grown over trusted points
                deviation, far = (
                    (float("nan"), False)
                    if keep_measured
                    else _replaceable(
                        P,
                        observed,
                        j,
                        region[observed[j, region]],
                        ring,
                        candidates[chosen],
                        keep_factor * (grown_factor if grown else 1.0),
                        keep_factor,
                        worst.get(chosen, np.inf),
                        spread,
                        own_errors.get(chosen, np.nan),
                    )
                )
                if guess and (far or holed):
                    reasons.add("max_error")
                # a group-based fill knows the shape there only when it validated
                # keep_factor times closer to the truth than a smooth bridge of the span
                knows = chosen == "smooth" or (
                    errors[chosen] * keep_factor <= errors.get("smooth", np.nan)
                )
                far = far and not guess and knows
                if holed and not far:
                    # kept as measured, its holes filled (smoothly where the fill is a guess)
                    chosen = "smooth" if guess else chosen
                elif not far:
                    chosen = None
            if chosen is None and not missing and not holed:
                repairs.append(RegionRepair(region, False, "kept", errors, worst, deviation))
                conf[region] = 0.0
                continue
            if chosen is None:
                # No fill keeps the outline simple: bridged from the measured points (the
                # outline found simple above; the smooth candidate, which replaces the
                # measured points too, was not).
                bridged_from_measured(region, lost, errors, worst)
                continue
            fill = candidates[chosen]
            held = region[observed[j, region]]
            if (missing or holed) and not far and len(held):
                # The measured points beside a missing part that screening doubted (its
                # flanks, off because of the gap next to them or of a slid correspondence) are
                # kept, and so are those of a corruption with holes that is not replaced:
                # only the missing points are filled, by the same kind of fill rebuilt to
                # meet them (bridged smoothly from them where that would make the outline
                # self-intersect).
                kept = _fill_missing(
                    P, A, mine, j, lost, held, chosen, graph, distances, ring_width
                )
                trial = points.copy()
                trial[lost] = kept[lost]
                if simple and not is_simple_polygon(trial):
                    bridged_from_measured(region, lost, errors, worst)
                    continue
                repairs.append(RegionRepair(held, False, "kept", errors, worst, np.nan))
                conf[held] = 0.0
                region, fill = lost, kept
            points[region] = fill[region]
            conf[region] = 1.0
            method[region] = 1 + FILLS.index(chosen)
            repairs.append(RegionRepair(region, missing or holed, chosen, errors, worst, deviation))
        missing_regions = [r for r in repairs if r.missing]
        if not all(
            np.isfinite(r.errors.get(r.fill, np.nan))
            and min(r.errors.get("group", np.inf), r.errors.get("local", np.inf))
            <= r.errors.get("smooth", np.inf)  # equal where no rim: smooth is the group's
            for r in missing_regions
        ):
            reasons.add("no_better_than_smooth")
        predicted = max((r.error for r in repairs if np.isfinite(r.error)), default=0.0)
        if not predicted <= max_error:
            reasons.add("max_error")
        order = [k for k in UNRELIABLE if k in reasons]
        return SampleRepair(points, conf, method, repairs, predicted, tuple(order))

    out = {}
    for j in targets:
        rep = repaired(j, False)
        if rep.reasons and np.any((rep.method > 0) & observed[j]):
            # An unreliable sample's measurements are not overruled: the evidence against
            # them (screening, fills validated on other samples) rests on the correspondence
            # that made the sample unreliable. Its missing parts are still filled, and it
            # keeps the reasons found with its measurements replaced.
            again = repaired(j, True)
            reasons = set(rep.reasons) | set(again.reasons)
            rep = replace(again, reasons=tuple(k for k in UNRELIABLE if k in reasons))
        out[j] = rep
    return out


def _like_rims(own, rims, fill, factor) -> bool:
    """Whether ``fill`` predicts the own rim about as well as the validation samples' rims.

    The ratio of the fill's error to the smooth fill's error on the rim: the sample's
    (``own``: its own check's scores) within ``factor`` times the median of the validation
    samples' (``rims``: their scores of the same span and rim); False without a validation
    sample.
    """
    ratios = [
        e[fill] / max(e["smooth"], 1e-12)
        for e in rims
        if np.isfinite(e.get(fill, np.nan)) and np.isfinite(e["smooth"])
    ]
    if not ratios:
        return False
    return bool(own[fill] / max(own["smooth"], 1e-12) <= factor * np.median(ratios))


def _replaceable(
    P, observed, j, region, ring, fill, factor, keep_factor, worst, spread, own
) -> tuple[float, bool]:
    """Mean distance of a fill from sample j's measured ``region``, and whether to replace it.

    Replaced when reliably far from the fill, by more than ``factor`` times both the fill's
    largest validated error (``worst``) and the spread of the locally aligned samples, when
    the fill knows this sample there: its error on the sample's own rim (``own``, NaN when
    not checked) is within the same ``factor`` of them, and when no other sample holds a
    shape like them: none that measured the region, aligned on the ring, lies within the
    deviation over ``keep_factor`` (:func:`_nearest_sample`, computed only for a measurement
    that is far).
    """
    deviation = float(np.linalg.norm(fill[region] - P[j, region], axis=1).mean())
    bound = factor * max(worst, spread)
    far = deviation > bound and not own > bound
    shared = far and _nearest_sample(P, observed, j, region, ring) <= deviation / keep_factor
    return deviation, far and not shared


def _bridge(points, conf, method, lost, graph, fallback) -> None:
    """Fill the ``lost`` points smoothly from all others, in place, as repaired.

    A piece of the template graph with no other point (a floating triangle of a mesh
    template) has nothing to interpolate from: it takes ``fallback`` (the group's estimate).
    """
    known = np.ones(len(points), bool)
    known[lost] = False
    points[lost] = harmonic_extension(points, known, graph, fallback)[lost]
    conf[lost] = 1.0
    method[lost] = 1 + FILLS.index("smooth")


def _is_spot(points, distances, width, largest: int = 200) -> bool:
    """No two of ``points`` farther apart on the template than half ``width`` (True if empty).

    False when two of them are beyond the reach of ``distances`` or there are more than
    ``largest`` points.
    """
    k = len(points)
    if k > largest:
        return False
    if k < 2:
        return True
    sub = distances[points][:, points].toarray()
    return bool((sub[~np.eye(k, dtype=bool)] > 0).all() and sub.max() <= width / 2)


def _fill_missing(P, A, trusted, j, lost, held, fill, graph, distances, width) -> np.ndarray:
    """Sample j's points with only ``lost`` filled by ``fill``, the ``held`` points kept.

    The fill is rebuilt (:func:`_candidates`) with the held points as part of the sample's
    trusted measurement, so that it meets them; a local fill that cannot be rebuilt falls
    back to the smooth one.
    """
    trusted = trusted.copy()
    trusted[j, held] = True
    ring = _ring(lost, trusted[j], distances, width)
    candidates = _candidates(P, A, trusted, j, lost, ring, graph)[0]
    return candidates.get(fill, candidates["smooth"])


def _grown(
    P,
    trusted,
    observed,
    j,
    graph,
    distances,
    width,
    ring_factor,
    n_val,
    min_region,
    rng,
    steps: int = 4,
    largest: float = 0.25,
    hole_share: float = 0.1,
) -> np.ndarray:
    """Sample j's damaged points, each corrupted region grown until its rim fits.

    Around a bite, screening finds the outline's change in pieces, and the partners beside it
    have slid along the outline: the rim of a piece fits the locally aligned group more than
    ``ring_factor`` times worse than the validation samples' rims do (:func:`_ring_typical`),
    and the piece would be kept as measured. Such a region is dilated by half ``width`` on
    the template, up to ``steps`` times, while the region it then forms (pieces that meet
    merge) is no gap (:func:`_is_gap`) and holds at most ``largest`` of the points.

    Returns
    -------
    (M,) bool array
        True where sample j is damaged: its untrusted points and those its regions grew over.
    """
    m = trusted.shape[1]
    damaged = ~trusted[j]
    for _ in range(steps):
        grow = np.zeros(m, bool)
        mine = trusted.copy()
        mine[j] = ~damaged
        for region in _regions(damaged, graph):
            if len(region) < min_region or _is_gap(observed[j, region], hole_share):
                continue
            ring = _ring(region, mine[j], distances, width)
            local = _local_fill(P, mine, j, region, ring)
            typical = _ring_typical(P, trusted, j, region, ring, distances, width, n_val, rng)
            if local is None or not local[2] > ring_factor * typical:  # fits, or no telling
                continue
            reach = dijkstra(
                distances, directed=False, indices=region, limit=width / 2, min_only=True
            )
            wider = np.isfinite(reach)
            merged = next(r for r in _regions(damaged | wider, graph) if region[0] in r)
            if len(merged) <= largest * m and not _is_gap(observed[j, merged], hole_share):
                grow |= wider
        if not (grow & ~damaged).any():
            break
        damaged |= grow
    return damaged


def _is_gap(observed, hole_share) -> bool:
    """Whether a region with these Omega flags (``observed``, (k,) bool) is a gap.

    A gap's missing points number more than ``hole_share`` of its measured ones; any other
    region is a corruption, perhaps with holes.
    """
    lost = int((~observed).sum())
    return lost > hole_share * (len(observed) - lost)


def _ring_typical(P, trusted, j, region, ring, distances, width, n_val, rng) -> float:
    """Median ring residual of up to ``n_val`` validation samples with the region hidden.

    NaN when no sample validates the region.
    """
    errors = []
    for v in _validators(trusted, j, region, ring, n_val, rng):
        hidden = trusted.copy()
        hidden[v, region] = False
        local = _local_fill(P, hidden, v, region, _ring(region, hidden[v], distances, width))
        if local is not None:
            errors.append(local[2])
    return float(np.median(errors)) if errors else float("nan")


def _validators(trusted, j, region, ring, n_val, rng) -> list[int]:
    """Up to ``n_val`` samples, drawn at random, that hold the region (and most of its rim)."""
    pool = [
        v
        for v in range(len(trusted))
        if v != j
        and trusted[v, region].mean() >= 0.95
        and (len(ring) == 0 or trusted[v, ring].mean() >= 0.9)
    ]
    if not pool:
        return []
    return [int(v) for v in rng.choice(pool, size=min(n_val, len(pool)), replace=False)]


def _rounds(regions, samples, n, m) -> list[list[int]]:
    """Pack held-out checks ``(regions[i], samples[i])`` into few group restorations.

    One restoration hides a region in each of several samples at once. A sample validates at
    most one region per restoration, and no point is hidden in more than a quarter of the
    group: hidden together with the damaged samples' own loss, a larger share leaves too few
    observed samples there, and the low-rank fit (whose lambda is small for long shape
    vectors) then shrinks towards zero. First fit in the checks' order (deterministic).
    """
    cap = max(1, (n - 1) // 4)
    rounds, busy, load = [], [], []
    for i, (region, v) in enumerate(zip(regions, samples, strict=True)):
        for k in range(len(rounds)):
            if v not in busy[k] and load[k][region].max() < cap:
                break
        else:
            rounds.append([])
            busy.append(set())
            load.append(np.zeros(m, dtype=np.int64))
            k = len(rounds) - 1
        rounds[k].append(i)
        busy[k].add(v)
        load[k][region] += 1
    return rounds


def _validate(P, trusted, regions, samples, graph, distances, width, restore, scored=None):
    """Held-out score of every check: a sample's copy of a region restored while hidden.

    Returns, per check, the dict of each fill's mean error over the region's trusted points
    of that sample (over those of ``scored[i]`` when given), and the validation rim's
    residual (:func:`_local_fill`).
    """
    n, m, _ = P.shape
    scores = [None] * len(regions)
    for part in _rounds(regions, samples, n, m):
        hidden = trusted.copy()
        for i in part:
            hidden[samples[i], regions[i]] = False
        A_cv = restore(P, hidden)
        for i in part:
            v, region = samples[i], regions[i]
            ring_v = _ring(region, hidden[v], distances, width)
            candidates, _, ring_error = _candidates(P, A_cv, hidden, v, region, ring_v, graph)
            on = region if scored is None else scored[i]
            on = on[trusted[v, on]]  # its own doubtful points prove nothing
            errors = {
                k: float(np.linalg.norm(fill[on] - P[v, on], axis=1).mean())
                for k, fill in candidates.items()
            }
            scores[i] = (errors, ring_error)
    return scores


def _summarise(scores):
    """Median and largest held-out error of each fill, and the validation rims' median residual."""
    if not scores:
        nan = {k: float("nan") for k in FILLS}
        return nan, nan, float("nan")
    errors = {k: [e[k] for e, _ in scores if k in e] for k in FILLS}
    median = {k: float(np.median(e)) if e else float("nan") for k, e in errors.items()}
    worst = {k: float(np.max(e)) if e else float("nan") for k, e in errors.items()}
    return median, worst, float(np.median([r for _, r in scores]))
