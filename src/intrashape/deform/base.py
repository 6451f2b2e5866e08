"""The deformation models' interface, their registry, and the dispatch of Alg. 1's fit.

Every model is fitted template -> sample on shapes that are already normalised (centred, unit
RMS radius, Eq. 8) and rigidly pre-aligned (Sec. 3.2.1), and returns a :class:`Deformation`:
a callable that maps ANY points near the template (not only the subsample it was fitted on) to
their deformed positions. The correspondences of Alg. 1 are then nearest neighbours of the
deformed template points on the sample (:func:`intrashape.correspond.match_points`).

A model is a subclass of :class:`DeformationModel` (after pycpd's ``EMRegistration``: the
constructor stores the parameters, ``fit`` does the work) decorated with :func:`register`;
:func:`fit_deformation` looks it up by name. A new model is one module in this package that
registers itself, plus its import line in ``intrashape/deform/__init__.py``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from intrashape.geometry.transforms import Similarity
from intrashape.validate import check_faces, check_points

try:  # a scikit-learn dependency; limits BLAS threads during the many small solves
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover
    from contextlib import nullcontext

    def threadpool_limits(*args, **kwargs):  # noqa: D103
        return nullcontext()


__all__ = [
    "Deformation",
    "DeformationModel",
    "fit_deformation",
    "get_model",
    "register",
    "registered",
    "threadpool_limits",
]

#: Rows per block when a fitted map is applied to many points.
CHUNK = 4096

_REGISTRY: dict[str, type[DeformationModel]] = {}


@dataclass(frozen=True, eq=False)
class Deformation:
    """A fitted template -> sample deformation, callable on any points near the template.

    Attributes
    ----------
    method : str
        Name of the model that made it (see :func:`registered`).
    converged : bool
        Whether the fit met its convergence criterion; ``bool(deformation)`` returns it.
    iterations : int
        Iterations used (EM iterations for CPD; 0 for closed-form fits).
    message : str
        Human-readable outcome, e.g. why a fit did not converge.
    dim : int
        Dimension (2 or 3) of the points the deformation accepts.
    details : dict
        Method-specific diagnostics (CPD: ``sigma2``, ``n_fit_source``, ``n_fit_target``;
        MLS: ``control_source`` (K, dim), ``control_target`` (K, dim), ``alpha``, ``distance``).
    transform : Similarity or None
        For models that also re-align the sample (the outline model fits a similarity, a
        reflection included, to its pairs): maps the aligned sample into the template frame.
        None for the identity. The deformed points and partners are in that frame.
    partners : callable or None
        For models that find the partners themselves instead of nearest neighbours
        (the outline model): ``partners(points) -> (positions, observed)`` for template points,
        positions on the sample (in the transformed frame), observed False for points whose
        counterpart is missing (a gap).

    Notes
    -----
    A deformation that did not converge is still callable (it applies the last iterate) so
    that a caller may inspect it; a numerical failure applies the identity. Check ``bool()``.
    """

    method: str
    converged: bool
    iterations: int
    message: str
    dim: int
    _apply: Callable[[np.ndarray], np.ndarray] = field(repr=False)
    details: dict[str, Any] = field(default_factory=dict, repr=False)
    transform: Similarity | None = field(default=None, repr=False)
    partners: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = field(
        default=None, repr=False
    )

    def __bool__(self) -> bool:
        return bool(self.converged)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Deform points.

        Parameters
        ----------
        points : (k, dim) float array
            Points near the template, in the template's (normalised) frame.

        Returns
        -------
        (k, dim) float64 array
            Deformed positions, in the sample's frame.
        """
        pts = check_points(points, "points", dim=self.dim)
        if len(pts) == 0:
            return pts.copy()
        return self._apply(pts)


def identity(points: np.ndarray) -> np.ndarray:
    """The identity map (a copy), applied by failed fits and the ``"none"`` model."""
    return points.copy()


