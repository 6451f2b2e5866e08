"""Reading, validating and writing shapes: 2D silhouettes/contours and 3D meshes/point clouds.

Every reader returns a :class:`Shape` record and every problem with an input file raises
:class:`ShapeError` (a :class:`ValueError`) whose message is ``"<path>: <problem>"``.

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
y = image row, the centre of pixel ``(row, col)`` being the point ``(col, row)``.
"""

from __future__ import annotations

import contextlib
import csv
import os
import re
import struct
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from intrashape.geodesic import signed_area

__all__ = [
    "ShapeError",
    "Shape",
    "read_shape",
    "count_points",
    "has_faces",
    "read_landmarks",
    "write_mesh",
    "write_contour_csv",
    "write_silhouette",
    "save_npz",
    "load_npz",
    "IMAGE_EXTENSIONS",
    "MESH_EXTENSIONS",
    "SUPPORTED_EXTENSIONS",
]

IMAGE_EXTENSIONS = (".png", ".gif", ".bmp", ".tif", ".tiff")
MESH_EXTENSIONS = (".ply", ".obj", ".off", ".stl")
_CONTOUR_EXTENSIONS = (".csv",)
_POINTCLOUD_EXTENSIONS = (".xyz",)
SUPPORTED_EXTENSIONS = IMAGE_EXTENSIONS + _CONTOUR_EXTENSIONS + MESH_EXTENSIONS + (".xyz",)

_KIND_DIM = {"mesh": 3, "pointcloud": 3, "contour": 2, "silhouette": 2}
_EIGHT = np.ones((3, 3), dtype=bool)  # 8-connectivity structuring element
_PLY_HEADER_LIMIT = 1 << 16
_UMASK = os.umask(0)
os.umask(_UMASK)


class ShapeError(ValueError):
    """A shape file (or shape record) is missing, unreadable or invalid.

    The message always starts with the path (or the record's ``source``), then ``": "``,
    then the problem, e.g. ``"data/x.ply: face indices out of range ..."``.
    """


def _fail(path: str | os.PathLike, problem: str) -> ShapeError:
    return ShapeError(f"{os.fspath(path)}: {problem}")


# --------------------------------------------------------------------------------------------
# Shape record
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Shape:
    """One validated shape sample.

    Parameters
    ----------
    points : (n_points, dim) float array
        Vertex / point / contour coordinates; stored as a read-only float64 C-contiguous copy.
        ``dim`` is 3 for ``"mesh"`` and ``"pointcloud"``, 2 for ``"contour"`` and
        ``"silhouette"`` (x = image column, y = image row).
    faces : (n_faces, 3) int array or None
        Triangles as indices into `points` (read-only int64), only for ``kind="mesh"``;
        None for every other kind.
    kind : {"mesh", "pointcloud", "contour", "silhouette"}
        What the points are.
    source : str
        Where the shape came from (the path for files); used in error messages.
    image_shape : tuple of int or None
        ``(height, width)`` of the source image for ``kind="silhouette"``, otherwise None.

    Raises
    ------
    ShapeError
        If the record is invalid: wrong dimension for the kind, no points, NaN or infinite
        coordinates, degenerate points (fewer than ``dim + 1`` or centred points of rank
        < ``dim``), faces that are not triangles or index missing vertices, faces on a
        non-mesh, missing faces on a mesh, or a bad `image_shape`.

    Notes
    -----
    Points of a contour or silhouette are an ordered closed polygon: the last point connects
    to the first and is not repeated. Unreferenced mesh vertices are kept, since vertex order
    carries the correspondence of homologous meshes.
    """

    points: np.ndarray
    faces: np.ndarray | None
    kind: str
    source: str
    image_shape: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        src = str(self.source)
        object.__setattr__(self, "source", src)
        if self.kind not in _KIND_DIM:
            raise _fail(
                src, f"unknown shape kind {self.kind!r} (expected one of {list(_KIND_DIM)})"
            )
        dim = _KIND_DIM[self.kind]
        try:
            pts = np.array(self.points, dtype=np.float64, order="C", copy=True)
        except (TypeError, ValueError) as exc:
            raise _fail(src, f"points are not numeric ({exc})") from exc
        if pts.ndim != 2 or pts.shape[1] != dim:
            if pts.size == 0:
                raise _fail(src, "empty: no points")
            raise _fail(
                src, f"points must have shape (n_points, {dim}) for a {self.kind}, got {pts.shape}"
            )
        _check_points(src, pts)
        pts.flags.writeable = False
        object.__setattr__(self, "points", pts)

        if self.kind == "mesh":
            if self.faces is None or np.size(self.faces) == 0:
                raise _fail(src, "mesh with no faces (use kind='pointcloud')")
            faces = _check_faces(src, self.faces, len(pts))
            faces.flags.writeable = False
            object.__setattr__(self, "faces", faces)
        elif self.faces is not None:
            raise _fail(src, f"a {self.kind} cannot have faces")

        if self.kind == "silhouette":
            shp = self.image_shape
            try:
                ok = len(shp) == 2 and all(int(s) == s and s >= 1 for s in shp)
            except (TypeError, ValueError):
                ok = False
            if not ok:
                raise _fail(src, f"silhouette needs image_shape=(height, width), got {shp!r}")
            object.__setattr__(self, "image_shape", (int(shp[0]), int(shp[1])))
        elif self.image_shape is not None:
            raise _fail(src, f"only a silhouette has an image_shape, not a {self.kind}")

    @property
    def dim(self) -> int:
        """Number of coordinates per point: 2 or 3."""
        return int(self.points.shape[1])


