"""Restoration of a group and of its members (Secs. 3.3, 4.1).

The samples of a group are restored together by masked Robust PCA (Eq. 15). Samples flagged as
unreliable (their matching left too much of the template missing) are kept out of the group's
own low-rank estimate, so that they cannot poison the others, and are restored from it
afterwards by :func:`intrashape.rpca.complete_from_low_rank`.

References
----------
.. [1] Lu et al., Secs. 3.3 and 4.1, Eqs. (11) and (15).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intrashape.geometry.meshes import harmonic_extension
from intrashape.matrix import point_mask, unstack
from intrashape.merge import blend, group_confidence
from intrashape.normalize import Similarity
from intrashape.rpca import complete_from_low_rank, masked_rpca

MIN_GROUP = 4

#: Candidate values of c for :func:`choose_c` (``restore.c: auto``).
C_GRID = (0.5, 0.75, 1.0, 1.5, 2.0, 3.0, 5.0)


@dataclass(frozen=True)
class GroupRestoration:
    """Result of :func:`restore_group`.

    Attributes
    ----------
    A : (m, n_samples) float array
        Restored shape vectors, every column of the input (flagged ones included).
    E : (m, n_samples) float array
        ``D - A``: sparse errors on observed entries, the fill on missing ones.
    iterations : int
    converged : bool
    rank : int
        Rank of the low-rank estimate of the unflagged samples.
    """

    A: np.ndarray
    E: np.ndarray
    iterations: int
    converged: bool
    rank: int


def restore_group(
    D: np.ndarray,
    observed: np.ndarray,
    flagged: np.ndarray | None = None,
    *,
    c: float = 1.0,
    tol: float = 1e-7,
    max_iter: int = 1000,
    sample_ids=None,
    weights=None,
) -> GroupRestoration:
    """Restore every column of ``D`` by masked RPCA of its unflagged columns (Eq. 15).

    Parameters
    ----------
    D : (m, n_samples) float array
        Data matrix (Eq. 13), null points substituted.
    observed : (m, n_samples) bool array
        Omega.
    flagged : (n_samples,) bool array, optional
        Columns kept out of the low-rank estimate and completed from it afterwards.
    c : float
        lambda = c / sqrt(max(m, n)) (:func:`intrashape.rpca.masked_rpca`).
    tol, max_iter
        Stopping rule of the inexact ALM.
    sample_ids : sequence of str, optional
        Names for error messages.
    weights : (n_samples,) positive float array, optional
        Weight of each sample in the low-rank estimate (1: an ordinary sample; the groups
        stage weighs a group's own samples against borrowed ones, Sec. 4.2.2).

    Returns
    -------
    GroupRestoration
        A and E in the input's scale (any weights undone).

    Raises
    ------
    ValueError
        If fewer than 4 unflagged samples are left: the method needs a group; if a weight is
        not a positive number.

    Notes
    -----
    Weights scale column j by ``s_j = sqrt(w_j)`` before the solve and back after. Scaling
    keeps a column's shape (a multiple of it is in every column space that holds it), so the
    weights change only how much each sample pulls on the shared low-rank estimate: in the
    Frobenius terms a weighted sample counts as ``w_j`` copies, as in a weighted PCA, and its
    errors cost ``s_j`` times more in ``lambda ||E||_1``.
    """
    n = D.shape[1]
    if weights is not None:
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,) or not np.all(np.isfinite(w)) or w.min() <= 0:
            raise ValueError(f"weights must be {n} positive numbers, got {w!r}")
        s = np.sqrt(w)
        result = restore_group(
            D * s, observed, flagged, c=c, tol=tol, max_iter=max_iter, sample_ids=sample_ids
        )
        A = result.A / s
        return GroupRestoration(A, D - A, result.iterations, result.converged, result.rank)
    flagged = np.zeros(n, dtype=bool) if flagged is None else np.asarray(flagged, dtype=bool)
    good = ~flagged
    if good.sum() < MIN_GROUP:
        names = [str(s) for s in sample_ids] if sample_ids is not None else list(range(n))
        bad = [names[k] for k in np.flatnonzero(flagged)]
        raise ValueError(
            f"only {int(good.sum())} usable sample(s) in a group of {n} (flagged: {bad}); "
            f"restoration from the group's low-rank structure needs at least {MIN_GROUP}"
        )
    result = masked_rpca(D[:, good], observed[:, good], c=c, tol=tol, max_iter=max_iter)
    A = np.empty_like(D, dtype=float)
    A[:, good] = result.A
    if flagged.any():
        A[:, flagged] = complete_from_low_rank(result.A, D[:, flagged], observed[:, flagged])
    return GroupRestoration(A, D - A, result.iterations, result.converged, result.rank)


def relative_residual(E: np.ndarray, observed: np.ndarray, D: np.ndarray) -> np.ndarray:
    """Per-column ``||P_Omega(E)||_F / ||P_Omega(D)||_F``: how much of the input was corrected.

    Parameters
    ----------
    E, D : (m, n) float arrays
    observed : (m, n) bool array

    Returns
    -------
    (n,) float array
    """
    num = np.sqrt(np.sum(np.where(observed, E, 0.0) ** 2, axis=0))
    den = np.sqrt(np.sum(np.where(observed, D, 0.0) ** 2, axis=0))
    return num / np.maximum(den, 1e-300)


def screen_group(
    D: np.ndarray,
    observed: np.ndarray,
    flagged: np.ndarray | None,
    *,
    dim: int,
    c: float = 1.0,
    z: tuple[float, float] = (3.0, 6.0),
    tol: float = 1e-7,
    max_iter: int = 1000,
    sample_ids=None,
) -> tuple[GroupRestoration, np.ndarray]:
    """Rough restoration of the whole group and its per-point confidence (Secs. 4.1.1, 4.1.2).

    Parameters
    ----------
    D, observed, flagged, c, tol, max_iter, sample_ids
        As :func:`restore_group`; ``c`` is ``restore.c_rough``: a rank-limited estimate whose
        errors show what does not fit the group.
    dim : int
    z : (float, float)
        ``restore.confidence_z``, see :func:`intrashape.merge.group_confidence`.

    Returns
    -------
    GroupRestoration
    confidence : (n_points, n_samples) float array in [0, 1]
        :func:`intrashape.merge.group_confidence` of the errors; the statistics are taken
        over the unflagged samples.
    """
    result = restore_group(
        D, observed, flagged, c=c, tol=tol, max_iter=max_iter, sample_ids=sample_ids
    )
    norms = np.linalg.norm(unstack(result.E, dim), axis=2).T
    obs = point_mask(observed, dim).T
    use = np.ones(D.shape[1], bool) if flagged is None else ~np.asarray(flagged, bool)
    confidence = np.ones_like(norms)
    confidence[:, use] = group_confidence(norms[:, use], obs[:, use], low=z[0], high=z[1])
    if not use.all():  # flagged samples measured against the unflagged group's errors
        both = np.concatenate([norms[:, use], norms[:, ~use]], axis=1)
        both_obs = np.concatenate([obs[:, use], obs[:, ~use]], axis=1)
        confidence[:, ~use] = group_confidence(both, both_obs, low=z[0], high=z[1])[:, use.sum() :]
    return result, confidence


@dataclass(frozen=True)
class ChoiceOfC:
    """Result of :func:`choose_c`.

    Attributes
    ----------
    c : float
        The value with the smallest held-out error.
    grid : (k,) float array
    error : (k,) float array
        Median held-out error per value (mean point distance in the held-out regions, in the
        units of D).
    smooth_error : float
        The same error of a smooth (harmonic) fill from the region's rim: what the group
        improves on, or not.
    """

    c: float
    grid: np.ndarray
    error: np.ndarray
    smooth_error: float


def graph_region(graph, positions: np.ndarray, size: int, rng) -> np.ndarray:
    """A connected region of ``size`` nodes grown from a random node (Dijkstra on lengths)."""
    from scipy.sparse.csgraph import dijkstra

    coo = graph.tocoo()
    lengths = np.linalg.norm(positions[coo.row] - positions[coo.col], axis=1) + 1e-12
    weighted = type(graph)((lengths, (coo.row, coo.col)), shape=graph.shape)
    d = dijkstra(weighted, directed=False, indices=int(rng.integers(graph.shape[0])))
    region = np.zeros(graph.shape[0], bool)
    region[np.argsort(d, kind="stable")[:size]] = True
    return region


def choose_c(
    D: np.ndarray,
    observed: np.ndarray,
    flagged: np.ndarray | None,
    *,
    dim: int,
    graph,
    grid=C_GRID,
    fraction: float = 0.15,
    folds: int = 3,
    per_fold: int = 3,
    seed: int = 0,
    tol: float = 1e-6,
    max_iter: int = 1000,
) -> ChoiceOfC:
    """Choose c of Eq. (15) by restoring regions held out of the group's complete samples.

    Parameters
    ----------
    D, observed, flagged
        As :func:`restore_group` (corruptions already removed from Omega).
    dim : int
    graph : (n_points, n_points) sparse matrix
        Template neighbour graph (held-out regions are connected on it).
    grid : sequence of float
        Candidate values.
    fraction : float
        Share of a sample's points in each held-out region.
    folds, per_fold : int
        Rounds, and samples held out per round.
    seed : int
    tol, max_iter
        Of the solver.

    Returns
    -------
    ChoiceOfC

    Notes
    -----
    The paper fixes c (Sec. 3.4.2, Fig. 9) and notes that it trades the group's similarity
    against each sample's individuality; the best value depends on the group (its size, how
    low-rank its shapes are, how good the correspondences are). Here each round hides a
    connected region of ``per_fold`` of the samples with the most observed points, restores
    the group with every candidate c, merges seamlessly (:func:`intrashape.merge.blend`) and
    measures the error in the hidden regions; the c of the smallest median error wins.
    """
    rng = np.random.default_rng(seed)
    n = D.shape[1]
    obs = point_mask(observed, dim)  # (n, n_points)
    usable = np.flatnonzero(~np.asarray(flagged, bool)) if flagged is not None else np.arange(n)
    order = usable[np.argsort(-obs[usable].sum(axis=1), kind="stable")]
    candidates = order[: max(per_fold, len(order) // 2)]
    positions = unstack(D, dim)
    size = max(1, int(round(fraction * obs.shape[1])))
    trials = []
    for _ in range(folds):
        pick = rng.choice(candidates, size=min(per_fold, len(candidates)), replace=False)
        trials.append({int(j): graph_region(graph, positions[j], size, rng) & obs[j] for j in pick})
    errors, smooth = [], []
    for c in grid:
        errs = []
        for regions in trials:
            mask = observed.copy()
            for j, region in regions.items():
                mask[:, j] &= ~np.repeat(region, dim)
            A = restore_group(D, mask, flagged, c=float(c), tol=tol, max_iter=max_iter).A
            for j, region in regions.items():
                kept = obs[j] & ~region
                out = blend(positions[j], unstack(A[:, j], dim), (~kept).astype(float), graph)
                errs.append(
                    float(np.linalg.norm(out[region] - positions[j][region], axis=1).mean())
                )
                if c == grid[0]:
                    patch = harmonic_extension(positions[j], kept, graph)
                    smooth.append(
                        float(np.linalg.norm(patch[region] - positions[j][region], axis=1).mean())
                    )
        errors.append(float(np.median(errs)))
    errors = np.asarray(errors)
    return ChoiceOfC(
        float(grid[int(np.argmin(errors))]),
        np.asarray(grid, float),
        errors,
        float(np.median(smooth)),
    )


@dataclass(frozen=True)
class SampleRestoration:
    """One sample's restoration in its own input coordinates (for export).

    Attributes
    ----------
    points : (n_points, dim) float array
        The exported shape: the merge of measured and restored points by confidence, or the
        restoration alone.
    restored : (n_points, dim) float array
        The column of A.
    measured : (n_points, dim) float array
        The column of D (null points substituted).
    observed : (n_points,) bool array
    confidence : (n_points,) float array in [0, 1]
        Weight of the restored point in the merge (Sec. 4.1.2).
    """

    points: np.ndarray
    restored: np.ndarray
    measured: np.ndarray
    observed: np.ndarray
    confidence: np.ndarray


def sample_restoration(
    a: np.ndarray,
    d: np.ndarray,
    observed: np.ndarray,
    exported: np.ndarray,
    confidence: np.ndarray,
    dim: int,
    to_input: Similarity,
) -> SampleRestoration:
    """Carry a sample's columns (template frame) into its input coordinates.

    Parameters
    ----------
    a, d : (m,) float arrays
        The sample's restored (A) and observed (D, null points substituted) columns.
    observed : (m,) bool array
        The sample's column of Omega.
    exported : (m,) float array
        The shape to export (the repaired shape, :mod:`intrashape.repair`, or A).
    confidence : (n_points,) float array in [0, 1]
        Per point: how much of the exported position comes from the group.
    dim : int
    to_input : Similarity
        Template frame -> the sample's input coordinates (alignment and normalisation undone).

    Returns
    -------
    SampleRestoration
    """
    return SampleRestoration(
        to_input.apply(unstack(exported, dim)),
        to_input.apply(unstack(a, dim)),
        to_input.apply(unstack(d, dim)),
        point_mask(observed, dim),
        np.clip(np.asarray(confidence, dtype=float), 0.0, 1.0),
    )
