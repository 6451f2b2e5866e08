"""Writers: triangle meshes and point clouds (PLY), contours (CSV) and silhouettes (images).

Every writer validates first and writes atomically (a temporary file in the same folder, then
``os.replace``), so a failed write leaves no partial file and keeps an older one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import BinaryIO

import numpy as np

from intrashape.io.shape import IMAGE_EXTENSIONS, _fail, shape_faces, shape_points

__all__ = [
    "atomic_open",
    "raster_frame",
    "write_contour_csv",
    "write_mesh",
    "write_shape",
    "write_silhouette",
]

#: PNG text key recording which point pixel (0, 0)'s centre is (see :func:`write_silhouette`).
ORIGIN_KEY = "intrashape:origin"

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike) -> Iterator[BinaryIO]:
    """Open a temporary file beside `path`; move it onto `path` only if the block succeeds."""
    target = Path(os.fspath(path))
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            os.fchmod(f.fileno(), 0o666 & ~_UMASK)  # mkstemp makes 0600; use normal modes
            yield f
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_mesh(path: str | os.PathLike, points, faces=None) -> None:
    """Write a triangle mesh (or, with ``faces=None``, a point cloud) as binary PLY.

    Parameters
    ----------
    path : str or path-like
        Output file, normally ``*.ply``; parent folders are created. Written atomically
        (temporary file in the same folder, then ``os.replace``).
    points : (n_points, 3) float array
        Vertex coordinates, stored as float64 (``property double x/y/z``) so nothing is lost.
    faces : (n_faces, 3) int array or None, optional
        Triangles indexing `points`, stored as ``property list uchar int vertex_indices``.
        None writes a point cloud (no face element).

    Raises
    ------
    ShapeError
        If `points` is not (n, 3), empty or not finite, or `faces` is not (m, 3) integer,
        empty, or indexes missing vertices (or exceeds int32). Nothing is written then.

    Notes
    -----
    ``read_shape`` gives back identical points and faces. Binary little-endian PLY with
    double vertices is read by trimesh, MeshLab / pymeshlab and Open3D.
    """
    src = os.fspath(path)
    pts = shape_points(src, points, 3)
    tri = None
    if faces is not None:
        if np.size(faces) == 0:
            raise _fail(src, "faces is empty; pass faces=None to write a point cloud")
        tri = shape_faces(src, faces, len(pts))
        if tri.max() > np.iinfo(np.int32).max:
            raise _fail(src, "face indices exceed the int32 range of PLY")
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment written by intrashape",
        f"element vertex {len(pts)}",
        "property double x",
        "property double y",
        "property double z",
    ]
    if tri is not None:
        header += [f"element face {len(tri)}", "property list uchar int vertex_indices"]
    header.append("end_header")
    with atomic_open(src) as f:
        f.write(("\n".join(header) + "\n").encode("ascii"))
        f.write(np.ascontiguousarray(pts, dtype="<f8").tobytes())
        if tri is not None:
            rec = np.empty(len(tri), dtype=[("n", "u1"), ("v", "<i4", (3,))])
            rec["n"] = 3
            rec["v"] = tri
            f.write(rec.tobytes())


def write_contour_csv(path: str | os.PathLike, points) -> None:
    """Write an ordered closed 2D contour as CSV with the header ``x,y``.

    Parameters
    ----------
    path : str or path-like
        Output ``*.csv``; parent folders are created; written atomically.
    points : (n_points, 2) float array
        Contour vertices (x = image column, y = image row) in order; the closing edge back
        to the first point is implicit, so do not repeat it.

    Raises
    ------
    ShapeError
        If `points` is not (n, 2), empty or not finite. Nothing is written then.

    Notes
    -----
    Values are written with Python's shortest round-trip ``repr`` of float64, so reading the
    file back with :func:`read_shape` reproduces `points` exactly.
    """
    src = os.fspath(path)
    pts = shape_points(src, points, 2)
    lines = ["x,y"] + [f"{float(x)!r},{float(y)!r}" for x, y in pts]
    with atomic_open(src) as f:
        f.write(("\n".join(lines) + "\n").encode("ascii"))


def raster_frame(points, *, margin: int = 1) -> tuple[tuple[int, int], tuple[float, float]]:
    """Image size and origin that hold a 2D contour with ``margin`` pixels around it.

    Parameters
    ----------
    points : (n_points, 2) float array
        x = column, y = row.
    margin : int

    Returns
    -------
    image_shape : (height, width)
    origin : (x0, y0)
        The point at the centre of pixel (0, 0): ``(0, 0)`` when no coordinate is negative
        (pixels are then the points' own coordinates, as for an input image), else shifted
        so that the negative coordinates are drawn too.
    """
    pts = shape_points("contour", points, 2)
    lowest = np.floor(pts.min(axis=0)) - margin
    origin = np.where(pts.min(axis=0) < 0, lowest, 0.0)
    width, height = (int(v) for v in np.ceil(pts.max(axis=0) - origin) + 1 + margin)
    return (height, width), (float(origin[0]), float(origin[1]))


def write_silhouette(
    path: str | os.PathLike, contour, image_shape, origin: tuple[float, float] = (0.0, 0.0)
) -> None:
    """Rasterise a closed contour as a binary silhouette image.

    Parameters
    ----------
    path : str or path-like
        Output image; the format follows the extension (``.png`` recommended; ``.gif``,
        ``.bmp``, ``.tif``, ``.tiff`` also work). Parent folders are created; written
        atomically.
    contour : (n_points, 2) float array
        Closed polygon, x = column, y = row (the convention of :func:`read_shape`).
    image_shape : tuple of int
        ``(height, width)`` of the image.
    origin : (x0, y0)
        The point drawn at the centre of pixel (0, 0) (:func:`raster_frame`); a PNG records
        a non-zero origin as the text chunk ``intrashape:origin`` ("x0 y0").

    Raises
    ------
    ShapeError
        If the contour is not (n >= 3, 2) finite, `image_shape` is not two positive ints, the
        extension is not an image format, or the polygon covers no pixel centre.

    Notes
    -----
    Pixels whose centres lie inside the polygon (``skimage.draw.polygon`` with rows = y,
    cols = x) are 255, all others 0, as an 8-bit grey image. Reading the file back with
    :func:`read_shape` reproduces the silhouette provided the shape does not cover most of the
    image border (see the binarisation rule there).
    """
    from PIL import Image
    from skimage.draw import polygon

    src = os.fspath(path)
    ext = Path(src).suffix.lower()
    if ext not in IMAGE_EXTENSIONS:
        raise _fail(
            src,
            f"unknown image extension {Path(src).suffix!r} (use one of "
            f"{', '.join(IMAGE_EXTENSIONS)})",
        )
    pts = shape_points(src, contour, 2, min_points=3)
    try:
        height, width = (int(s) for s in image_shape)
        ok = (height, width) == tuple(image_shape) and height > 0 and width > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise _fail(src, f"image_shape must be (height, width) positive ints, got {image_shape!r}")
    x0, y0 = (float(v) for v in origin)
    img = np.zeros((height, width), dtype=np.uint8)
    rr, cc = polygon(pts[:, 1] - y0, pts[:, 0] - x0, shape=(height, width))
    if rr.size == 0:
        raise _fail(src, "contour covers no pixel centre inside the image; nothing to draw")
    img[rr, cc] = 255
    fmt = {".png": "PNG", ".gif": "GIF", ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF"}[ext]
    extra = {}
    if fmt == "PNG" and (x0, y0) != (0.0, 0.0):
        from PIL.PngImagePlugin import PngInfo

        extra["pnginfo"] = PngInfo()
        extra["pnginfo"].add_text(ORIGIN_KEY, f"{x0!r} {y0!r}")
    with atomic_open(src) as f:
        Image.fromarray(img, mode="L").save(f, format=fmt, **extra)


def write_shape(
    path: str | os.PathLike, points, faces=None, image_shape=None, origin=(0.0, 0.0)
) -> None:
    """Write a shape in the format its extension names (``.ply``, ``.csv`` or an image).

    Parameters
    ----------
    path : str or path-like
        ``*.ply`` (:func:`write_mesh`), ``*.csv`` (:func:`write_contour_csv`) or an image
        extension (:func:`write_silhouette`).
    points : (n_points, dim) float array
    faces : (n_faces, 3) int array or None
        Triangles, for ``.ply`` only.
    image_shape : tuple of int or None
        ``(height, width)``, for images only.
    origin : (x0, y0)
        For images only, see :func:`write_silhouette`.

    Raises
    ------
    ShapeError
        As the writer it dispatches to.
    """
    suffix = Path(os.fspath(path)).suffix.lower()
    if suffix == ".ply":
        write_mesh(path, points, faces)
    elif suffix == ".csv":
        write_contour_csv(path, points)
    else:
        write_silhouette(path, points, image_shape, origin)
