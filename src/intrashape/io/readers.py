"""Readers: one shape file into a :class:`~intrashape.io.shape.Shape`, and landmark CSVs.

Supported inputs (by file extension, case-insensitive):

===========================  ==============  =====================================================
extension                    ``kind``        notes
===========================  ==============  =====================================================
``.png .gif .bmp .tif        "silhouette"    binary image; outer boundary of the largest
.tiff``                                      8-connected foreground component
``.csv``                     "contour"       header with exactly the columns ``x`` and ``y``
``.ply .obj .off .stl``      "mesh"          triangle mesh, vertex order kept; without faces:
                                             ``"pointcloud"``
``.xyz``                     "pointcloud"    ``x y z [extra columns ignored]`` per line
===========================  ==============  =====================================================

Coordinates follow the project convention: 3D (x, y, z); 2D (x, y) with x = image column and
y = image row, the centre of pixel ``(row, col)`` being the point ``(col, row)``. The mesh
formats' parsers are in :mod:`intrashape.io.meshfiles`.
"""

from __future__ import annotations

import csv
import os
import re
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from intrashape.geometry.curves import signed_area
from intrashape.io.meshfiles import read_obj, read_off, read_ply, read_stl
from intrashape.io.shape import IMAGE_EXTENSIONS, SUPPORTED_EXTENSIONS, Shape, ShapeError, _fail
from intrashape.validate import check_points

__all__ = ["existing_file", "read_landmarks", "read_shape"]

_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity structuring element
_SPLIT = re.compile(r"[\s,]+")


def existing_file(path: str | os.PathLike) -> tuple[Path, str]:
    """Return (Path, lower-case extension) of an existing file with a supported extension."""
    try:
        p = Path(os.fspath(path))
    except TypeError as exc:
        raise ShapeError(f"{path!r}: not a path ({exc})") from exc
    ext = p.suffix.lower()
    if not p.exists():
        raise _fail(path, "file not found")
    if not p.is_file():
        raise _fail(path, "not a regular file")
    if p.stat().st_size == 0:
        raise _fail(path, "empty file (0 bytes)")
    if ext not in SUPPORTED_EXTENSIONS:
        raise _fail(
            path, f"unknown extension {p.suffix!r} (supported: {', '.join(SUPPORTED_EXTENSIONS)})"
        )
    return p, ext


def read_shape(path: str | os.PathLike, *, need_faces: bool = False) -> Shape:
    """Read and validate one shape file.

    Parameters
    ----------
    path : str or path-like
        A ``.png .gif .bmp .tif .tiff`` silhouette, a ``.csv`` contour, a ``.ply .obj .off
        .stl`` mesh (or point cloud when it has no faces) or a ``.xyz`` point cloud.
    need_faces : bool, optional
        If True, raise unless the file is a triangle mesh with faces.

    Returns
    -------
    Shape
        ``points`` (n_points, dim) float64, ``faces`` (n_faces, 3) int64 or None, ``kind``,
        ``source`` (``str(path)``) and ``image_shape`` (silhouettes only).

    Raises
    ------
    ShapeError
        Message ``"<path>: <problem>"``: file not found, unknown extension, unreadable or
        corrupt file, empty (no points), NaN or infinite coordinates, degenerate points,
        image with no foreground, face indices out of range, or no faces where needed.

    Notes
    -----
    Silhouettes. The image is binarised as follows: a palette image uses its palette indices, a
    single-channel image its values, any other image its Pillow ``convert("L")`` luminance. If
    at most two distinct values occur, the larger value is foreground; otherwise luminance > 127
    is foreground (a 50 % coverage threshold, so a faint anti-aliasing fringe, as in a few Kimia
    files such as ``fgen5cp.png``, is background). Then, if more than half of the image-border
    pixels are foreground, the mask is inverted: **the background is the value that dominates
    the image border.** This reads MPEG-7 GIFs (index 1 = white shape on black) and Kimia/LEMS
    PNGs (index 255 = shape, rendered black on white by an inverted palette) alike, even when
    the shape covers most of the image; it fails only for shapes covering most of the border.
    The shape is the largest 8-connected foreground component (ties: first in raster order) with
    its holes filled; ``points`` is its outer boundary, ``skimage.measure.find_contours`` at
    level 0.5 with 8-connected foreground, i.e. a closed polygon through the midpoints between
    boundary pixel centres (last point not repeated). Its signed shoelace area in the stored (x,
    y) coordinates is positive ("counter-clockwise in (x, y)"; as y = row points down, it runs
    clockwise on screen).

    Contours (CSV). The header must have exactly the two columns ``x`` and ``y`` (any order,
    case and surrounding spaces ignored); other columns are an error, so a multi-specimen table
    (e.g. ``specimen_id, coord_id, x, y``) is never merged silently into one contour. Blank
    rows are skipped; rows are kept in file order as an implicitly closed contour, without any
    reorientation, since point order may carry correspondence.

    Meshes. PLY and STL are read with trimesh (``process=False``: nothing merged, reordered
    or dropped; STL therefore gives 3 vertices per triangle). OBJ and OFF are parsed here so
    that unreferenced vertices are kept; polygons are fan-triangulated, OBJ ``v/vt/vn`` tokens
    and negative indices are understood, extra vertex values (colours) are ignored. A file
    without faces gives ``kind="pointcloud"``. XYZ: one point per line, values separated by
    whitespace or commas, the first three are x y z and further columns (normals, colours) are
    ignored; blank lines and lines starting with ``#`` are skipped.
    """
    p, ext = existing_file(path)
    src = os.fspath(path)
    try:
        if ext in IMAGE_EXTENSIONS:
            shape = _read_silhouette(p, src)
        elif ext == ".csv":
            shape = Shape(_read_contour_csv(p, src), None, "contour", src)
        elif ext == ".xyz":
            shape = Shape(_read_xyz(p, src), None, "pointcloud", src)
        else:
            reader = {".ply": read_ply, ".stl": read_stl, ".obj": read_obj, ".off": read_off}
            verts, faces = reader[ext](p, src)
            if faces is None or len(faces) == 0:
                shape = Shape(verts, None, "pointcloud", src)
            else:
                shape = Shape(verts, faces, "mesh", src)
    except ShapeError:
        raise
    except Exception as exc:  # any parser failure means an unreadable file
        raise _fail(
            src, f"unreadable or corrupt {ext[1:].upper()} file ({type(exc).__name__}: {exc})"
        ) from exc
    if need_faces and shape.faces is None:
        raise _fail(src, f"mesh with no faces where faces are needed (file is a {shape.kind})")
    return shape