class DeformationModel:
    """Base class of the template -> sample deformation models.

    Subclasses set ``name`` (the ``match.method`` of the config), optionally ``dims`` (the
    dimensions they accept), ``uses_landmarks``, ``ordered`` (partners by order-preserving
    contour matching) and ``dim_message`` (why another dimension is refused), and implement
    :meth:`fit`. The constructor only stores keyword parameters,
    as in scikit-learn and pycpd.

    Parameters
    ----------
    **params
        Model parameters, passed on by :meth:`fit`.
    """

    name: ClassVar[str] = ""
    dims: ClassVar[tuple[int, ...]] = (2, 3)
    uses_landmarks: ClassVar[bool] = False
    #: Partners are then found by order-preserving matching of ordered contours
    #: (:func:`intrashape.correspond.match_points` with ``ordered=True``).
    ordered: ClassVar[bool] = False
    dim_message: ClassVar[str] = ""

    def __init__(self, **params: Any):
        self.params = params

    def fit(
        self,
        source: np.ndarray,
        target: np.ndarray,
        *,
        source_faces: np.ndarray | None = None,
        landmarks: tuple[np.ndarray, np.ndarray] | None = None,
        seed: int = 0,
    ) -> Deformation:
        """Fit the deformation of ``source`` (the template) onto ``target`` (a sample).

        Parameters
        ----------
        source : (M, dim) float array
            Template points, normalised and rigidly pre-aligned (validated by the caller).
        target : (N, dim) float array
            Sample points in the same frame.
        source_faces : (n_faces, 3) int array or None
            Template triangles.
        landmarks : tuple of two (K, dim) float arrays or None
            Control point pairs (p on the template, q on the sample).
        seed : int
            Seed of every random choice.

        Returns
        -------
        Deformation
        """
        raise NotImplementedError


def register(cls: type[DeformationModel]) -> type[DeformationModel]:
    """Class decorator: make a :class:`DeformationModel` available by its ``name``.

    Raises
    ------
    ValueError
        If the name is empty or already taken.
    """
    if not cls.name or cls.name in _REGISTRY:
        raise ValueError(f"deformation model name {cls.name!r} is empty or already registered")
    _REGISTRY[cls.name] = cls
    return cls


def registered() -> tuple[str, ...]:
    """Names of the registered models, in registration order."""
    return tuple(_REGISTRY)


def get_model(method: str) -> type[DeformationModel]:
    """The model class registered as ``method``.

    Raises
    ------
    ValueError
        ``"unknown deformation method ...; valid: ..."``.
    """
    if method not in _REGISTRY:
        raise ValueError(f"unknown deformation method {method!r}; valid: {', '.join(registered())}")
    return _REGISTRY[method]


def check_pair(source: Any, target: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validate template and sample points: (M, 2|3) and (N, same dim), finite, non-empty."""
    src = check_points(source, "source", min_points=1)
    tgt = check_points(target, "target", dim=src.shape[1], min_points=1)
    return src, tgt


def fit_deformation(
    method: str,
    source: np.ndarray,
    target: np.ndarray,
    *,
    source_faces: np.ndarray | None = None,
    landmarks: tuple[np.ndarray, np.ndarray] | None = None,
    seed: int = 0,
    **params: Any,
) -> Deformation:
    """Fit the template -> sample deformation F of Alg. 1 with the chosen model.

    Parameters
    ----------
    method : str
        A registered model (:func:`registered`): ``"none"`` (identity, rigid alignment only),
        ``"cpd"`` (:func:`intrashape.deform.cpd.fit_cpd`), ``"mls"``
        (:func:`intrashape.deform.mls.fit_mls`, Eq. 9) or ``"contour"`` (ordered 2D contours
        only, :func:`intrashape.deform.contour.fit_contour`, Sec. 5.1).
    source : (M, dim) float array
        Template points, normalised and rigidly pre-aligned (dim 2 or 3).
    target : (N, dim) float array
        Sample points in the same frame.
    source_faces : (n_faces, 3) int array or None
        Template triangles (used by "mls" for geodesic distances; ignored by the others).
    landmarks : tuple of two (K, dim) float arrays or None
        Control point pairs (p on the template, q on the sample), for models that use them.
    seed : int
        Seed for every random choice of the fit.
    **params
        Model parameters.

    Returns
    -------
    Deformation
        Callable on any (k, dim) points near the template.

    Raises
    ------
    ValueError
        Unknown method, bad shapes, non-finite values, dimension mismatch, bad faces,
        landmarks for a model without them, a dimension the model does not handle.
    """
    model = get_model(method)
    src, tgt = check_pair(source, target)
    if source_faces is not None:
        check_faces(source_faces, len(src), "source_faces")
    if landmarks is not None and not model.uses_landmarks:
        raise ValueError(f"method {method!r} does not use landmarks")
    if src.shape[1] not in model.dims:
        raise ValueError(model.dim_message or f"method {method!r} handles {model.dims}D shapes")
    return model(**params).fit(src, tgt, source_faces=source_faces, landmarks=landmarks, seed=seed)
