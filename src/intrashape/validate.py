"""Input validation shared by the whole library (after skimage's check_nD, sklearn's check_array).

Every public function validates its arguments up front with these helpers and fails with a
:class:`ValueError` whose message names the argument and the problem, e.g.
``"source has dim 2, expected 3"``. The helpers return the validated value converted to the
dtype the caller works in (float64 points, int64 faces, bool masks, Python numbers), so a
caller writes ``pts = check_points(points, "points", dim=3)`` and uses ``pts``.

This module imports nothing else of the package.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

__all__ = [
    "check_choice",
    "check_contour",
    "check_faces",
    "check_ids",
    "check_int",
    "check_mask",
    "check_nondegenerate",
    "check_points",
    "check_positive",
    "check_same_dim",
    "check_stack",
]


def check_points(
    points: Any,
    name: str = "points",
    *,
    dim: int | None = None,
    dims: Sequence[int] = (2, 3),
    min_points: int = 0,
    finite: bool = True,
    copy: bool = False,
) -> np.ndarray:
    """Validate an ``(n_points, dim)`` coordinate array and return it as float64.

    Parameters
    ----------
    points : array_like
    name : str
        Argument name used in the messages.
    dim : int, optional
        Required number of columns.
    dims : sequence of int
        Allowed numbers of columns when ``dim`` is None.
    min_points : int
        Smallest number of rows.
    finite : bool
        Reject NaN and infinite coordinates.
    copy : bool
        Always return a new array.

    Returns
    -------
    (n_points, dim) float64 array

    Raises
    ------
    ValueError
        ``"<name> must be a (n_points, dim) array, got shape ..."``, ``"<name> must have dim
        2 or 3 columns, got k"``, ``"<name> must have shape (n_points, d), got ... (dim k,
        expected d)"``, ``"<name> needs at least m points, got n"``, ``"<name> contains NaN
        or infinite coordinates in k of n points (first at point index i)"``, or ``"<name>
        must hold real numbers ..."``.
    """
    try:
        arr = (
            np.array(points, dtype=np.float64, copy=True)
            if copy
            else np.asarray(points, dtype=np.float64)
        )
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must hold real numbers ({exc})") from None
    if arr.ndim != 2:
        raise ValueError(f"{name} must be a (n_points, dim) array, got shape {arr.shape}")
    if dim is None and arr.shape[1] not in dims:
        allowed = " or ".join(str(d) for d in dims)
        raise ValueError(f"{name} must have dim {allowed} columns, got {arr.shape[1]}")
    if dim is not None and arr.shape[1] != dim:
        raise ValueError(
            f"{name} must have shape (n_points, {dim}), got {arr.shape} "
            f"(dim {arr.shape[1]}, expected {dim})"
        )
    if len(arr) < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {len(arr)}")
    if finite:
        bad = ~np.isfinite(arr).all(axis=1)
        if bad.any():
            raise ValueError(
                f"{name} contains NaN or infinite coordinates in {int(bad.sum())} of "
                f"{len(arr)} points (first at point index {int(np.flatnonzero(bad)[0])})"
            )
    return arr


def check_nondegenerate(points: np.ndarray, name: str = "points") -> None:
    """Raise unless ``(n, dim)`` finite points span ``dim`` dimensions.

    Raises
    ------
    ValueError
        ``"<name> are degenerate: 2 point(s), a 3D shape needs at least 4"`` or ``"<name> are
        degenerate: all points collinear (rank 1 < 3 of the centred points)"``.
    """
    n, dim = points.shape
    if n < dim + 1:
        raise ValueError(
            f"{name} are degenerate: {n} point(s), a {dim}D shape needs at least {dim + 1}"
        )
    centred = points - points.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    tol = sv[0] * max(n, dim) * np.finfo(np.float64).eps
    rank = int((sv > tol).sum()) if sv[0] > 0 else 0
    if rank < dim:
        what = {0: "all points coincident", 1: "all points collinear", 2: "all points coplanar"}
        raise ValueError(
            f"{name} are degenerate: {what[rank]} (rank {rank} < {dim} of the centred points)"
        )


def check_same_dim(a: np.ndarray, b: np.ndarray, name_a: str, name_b: str) -> None:
    """Raise ``ValueError("dimension mismatch: a is 2D, b is 3D")`` unless the columns agree."""
    if a.shape[1] != b.shape[1]:
        raise ValueError(
            f"dimension mismatch: {name_a} is {a.shape[1]}D, {name_b} is {b.shape[1]}D"
        )


def check_contour(points: Any, name: str = "contour", *, min_points: int = 3) -> np.ndarray:
    """Validate an ordered closed 2D contour ``(n_points, 2)`` and return it as float64.

    Raises
    ------
    ValueError
        Not ``(n, 2)``, fewer than ``min_points`` points, or NaN/infinite coordinates.
    """
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise ValueError(f"{name} must be an ordered (n_points, 2) contour, got shape {arr.shape}")
    if len(arr) < min_points:
        raise ValueError(f"{name} needs at least {min_points} points, got {len(arr)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or infinite coordinates")
    return arr


def check_faces(
    faces: Any,
    n_vertices: int,
    name: str = "faces",
    *,
    allow_empty: bool = False,
    float_ok: bool = True,
) -> np.ndarray:
    """Validate a triangle array and return it as int64.

    Parameters
    ----------
    faces : (n_faces, 3) int array
        Vertex indices of the triangles.
    n_vertices : int
        Number of vertices the indices refer to.
    name : str
        Argument name used in the messages.
    allow_empty : bool
        Accept zero triangles.
    float_ok : bool
        Accept a float array holding whole numbers (as some readers return).

    Returns
    -------
    (n_faces, 3) int64 array (a new array)

    Raises
    ------
    ValueError
        ``"<name> must be triangles of shape (n_faces, 3), got ..."``, ``"<name> must be a
        non-empty ..."``, ``"<name> must hold integer vertex indices, got dtype ..."`` or
        ``"<name>: face indices out of range: k face(s) use indices in [a, b], valid is [0,
        n - 1]"``.
    """
    arr = np.asarray(faces)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name} must be triangles of shape (n_faces, 3), got {arr.shape}")
    if len(arr) == 0 and not allow_empty:
        raise ValueError(f"{name} must be a non-empty (n_faces, 3) array, got shape {arr.shape}")
    if arr.dtype.kind not in "iu":
        whole = (
            float_ok
            and arr.dtype.kind == "f"
            and np.all(np.isfinite(arr))
            and np.all(arr == np.round(arr))
        )
        if arr.size and not whole:
            raise ValueError(f"{name} must hold integer vertex indices, got dtype {arr.dtype}")
    out = np.array(arr, dtype=np.int64, order="C", copy=True)
    if out.size and (out.min() < 0 or out.max() >= n_vertices):
        bad = int(((out < 0) | (out >= n_vertices)).any(axis=1).sum())
        raise ValueError(
            f"{name}: face indices out of range: {bad} face(s) use indices in "
            f"[{int(out.min())}, {int(out.max())}], valid is [0, {n_vertices - 1}]"
        )
    return out


def check_mask(mask: Any, shape: tuple[int, ...], name: str = "mask") -> np.ndarray:
    """Validate a boolean mask of a given shape (True = observed) and return it.

    Raises
    ------
    ValueError
        ``"<name> must be a boolean array (True = observed), got dtype ..."`` or ``"<name>
        must have shape (...), got (...)"``.
    """
    m = np.asarray(mask)
    if m.dtype != np.bool_:
        raise ValueError(f"{name} must be a boolean array (True = observed), got dtype {m.dtype}")
    if m.shape != tuple(shape):
        raise ValueError(f"{name} must have shape {tuple(shape)}, got {m.shape}")
    return m


def check_positive(value: Any, name: str, *, allow_zero: bool = False) -> float:
    """Validate a positive finite number and return it as float.

    Raises
    ------
    TypeError
        ``"<name> must be a real number, got '1' (str)"``: strings, bools and other
        non-numbers are refused rather than converted.
    ValueError
        ``"<name> must be a positive finite number, got ..."`` (``non-negative`` with
        ``allow_zero``).
    """
    numeric = isinstance(value, (int, float, np.integer, np.floating)) or (
        isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf"
    )
    if isinstance(value, (bool, np.bool_)) or not numeric:
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {value!r}") from None
    ok = np.isfinite(number) and (number >= 0 if allow_zero else number > 0)
    if not ok:
        what = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be a {what} finite number, got {number}")
    return number


def check_int(value: Any, name: str, *, minimum: int = 1) -> int:
    """Validate an integer (not a bool) of at least ``minimum`` and return it.

    Raises
    ------
    ValueError
        ``"<name> must be an integer >= m, got ..."``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def check_choice(value: Any, name: str, choices: Iterable[str]) -> str:
    """Validate that ``value`` is one of ``choices``.

    Raises
    ------
    ValueError
        ``"unknown <name> 'x'; choose one of (...)"``.
    """
    choices = tuple(choices)
    if value not in choices:
        raise ValueError(f"unknown {name} {value!r}; choose one of {choices}")
    return value