def _image_mask(p: Path, src: str) -> np.ndarray:
    """Binary foreground mask of an image file (see read_shape Notes for the rule)."""
    from PIL import Image

    with Image.open(p) as im:
        im.load()
        if im.mode == "P" or len(im.getbands()) == 1:
            raw = np.asarray(im)
        else:
            raw = None
        lum = np.asarray(im.convert("L"))
    if raw is None:
        raw = lum
    if raw.ndim != 2:
        raise _fail(src, f"unsupported image layout {raw.shape}")
    values = np.unique(raw)
    if values.size == 1:
        mask = np.zeros(raw.shape, dtype=bool)
    elif values.size == 2:
        mask = raw == values[1]
    else:
        mask = lum > 127
    border = np.concatenate([mask[0], mask[-1], mask[1:-1, 0], mask[1:-1, -1]])
    if 2 * int(border.sum()) > border.size:
        mask = ~mask
    return mask


def _largest_component(mask: np.ndarray, src: str) -> np.ndarray:
    """Boolean mask of the largest 8-connected component (first in raster order on ties)."""
    from scipy import ndimage

    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        raise _fail(src, "image has no foreground pixels (empty silhouette)")
    sizes = np.bincount(labels.ravel())[1:]
    return labels == (int(np.argmax(sizes)) + 1)


def _outer_contour(component: np.ndarray) -> np.ndarray:
    """Ordered outer boundary (x, y) of a non-empty component, positive shoelace area."""
    from scipy import ndimage
    from skimage import measure

    (rows, cols) = ndimage.find_objects(component.astype(np.int8))[0]
    crop = ndimage.binary_fill_holes(component[rows, cols])
    padded = np.pad(crop, 1).astype(np.float64)
    contours = measure.find_contours(padded, 0.5, fully_connected="high")
    longest = max(contours, key=len)  # max keeps the first on ties
    if len(longest) > 1 and np.array_equal(longest[0], longest[-1]):
        longest = longest[:-1]
    xy = np.column_stack([longest[:, 1] + (cols.start - 1), longest[:, 0] + (rows.start - 1)])
    if signed_area(xy) < 0:
        xy = xy[::-1]
    return np.ascontiguousarray(xy)


