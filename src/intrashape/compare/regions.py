"""Identifiable regions (Lu et al., Sec. 5.2.2, Algorithm 3) on arrays in template order.

Pipeline: displacement matrix from the mean shape -> optional Robust PCA filter -> binarisation
by a data-driven threshold -> cross-associations -> regions = column groups (sets of template
points) whose block is distinctive (dense) for some row groups (sets of samples).

Orientation: the paper writes ``D = [d_S1 | ... | d_SN]`` (one column per sample, M x N);
the arrays here are N x M (one row per sample) and the filter transposes internally so that
the RPCA sees samples as columns, as in the project's ``masked_rpca``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from skimage.filters import threshold_otsu
from sklearn.mixture import GaussianMixture

from intrashape.compare.coclustering import CrossAssociations
from intrashape.rpca import masked_rpca
from intrashape.validate import check_choice, check_positive, check_stack

__all__ = [
    "Binarisation",
    "FilterResult",
    "Region",
    "RegionResult",
    "binarise",
    "detect_regions",
    "displacement_matrix",
    "filter_displacements",
    "match_regions",
    "point_scores",
]

_PARTS = ("none", "A", "E")
_THRESHOLDS = ("otsu", "robust_z", "gmm")


def _check_shapes(P) -> np.ndarray:
    return check_stack(P, "P", min_items=2)


def displacement_matrix(P, *, reference="mean") -> np.ndarray:
    """Per-point displacement of every sample from the reference shape (Algorithm 3).

    ``D[i, k] = || P[i, k] - Pbar[k] ||`` with ``Pbar = (1/N) sum_i P_i`` (the paper's
    "average"), or the coordinate-wise median with ``reference="median"``.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
        Samples in template order, in a common aligned frame.
    reference : {"mean", "median"}

    Returns
    -------
    (n_samples, n_points) float array
        In the units of P.

    Raises
    ------
    ValueError
        If P is not (N, M, 2|3), has fewer than 2 samples or is not finite; if
        ``reference`` is unknown.
    """
    P = _check_shapes(P)
    if reference == "mean":
        ref = P.mean(axis=0)
    else:
        check_choice(reference, "reference", ("mean", "median"))
        ref = np.median(P, axis=0)
    return np.linalg.norm(P - ref[None], axis=2)


@dataclass(frozen=True)
class FilterResult:
    """The filtered displacement matrix and the RPCA parts it came from.

    Attributes
    ----------
    X : (n_samples, n_points) float array
        What is binarised: ``D``, ``A`` or ``E``.
    A, E : (n_samples, n_points) float arrays or None
        Low-rank and sparse parts (None for ``part="none"``).
    rank : int or None
    part : str
    """

    X: np.ndarray
    A: np.ndarray | None
    E: np.ndarray | None
    rank: int | None
    part: str


def filter_displacements(D, *, part="A", c=1.0) -> FilterResult:
    """Robust-PCA filter of the displacement matrix ("Filter D to matrix A", Algorithm 3).

    Solves ``D^T = A + E`` (Eq. 7; samples as columns) with the package's engine,
    :func:`intrashape.rpca.masked_rpca`, and returns the chosen part.

    Parameters
    ----------
    D : (n_samples, n_points) float array
    part : {"A", "E", "none"}
        ``"A"``: the low-rank part (the paper's choice: "Filter D to matrix A"); ``"E"``: the
        sparse part, i.e. what the low-rank model of the group does not explain; ``"none"``:
        no filter.
    c : float
        ``lam = c / sqrt(max(M, N))``.

    Returns
    -------
    FilterResult

    Raises
    ------
    ValueError
        If ``part`` is unknown or D is not 2-D.

    Notes
    -----
    Which part highlights a sub-group's region depends on lam (measured on planted bulges,
    benchmarks/README.md): at ``c = 1`` A keeps rank ~N/2 and is close to D (ROC AUC of the planted
    cells 0.98-0.99 for both); at ``c = 0.5`` A is the rank-2 common pattern and the
    sub-group's bulge goes to E (E's AUC 0.98, A's 0.72-0.79); at ``c = 2`` A = D, E = 0.
    A bulge shared by a sub-group is a low-rank but also a sparse block, so RPCA cannot
    "highlight" it in A without also keeping everything else.
    """
    D = np.asarray(D, dtype=float)
    if D.ndim != 2:
        raise ValueError(f"D must be (n_samples, n_points), got shape {D.shape}")
    check_choice(part, "part", _PARTS)
    if part == "none":
        return FilterResult(D, None, None, None, "none")
    res = masked_rpca(D.T, None, c=check_positive(c, "c"))
    A, E = np.asarray(res.A).T, np.asarray(res.E).T
    return FilterResult(A if part == "A" else E, A, E, int(res.rank), part)


@dataclass(frozen=True)
class Binarisation:
    """A binarised matrix and how its threshold was found.

    Attributes
    ----------
    B : (n_samples, n_points) bool array
    method : str
    threshold : float or (n_points,) float array
        The cut on the filtered values (per point for ``robust_z``).
    """

    B: np.ndarray
    method: str
    threshold: float | np.ndarray


def binarise(X, *, method="otsu", z=3.0, scale="pooled", random_state=0) -> Binarisation:
    """Binarise a (filtered) displacement matrix by a data-driven threshold ("Binarize A").

    Parameters
    ----------
    X : (n_samples, n_points) float array
    method : {"otsu", "robust_z", "gmm"}
        ``"otsu"``: one global threshold maximising the between-class variance of all
        entries (Otsu 1979). ``"robust_z"``: per point, ``X_ik`` is "on" when it exceeds the
        point's median over samples by ``z`` robust standard deviations; the deviation
        ``1.4826 x median |X - median_k|`` is pooled over all points (over the non-zero
        deviations if most are exactly zero, as in a sparse E). ``"gmm"``: a two-component
        1-D Gaussian mixture on all entries; "on" where the component of larger mean has
        posterior > 1/2.
    z : float
        Cut for ``robust_z``.
    scale : {"pooled", "point"}
        For ``robust_z``: one robust deviation for all points, or each point's own (never
        below the pooled one's tenth, so that a point without spread is not flagged by
        rounding).
    random_state : int
        For the mixture's initialisation.

    Returns
    -------
    Binarisation

    Raises
    ------
    ValueError
        If the method is unknown or X is constant.
    """
    X = np.asarray(X, dtype=float)
    if X.ndim != 2:
        raise ValueError(f"X must be 2-D, got shape {X.shape}")
    if np.ptp(X) == 0:
        raise ValueError("X is constant: nothing to binarise")
    if method == "otsu":
        t = float(threshold_otsu(X.ravel(), nbins=512))
        return Binarisation(X > t, method, t)
    if method == "robust_z":
        med = np.median(X, axis=0)
        dev = np.abs(X - med[None])
        s = 1.4826 * np.median(dev)
        if s <= 0:
            s = 1.4826 * np.median(dev[dev > 0])
        if scale == "point":
            s = np.maximum(1.4826 * np.median(dev, axis=0), 0.1 * s)
        elif scale != "pooled":
            raise ValueError(f"scale must be 'pooled' or 'point', got {scale!r}")
        t = med + z * s
        return Binarisation(X > t[None], method, t)
    if method == "gmm":
        v = X.reshape(-1, 1)
        gm = GaussianMixture(2, random_state=random_state).fit(v)
        hi = int(np.argmax(gm.means_.ravel()))
        post = gm.predict_proba(v)[:, hi].reshape(X.shape)
        on = post > 0.5
        # report the threshold as the smallest value classified "on" above the high mean side
        t = float(X[on].min()) if on.any() else float(X.max())
        return Binarisation(on & (X >= gm.means_.ravel().min()), method, t)
    raise ValueError(f"method must be one of {_THRESHOLDS}, got {method!r}")


@dataclass(frozen=True)
class Region:
    """One identifiable region.

    Attributes
    ----------
    points : (n,) int array
        Template point indices k.
    samples : (s,) int array
        Row indices of the samples in which the region is distinctive.
    density : float
        Density of ones in the (samples x points) block.
    lift : float
        ``density / background`` with the background density of B.
    """

    points: np.ndarray
    samples: np.ndarray
    density: float
    lift: float


@dataclass
class RegionResult:
    """Everything Algorithm 3 produced.

    Attributes
    ----------
    regions : list of Region
        Sorted by decreasing ``density x n_points x n_samples``.
    D : (N, M) displacement matrix
    filtered : FilterResult
    binary : Binarisation
    model : CrossAssociations or None
        The fitted co-clustering of ``binary.B`` (None when B is all zeros or all ones:
        then no point stands out and ``regions`` is empty).
    background : float
        Density of ones in ``binary.B``.
    """

    regions: list
    D: np.ndarray
    filtered: FilterResult
    binary: Binarisation
    model: CrossAssociations
    background: float
    params: dict = field(default_factory=dict)

    def region_points(self) -> np.ndarray:
        """(M,) bool: True on points in any region."""
        m = np.zeros(self.D.shape[1], dtype=bool)
        for r in self.regions:
            m[r.points] = True
        return m

    def tables(self, sample_ids=None):
        """Rows for ``regions.tsv`` (region, point) and ``region_samples.tsv`` (region, sample).

        Parameters
        ----------
        sample_ids : sequence of str or None
            Names of the samples in row order (None: row indices).

        Returns
        -------
        points : list of (int, int)
        samples : list of (int, str or int)
        """
        pts, smp = [], []
        for t, r in enumerate(self.regions):
            pts += [(t, int(k)) for k in r.points]
            smp += [(t, sample_ids[i] if sample_ids is not None else int(i)) for i in r.samples]
        return pts, smp


def detect_regions(
    P,
    *,
    reference="median",
    part="none",
    threshold="robust_z",
    z=3.0,
    scale="pooled",
    c=1.0,
    graph=None,
    spatial=None,
    min_density=0.5,
    min_lift=2.0,
    max_sample_fraction=0.999,
    min_samples=2,
    min_points=1,
    random_state=0,
    **ca_params,
) -> RegionResult:
    """Algorithm 3 end to end: identifiable regions of a group of shapes.

    Parameters
    ----------
    P : (n_samples, n_points, dim) float array
        Restored shapes in template order, aligned.
    reference : {"median", "mean"}
        See :func:`displacement_matrix`. The paper uses the mean; the median is the default
        because it keeps the samples outside a sub-group at zero displacement where the
        sub-group differs (measured in benchmarks/README.md: sample F1 0.97-0.99 against 0.80-0.87).
    part : {"none", "A", "E"}
        See :func:`filter_displacements`. The paper filters to A; on the planted cases
        (with and without sparse gross errors) no filter recovered the regions as well or
        better, so the filter is optional and off by default (benchmarks/README.md).
    threshold : {"robust_z", "otsu", "gmm"}
        See :func:`binarise`; ``robust_z`` recovered the planted regions best.
    z, scale, c
        Passed to :func:`binarise` / :func:`filter_displacements`.
    graph : (M, M) sparse adjacency or None
        Neighbour graph of the template points; needed by ``spatial``.
    spatial : {None, "potts", "components", "potts+components"}
        Spatial constraint of :class:`~intrashape.compare.coclustering.CrossAssociations`.
    min_density, min_lift : float
        A block (row group x column group) is distinctive if its density is at least
        ``min_density`` and at least ``min_lift`` times the density of the whole B.
    max_sample_fraction : float
        A column group whose distinctive samples are more than this fraction of all samples
        is not reported: distinctive everywhere, it separates no sub-category.
    min_samples : int
        Nor is one distinctive in fewer samples: a single sample's deviation (one unusual
        specimen, or a restoration artefact) is not a sub-category's region.
    min_points : int
        Nor is one of fewer template points (a point or two are a correspondence glitch, or
        a fragment left by the ``components`` split).
    random_state : int
    **ca_params
        Further parameters of :class:`~intrashape.compare.coclustering.CrossAssociations`.

    Returns
    -------
    RegionResult

    Raises
    ------
    ValueError
        From the steps above, or if ``spatial`` is set without a graph. A binarised matrix
        without any one (or without any zero) is no error: it gives no region.

    Notes
    -----
    Algorithm 3 of Lu et al.: ``Pbar = (1/N) sum_i P_Si``; ``d_Si = |P_Si - Pbar|`` per
    point; ``D = [d_S1 | ... | d_SN]``; filter D to A; binarise A to B; bicluster B into
    regions ``{R_t}``. Each region here is a column group of the cross-association together
    with the union of the row groups in which its block is distinctive. The paper's exact
    settings are ``reference="mean", part="A"`` (its threshold is not stated).

    References
    ----------
    .. [1] Z. Lu et al., Sec. 5.2.2, Algorithm 3, Figs. 19, 23, 24.
    .. [2] D. Chakrabarti et al., "Fully automatic cross-associations", KDD 2004.
    .. [3] N. Otsu, "A threshold selection method from gray-level histograms", IEEE Trans.
       SMC 9(1), 1979.
    """
    P = _check_shapes(P)
    D = displacement_matrix(P, reference=reference)
    filt = filter_displacements(D, part=part, c=c)
    binz = binarise(filt.X, method=threshold, z=z, scale=scale, random_state=random_state)
    B = binz.B
    params = dict(reference=reference, part=part, threshold=threshold, spatial=spatial)
    bg = float(B.mean())
    if not B.any() or B.all():  # nothing stands out (or everything does): no region
        return RegionResult([], D, filt, binz, None, bg, params)
    model = CrossAssociations(spatial=spatial, random_state=random_state, **ca_params)
    model.fit(B, graph=graph)
    dens = model.block_density_
    N = B.shape[0]
    regions = []
    for j in range(model.n_column_clusters_):
        hot = np.flatnonzero((dens[:, j] >= min_density) & (dens[:, j] >= min_lift * bg))
        if hot.size == 0:
            continue
        samples = np.flatnonzero(np.isin(model.row_labels_, hot))
        if samples.size > max_sample_fraction * N or samples.size < min_samples:
            continue
        points = np.flatnonzero(model.column_labels_ == j)
        if points.size < min_points:
            continue
        d = float(B[np.ix_(samples, points)].mean())
        regions.append(Region(points, samples, d, d / bg))
    regions.sort(key=lambda r: -r.density * r.points.size * r.samples.size)
    return RegionResult(regions, D, filt, binz, model, bg, params)


def point_scores(found, truth, *, ignore=None) -> dict:
    """Precision, recall and F1 of a found point (or sample) set against the truth.

    Parameters
    ----------
    found, truth : (n,) bool arrays
    ignore : (n,) bool array or None
        A "don't care" zone (e.g. the tails of a planted bulge, moved but below the level
        that defines the truth): found points there count neither for nor against precision.

    Returns
    -------
    dict with ``precision``, ``recall``, ``f1`` (precision is 0 when nothing is found).
    """
    found = np.asarray(found, dtype=bool)
    truth = np.asarray(truth, dtype=bool)
    keep = np.ones_like(found) if ignore is None else ~(np.asarray(ignore, bool) & ~truth)
    tp = np.sum(found & truth)
    nf = np.sum(found & keep)
    p = tp / nf if nf else 0.0
    r = tp / truth.sum() if truth.any() else 0.0
    f = 2 * p * r / (p + r) if p + r > 0 else 0.0
    return {"precision": float(p), "recall": float(r), "f1": float(f)}


def match_regions(result, truth_points, truth_samples, *, ignore=None) -> dict:
    """Score the found regions against planted ones.

    For every planted region t, the found region with the best point F1 is matched to it.

    Parameters
    ----------
    result : RegionResult
    truth_points : (K, M) bool array
    truth_samples : (K, N) bool array
    ignore : (K, M) bool array or None
        Don't-care zones for the point precision (see :func:`point_scores`).

    Returns
    -------
    dict
        ``per_region``: list of dicts (point and sample precision/recall of the match, or
        zeros when nothing was found); ``union``: point scores of the union of all found
        regions against the union of the truth; ``n_found``.
    """
    tp = np.atleast_2d(truth_points)
    ts = np.atleast_2d(truth_samples)
    ig = None if ignore is None else np.atleast_2d(ignore)
    M, N = tp.shape[1], ts.shape[1]
    out = []
    for t in range(tp.shape[0]):
        best = None
        for r in result.regions:
            f = np.zeros(M, dtype=bool)
            f[r.points] = True
            s = np.zeros(N, dtype=bool)
            s[r.samples] = True
            ps = point_scores(f, tp[t], ignore=None if ig is None else ig[t])
            if best is None or ps["f1"] > best[0]["f1"]:
                best = (ps, point_scores(s, ts[t]))
        if best is None:
            z = {"precision": 0.0, "recall": 0.0, "f1": 0.0}
            best = (z, z)
        out.append({"points": best[0], "samples": best[1]})
    union = point_scores(
        result.region_points(), tp.any(axis=0), ignore=None if ig is None else ig.any(axis=0)
    )
    return {"per_region": out, "union": union, "n_found": len(result.regions)}