def check_ids(ids: Any, n: int, name: str = "sample_ids") -> list[str]:
    """Validate ``n`` labels (None gives ``"0", "1", ...``) and return them as strings.

    Raises
    ------
    ValueError
        ``"<name> has k entries but there are n samples"``.
    """
    if ids is None:
        return [str(i) for i in range(n)]
    ids = [str(s) for s in ids]
    if len(ids) != n:
        raise ValueError(f"{name} has {len(ids)} entries but there are {n} samples")
    return ids


def check_stack(
    arr: Any,
    name: str,
    *,
    layout: str = "(n_samples, n_points, dim)",
    min_items: int = 0,
    items: str = "samples",
    finite: bool = True,
) -> np.ndarray:
    """Validate a stack of point sets, e.g. ``(n_samples, n_points, dim)``, as float64.

    Parameters
    ----------
    arr : array_like
    name : str
    layout : str
        The expected layout; its number of axes (counted by commas) is required, the last axis
        being 2 or 3.
    min_items : int
        Smallest length of the first axis.
    items : str
        What the first axis counts, for the message.
    finite : bool
        Reject NaN and infinite values.

    Returns
    -------
    float64 array (a new array)

    Raises
    ------
    ValueError
        ``"<name> must be a <layout> array with dim 2 or 3, got shape ..."``, ``"<name> must
        hold real numbers ..."``, ``"<name> must hold at least k <items>, got n"`` or
        ``"<name> contains NaN or infinite coordinates"``.
    """
    ndim = layout.count(",") + 1
    out = np.asarray(arr)
    if out.ndim != ndim or out.shape[-1] not in (2, 3):
        raise ValueError(f"{name} must be a {layout} array with dim 2 or 3, got shape {out.shape}")
    if not np.issubdtype(out.dtype, np.number) or np.issubdtype(out.dtype, np.complexfloating):
        raise ValueError(f"{name} must hold real numbers, got dtype {out.dtype}")
    if out.shape[0] < min_items:
        raise ValueError(f"{name} must hold at least {min_items} {items}, got {out.shape[0]}")
    out = out.astype(np.float64, copy=True)
    if finite and not np.all(np.isfinite(out)):
        raise ValueError(f"{name} contains NaN or infinite coordinates")
    return out
