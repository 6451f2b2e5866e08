"""Stage match (Alg. 1, Sec. 3.2.2): deform the template onto one sample, then match.

Algorithm 1: deform the template onto the sample (:mod:`intrashape.deform`), take each
deformed template point's partner on the sample within ``max_distance``
(:func:`intrashape.correspond.match_points`), widen the null region by ``null_margin`` and put
the null points on the sample's bounding box or hull (Sec. 3.2.2). :func:`match` is
:func:`fit_template_deformation` followed by :func:`correspond`; the benchmarks time the two
apart.
"""

from __future__ import annotations

import logging

import numpy as np

from intrashape.artifacts import AlignmentRecord, MatchRecord, NormalizedShape, TemplateRecord
from intrashape.correspond import (
    Correspondence,
    grow_null_region,
    match_points,
    substitute_null_points,
)
from intrashape.deform import Deformation, fit_deformation, get_model
from intrashape.geometry.transforms import Similarity

__all__ = ["correspond", "fit_template_deformation", "landmark_pairs", "match"]

LOG = logging.getLogger("intrashape")
RESOLUTIONS = ("low", "high")


def landmark_pairs(
    template_normalized: NormalizedShape,
    normalized: NormalizedShape,
    aligned: AlignmentRecord,
    template_landmarks: np.ndarray,
    landmarks: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Control points of Eq. (9) in the template frame: the template's and the sample's picks.

    Each set is carried by its own normalisation (and the sample's alignment).

    Returns
    -------
    p, q : (K, dim) float arrays

    Raises
    ------
    ValueError
        If the two files hold different numbers of landmarks.
    """
    to_template = aligned.transform.compose(normalized.transform)
    p = template_normalized.transform.apply(template_landmarks)
    q = to_template.apply(landmarks)
    if len(p) != len(q):
        raise ValueError(f"{len(q)} landmarks but the template has {len(p)}")
    return p, q


def fit_template_deformation(
    template: TemplateRecord,
    target: np.ndarray,
    *,
    sample: str,
    method: str,
    max_distance: float,
    deform: dict,
    landmarks: tuple[np.ndarray, np.ndarray] | None = None,
    seed: int,
    log=LOG,
) -> Deformation:
    """The deformation F of Alg. 1 of the template onto one aligned sample.

    Parameters
    ----------
    template : TemplateRecord
    target : (n, dim) float array
        The sample, normalised and aligned to the template.
    sample : str
        For the log.
    method : str
        ``match.method``: a registered model of :mod:`intrashape.deform`.
    max_distance : float
        ``match.max_distance`` (the contour model's null cost).
    deform : dict
        The CPD parameters of the config (``beta, lam, w, sigma2, max_iter, max_points``),
        for ``cpd`` and for the CPD start of ``contour``.
    landmarks : (p, q) or None
        Control points for ``mls`` (:func:`landmark_pairs`).
    seed : int
    log : logging.Logger

    Returns
    -------
    Deformation
    """
    options = {
        "cpd": deform,
        "contour": {"null_cost": max_distance, "cpd_params": deform},
    }.get(method, {})
    if landmarks is not None:
        log.info("sample %s: MLS with %d landmarks as control points", sample, len(landmarks[0]))
    deformation = fit_deformation(
        method,
        template.points,
        target,
        source_faces=template.faces,
        landmarks=landmarks,
        seed=seed,
        **options,
    )
    (log.info if deformation else log.warning)("sample %s: %s", sample, deformation.message)
    return deformation


def correspond(
    deformation: Deformation,
    template: TemplateRecord,
    target: np.ndarray,
    target_faces: np.ndarray | None,
    *,
    alignment: Similarity,
    sample: str,
    method: str,
    max_distance: float,
    substitute: str,
    null_margin: float,
    log=LOG,
) -> MatchRecord:
    """Partners of the deformed template on the sample at both resolutions (Alg. 1).

    Parameters
    ----------
    deformation : Deformation
        From :func:`fit_template_deformation`.
    template : TemplateRecord
    target : (n, dim) float array
        The aligned sample.
    target_faces : (n_faces, 3) int array or None
        The sample's triangles (partners on its surface, not only its vertices).
    alignment : Similarity
        The rigid alignment (normalised sample -> template frame) that gave ``target``.
    sample : str
        For the log.
    method : str
        The model; one with ``ordered`` partners uses order-preserving contour matching.
    max_distance, substitute, null_margin
        ``match.max_distance``, ``match.substitute``, ``match.null_margin``.
    log : logging.Logger

    Returns
    -------
    MatchRecord
    """
    arrays = {}
    to_template = alignment
    if deformation.transform is not None:  # the model re-aligned the sample
        target = deformation.transform.apply(target)
        to_template = deformation.transform.compose(alignment)
    for res in RESOLUTIONS:
        points = template.points_at(res)
        deformed = deformation(points)
        if deformation.partners is not None:
            partners, found = deformation.partners(points)
            distance = np.linalg.norm(partners - points, axis=1)
            corr = Correspondence(partners, found, distance, np.full(len(points), -1))
        else:
            corr = match_points(
                deformed,
                target,
                max_distance=max_distance,
                sample_faces=target_faces,
                ordered=get_model(method).ordered,
            )
        observed = grow_null_region(points, corr.observed, null_margin)
        arrays[f"{res}_points"] = substitute_null_points(corr.points, observed, target, substitute)
        arrays[f"{res}_observed"] = observed
        arrays[f"{res}_distance"] = corr.distance
        log.info(
            "sample %s, %s resolution: %.1f%% of %d template points are null points "
            "(%.1f%% with the rim band)",
            sample,
            res,
            100 * corr.missing_fraction,
            len(deformed),
            100 * (1 - observed.mean()),
        )
    return MatchRecord(
        deform_converged=bool(deformation),
        deform_message=deformation.message,
        to_template=to_template.as_matrix(),
        **arrays,
    )


def match(
    normalized: NormalizedShape,
    aligned: AlignmentRecord,
    template: TemplateRecord,
    *,
    sample: str,
    method: str,
    max_distance: float,
    substitute: str,
    null_margin: float,
    deform: dict,
    landmarks: tuple[np.ndarray, np.ndarray] | None = None,
    seed: int,
    log=LOG,
) -> MatchRecord:
    """Algorithm 1 for one sample: deform the template onto it, then match (Sec. 3.2.2).

    Parameters are those of :func:`fit_template_deformation` and :func:`correspond`; the
    sample is ``aligned.points`` with the triangles of ``normalized``.

    Returns
    -------
    MatchRecord
    """
    deformation = fit_template_deformation(
        template,
        aligned.points,
        sample=sample,
        method=method,
        max_distance=max_distance,
        deform=deform,
        landmarks=landmarks,
        seed=seed,
        log=log,
    )
    return correspond(
        deformation,
        template,
        aligned.points,
        normalized.faces,
        alignment=aligned.transform,
        sample=sample,
        method=method,
        max_distance=max_distance,
        substitute=substitute,
        null_margin=null_margin,
        log=log,
    )
