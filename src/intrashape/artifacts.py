"""Typed records of the files that pass between the workflow's rules.

Every intermediate file is one frozen record with declared keys and dtypes, written and read
as a pickle-free ``.npz`` (:func:`intrashape.io.save_npz`, :func:`intrashape.io.load_npz`).
An absent value is ``None`` in the record and a missing key in the file, never an empty
array. Each file also stores ``artifact`` (the record's name) and ``schema_version``
(:data:`SCHEMA_VERSION`), so that a file from an older layout is refused with a clear message
instead of being misread.

====================  ===================  ===================================================
record                written by rule      holds
====================  ===================  ===================================================
``DamageRecord``      ``damage``           the damaged region and the kept points (truth)
``NormalizedShape``   ``normalize``        a sample in the normalised frame (Eq. 8)
``TemplateRecord``    ``template``         the template's sampling at two resolutions
``AlignmentRecord``   ``align``            the rigid alignment to the template
``MatchRecord``       ``match``            partners and null points at both resolutions
``MatrixRecord``      ``assemble``         D, Omega and the ordered sample ids
``RoughRecord``       ``restore_rough``    rough restoration of all samples, confidence
``ClusterRecord``     ``cluster``          clusters, dendrogram and refinement groups
``RefinementRecord``  ``refine``           one cluster's restoration at high resolution
``RestoredRecord``    ``export``           a restored sample in its input coordinates
``GroupsRecord``      ``groups``           restoration within groups, representatives,
                                           clusters of groups and outliers (Sec. 4.2.2)
====================  ===================  ===================================================

The files' paths are the rules' business (``rules/``; listed in ``docs/ARCHITECTURE.md``).

A new stage adds its record here (a frozen ``kw_only`` dataclass deriving from
:class:`Artifact`, each field declared with :func:`spec`) and bumps :data:`SCHEMA_VERSION`
when an existing record changes.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
import pandas as pd

from intrashape.geometry.transforms import Similarity
from intrashape.io.npz import load_npz, save_npz
from intrashape.io.shape import ShapeError
from intrashape.matrix import DataMatrix

__all__ = [
    "SCHEMA_VERSION",
    "AlignmentRecord",
    "Artifact",
    "ArtifactError",
    "ClusterRecord",
    "ComparisonRecord",
    "DamageRecord",
    "GroupsRecord",
    "MatchRecord",
    "MatrixRecord",
    "NormalizedShape",
    "RefinementRecord",
    "RestoredRecord",
    "RoughRecord",
    "TemplateRecord",
    "spec",
]

#: Layout version of every record; bump it when a record's keys or dtypes change.
SCHEMA_VERSION = 5

_DTYPES = {"f": np.float64, "i": np.int64, "b": np.bool_, "U": np.str_}
_KINDS = {"f": "fiub", "i": "iub", "b": "b", "U": "U"}


class ArtifactError(ShapeError):
    """An intermediate file is stale, of another record, or does not match its declaration."""


def spec(kind: str, ndim: int = 0, *, optional: bool = False) -> Any:
    """Declare a record field: dtype ``kind`` ("f", "i", "b" or "U") and number of axes.

    Optional fields default to None.
    """
    meta = {"kind": kind, "ndim": ndim, "optional": optional}
    return field(default=None, metadata=meta) if optional else field(metadata=meta)


def _fail(path, problem: str) -> ArtifactError:
    return ArtifactError(f"{os.fspath(path)}: {problem}")


def _to_array(path, name: str, value, kind: str, ndim: int) -> np.ndarray:
    arr = np.asarray(value)
    if arr.dtype.kind not in _KINDS[kind] or arr.ndim != ndim:
        raise _fail(
            path,
            f"{name} must be a {ndim}-axis array of kind {kind!r}, got {arr.dtype} {arr.shape}",
        )
    return arr.astype(_DTYPES[kind], copy=False)


@dataclass(frozen=True, kw_only=True)
class Artifact:
    """Base of the records: declared fields, :meth:`save` and :meth:`load`."""

    def save(self, path: str | os.PathLike) -> None:
        """Write the record to ``path`` (atomically, pickle-free), with its schema version.

        Raises
        ------
        ArtifactError
            If a field is None but not optional, or has another dtype kind or number of axes
            than declared.
        """
        arrays = {"artifact": np.str_(type(self).__name__), "schema_version": SCHEMA_VERSION}
        for f in fields(self):
            value, meta = getattr(self, f.name), f.metadata
            if value is None:
                if not meta["optional"]:
                    raise _fail(path, f"{f.name} is required, got None")
                continue
            arrays[f.name] = _to_array(path, f.name, value, meta["kind"], meta["ndim"])
        save_npz(path, **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike):
        """Read a record written by :meth:`save`.

        Raises
        ------
        ArtifactError
            If the file was written with another schema version (``"... was written by an
            older intrashape (schema 1, expected 2); delete results/ or rerun with
            --forceall"``), holds another record, lacks a required key or has a key of another
            dtype or number of axes than declared.
        ShapeError
            If the file is missing or not a readable ``.npz``.
        """
        data = load_npz(path)
        version = int(data["schema_version"]) if "schema_version" in data else 1
        if version != SCHEMA_VERSION:
            age = "an older" if version < SCHEMA_VERSION else "a newer"
            raise _fail(
                path,
                f"was written by {age} intrashape (schema {version}, expected "
                f"{SCHEMA_VERSION}); delete results/ or rerun with --forceall",
            )
        stored = str(data["artifact"]) if "artifact" in data else "?"
        if stored != cls.__name__:
            raise _fail(path, f"holds a {stored}, not a {cls.__name__}")
        values = {}
        for f in fields(cls):
            meta = f.metadata
            if f.name not in data:
                if not meta["optional"]:
                    raise _fail(path, f"missing required array {f.name!r} of {cls.__name__}")
                values[f.name] = None
                continue
            arr = _to_array(path, f.name, data[f.name], meta["kind"], meta["ndim"])
            values[f.name] = arr.item() if meta["ndim"] == 0 else arr
        return cls(**values)


@dataclass(frozen=True, kw_only=True)
class DamageRecord(Artifact):
    """Truth of a synthetic damage: which original points were damaged, which were kept."""

    region: np.ndarray = spec("b", 1)
    kept: np.ndarray = spec("i", 1)


@dataclass(frozen=True, kw_only=True)
class NormalizedShape(Artifact):
    """A sample centred and scaled to unit RMS radius (Eq. 8), reduced if it was large.

    ``points``/``faces`` are what alignment and matching use; ``to_normalized`` maps the
    sample's input coordinates into this frame.
    """

    points: np.ndarray = spec("f", 2)
    faces: np.ndarray | None = spec("i", 2, optional=True)
    to_normalized: np.ndarray = spec("f", 2)
    rms_radius: float = spec("f")
    kind: str = spec("U")
    source: str = spec("U")
    image_shape: np.ndarray | None = spec("i", 1, optional=True)

    @property
    def transform(self) -> Similarity:
        """Input coordinates -> normalised frame."""
        return Similarity.from_matrix(self.to_normalized)


@dataclass(frozen=True, kw_only=True)
class TemplateRecord(Artifact):
    """The normalised template and its sampling points at the two resolutions (Sec. 3.2.1)."""

    sample: str = spec("U")
    points: np.ndarray = spec("f", 2)
    faces: np.ndarray | None = spec("i", 2, optional=True)
    low_points: np.ndarray = spec("f", 2)
    high_points: np.ndarray = spec("f", 2)
    high_faces: np.ndarray | None = spec("i", 2, optional=True)

    def points_at(self, res: str) -> np.ndarray:
        """Sampling points at ``res`` ("low" or "high")."""
        return {"low": self.low_points, "high": self.high_points}[res]

    def graph(self, res: str):
        """Neighbour graph of the sampling points at ``res`` (:func:`neighbour_graph`).

        Mesh edges (high resolution of a mesh template), the contour ring (2D) or nearest
        neighbours (point clouds).
        """
        from intrashape.geometry.meshes import neighbour_graph

        points = self.points_at(res)
        faces = self.high_faces if res == "high" else None
        return neighbour_graph(points, faces, ordered=points.shape[1] == 2)


@dataclass(frozen=True, kw_only=True)
class AlignmentRecord(Artifact):
    """A sample rigidly aligned to the template (Sec. 3.2.1)."""

    to_template: np.ndarray = spec("f", 2)
    points: np.ndarray = spec("f", 2)
    rms: float = spec("f")
    overlap: float = spec("f")
    converged: bool = spec("b")
    message: str = spec("U")

    @property
    def transform(self) -> Similarity:
        """Normalised sample frame -> template frame."""
        return Similarity.from_matrix(self.to_template)


@dataclass(frozen=True, kw_only=True)
class MatchRecord(Artifact):
    """The template's partners on a sample at both resolutions (Alg. 1), null points substituted.

    The partners are in the template frame reached by ``to_template`` from the normalised
    sample: the rigid alignment, followed by the correspondence model's own re-alignment
    where it has one (the outline model's similarity, a reflection included).
    """

    deform_converged: bool = spec("b")
    deform_message: str = spec("U")
    to_template: np.ndarray = spec("f", 2)
    low_points: np.ndarray = spec("f", 2)
    low_observed: np.ndarray = spec("b", 1)
    low_distance: np.ndarray = spec("f", 1)
    high_points: np.ndarray = spec("f", 2)
    high_observed: np.ndarray = spec("b", 1)
    high_distance: np.ndarray = spec("f", 1)

    @property
    def transform(self) -> Similarity:
        """Normalised sample frame -> the template frame of the partners."""
        return Similarity.from_matrix(self.to_template)

    def points(self, res: str) -> np.ndarray:
        """Corresponded points at ``res`` ("low" or "high")."""
        return getattr(self, f"{res}_points")

    def observed(self, res: str) -> np.ndarray:
        """Observed flags at ``res``."""
        return getattr(self, f"{res}_observed")


@dataclass(frozen=True, kw_only=True)
class MatrixRecord(Artifact):
    """D and Omega of one resolution with the ordered sample ids (Eqs. 12-14) and flags."""

    D: np.ndarray = spec("f", 2)
    observed: np.ndarray = spec("b", 2)
    sample_ids: np.ndarray = spec("U", 1)
    dim: int = spec("i")
    missing_fraction: np.ndarray = spec("f", 1)
    flagged: np.ndarray = spec("b", 1)

    @property
    def matrix(self) -> DataMatrix:
        """The :class:`~intrashape.matrix.DataMatrix` view (D, Omega, ids, dim)."""
        return DataMatrix(self.D, self.observed, self.sample_ids, self.dim)

    def columns(self, sample_ids) -> list[int]:
        """Column indices of ``sample_ids``, in that order (KeyError naming a missing one)."""
        matrix = self.matrix
        return [matrix.column(s) for s in sample_ids]


@dataclass(frozen=True, kw_only=True)
class RoughRecord(Artifact):
    """The rough restoration of all samples at one resolution (Eq. 15, Sec. 4.1.1).

    ``confidence`` (n_points, n_samples): weight of the restoration per point
    (:func:`intrashape.restore.screen_group`); 1 where nothing was measured, near 1 where the
    measurement does not fit the group (a corruption), 0 where it does.
    """

    A: np.ndarray = spec("f", 2)
    E: np.ndarray = spec("f", 2)
    confidence: np.ndarray = spec("f", 2)
    sample_ids: np.ndarray = spec("U", 1)
    flagged: np.ndarray = spec("b", 1)
    c: float = spec("f")
    iterations: int = spec("i")
    converged: bool = spec("b")
    rank: int = spec("i")

    def trusted(self) -> np.ndarray:
        """(n_points, n_samples) weight of each measured point: ``1 - confidence``."""
        return 1.0 - self.confidence


@dataclass(frozen=True, kw_only=True)
class ClusterRecord(Artifact):
    """Clusters of the rough restorations and each cluster's refinement group (Sec. 4.1).

    ``labels``/``flagged``/``known`` are per sample (``sample_ids``); the dendrogram is over
    the unflagged ``leaves`` with their clusters ``leaf_clusters``; refinement group entry k
    is sample ``group_samples[k]`` of cluster ``group_clusters[k]``.
    """

    sample_ids: np.ndarray = spec("U", 1)
    labels: np.ndarray = spec("i", 1)
    flagged: np.ndarray = spec("b", 1)
    known: np.ndarray = spec("U", 1)
    linkage: np.ndarray = spec("f", 2)
    leaves: np.ndarray = spec("U", 1)
    leaf_clusters: np.ndarray = spec("i", 1)
    cut_height: float = spec("f")
    group_clusters: np.ndarray = spec("i", 1)
    group_samples: np.ndarray = spec("U", 1)

    def members(self, cluster: int) -> list[str]:
        """Samples of ``cluster``, in sheet order."""
        return self.sample_ids[self.labels == cluster].tolist()

    def group(self, cluster: int) -> list[str]:
        """Samples of ``cluster``'s refinement group."""
        return self.group_samples[self.group_clusters == cluster].tolist()

    def clusters_table(self) -> pd.DataFrame:
        """The clusters table: sample, cluster, flagged, label."""
        return pd.DataFrame(
            {
                "sample": self.sample_ids,
                "cluster": self.labels,
                "flagged": self.flagged,
                "label": self.known,
            }
        )

    def groups_table(self) -> pd.DataFrame:
        """The refinement-groups table: cluster, sample."""
        return pd.DataFrame({"cluster": self.group_clusters, "sample": self.group_samples})


@dataclass(frozen=True, kw_only=True)
class RefinementRecord(Artifact):
    """One cluster's restoration at high resolution: its members' columns of A and E.

    ``repaired`` (like A, one column a member): the exported shape in the template frame, each
    damaged region repaired by the fill that validated best (:mod:`intrashape.repair`);
    ``confidence`` and ``method`` (n_points, n_members): 1 where the repair replaced the
    measurement, and which fill (0 kept, 1 group, 2 local, 3 smooth); ``reliable`` and
    ``predicted_error`` per member. Points whose rough-restoration confidence is >= 0.5 were
    left out of Omega (treated as missing). ``c`` is
    the value used, chosen from ``c_grid`` by the held-out errors ``c_error`` when
    ``restore.c`` is ``auto`` (:func:`intrashape.restore.choose_c`); ``smooth_error`` is the
    held-out error of a smooth fill (NaN when c was given).
    """

    A: np.ndarray = spec("f", 2)
    E: np.ndarray = spec("f", 2)
    repaired: np.ndarray = spec("f", 2)
    confidence: np.ndarray = spec("f", 2)
    method: np.ndarray = spec("i", 2)
    reliable: np.ndarray = spec("b", 1)
    predicted_error: np.ndarray = spec("f", 1)
    sample_ids: np.ndarray = spec("U", 1)
    group: np.ndarray = spec("U", 1)
    c: float = spec("f")
    c_grid: np.ndarray = spec("f", 1)
    c_error: np.ndarray = spec("f", 1)
    smooth_error: float = spec("f")
    iterations: int = spec("i")
    converged: bool = spec("b")
    rank: int = spec("i")


@dataclass(frozen=True, kw_only=True)
class RestoredRecord(Artifact):
    """A restored sample in its own input coordinates (Sec. 4.1.2).

    ``points``: exported shape (measured points kept, damaged regions repaired); ``restored``:
    the column of A; ``measured``: the column of D; ``observed``: per point; ``confidence``:
    how much of each exported point comes from the group; ``method``: per point, 0 measured,
    1 + index into :data:`intrashape.repair.FILLS` for repaired points; ``reliable``: False
    for a reason of :data:`intrashape.repair.UNRELIABLE` (a missing part filled smoothly
    from a doubtful rim or bridged, predicted no better than a smooth fill or filled
    smoothly because the group's fills did not predict the sample's own rim, or a fill used
    validated with an error above ``restore.max_predicted_error``);
    ``predicted_error``: the largest held-out error of the fills used (RMS radii);
    ``outline`` (2D only): the exported outline, ``points`` with the measured outline's own
    vertices between consecutive kept measurements
    (:func:`intrashape.geometry.curves.insert_measured_arcs`), which the shape files hold.
    """

    points: np.ndarray = spec("f", 2)
    restored: np.ndarray = spec("f", 2)
    measured: np.ndarray = spec("f", 2)
    observed: np.ndarray = spec("b", 1)
    confidence: np.ndarray = spec("f", 1)
    method: np.ndarray = spec("i", 1)
    reliable: bool = spec("b")
    predicted_error: float = spec("f")
    outline: np.ndarray | None = spec("f", 2, optional=True)

    def arrays(self) -> dict[str, np.ndarray]:
        """The fields as a dict (for :func:`intrashape.evaluate.restoration_error`)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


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


@dataclass(frozen=True, kw_only=True)
class GroupsRecord(Artifact):
    """The group ("tower") analysis (Sec. 4.2.2), in template order, for its figures.

    Per sample (``sample_ids``, sheet order): its ``groups`` entry, the within-group
    restoration ``shapes`` (N, M, dim) and the ``measured`` shapes (D, null points
    substituted) in the template frame, which points were ``observed`` (N, M), ``damaged``.
    Per group (``group_names``, first appearance order): the representative ``reps``
    (G, M, dim, template frame), cluster ``labels`` (0 for an outlier), ``outlier``, the plan
    position ``x``/``y`` (NaN if the sheet has none), ``n_samples``, ``n_damaged``; the RMS
    distances between representatives ``distances`` (G, G) and their dendrogram ``linkage``
    (mm: template units x ``scale``), the outlier test's ``nearest`` distances and
    ``outlier_threshold``, the inliers' ``cut_height``. ``scale``: the template's RMS radius
    in input units; ``faces``: the template's high-resolution triangles (3D meshes).
    """

    sample_ids: np.ndarray = spec("U", 1)
    groups: np.ndarray = spec("U", 1)
    shapes: np.ndarray = spec("f", 3)
    measured: np.ndarray = spec("f", 3)
    observed: np.ndarray = spec("b", 2)
    damaged: np.ndarray = spec("b", 1)
    group_names: np.ndarray = spec("U", 1)
    reps: np.ndarray = spec("f", 3)
    labels: np.ndarray = spec("i", 1)
    outlier: np.ndarray = spec("b", 1)
    x: np.ndarray = spec("f", 1)
    y: np.ndarray = spec("f", 1)
    n_samples: np.ndarray = spec("i", 1)
    n_damaged: np.ndarray = spec("i", 1)
    distances: np.ndarray = spec("f", 2)
    linkage: np.ndarray = spec("f", 2)
    nearest: np.ndarray = spec("f", 1)
    outlier_threshold: float = spec("f")
    cut_height: float = spec("f")
    scale: float = spec("f")
    faces: np.ndarray | None = spec("i", 2, optional=True)
