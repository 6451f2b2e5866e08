"""Stage compare (Sec. 5): distances, similarity tensor, identifiable regions of the group."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np
import pandas as pd
from sklearn.metrics import adjusted_rand_score

from intrashape.artifacts import ClusterRecord, ComparisonRecord, RestoredRecord, TemplateRecord
from intrashape.compare.distances import common_frame, dendrogram_order, rms_distance_matrix
from intrashape.compare.regions import binarise, detect_regions, filter_displacements
from intrashape.compare.separation import label_separation
from intrashape.compare.spatial import contiguity, template_graph
from intrashape.compare.tensor import cp_embedding, pca_embedding, tucker_embedding

__all__ = ["Comparison", "compare"]

LOG = logging.getLogger("intrashape")


@dataclass(frozen=True)
class Comparison:
    """What :func:`compare` returns: the record and its tables.

    Attributes
    ----------
    record : ComparisonRecord
    distance : pandas.DataFrame
        The distance matrix in dendrogram order (index and columns: sample ids), template RMS
        radii.
    embedding : pandas.DataFrame
        ``sample, label, cluster, damaged, pca_1.., tucker_1.., cp_1..``.
    separation : pandas.DataFrame
        One row per embedding (and the clusters themselves): ARI of k-means / Ward /
        average-linkage clusters and 1-NN accuracy against the sheet's labels; no rows when
        the sheet has fewer than 2 distinct labels.
    regions, region_samples : pandas.DataFrame
        ``region, point`` and ``region, sample``.
    """

    record: ComparisonRecord
    distance: pd.DataFrame
    embedding: pd.DataFrame
    separation: pd.DataFrame
    regions: pd.DataFrame
    region_samples: pd.DataFrame


def _embeddings(P, q, cp_rank, seed, log):
    """PCA, Tucker (HOSVD of the factored similarity tensor) and CP embeddings (N, q)."""
    start = time.perf_counter()
    pca = pca_embedding(P, q)
    # Tucker ranks (q+1, q+1, q); its first mode-1 factor is the constant vector (no sample
    # information), dropped here.
    tucker = tucker_embedding(P, q)[:, 1:]
    cp, err = cp_embedding(P, cp_rank, compress=q, random_state=seed)
    n, length = P.shape[0], P.shape[1] * P.shape[2]
    log.info(
        "similarity tensor %d x %d x %d (%.1f MB if dense; factored: %.1f MB), "
        "Tucker (%d, %d, %d) and CP rank %d (relative error %.3g) in %.2f s",
        n,
        n,
        length,
        n * n * length * 8 / 1e6,
        n * length * 8 / 1e6,
        q + 1,
        q + 1,
        q,
        cp_rank,
        err,
        time.perf_counter() - start,
    )
    return pca, tucker, cp


def _separation(embeddings: dict, labels: np.ndarray, clusters: np.ndarray, seed, log):
    known = labels != ""
    columns = ["embedding", "kmeans_ari", "ward_ari", "average_ari", "nn_accuracy", "majority"]
    columns += ["n_labels"]
    if len(np.unique(labels[known])) < 2 or known.sum() <= len(np.unique(labels[known])):
        log.info("fewer than 2 known labels: no label separation")
        return pd.DataFrame(columns=columns)
    rows = []
    for name, X in embeddings.items():
        sep = label_separation(X[known], labels[known], random_state=seed)
        rows.append({"embedding": name, **sep.as_dict()})
        log.info("label separation of %s: %s", name, sep)
    ari = float(adjusted_rand_score(labels[known], clusters[known]))
    rows.append({"embedding": "clusters (Sec. 4.1)", "kmeans_ari": ari})
    return pd.DataFrame(rows, columns=columns)


def compare(
    restored: list[RestoredRecord],
    template: TemplateRecord,
    clusters: ClusterRecord,
    *,
    sample_ids: list[str],
    labels: dict[str, str],
    damaged: list[str],
    linkage: str = "average",
    components: int = 5,
    cp_rank: int | None = None,
    reference: str = "median",
    part: str = "none",
    c: float = 1.0,
    threshold: str = "robust_z",
    z: float = 3.0,
    spatial: str | None = "components",
    min_density: float = 0.5,
    min_lift: float = 2.0,
    min_samples: int = 2,
    min_points: int = 3,
    seed: int = 0,
    log=LOG,
) -> Comparison:
    """Quantitative comparison of the restored group (Sec. 5, Alg. 3).

    Parameters
    ----------
    restored : list of RestoredRecord
        The export rule's records, in ``sample_ids`` order; point k of each is template
        point k.
    template : TemplateRecord
        Its high-resolution points are the common frame (template RMS radii, Eq. 8) and its
        outline order / triangles give the neighbour graph of the spatial constraint.
    clusters : ClusterRecord
        Clusters of Sec. 4.1, for the figures and the separation table.
    sample_ids : list of str
    labels : dict of str to str
        The sheet's ``label`` column ("" or missing: unknown).
    damaged : list of str
        Samples replaced by synthetic damaged copies (marked in the figures).
    linkage : str
        Linkage of the dendrogram that orders the distance matrix (Fig. 18).
    components : int
        q, dimension of the embeddings (at most N - 1).
    cp_rank : int or None
        CP components; None uses 2 q, with which the CP reproduces the q-truncated tensor
        exactly (its CP rank is at most 2 q, see :mod:`intrashape.compare.tensor`).
    reference, part, c, threshold, z, spatial, min_density, min_lift, min_samples, min_points
        ``compare.regions.*`` (:func:`intrashape.compare.regions.detect_regions`); ``part``
        is ``"none"``, ``"A"`` (the paper's filter) or ``"E"``; ``spatial`` None or
        ``"components"``, ``"potts"``, ``"potts+components"``.
    seed : int
        The config's ``seed`` (CP initialisation, k-means, the co-clustering's fallback).
    log : logging.Logger

    Returns
    -------
    Comparison

    Raises
    ------
    ValueError
        If the records disagree in number of points, or a parameter is invalid.
    """
    ids = list(sample_ids)
    if len(restored) != len(ids):
        raise ValueError(f"{len(restored)} restored records for {len(ids)} samples")
    ref = template.high_points
    shapes = [r.points for r in restored]
    bad = [s for s, p in zip(ids, shapes, strict=True) if p.shape != ref.shape]
    if bad:
        raise ValueError(f"restored shapes of {bad} do not have the template's {ref.shape} points")
    frame = common_frame(np.stack(shapes), reference=ref)
    P = frame.P
    n, m = P.shape[:2]
    q = max(1, min(int(components), n - 1))
    if q != components:
        log.info("compare.components %d > N - 1: using %d", components, q)

    # 1. Distance matrix (Fig. 18), template RMS radii.
    D = rms_distance_matrix(P)
    tree = dendrogram_order(D, method=linkage)
    order_ids = [ids[i] for i in tree.order]
    distance = pd.DataFrame(tree.reordered, index=order_ids, columns=order_ids)
    distance.index.name = "sample"
    off = D[np.triu_indices(n, 1)]
    log.info(
        "RMS distances (template RMS radii): median %.4f, max %.4f", *np.quantile(off, [0.5, 1])
    )

    # 2. Similarity tensor of the pairwise deformation fields, factored; embeddings.
    pca, tucker, cp = _embeddings(P, q, cp_rank or 2 * q, seed, log)
    cl = clusters.labels[[clusters.sample_ids.tolist().index(s) for s in ids]]
    lab = np.array([labels.get(s, "") or "" for s in ids], dtype=str)
    is_damaged = np.isin(ids, list(damaged))
    embedding = pd.DataFrame({"sample": ids, "label": lab, "cluster": cl, "damaged": is_damaged})
    for name, X in (("pca", pca), ("tucker", tucker), ("cp", cp)):
        for k in range(X.shape[1]):
            embedding[f"{name}_{k + 1}"] = X[:, k]
    separation = _separation(
        {
            f"PCA q={q}": pca,
            f"Tucker ({q + 1},{q + 1},{q})": tucker,
            f"CP R={cp.shape[1] // 2}": cp,
        },
        lab,
        cl,
        seed,
        log,
    )

    # 3. Identifiable regions (Alg. 3), with the spatial constraint beyond the paper.
    graph = template_graph(ref, template.high_faces)
    start = time.perf_counter()
    found = detect_regions(
        P,
        reference=reference,
        part=part,
        threshold=threshold,
        z=z,
        c=c,
        graph=graph if spatial else None,
        spatial=spatial,
        min_density=min_density,
        min_lift=min_lift,
        min_samples=min_samples,
        min_points=min_points,
        random_state=seed,
    )
    model = found.model
    log.info(
        "Alg. 3 (reference %s, filter %s, threshold %s, spatial %s): %.1f%% of B set, "
        "%s row x %s column groups, %d regions in %.2f s",
        reference,
        part,
        threshold,
        spatial,
        100 * found.background,
        model.n_row_clusters_ if model else 0,
        model.n_column_clusters_ if model else 0,
        len(found.regions),
        time.perf_counter() - start,
    )
    for t, r in enumerate(found.regions):
        lab_r = np.zeros(m, dtype=int)
        lab_r[r.points] = 1
        log.info(
            "region %d: %d points (contiguity %.2f), density %.2f (x%.1f), samples %s",
            t,
            r.points.size,
            contiguity(lab_r, graph)["per_group"][-1],  # label 1 (the region) sorts last
            r.density,
            r.lift,
            [ids[i] for i in r.samples],
        )
    # Fig. 23: the other variant, with the paper's RPCA filter or without any.
    alt_part = "A" if part == "none" else "none"
    alt = filter_displacements(found.D, part=alt_part, c=c)
    alt_binary = binarise(alt.X, method=threshold, z=z, random_state=seed).B
    pts, smp = found.tables(sample_ids=ids)
    regions = pd.DataFrame(pts, columns=["region", "point"])
    region_samples = pd.DataFrame(smp, columns=["region", "sample"])
    record = ComparisonRecord(
        sample_ids=np.array(ids, dtype=str),
        points=P,
        reference=ref,
        faces=template.high_faces,
        clusters=cl,
        labels=lab,
        damaged=is_damaged,
        distance=D,
        order=tree.order,
        linkage=tree.linkage,
        pca=pca,
        tucker=tucker,
        cp=cp,
        displacement=found.D,
        filter_part=part,
        filtered=found.filtered.X,
        binary=found.binary.B,
        alt_part=alt_part,
        alt_filtered=alt.X,
        alt_binary=alt_binary,
        row_labels=model.row_labels_ if model else np.zeros(n, dtype=int),
        column_labels=model.column_labels_ if model else np.zeros(m, dtype=int),
        cost_history=model.cost_history_ if model else np.zeros(1),
        region_of_point=regions["region"].to_numpy(np.int64),
        region_point=regions["point"].to_numpy(np.int64),
        region_of_sample=region_samples["region"].to_numpy(np.int64),
        region_sample=region_samples["sample"].to_numpy(str),
    )
    return Comparison(record, distance, embedding, separation, regions, region_samples)
