"""Stage cluster (Sec. 4.1): hierarchy of the rough restorations, refinement groups."""

from __future__ import annotations

import logging

import numpy as np

from intrashape.artifacts import ClusterRecord, RoughRecord
from intrashape.cluster import cluster_restorations

__all__ = ["cluster"]

LOG = logging.getLogger("intrashape")


def cluster(
    rough: RoughRecord,
    *,
    linkage: str,
    n_clusters: int | None,
    height: float | None,
    min_cluster_size: int,
    known: dict[str, str],
    log=LOG,
) -> ClusterRecord:
    """Hierarchical clustering of the rough restorations and the refinement groups (Sec. 4.1).

    Distances are taken over the points both samples trust (measured and fitting the group,
    :func:`intrashape.cluster.masked_distances`), so that clusters follow the shapes rather
    than where the damage sits.

    Parameters
    ----------
    rough : RoughRecord
    linkage, n_clusters, height, min_cluster_size
        ``cluster.*`` of the config (:func:`intrashape.cluster.cluster_restorations`).
    known : dict of str to str
        The sheet's ``label`` column (known sub-categories), only carried into the table.
    log : logging.Logger

    Returns
    -------
    ClusterRecord
    """
    ids = rough.sample_ids
    dim = rough.A.shape[0] // rough.confidence.shape[0]
    result = cluster_restorations(
        rough.A.T,
        rough.flagged,
        weights=np.repeat(rough.trusted(), dim, axis=0).T,
        method=linkage,
        n_clusters=n_clusters,
        height=height,
        min_size=min_cluster_size,
    )
    groups = sorted(result.groups.items())
    for k, idx in groups:
        log.info(
            "cluster %d: members %s; refined with %s",
            k,
            ids[result.labels == k].tolist(),
            ids[idx].tolist(),
        )
    return ClusterRecord(
        sample_ids=ids,
        labels=result.labels,
        flagged=rough.flagged,
        known=np.array([known.get(s, "") for s in ids], dtype=str),
        linkage=result.clustering.linkage,
        leaves=ids[result.members],
        leaf_clusters=result.clustering.labels,
        cut_height=result.clustering.cut_height,
        group_clusters=np.array([k for k, idx in groups for _ in idx], dtype=np.int64),
        group_samples=np.array([ids[i] for _, idx in groups for i in idx], dtype=str),
    )
