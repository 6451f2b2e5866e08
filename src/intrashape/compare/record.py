"""The record the ``compare`` rule writes for its figure rules (``ComparisonRecord``).

It follows :mod:`intrashape.artifacts` (a frozen record of declared arrays, saved as a
pickle-free ``.npz`` with its schema version) and lives here only while ``artifacts.py`` is
being changed on another branch; it moves there when both are merged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from intrashape.artifacts import Artifact, spec

__all__ = ["ComparisonRecord"]


@dataclass(frozen=True, kw_only=True)
class ComparisonRecord(Artifact):
    """Everything the comparison (Sec. 5) found, in template order, for its figures.

    Per sample (``sample_ids``, sheet order): the aligned shapes ``points`` (N, M, dim) in
    template RMS radii, ``clusters``, ``labels`` (the sheet's ``label`` column, "" if
    none), ``damaged``. ``distance`` (N, N) and its dendrogram ``order`` and ``linkage``
    (Fig. 18). Embeddings (N, q) of PCA, Tucker and CP. Alg. 3: the displacement matrix
    ``displacement`` (N, M), the matrix that was binarised ``filtered`` and its binarisation
    ``binary``, the other filter variant ``alt_filtered``/``alt_binary`` (Fig. 23), the
    co-clustering labels, and the regions as the rows of ``regions.tsv`` and
    ``region_samples.tsv``.
    """

    sample_ids: np.ndarray = spec("U", 1)
    points: np.ndarray = spec("f", 3)
    reference: np.ndarray = spec("f", 2)
    faces: np.ndarray | None = spec("i", 2, optional=True)
    clusters: np.ndarray = spec("i", 1)
    labels: np.ndarray = spec("U", 1)
    damaged: np.ndarray = spec("b", 1)
    distance: np.ndarray = spec("f", 2)
    order: np.ndarray = spec("i", 1)
    linkage: np.ndarray = spec("f", 2)
    pca: np.ndarray = spec("f", 2)
    tucker: np.ndarray = spec("f", 2)
    cp: np.ndarray = spec("f", 2)
    displacement: np.ndarray = spec("f", 2)
    filter_part: str = spec("U")
    filtered: np.ndarray = spec("f", 2)
    binary: np.ndarray = spec("b", 2)
    alt_part: str = spec("U")
    alt_filtered: np.ndarray = spec("f", 2)
    alt_binary: np.ndarray = spec("b", 2)
    row_labels: np.ndarray = spec("i", 1)
    column_labels: np.ndarray = spec("i", 1)
    cost_history: np.ndarray = spec("f", 1)
    region_of_point: np.ndarray = spec("i", 1)
    region_point: np.ndarray = spec("i", 1)
    region_of_sample: np.ndarray = spec("i", 1)
    region_sample: np.ndarray = spec("U", 1)

    @property
    def n_regions(self) -> int:
        """Number of identifiable regions."""
        return int(self.region_of_point.max()) + 1 if self.region_of_point.size else 0

    def region_points(self, region: int) -> np.ndarray:
        """Template point indices k of ``region``."""
        return self.region_point[self.region_of_point == region]

    def region_samples(self, region: int) -> list[str]:
        """Samples in which ``region`` is distinctive."""
        return self.region_sample[self.region_of_sample == region].tolist()