def _check_points(src: str, pts: np.ndarray) -> None:
    """Raise ShapeError for empty, non-finite or degenerate (n, dim) points."""
    n, dim = pts.shape
    if n == 0:
        raise _fail(src, "empty: no points")
    bad = ~np.isfinite(pts).all(axis=1)
    if bad.any():
        first = int(np.flatnonzero(bad)[0])
        raise _fail(
            src,
            f"NaN or infinite coordinates in {int(bad.sum())} of {n} points "
            f"(first at point index {first})",
        )
    if n < dim + 1:
        raise _fail(src, f"degenerate: {n} point(s), a {dim}D shape needs at least {dim + 1}")
    centred = pts - pts.mean(axis=0)
    sv = np.linalg.svd(centred, compute_uv=False)
    tol = sv[0] * max(n, dim) * np.finfo(np.float64).eps
    rank = int((sv > tol).sum()) if sv[0] > 0 else 0
    if rank < dim:
        what = {0: "all points coincident", 1: "all points collinear", 2: "all points coplanar"}
        raise _fail(src, f"degenerate: {what[rank]} (rank {rank} < {dim} of the centred points)")


def _check_faces(src: str, faces, n_points: int) -> np.ndarray:
    """Return faces as (m, 3) int64 or raise ShapeError."""
    arr = np.asarray(faces)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise _fail(src, f"faces must be triangles of shape (n_faces, 3), got {arr.shape}")
    if arr.dtype.kind not in "iu":
        if arr.dtype.kind == "f" and np.isfinite(arr).all() and (arr == np.round(arr)).all():
            arr = arr.astype(np.int64)
        else:
            raise _fail(src, f"face indices must be integers, got dtype {arr.dtype}")
    out = np.array(arr, dtype=np.int64, order="C", copy=True)
    if out.size and (out.min() < 0 or out.max() >= n_points):
        bad = int(((out < 0) | (out >= n_points)).any(axis=1).sum())
        raise _fail(
            src,
            f"face indices out of range: {bad} face(s) use indices in "
            f"[{int(out.min())}, {int(out.max())}], valid is [0, {n_points - 1}]",
        )
    return out


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


def _existing_file(path: str | os.PathLike) -> tuple[Path, str]:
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
    p, ext = _existing_file(path)
    src = os.fspath(path)
    try:
        if ext in IMAGE_EXTENSIONS:
            shape = _read_silhouette(p, src)
        elif ext == ".csv":
            shape = Shape(_read_contour_csv(p, src), None, "contour", src)
        elif ext == ".xyz":
            shape = Shape(_read_xyz(p, src), None, "pointcloud", src)
        else:
            reader = {".ply": _read_ply, ".stl": _read_stl, ".obj": _read_obj, ".off": _read_off}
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


