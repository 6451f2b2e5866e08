"""Group ("tower") analysis (Sec. 4.2.2): restoration within groups, clusters of groups.

Also the representatives, the outliers and the within/between-group spread.

Lu et al. treat each Bayon face tower as a unit: its damaged faces are restored "within each
tower", each tower is represented by "the average shapes of restored faces", and the
representatives are clustered hierarchically into three groups, with one tower (No. 52) left
out as "far from all the other towers" (Figs. 15-17). A tower carries four faces, fewer than
the group masked RPCA needs once one is damaged (:data:`intrashape.restore.MIN_GROUP` usable
samples), so the restoration here borrows samples from the nearest groups:

- **pool** (:func:`restoration_pools`): a group's own samples, then the samples of the other
  groups in order of the distance between group means of a first restoration of everything
  (the rough restoration), whole groups at a time, until the pool holds ``min_pool`` usable
  samples;
- **weights** (``weights`` of :func:`intrashape.restore.restore_group`): the own group's
  columns may count ``weight`` times as much as a borrowed one: masked RPCA of
  ``D diag(sqrt(w))``, as a weighted PCA weighs a sample, then the columns scaled back (column
  scaling keeps a column's shape);
- **a group of one** keeps its shape, as in the paper ("the restoration step would be
  skipped, keeping the original shape"); the workflow (:mod:`intrashape.stages.groups`) fills
  only its missing points, from the rough restoration of the whole set.

References
----------
.. [1] Lu et al., Sec. 4.2.2, Figs. 15-17.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.cluster import hierarchy
from scipy.spatial.distance import squareform

from intrashape.cluster import cluster_shapes
from intrashape.compare.distances import rms_distance_matrix
from intrashape.matrix import unstack
from intrashape.restore import MIN_GROUP
from intrashape.validate import check_int, check_positive

__all__ = [
    "GroupClusters",
    "SpreadTest",
    "cluster_groups",
    "group_index",
    "nearest_neighbour_outliers",
    "representatives",
    "restoration_pools",
    "spread_test",
]

#: Robust z of a group's nearest-neighbour distance above which it is an outlier.
OUTLIER_Z = 3.5
#: Consistency constant of the MAD for a normal distribution.
MAD_SCALE = 1.4826
#: Fewest items among which an outlier is sought (see :func:`nearest_neighbour_outliers`).
MIN_OUTLIER_ITEMS = 5


def group_index(groups) -> tuple[list[str], np.ndarray]:
    """Group names in order of first appearance and each sample's group number.

    Parameters
    ----------
    groups : (n_samples,) sequence of str

    Returns
    -------
    names : list of str
    index : (n_samples,) int array
        ``names[index[i]]`` is sample i's group.
    """
    groups = [str(g) for g in groups]
    names = list(dict.fromkeys(groups))
    return names, np.array([names.index(g) for g in groups], dtype=np.int64)


def restoration_pools(
    first: np.ndarray,
    groups,
    *,
    dim: int,
    usable: np.ndarray | None = None,
    min_pool: int = 8,
) -> dict[str, list[int]]:
    """The samples each group is restored from: its own, then whole nearest groups.

    Parameters
    ----------
    first : (m, n_samples) float array
        A first restoration of every sample (columns stacked as in Eq. 13), e.g. the rough
        restoration of the whole set; only the distances between group means are used.
    groups : (n_samples,) sequence of str
    dim : int
    usable : (n_samples,) bool array, optional
        Samples that count towards ``min_pool`` (the unflagged ones); all by default.
    min_pool : int
        Usable samples a pool needs (at least :data:`intrashape.restore.MIN_GROUP`).

    Returns
    -------
    dict of str to list of int
        Per group with at least 2 samples, the columns of its pool: its own first (sheet
        order), then the borrowed groups' in order of their mean's RMS distance to its mean.
        A group of one is absent (it keeps its shape).

    Raises
    ------
    ValueError
        If ``min_pool`` is below 4 or more than the usable samples of the whole set.
    """
    check_int(min_pool, "min_pool", minimum=MIN_GROUP)
    names, index = group_index(groups)
    n = first.shape[1]
    usable = np.ones(n, bool) if usable is None else np.asarray(usable, bool)
    if min_pool > usable.sum():
        raise ValueError(
            f"min_pool = {min_pool} but only {int(usable.sum())} usable samples in the set"
        )
    shapes = unstack(first, dim)
    means = np.stack([shapes[index == g].mean(axis=0) for g in range(len(names))])
    dist = rms_distance_matrix(means) if len(names) > 1 else np.zeros((1, 1))
    pools = {}
    for g, name in enumerate(names):
        own = np.flatnonzero(index == g)
        if len(own) < 2:
            continue
        pool = own.tolist()
        for other in np.argsort(dist[g], kind="stable"):
            if usable[pool].sum() >= min_pool:
                break
            if other != g:
                pool += np.flatnonzero(index == other).tolist()
        pools[name] = pool
    return pools


def representatives(shapes: np.ndarray, groups) -> np.ndarray:
    """Each group's representative: the mean of its samples (Sec. 4.2.2).

    Parameters
    ----------
    shapes : (n_samples, n_points, dim) float array
        Restored shapes in template order and one frame.
    groups : (n_samples,) sequence of str

    Returns
    -------
    (n_groups, n_points, dim) float array
        In the order of :func:`group_index`.
    """
    names, index = group_index(groups)
    shapes = np.asarray(shapes, dtype=float)
    return np.stack([shapes[index == g].mean(axis=0) for g in range(len(names))])


@dataclass(frozen=True)
class Outliers:
    """Result of :func:`nearest_neighbour_outliers`.

    Attributes
    ----------
    outlier : (n,) bool array
    nearest : (n,) float array
        Each item's distance to its nearest other item.
    threshold : float
        ``median(nearest) + z * 1.4826 * MAD(nearest)``; inf when no outlier can be judged.
    """

    outlier: np.ndarray
    nearest: np.ndarray
    threshold: float


def nearest_neighbour_outliers(distances: np.ndarray, *, z: float = OUTLIER_Z) -> Outliers:
    """Items "far from all the others": a robust test on leave-one-out nearest distances.

    Parameters
    ----------
    distances : (n, n) float array
        Symmetric, zero diagonal.
    z : float
        Robust z-score above which an item's nearest-neighbour distance is an outlier.

    Returns
    -------
    Outliers

    Notes
    -----
    Item i's nearest-neighbour distance ``d_i = min_{j != i} D_ij`` is the height at which it
    first joins any other item in the dendrogram (single linkage). An item of a cluster has
    a near neighbour in it whatever the distances between clusters, so ``d_i`` measures only
    how isolated item i is. It is an outlier when ``d_i > median(d) + z * 1.4826 * MAD(d)``
    (median and MAD resist the outliers themselves; 1.4826 makes the MAD a standard
    deviation for normal data). Two mutual nearest neighbours share their distance, so with
    few items the MAD is often 0 (with 3 items always, and the farthest item would always be an
    outlier): with fewer than :data:`MIN_OUTLIER_ITEMS` items, or a MAD of 0, no item is one.
    """
    D = np.asarray(distances, dtype=float)
    if D.ndim != 2 or D.shape[0] != D.shape[1]:
        raise ValueError(f"distances must be a square matrix, got shape {D.shape}")
    check_positive(z, "z")
    n = len(D)
    nearest = np.min(D + np.diag(np.full(n, np.inf)), axis=1) if n > 1 else np.full(n, np.inf)
    median = float(np.median(nearest)) if n else 0.0
    mad = float(np.median(np.abs(nearest - median))) if n else 0.0
    if n < MIN_OUTLIER_ITEMS or not mad > 0:
        return Outliers(np.zeros(n, bool), nearest, float("inf"))
    threshold = median + z * MAD_SCALE * mad
    return Outliers(nearest > threshold, nearest, float(threshold))


@dataclass(frozen=True)
class GroupClusters:
    """Result of :func:`cluster_groups`.

    Attributes
    ----------
    distances : (n_groups, n_groups) float array
        RMS point distances between representatives (units of the shapes).
    linkage : (n_groups - 1, 4) float array
        Dendrogram of all groups (outliers included), for Fig. 16.
    labels : (n_groups,) int array
        Cluster 1, 2, ... of each group (first appearance order); 0 for an outlier.
    outlier : (n_groups,) bool array
    nearest : (n_groups,) float array
        Nearest-neighbour distances of the outlier test.
    outlier_threshold : float
    cut_height : float
        Height at which the inliers' dendrogram was cut (in the units of ``distances``).
    """

    distances: np.ndarray
    linkage: np.ndarray
    labels: np.ndarray
    outlier: np.ndarray
    nearest: np.ndarray
    outlier_threshold: float
    cut_height: float


def cluster_groups(
    reps: np.ndarray,
    *,
    method: str = "average",
    n_clusters: int | None = None,
    height: float | None = None,
    outlier_z: float | None = OUTLIER_Z,
) -> GroupClusters:
    """Hierarchical clustering of group representatives and their outliers (Figs. 16-17).

    Parameters
    ----------
    reps : (n_groups, n_points, dim) float array
        Representatives in template order and one frame.
    method : str
        Linkage (:data:`intrashape.cluster.LINKAGES`).
    n_clusters : int, optional
        Cut the inliers' dendrogram into this many clusters (at most the number of inliers).
    height : float, optional
        Cut it at this RMS distance instead. Exactly one of the two.
    outlier_z : float or None
        :func:`nearest_neighbour_outliers` with this z; None: no outliers.

    Returns
    -------
    GroupClusters

    Raises
    ------
    ValueError
        With fewer than 2 groups (or 2 inliers), or an invalid cut
        (:func:`intrashape.cluster.cluster_shapes`).

    Notes
    -----
    Outliers are found first and get no cluster; the inliers are clustered with the Euclidean
    distance of their flattened points divided by ``sqrt(n_points)``, which is the RMS point
    distance of :func:`intrashape.compare.distances.rms_distance_matrix`.
    """
    reps = np.asarray(reps, dtype=float)
    G, M = reps.shape[:2]
    if G < 2:
        raise ValueError(f"need at least 2 groups to cluster, got {G}")
    X = reps.reshape(G, -1) / np.sqrt(M)
    dist = rms_distance_matrix(reps)
    linkage = hierarchy.linkage(squareform(dist, checks=False), method=method)
    if outlier_z is None:
        found = Outliers(np.zeros(G, bool), np.full(G, np.nan), float("inf"))
    else:
        found = nearest_neighbour_outliers(dist, z=outlier_z)
    inliers = np.flatnonzero(~found.outlier)
    labels = np.zeros(G, dtype=np.int64)
    if len(inliers) >= 2:
        clustering = cluster_shapes(X[inliers], method=method, n_clusters=n_clusters, height=height)
        labels[inliers], cut = clustering.labels, clustering.cut_height
    else:
        labels[inliers], cut = 1, float("nan")
    return GroupClusters(dist, linkage, labels, found.outlier, found.nearest, found.threshold, cut)


@dataclass(frozen=True)
class SpreadTest:
    """Result of :func:`spread_test`.

    Attributes
    ----------
    within, between : float
        Mean distance of the pairs of samples in the same group, in different groups.
    ratio : float
        ``within / between``.
    p_value : float
        One-sided permutation p-value of ``within`` being this small if the group labels
        were exchangeable: ``(1 + #{perm: within_perm <= within}) / (1 + n_permutations)``.
    n_permutations : int
    n_within, n_between : int
        Numbers of pairs.
    """

    within: float
    between: float
    ratio: float
    p_value: float
    n_permutations: int
    n_within: int
    n_between: int


def spread_test(
    distances: np.ndarray, groups, *, n_permutations: int = 9999, seed: int = 0
) -> SpreadTest:
    """Are samples closer within a group than between groups? A permutation test.

    Parameters
    ----------
    distances : (n_samples, n_samples) float array
        Pairwise sample distances (symmetric; NaN pairs are left out).
    groups : (n_samples,) sequence of str
    n_permutations : int
        Random relabellings (group sizes kept).
    seed : int

    Returns
    -------
    SpreadTest

    Raises
    ------
    ValueError
        If no pair lies within a group, or none between groups.
    """
    check_int(n_permutations, "n_permutations", minimum=1)
    _, index = group_index(groups)
    D = np.asarray(distances, dtype=float)
    iu = np.triu_indices(len(D), k=1)
    d = D[iu]
    keep = np.isfinite(d)
    same = (index[iu[0]] == index[iu[1]])[keep]
    d = d[keep]
    if not same.any() or same.all():
        raise ValueError("need pairs of samples both within a group and between groups")
    within, between = float(d[same].mean()), float(d[~same].mean())
    rng = np.random.default_rng(seed)
    i, j = iu[0][keep], iu[1][keep]
    hits = 0
    for _ in range(int(n_permutations)):
        perm = rng.permutation(index)
        hits += d[perm[i] == perm[j]].mean() <= within
    return SpreadTest(
        within,
        between,
        within / between,
        (1 + hits) / (1 + int(n_permutations)),
        int(n_permutations),
        int(same.sum()),
        int((~same).sum()),
    )