def _check_area(component: np.ndarray, src: str) -> None:
    """Refuse a component without interior: a line, not a silhouette.

    The outline of a one-pixel-wide line runs along it and back; restored, it becomes a
    self-overlapping "butterfly". A silhouette needs at least one pixel whose four neighbours
    are all foreground (thin parts such as antennae are fine next to a body).
    """
    from scipy import ndimage

    filled = ndimage.binary_fill_holes(component)
    if not ndimage.binary_erosion(filled, border_value=0).any():
        raise _fail(
            src,
            f"degenerate silhouette: its largest foreground component ({int(filled.sum())} "
            f"pixels) is a line one or two pixels wide with no interior pixel; a silhouette "
            f"needs an area (check the image's threshold, or give the outline as a contour CSV)",
        )


def _read_silhouette(p: Path, src: str) -> Shape:
    mask = _image_mask(p, src)
    component = _largest_component(mask, src)
    _check_area(component, src)
    return Shape(_outer_contour(component), None, "silhouette", src, image_shape=mask.shape)


def _contour_header(reader: Iterator[list[str]], src: str) -> list[int]:
    """Validate the CSV header; return the column indices of x and y."""
    header = next(reader, None)
    while header is not None and not any(h.strip() for h in header):
        header = next(reader, None)
    if header is None:
        raise _fail(src, "empty: no header and no points (expected a header 'x,y')")
    names = [h.strip().lower() for h in header]
    if sorted(names) != ["x", "y"]:
        raise _fail(
            src, f"unreadable contour CSV: header must be exactly the columns x,y, got {header!r}"
        )
    return [names.index("x"), names.index("y")]


def _read_contour_csv(p: Path, src: str) -> np.ndarray:
    with open(p, newline="", encoding="utf-8-sig") as f:
        reader = csv.reader(f)
        ix, iy = _contour_header(reader, src)
        rows = []
        for row in reader:
            if not any(c.strip() for c in row):
                continue
            if len(row) != 2:
                raise _fail(
                    src,
                    f"unreadable contour CSV: line {reader.line_num} has "
                    f"{len(row)} fields, expected 2 (x,y)",
                )
            try:
                rows.append((float(row[ix]), float(row[iy])))
            except ValueError as exc:
                raise _fail(src, f"unreadable contour CSV: line {reader.line_num}: {exc}") from exc
    return np.array(rows, dtype=np.float64).reshape(-1, 2)


def _xyz_lines(p: Path) -> Iterator[tuple[int, str]]:
    with open(p, encoding="utf-8") as f:
        for number, line in enumerate(f, start=1):
            s = line.strip()
            if s and not s.startswith("#"):
                yield number, s


def _read_xyz(p: Path, src: str) -> np.ndarray:
    pts = []
    for number, line in _xyz_lines(p):
        fields = _SPLIT.split(line)
        if len(fields) < 3:
            raise _fail(
                src,
                f"unreadable XYZ file: line {number} has {len(fields)} value(s), "
                "expected at least 3 (x y z)",
            )
        try:
            pts.append((float(fields[0]), float(fields[1]), float(fields[2])))
        except ValueError as exc:
            raise _fail(src, f"unreadable XYZ file: line {number}: {exc}") from exc
    return np.array(pts, dtype=np.float64).reshape(-1, 3)


def read_landmarks(path: str | os.PathLike, dim: int) -> np.ndarray:
    """Read manually picked landmarks: a CSV with header ``x,y`` (2D) or ``x,y,z`` (3D).

    Row k of every sample's file must be the same anatomical point (the paper's manual control
    points of Eq. 9), in the sample's own input coordinates.

    Parameters
    ----------
    path : str or path-like
    dim : int
        2 or 3.

    Returns
    -------
    (n_landmarks, dim) float array

    Raises
    ------
    ShapeError
        Missing or unreadable file, a header that is not exactly the coordinate names, fewer
        than dim + 1 rows, or NaN/infinite values.
    """
    names = ["x", "y", "z"][:dim]
    p = Path(os.fspath(path))
    if not p.is_file():
        raise _fail(path, "landmark file not found")
    with open(p, newline="", encoding="utf-8-sig") as f:
        rows = [row for row in csv.reader(f) if any(c.strip() for c in row)]
    if not rows or [c.strip().lower() for c in rows[0]] != names:
        raise _fail(path, f"landmark CSV needs the header {','.join(names)}")
    try:
        values = np.array([[float(c) for c in row] for row in rows[1:]], dtype=np.float64)
    except ValueError as exc:
        raise _fail(path, f"unreadable landmark CSV ({exc})") from exc
    if values.ndim != 2 or values.shape[1] != dim or len(values) < dim + 1:
        raise _fail(path, f"landmark CSV needs at least {dim + 1} rows of {dim} values")
    try:
        return check_points(values, "landmarks", dim=dim)
    except ValueError as exc:
        raise _fail(path, str(exc)) from None