def _read_silhouette(p: Path, src: str) -> Shape:
    mask = _image_mask(p, src)
    component = _largest_component(mask, src)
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


_SPLIT = re.compile(r"[\s,]+")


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


def _trimesh_load(p: Path, src: str, file_type: str):
    import trimesh

    loaded = trimesh.load(str(p), file_type=file_type, process=False)
    if isinstance(loaded, trimesh.Scene):
        geoms = list(loaded.geometry.values())
        if not geoms:
            return np.zeros((0, 3)), None
        if len(geoms) != 1:
            raise _fail(src, f"file holds {len(geoms)} geometries, expected a single mesh")
        loaded = geoms[0]
    verts = np.asarray(loaded.vertices, dtype=np.float64)
    faces = getattr(loaded, "faces", None)
    if faces is not None:
        faces = np.asarray(faces)
    return verts, faces


def _ply_header(p: Path, src: str) -> dict[str, int]:
    """Element counts from a PLY header, e.g. {"vertex": 5355, "face": 9999}."""
    with open(p, "rb") as f:
        head = f.read(_PLY_HEADER_LIMIT)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        raise _fail(src, "unreadable or corrupt PLY file (no 'ply ... end_header' header)")
    counts: dict[str, int] = {}
    for line in head[:end].decode("ascii", errors="replace").splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[0] == "element":
            try:
                counts[parts[1]] = int(parts[2])
            except ValueError as exc:
                raise _fail(
                    src, f"unreadable or corrupt PLY file (bad header line {line!r})"
                ) from exc
    if "vertex" not in counts:
        raise _fail(src, "unreadable or corrupt PLY file (header has no 'element vertex')")
    return counts


def _read_ply(p: Path, src: str):
    counts = _ply_header(p, src)
    verts, faces = _trimesh_load(p, src, "ply")
    if len(verts) != counts["vertex"]:
        raise _fail(
            src,
            f"unreadable or corrupt PLY file: header declares {counts['vertex']} "
            f"vertices, read {len(verts)}",
        )
    n_read = 0 if faces is None else len(faces)
    if n_read < counts.get("face", 0):  # triangulating polygons can only add faces
        raise _fail(
            src,
            f"unreadable or corrupt PLY file: header declares {counts['face']} faces, "
            f"read {n_read} triangles",
        )
    return verts, faces


def _stl_binary_triangles(p: Path, src: str) -> int | None:
    """Triangle count of a binary STL, None for ASCII STL; ShapeError if it is neither."""
    size = p.stat().st_size
    with open(p, "rb") as f:
        head = f.read(84)
    if size >= 84:
        (n_tri,) = struct.unpack("<I", head[80:84])
        if size == 84 + 50 * n_tri:
            return n_tri
    if head.lstrip().lower().startswith(b"solid"):
        return None
    raise _fail(
        src,
        "unreadable or corrupt STL file (neither a binary STL of consistent "
        "size nor an ASCII STL starting with 'solid')",
    )


def _stl_count(p: Path, src: str) -> int:
    """Count the vertices trimesh returns for an STL with process=False (3 per triangle)."""
    n_tri = _stl_binary_triangles(p, src)
    if n_tri is not None:
        return 3 * n_tri
    with open(p, "rb") as f:
        return sum(1 for line in f if line.lstrip().lower().startswith(b"vertex"))


def _read_stl(p: Path, src: str):
    _stl_binary_triangles(p, src)
    return _trimesh_load(p, src, "stl")


def _obj_is_vertex(line: str) -> bool:
    return line.startswith("v ") or line.startswith("v\t")


