"""How well a per-sample embedding separates known labels (the sheet's ``label`` column).

Used to compare the tensor embeddings of :mod:`intrashape.compare.tensor` with PCA (Lu et al.
claim a "low-dimensional shape representation via tensor decomposition", Secs. 1.4, 6): the
adjusted Rand index (ARI) of unsupervised clusters of the embedding against the labels, and
the leave-one-out nearest-neighbour label accuracy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage
from scipy.spatial.distance import pdist, squareform
from sklearn.cluster import KMeans
from sklearn.metrics import adjusted_rand_score

from intrashape.validate import check_int

__all__ = ["Separation", "label_separation"]


@dataclass(frozen=True)
class Separation:
    """Label separation of one embedding.

    Attributes
    ----------
    kmeans_ari : float
        ARI of k-means (k = number of labels, 20 seeded starts) against the labels.
    ward_ari, average_ari : float
        ARI of Ward / average-linkage clusters cut into k.
    nn_accuracy : float
        Leave-one-out 1-nearest-neighbour label accuracy.
    majority : float
        Share of the most frequent label: the accuracy of always guessing it.
    n_labels : int
    """

    kmeans_ari: float
    ward_ari: float
    average_ari: float
    nn_accuracy: float
    majority: float
    n_labels: int

    def as_dict(self) -> dict:
        """The fields as a dict (a row of ``separation.tsv``)."""
        return asdict(self)


def label_separation(embedding, labels, *, random_state: int = 0) -> Separation:
    """Separation of known labels by an embedding (unsupervised clusters and 1-NN).

    Parameters
    ----------
    embedding : (n_samples, n_components) float array
    labels : (n_samples,) array of str or int
        Known sub-categories; at least 2 distinct ones.
    random_state : int
        Seed of the k-means starts.

    Returns
    -------
    Separation

    Raises
    ------
    ValueError
        If the embedding is not 2-D and finite, the lengths differ, or there are fewer than
        2 distinct labels or fewer samples than labels + 1.

    Notes
    -----
    ARI is 1 for clusters equal to the labels and about 0 for chance (Hubert and Arabie
    1985). The 1-NN accuracy is to be read against ``majority``.

    References
    ----------
    .. [1] L. Hubert, P. Arabie, "Comparing partitions", J. Classification 2, 1985.
    """
    X = np.asarray(embedding, dtype=float)
    y = np.asarray(labels)
    if X.ndim != 2 or not np.all(np.isfinite(X)):
        raise ValueError(
            f"embedding must be a finite (n_samples, n_components) array, got {X.shape}"
        )
    if y.shape != (X.shape[0],):
        raise ValueError(f"labels has shape {y.shape}, expected ({X.shape[0]},)")
    names, counts = np.unique(y, return_counts=True)
    k = check_int(len(names), "number of distinct labels", minimum=2)
    if X.shape[0] <= k:
        raise ValueError(f"{X.shape[0]} samples cannot be split into {k} labels and compared")
    km = KMeans(k, n_init=20, random_state=random_state).fit_predict(X)
    aris = {}
    for method in ("ward", "average"):
        cut = fcluster(linkage(X, method=method), k, criterion="maxclust")
        aris[method] = float(adjusted_rand_score(y, cut))
    D = squareform(pdist(X))
    np.fill_diagonal(D, np.inf)
    return Separation(
        kmeans_ari=float(adjusted_rand_score(y, km)),
        ward_ari=aris["ward"],
        average_ari=aris["average"],
        nn_accuracy=float(np.mean(y[np.argmin(D, axis=1)] == y)),
        majority=float(counts.max() / counts.sum()),
        n_labels=k,
    )