def _read_obj(p: Path, src: str):
    verts: list[tuple[float, float, float]] = []
    tris: list[tuple[int, int, int]] = []
    with open(p, encoding="utf-8") as f:
        for number, raw in enumerate(f, start=1):
            line = raw.split("#", 1)[0].strip()
            if _obj_is_vertex(line):
                fields = line.split()[1:]
                if len(fields) < 3:
                    raise _fail(
                        src,
                        f"unreadable OBJ file: line {number}: vertex with "
                        f"{len(fields)} coordinate(s)",
                    )
                try:
                    verts.append((float(fields[0]), float(fields[1]), float(fields[2])))
                except ValueError as exc:
                    raise _fail(src, f"unreadable OBJ file: line {number}: {exc}") from exc
            elif line.startswith("f ") or line.startswith("f\t"):
                try:
                    idx = [int(tok.split("/", 1)[0]) for tok in line.split()[1:]]
                except ValueError as exc:
                    raise _fail(src, f"unreadable OBJ file: line {number}: {exc}") from exc
                if len(idx) < 3 or 0 in idx:
                    raise _fail(src, f"unreadable OBJ file: line {number}: bad face {line!r}")
                # 1-based; negative = relative to the vertices read so far
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                tris.extend((idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1))
    faces = np.array(tris, dtype=np.int64).reshape(-1, 3) if tris else None
    return np.array(verts, dtype=np.float64).reshape(-1, 3), faces


def _off_lines(p: Path) -> Iterator[str]:
    with open(p, encoding="utf-8") as f:
        for raw in f:
            line = raw.split("#", 1)[0].strip()
            if line:
                yield line


def _off_counts(lines: Iterator[str], src: str) -> tuple[int, int]:
    first = next(lines, None)
    if first is None or not first.split()[0].upper().endswith("OFF"):
        raise _fail(src, "unreadable or corrupt OFF file (missing 'OFF' header)")
    keyword, *rest = first.split()
    if keyword.upper().startswith(("4", "N")) and keyword.upper() not in ("NOFF",):
        raise _fail(src, f"unreadable OFF file: unsupported variant {keyword!r}")
    if not rest:
        counts_line = next(lines, None)
        rest = counts_line.split() if counts_line else []
    try:
        n_verts, n_faces = int(rest[0]), int(rest[1])
    except (IndexError, ValueError) as exc:
        raise _fail(src, "unreadable or corrupt OFF file (bad vertex/face counts)") from exc
    if n_verts < 0 or n_faces < 0:
        raise _fail(src, "unreadable or corrupt OFF file (negative counts)")
    return n_verts, n_faces


def _read_off(p: Path, src: str):
    lines = _off_lines(p)
    n_verts, n_faces = _off_counts(lines, src)
    verts = np.empty((n_verts, 3), dtype=np.float64)
    for k in range(n_verts):
        line = next(lines, None)
        if line is None:
            raise _fail(
                src, f"unreadable or corrupt OFF file: truncated, {k} of {n_verts} vertices"
            )
        verts[k] = [float(v) for v in line.split()[:3]]
    tris: list[tuple[int, int, int]] = []
    for k in range(n_faces):
        line = next(lines, None)
        if line is None:
            raise _fail(src, f"unreadable or corrupt OFF file: truncated, {k} of {n_faces} faces")
        fields = line.split()
        m = int(fields[0])
        if m < 3 or len(fields) < m + 1:
            raise _fail(src, f"unreadable or corrupt OFF file: bad face {line!r}")
        idx = [int(v) for v in fields[1 : m + 1]]
        tris.extend((idx[0], idx[j], idx[j + 1]) for j in range(1, m - 1))
    faces = np.array(tris, dtype=np.int64).reshape(-1, 3) if tris else None
    return verts, faces


def count_points(path: str | os.PathLike) -> int:
    """Count a shape file's points cheaply, without building the shape.

    Used at workflow DAG build time to pick the most complete sample as the template.

    Parameters
    ----------
    path : str or path-like
        Any file :func:`read_shape` accepts.

    Returns
    -------
    int
        PLY: the header's vertex count. OFF: the header's vertex count. OBJ: the number of
        ``v`` lines. STL: 3 x the number of triangles. CSV: the number of non-blank data
        rows. XYZ: the number of non-blank, non-comment lines. These equal
        ``len(read_shape(path).points)`` for valid files. Images: the number of pixels of the
        largest 8-connected foreground component (holes not filled), a measure of area, not
        the number of contour points.

    Raises
    ------
    ShapeError
        File not found, unknown extension, a header that cannot be parsed, or an image that
        cannot be read or has no foreground. The file body is not validated: use
        :func:`read_shape` for that.
    """
    p, ext = _existing_file(path)
    src = os.fspath(path)
    try:
        if ext in IMAGE_EXTENSIONS:
            return int(_largest_component(_image_mask(p, src), src).sum())
        if ext == ".ply":
            return _ply_header(p, src)["vertex"]
        if ext == ".off":
            return _off_counts(_off_lines(p), src)[0]
        if ext == ".obj":
            with open(p, encoding="utf-8") as f:
                return sum(1 for line in f if _obj_is_vertex(line.strip()))
        if ext == ".stl":
            return _stl_count(p, src)
        if ext == ".xyz":
            return sum(1 for _ in _xyz_lines(p))
        with open(p, newline="", encoding="utf-8-sig") as f:  # .csv
            reader = csv.reader(f)
            _contour_header(reader, src)
            return sum(1 for row in reader if any(c.strip() for c in row))
    except ShapeError:
        raise
    except Exception as exc:
        raise _fail(
            src, f"unreadable or corrupt {ext[1:].upper()} file ({type(exc).__name__}: {exc})"
        ) from exc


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
    if not np.all(np.isfinite(values)):
        raise _fail(path, "landmarks contain NaN or infinite coordinates")
    return values


def has_faces(path: str | os.PathLike) -> bool:
    """Whether a shape file holds triangles, read cheaply from its header or face lines.

    Parameters
    ----------
    path : str or path-like
        Any file :func:`read_shape` accepts.

    Returns
    -------
    bool
        PLY and OFF: a non-zero face count in the header; OBJ: at least one ``f`` line; STL:
        always; images, CSV contours and XYZ point clouds: never.

    Raises
    ------
    ShapeError
        As :func:`count_points`.
    """
    p, ext = _existing_file(path)
    src = os.fspath(path)
    if ext == ".ply":
        return _ply_header(p, src).get("face", 0) > 0
    if ext == ".off":
        return _off_counts(_off_lines(p), src)[1] > 0
    if ext == ".obj":
        with open(p, encoding="utf-8", errors="replace") as f:
            return any(line.startswith("f ") for line in f)
    return ext == ".stl"


# --------------------------------------------------------------------------------------------
# Writing
# --------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _atomic_open(path: str | os.PathLike) -> Iterator[BinaryIO]:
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


def _writable_points(path, points, dim: int, min_points: int = 1) -> np.ndarray:
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _fail(path, f"points are not numeric ({exc})") from exc
    if pts.ndim != 2 or pts.shape[1] != dim:
        raise _fail(path, f"points must have shape (n_points, {dim}), got {pts.shape}")
    if len(pts) < min_points:
        raise _fail(path, f"need at least {min_points} point(s) to write, got {len(pts)}")
    if not np.isfinite(pts).all():
        raise _fail(path, "NaN or infinite coordinates; refusing to write them")
    return pts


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
    pts = _writable_points(src, points, 3)
    tri = None
    if faces is not None:
        if np.size(faces) == 0:
            raise _fail(src, "faces is empty; pass faces=None to write a point cloud")
        tri = _check_faces(src, faces, len(pts))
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
    with _atomic_open(src) as f:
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
    pts = _writable_points(src, points, 2)
    lines = ["x,y"] + [f"{float(x)!r},{float(y)!r}" for x, y in pts]
    with _atomic_open(src) as f:
        f.write(("\n".join(lines) + "\n").encode("ascii"))


def write_silhouette(path: str | os.PathLike, contour, image_shape) -> None:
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
    pts = _writable_points(src, contour, 2, min_points=3)
    try:
        height, width = (int(s) for s in image_shape)
        ok = (height, width) == tuple(image_shape) and height > 0 and width > 0
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise _fail(src, f"image_shape must be (height, width) positive ints, got {image_shape!r}")
    img = np.zeros((height, width), dtype=np.uint8)
    rr, cc = polygon(pts[:, 1], pts[:, 0], shape=(height, width))
    if rr.size == 0:
        raise _fail(src, "contour covers no pixel centre inside the image; nothing to draw")
    img[rr, cc] = 255
    fmt = {".png": "PNG", ".gif": "GIF", ".bmp": "BMP", ".tif": "TIFF", ".tiff": "TIFF"}[ext]
    with _atomic_open(src) as f:
        Image.fromarray(img, mode="L").save(f, format=fmt)


def save_npz(path: str | os.PathLike, /, **arrays) -> None:
    """Save named plain arrays to a compressed ``.npz`` file, never pickling.

    Parameters
    ----------
    path : str or path-like
        Output file, written exactly at this path (no ``.npz`` is appended); parent folders are
        created; written atomically.
    **arrays : array_like
        Name -> array. Numeric, boolean, string or structured arrays without objects. Names
        become the keys of :func:`load_npz` (any name, including ``path`` and ``file``).

    Raises
    ------
    ShapeError
        If no arrays are given or an array holds Python objects (dtype object), which would
        need pickling. Nothing is written then.

    Notes
    -----
    Equivalent to ``np.savez_compressed`` (a ZIP of ``<name>.npy`` members, deflated) but
    with ``allow_pickle=False``; readable with ``np.load(path, allow_pickle=False)``.
    """
    src = os.fspath(path)
    if not arrays:
        raise _fail(src, "no arrays to save")
    plain = {}
    for name, value in arrays.items():
        arr = np.asanyarray(value)
        if isinstance(arr, np.ma.MaskedArray) or type(arr) is not np.ndarray:
            arr = np.asarray(arr)
        if arr.dtype.hasobject:
            raise _fail(
                src,
                f"array {name!r} has dtype {arr.dtype} holding Python objects; "
                "only plain arrays can be saved (no pickling)",
            )
        plain[name] = arr
    with _atomic_open(src) as f:
        with zipfile.ZipFile(f, mode="w", compression=zipfile.ZIP_DEFLATED) as zf:
            for name, arr in plain.items():
                with zf.open(f"{name}.npy", mode="w", force_zip64=True) as member:
                    np.lib.format.write_array(member, arr, allow_pickle=False)


def load_npz(path: str | os.PathLike, required: Iterable[str] = ()) -> dict[str, np.ndarray]:
    """Load every array of an ``.npz`` file (``allow_pickle=False``).

    Parameters
    ----------
    path : str or path-like
        An ``.npz`` archive, e.g. written by :func:`save_npz` or ``np.savez``.
    required : iterable of str, optional
        Keys that must be present (a single string counts as one key).

    Returns
    -------
    dict of str to ndarray
        All arrays of the archive, fully loaded (the file is closed).

    Raises
    ------
    ShapeError
        ``"<path>: file not found"``, an unreadable archive (not a ZIP/npz, or it holds object
        arrays that would need pickling), or ``"<path>: missing required array(s) ..."`` naming
        the missing keys and the keys found.
    """
    src = os.fspath(path)
    p = Path(src)
    if not p.exists():
        raise _fail(src, "file not found")
    if not p.is_file():
        raise _fail(src, "not a regular file")
    keys = (required,) if isinstance(required, str) else tuple(required)
    try:
        data = np.load(p, allow_pickle=False)
    except Exception as exc:
        raise _fail(src, f"unreadable or corrupt NPZ file ({type(exc).__name__}: {exc})") from exc
    if not isinstance(data, np.lib.npyio.NpzFile):
        raise _fail(src, "not an .npz archive (a single .npy array?)")
    try:
        with data:
            out = {k: data[k] for k in data.files}
    except Exception as exc:
        raise _fail(src, f"unreadable or corrupt NPZ file ({type(exc).__name__}: {exc})") from exc
    missing = [k for k in keys if k not in out]
    if missing:
        raise _fail(
            src,
            f"missing required array(s) {', '.join(missing)} "
            f"(found: {', '.join(sorted(out)) or 'none'})",
        )
    return out
