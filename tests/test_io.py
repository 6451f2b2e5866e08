import os
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
from PIL import Image
from scipy import ndimage

from intrashape.io import (
    Shape,
    ShapeError,
    count_points,
    load_npz,
    read_shape,
    save_npz,
    write_contour_csv,
    write_mesh,
    write_silhouette,
)

REPO = Path(__file__).resolve().parents[1]
FACES = REPO / "data" / "faces"
BUTTERFLIES = REPO / "data" / "butterflies"
SHARED = REPO.parent / "shared" / "data"
if not SHARED.is_dir():
    SHARED = Path("/work/shared/data")
KIMIA = SHARED / "kimia_lems" / "Kimia99" / "bunny04.png"
MOSQUITO = SHARED / "ktch_mosquito_wing_outlines_2d" / "data_outline_mosquito_wings.csv"


def raises(path, problem):
    """pytest.raises(ShapeError) whose message starts with the path and names the problem."""
    return pytest.raises(ShapeError, match="^" + re.escape(os.fspath(path)) + ": .*" + problem)


def signed_area(xy):
    x, y = xy[:, 0], xy[:, 1]
    return 0.5 * (np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def largest_component(mask):
    lab, n = ndimage.label(mask, structure=np.ones((3, 3)))
    sizes = np.bincount(lab.ravel())[1:]
    return lab == np.argmax(sizes) + 1


def assert_closed_contour(xy):
    steps = np.linalg.norm(np.diff(np.vstack([xy, xy[:1]]), axis=0), axis=1)
    assert steps.min() > 0.4  # no repeated points, in particular no repeated closing point
    assert steps.max() <= 1.0 + 1e-12  # neighbouring pixel-edge midpoints, closing step too


def tetra(seed=0):
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(6, 3)) / 3.0  # irrational-ish float64 values
    faces = np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]])
    return pts, faces  # vertices 4, 5 unreferenced on purpose


# ---------------------------------------------------------------- bundled real files


def test_face_ply_real_file():
    path = FACES / "f18.ply"
    shape = read_shape(path, need_faces=True)
    assert shape.kind == "mesh" and shape.dim == 3 and shape.source == str(path)
    assert shape.points.shape == (5355, 3) and shape.points.dtype == np.float64
    assert shape.faces.shape == (9999, 3) and shape.faces.dtype == np.int64
    assert shape.image_shape is None
    assert count_points(path) == 5355
    ref = trimesh.load(path, process=False)
    np.testing.assert_array_equal(shape.points, ref.vertices)
    np.testing.assert_array_equal(shape.faces, ref.faces)
    other = read_shape(FACES / "m66.ply")
    np.testing.assert_array_equal(other.faces, shape.faces)  # homologous: same triangles
    assert not shape.points.flags.writeable and not shape.faces.flags.writeable


@pytest.mark.parametrize("name", ["butterfly-1.gif", "butterfly-11.gif"])
def test_butterfly_gif_real_file(name):
    path = BUTTERFLIES / name
    shape = read_shape(path)
    with Image.open(path) as im:
        width, height = im.size
        mask = np.asarray(im.convert("L")) > 127  # provenance rule: 255 inside the shape
    assert shape.kind == "silhouette" and shape.dim == 2 and shape.faces is None
    assert shape.image_shape == (height, width)
    comp = largest_component(mask)
    assert count_points(path) == comp.sum()
    xy = shape.points
    assert_closed_contour(xy)
    area = signed_area(xy)
    assert area > 0  # counter-clockwise in (x, y)
    assert abs(area - comp.sum()) < 0.03 * comp.sum()
    rows, cols = np.nonzero(comp)
    assert xy[:, 0].min() == cols.min() - 0.5 and xy[:, 0].max() == cols.max() + 0.5
    assert xy[:, 1].min() == rows.min() - 0.5 and xy[:, 1].max() == rows.max() + 0.5


def test_butterfly_1_foreground_is_the_majority_value():
    # butterfly-1's shape covers more than half of the image: a "minority value" rule fails.
    path = BUTTERFLIES / "butterfly-1.gif"
    with Image.open(path) as im:
        mask = np.asarray(im.convert("L")) > 127
    assert mask.mean() > 0.5
    assert count_points(path) == largest_component(mask).sum()


def test_kimia_palette_png_real_file():
    if not KIMIA.exists():
        pytest.skip("shared Kimia data not available")
    with Image.open(KIMIA) as im:
        assert im.mode == "P"
        mask = np.asarray(im) > 0  # provenance rule: palette index 255 = shape
        height_width = (im.size[1], im.size[0])
    shape = read_shape(KIMIA)
    comp = largest_component(mask)
    assert shape.image_shape == height_width
    assert count_points(KIMIA) == comp.sum()
    assert abs(signed_area(shape.points) - comp.sum()) < 0.03 * comp.sum()
    assert_closed_contour(shape.points)


def test_mosquito_multispecimen_csv_is_rejected():
    if not MOSQUITO.exists():
        pytest.skip("shared mosquito data not available")
    with raises(MOSQUITO, "header must be exactly the columns x,y"):
        read_shape(MOSQUITO)


# ---------------------------------------------------------------- synthetic silhouettes


def _palette_image(index_mask, inverted=True):
    """A Kimia-like 'P' image: index 255 inside, palette inverted (shape renders black)."""
    im = Image.fromarray(np.where(index_mask, 255, 0).astype(np.uint8), mode="P")
    ramp = list(range(256))[::-1] if inverted else list(range(256))
    im.putpalette([v for g in ramp for v in (g, g, g)])
    return im


def test_silhouette_rules_largest_component_holes_and_8_connectivity(tmp_path):
    mask = np.zeros((30, 40), dtype=bool)
    mask[2:5, 5:10] = True  # small blob: not the largest
    mask[10:25, 10:30] = True  # large blob with a hole
    mask[14:18, 15:20] = False
    mask[25, 30] = mask[26, 31] = True  # diagonal tail, 8-connected to the large blob
    path = tmp_path / "synthetic.png"
    Image.fromarray(mask.astype(np.uint8) * 255).save(path)
    shape = read_shape(path)
    assert count_points(path) == 15 * 20 - 4 * 5 + 2
    filled = 15 * 20 + 2
    assert abs(signed_area(shape.points) - filled) < 2.0  # outer boundary only, hole ignored
    assert shape.points[:, 0].max() == 31.5 and shape.points[:, 1].max() == 26.5
    assert shape.points[:, 0].min() == 9.5 and shape.points[:, 1].min() == 9.5
    assert_closed_contour(shape.points)

    # the same shape as an inverted-palette image, and as black-on-white luminance
    pal = tmp_path / "palette.png"
    _palette_image(mask).save(pal)
    grey = tmp_path / "inverted.bmp"
    Image.fromarray((~mask).astype(np.uint8) * 255).save(grey)
    for other in (pal, grey):
        np.testing.assert_array_equal(read_shape(other).points, shape.points)


def test_multivalued_palette_uses_mid_grey_threshold(tmp_path):
    # Like Kimia fgen5cp.png: inverted palette, shape index 255 plus a faint anti-aliasing
    # fringe of low indices (rendered near white). Fringe below 50 % coverage is background.
    index = np.zeros((20, 20), dtype=np.uint8)
    index[5:15, 5:15] = 255
    index[4, 5:15] = 20  # faint fringe row, excluded
    index[15, 5:15] = 200  # strong fringe row, included
    index[0, 0] = 7  # a third value elsewhere makes the image multi-valued
    path = tmp_path / "fringe.png"
    im = Image.fromarray(index, mode="P")
    im.putpalette([v for g in range(255, -1, -1) for v in (g, g, g)])
    im.save(path)
    assert count_points(path) == 10 * 11
    ys = read_shape(path).points[:, 1]
    assert ys.min() == 4.5 and ys.max() == 15.5


def test_silhouette_round_trip_through_write_silhouette(tmp_path):
    shape = read_shape(BUTTERFLIES / "butterfly-11.gif")
    out = tmp_path / "out" / "b.png"
    write_silhouette(out, shape.points, shape.image_shape)
    with Image.open(out) as im:
        assert im.mode == "L" and im.size == shape.image_shape[::-1]
        written = np.asarray(im)
    assert set(np.unique(written)) == {0, 255}
    with Image.open(BUTTERFLIES / "butterfly-11.gif") as im:
        original = ndimage.binary_fill_holes(largest_component(np.asarray(im.convert("L")) > 127))
    inter = np.logical_and(written > 0, original).sum()
    union = np.logical_or(written > 0, original).sum()
    assert inter / union > 0.995
    back = read_shape(out)
    assert abs(signed_area(back.points) - signed_area(shape.points)) < 0.01 * signed_area(
        shape.points
    )


@pytest.mark.parametrize("ext", [".png", ".gif", ".bmp", ".tif"])
def test_write_silhouette_square_exact(tmp_path, ext):
    square = np.array([[4.5, 1.5], [9.5, 1.5], [9.5, 4.5], [4.5, 4.5]])  # x = col, y = row
    path = tmp_path / f"sq{ext}"
    write_silhouette(path, square, (8, 12))
    expected = np.zeros((8, 12), dtype=np.uint8)
    expected[2:5, 5:10] = 255
    with Image.open(path) as im:
        np.testing.assert_array_equal(np.asarray(im.convert("L")), expected)
    assert count_points(path) == 15
    back = read_shape(path).points
    assert len(back) == 2 * (5 + 3) and back[0].tolist() == [9.0, 4.5]
    assert signed_area(back) == 15 - 4 / 8  # marching squares cuts 1/8 pixel at each corner


# ---------------------------------------------------------------- meshes and point clouds


def test_write_mesh_round_trip_exact_and_readable_elsewhere(tmp_path):
    pts, faces = tetra()
    path = tmp_path / "sub" / "t.ply"
    write_mesh(path, pts, faces)
    shape = read_shape(path, need_faces=True)
    assert shape.kind == "mesh"
    np.testing.assert_array_equal(shape.points, pts)  # exact, unreferenced vertices kept
    np.testing.assert_array_equal(shape.faces, faces)
    assert count_points(path) == 6
    assert path.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    ref = trimesh.load(path, process=False)
    np.testing.assert_array_equal(ref.vertices, pts)
    assert [p.name for p in path.parent.iterdir()] == ["t.ply"]  # no temp file left


def test_write_mesh_readable_by_pymeshlab(tmp_path):
    pymeshlab = pytest.importorskip("pymeshlab")
    pts, faces = tetra(1)
    path = tmp_path / "t.ply"
    write_mesh(path, pts, faces)
    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    m = ms.current_mesh()
    assert m.vertex_number() == 6  # MeshLab keeps the unreferenced vertices too
    np.testing.assert_allclose(m.vertex_matrix(), pts, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(m.face_matrix(), faces)


def test_point_cloud_ply_round_trip_and_need_faces(tmp_path):
    pts, _ = tetra(2)
    path = tmp_path / "cloud.ply"
    write_mesh(path, pts)
    shape = read_shape(path)
    assert shape.kind == "pointcloud" and shape.faces is None
    np.testing.assert_array_equal(shape.points, pts)
    assert count_points(path) == 6
    with raises(path, "mesh with no faces where faces are needed"):
        read_shape(path, need_faces=True)


def test_obj_by_hand_keeps_unreferenced_vertices(tmp_path):
    path = tmp_path / "hand.obj"
    path.write_text(
        "# comment\no thing\nv 0 0 0\nv 9 9 9 0.5 0.5 0.5\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
        "vt 0 0\nvn 0 0 1\nf 1/1/1 3/1/1 4/1/1\nf 1//1 3//1 5//1 2//1\nf -5 -2 -1\n"
    )
    shape = read_shape(path)
    assert shape.kind == "mesh" and count_points(path) == 5
    np.testing.assert_array_equal(shape.points[1], [9, 9, 9])
    np.testing.assert_array_equal(shape.faces, [[0, 2, 3], [0, 2, 4], [0, 4, 1], [0, 3, 4]])


def test_obj_stl_off_exported_by_trimesh(tmp_path):
    box = trimesh.creation.box(extents=(1.0, 2.0, 3.0))
    obj = tmp_path / "box.obj"
    box.export(obj)
    shape = read_shape(obj, need_faces=True)
    assert count_points(obj) == len(shape.points) == len(box.vertices)
    np.testing.assert_allclose(shape.points, box.vertices)
    np.testing.assert_array_equal(shape.faces, box.faces)
    off = tmp_path / "box.off"
    box.export(off)
    shape = read_shape(off, need_faces=True)
    assert count_points(off) == len(box.vertices)
    np.testing.assert_allclose(shape.points, box.vertices)
    np.testing.assert_array_equal(shape.faces, box.faces)
    for file_type in ("stl", "stl_ascii"):
        stl = tmp_path / f"box_{file_type}.stl"
        box.export(stl, file_type=file_type)
        shape = read_shape(stl, need_faces=True)
        assert len(shape.faces) == 12 and count_points(stl) == len(shape.points) == 36
        np.testing.assert_allclose(shape.points[shape.faces], box.triangles, atol=1e-6)


def test_off_by_hand_with_comments_colours_and_quads(tmp_path):
    path = tmp_path / "hand.off"
    path.write_text(
        "COFF\n# a comment\n5 2 0\n0 0 0 255 0 0 255\n9 9 9 0 0 0 255\n1 0 0 0 0 0 255\n"
        "0 1 0 0 0 0 255\n0 0 1 0 0 0 255\n3 0 2 3\n4 0 2 4 3 10 20 30\n"
    )
    shape = read_shape(path)
    assert count_points(path) == 5 and shape.points.shape == (5, 3)
    np.testing.assert_array_equal(shape.faces, [[0, 2, 3], [0, 2, 4], [0, 4, 3]])
    cloud = tmp_path / "cloud.off"
    cloud.write_text("OFF 4 0 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
    assert read_shape(cloud).kind == "pointcloud"


def test_xyz_point_cloud_extra_columns_ignored(tmp_path):
    path = tmp_path / "p.xyz"
    pts, _ = tetra(3)
    lines = ["# x y z nx ny nz", ""] + [f"{x!r} {y!r}\t{z!r} 0 0 1" for x, y, z in pts.tolist()]
    path.write_text("\n".join(lines) + "\n")
    shape = read_shape(path)
    assert shape.kind == "pointcloud" and count_points(path) == 6
    np.testing.assert_array_equal(shape.points, pts)


# ---------------------------------------------------------------- contours, npz


def test_contour_csv_round_trip_exact(tmp_path):
    rng = np.random.default_rng(4)
    t = np.sort(rng.uniform(0, 2 * np.pi, 50))
    pts = np.column_stack([np.cos(t) * 1e3 / 7, np.sin(t) * 1e-5 / 3])
    path = tmp_path / "c.csv"
    write_contour_csv(path, pts)
    assert path.read_text().splitlines()[0] == "x,y"
    shape = read_shape(path)
    assert shape.kind == "contour" and shape.dim == 2 and count_points(path) == 50
    np.testing.assert_array_equal(shape.points, pts)


def test_contour_csv_column_order_and_blank_rows(tmp_path):
    path = tmp_path / "yx.csv"
    path.write_text(" Y , X \n1,0\n\n0,1\n0,0\n")
    np.testing.assert_array_equal(read_shape(path).points, [[0, 1], [1, 0], [0, 0]])
    assert count_points(path) == 3


def test_npz_round_trip_and_required(tmp_path):
    arrays = {
        "points": np.arange(12.0).reshape(4, 3) / 7,
        "mask": np.array([True, False]),
        "names": np.array(["a", "bb"]),
        "file": np.int64(3),
        "path": np.zeros((0, 2)),
    }
    path = tmp_path / "x" / "a.npz"
    save_npz(path, **arrays)
    assert path.exists() and zipfile.is_zipfile(path)
    out = load_npz(path, required=("points", "mask"))
    assert set(out) == set(arrays)
    for k, v in arrays.items():
        np.testing.assert_array_equal(out[k], v)
        assert out[k].dtype == np.asarray(v).dtype
    with np.load(path, allow_pickle=False) as data:
        np.testing.assert_array_equal(data["points"], arrays["points"])
    with raises(path, r"missing required array\(s\) faces, omega \(found: "):
        load_npz(path, required=("points", "faces", "omega"))
    with raises(path, "missing required array"):
        load_npz(path, required="faces")


def test_save_npz_rejects_object_arrays_and_keeps_old_file(tmp_path):
    path = tmp_path / "a.npz"
    save_npz(path, a=np.ones(3))
    before = path.read_bytes()
    with raises(path, "'bad' has dtype object"):
        save_npz(path, a=np.ones(3), bad=np.array([1, "x", None], dtype=object))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["a.npz"]
    with raises(tmp_path / "none.npz", "no arrays"):
        save_npz(tmp_path / "none.npz")


def test_load_npz_refuses_pickles_and_non_npz(tmp_path):
    pickled = tmp_path / "p.npz"
    np.savez(pickled, obj=np.array([{"a": 1}], dtype=object))
    with raises(pickled, "unreadable or corrupt NPZ"):
        load_npz(pickled)
    npy = tmp_path / "single.npz"
    with open(npy, "wb") as f:
        np.save(f, np.ones(3))
    with raises(npy, "not an .npz archive"):
        load_npz(npy)
    with raises(tmp_path / "missing.npz", "file not found"):
        load_npz(tmp_path / "missing.npz")


# ---------------------------------------------------------------- bad inputs


def test_missing_file(tmp_path):
    path = tmp_path / "nope.ply"
    with raises(path, "file not found"):
        read_shape(path)
    with raises(path, "file not found"):
        count_points(path)


def test_unknown_extension(tmp_path):
    path = tmp_path / "shape.vtk"
    path.write_text("# vtk DataFile Version 3.0\n")
    with raises(path, "unknown extension '.vtk'"):
        read_shape(path)
    with raises(path, "unknown extension"):
        count_points(path)


def test_truncated_ply(tmp_path):
    path = tmp_path / "truncated.ply"
    data = (FACES / "f18.ply").read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with raises(path, "unreadable or corrupt PLY"):
        read_shape(path)
    assert count_points(path) == 5355  # header only: cheap, body not validated


def test_truncated_ascii_ply_faces(tmp_path):
    path = tmp_path / "cut.ply"
    path.write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n"
    )
    with raises(path, "unreadable or corrupt PLY"):
        read_shape(path)


def test_random_bytes_ply_and_png(tmp_path):
    rng = np.random.default_rng(5)
    for name in ("random.ply", "random.png", "random.stl", "random.obj"):
        path = tmp_path / name
        path.write_bytes(rng.integers(0, 256, 3000, dtype=np.uint8).tobytes())
        with raises(path, "unreadable or corrupt"):
            read_shape(path)
    with raises(tmp_path / "random.ply", "unreadable or corrupt PLY"):
        count_points(tmp_path / "random.ply")


def test_garbage_csv(tmp_path):
    path = tmp_path / "garbage.csv"
    path.write_text("lorem ipsum dolor\nsit amet\n")
    with raises(path, "header must be exactly the columns x,y"):
        read_shape(path)
    with raises(path, "header must be exactly the columns x,y"):
        count_points(path)
    extra = tmp_path / "extra.csv"
    extra.write_text("x,y,z\n0,0,0\n")
    with raises(extra, "header must be exactly the columns x,y"):
        read_shape(extra)
    words = tmp_path / "words.csv"
    words.write_text("x,y\n0,0\n1,one\n")
    with raises(words, "line 3"):
        read_shape(words)
    ragged = tmp_path / "ragged.csv"
    ragged.write_text("x,y\n0,0\n1,2,3\n")
    with raises(ragged, "line 3 has 3 fields"):
        read_shape(ragged)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00\x81" * 100)
    with raises(binary, "unreadable or corrupt CSV"):
        read_shape(binary)


def test_corrupt_xyz_and_off(tmp_path):
    xyz = tmp_path / "short.xyz"
    xyz.write_text("0 0 0\n1 1\n")
    with raises(xyz, "line 2 has 2 value"):
        read_shape(xyz)
    off = tmp_path / "short.off"
    off.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n")
    with raises(off, "truncated"):
        read_shape(off)
    noheader = tmp_path / "noheader.off"
    noheader.write_text("4 1 0\n")
    with raises(noheader, "missing 'OFF' header"):
        count_points(noheader)


def test_empty_files(tmp_path):
    csv_path = tmp_path / "empty.csv"
    csv_path.write_text("x,y\n")
    with raises(csv_path, "empty: no points"):
        read_shape(csv_path)
    assert count_points(csv_path) == 0
    xyz = tmp_path / "empty.xyz"
    xyz.write_text("# nothing\n")
    with raises(xyz, "empty: no points"):
        read_shape(xyz)
    blank = tmp_path / "blank.csv"
    blank.write_text("")
    with raises(blank, "empty"):
        read_shape(blank)
    ply = tmp_path / "empty.ply"
    ply.write_text(
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n"
    )
    with raises(ply, "empty: no points"):
        read_shape(ply)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf"])
def test_nan_or_infinite_coordinates(tmp_path, bad):
    path = tmp_path / "bad.csv"
    path.write_text(f"x,y\n0,0\n1,0\n{bad},1\n0,1\n")
    with raises(path, r"NaN or infinite coordinates in 1 of 4 points \(first at point index 2\)"):
        read_shape(path)
    obj = tmp_path / "bad.obj"
    obj.write_text(f"v 0 0 0\nv 1 0 0\nv 0 1 {bad}\nv 0 0 1\nf 1 2 3\n")
    with raises(obj, "NaN or infinite"):
        read_shape(obj)


def test_degenerate_shapes(tmp_path):
    two = tmp_path / "two.csv"
    two.write_text("x,y\n0,0\n1,1\n")
    with raises(two, "degenerate: 2 point"):
        read_shape(two)
    line = tmp_path / "line.csv"
    line.write_text("x,y\n0,0\n1,1\n2,2\n3,3\n")
    with raises(line, "degenerate: all points collinear"):
        read_shape(line)
    same = tmp_path / "same.xyz"
    same.write_text("1 2 3\n" * 5)
    with raises(same, "degenerate: all points coincident"):
        read_shape(same)
    flat = tmp_path / "flat.xyz"
    flat.write_text("0 0 5\n1 0 5\n0 1 5\n1 1 5\n")
    with raises(flat, "degenerate: all points coplanar"):
        read_shape(flat)
    line3 = tmp_path / "line3.ply"
    write_mesh(line3, np.outer(np.arange(5.0), [1.0, 2.0, 3.0]), [[0, 1, 2]])
    with raises(line3, "degenerate: all points collinear"):
        read_shape(line3)


@pytest.mark.parametrize("value", [0, 255])
def test_image_without_foreground(tmp_path, value):
    path = tmp_path / f"blank{value}.png"
    Image.fromarray(np.full((10, 12), value, dtype=np.uint8)).save(path)
    with raises(path, "image has no foreground"):
        read_shape(path)
    with raises(path, "image has no foreground"):
        count_points(path)


def test_need_faces_on_contour_silhouette_and_pointcloud(tmp_path):
    path = tmp_path / "c.csv"
    write_contour_csv(path, [[0, 0], [1, 0], [0, 1]])
    with raises(path, "mesh with no faces where faces are needed"):
        read_shape(path, need_faces=True)
    gif = BUTTERFLIES / "butterfly-2.gif"
    with raises(gif, "mesh with no faces where faces are needed"):
        read_shape(gif, need_faces=True)
    xyz = tmp_path / "p.xyz"
    xyz.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 1\n")
    with raises(xyz, "mesh with no faces where faces are needed"):
        read_shape(xyz, need_faces=True)


def test_face_indices_out_of_range(tmp_path):
    ply = tmp_path / "bad.ply"
    ply.write_text(
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 2\n3 0 1 7\n"
    )
    with raises(ply, r"face indices out of range: 1 face\(s\) .* valid is \[0, 3\]"):
        read_shape(ply)
    obj = tmp_path / "bad.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 99\n")
    with raises(obj, "face indices out of range"):
        read_shape(obj)
    off = tmp_path / "bad.off"
    off.write_text("OFF\n4 1 0\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 1 -1\n")
    with raises(off, "face indices out of range"):
        read_shape(off)


def test_writers_validate_before_writing(tmp_path):
    pts, faces = tetra()
    path = tmp_path / "w.ply"
    with raises(path, "face indices out of range"):
        write_mesh(path, pts, [[0, 1, 6]])
    with raises(path, "NaN or infinite"):
        write_mesh(path, np.vstack([pts, [np.nan, 0, 0]]))
    with raises(path, r"points must have shape \(n_points, 3\)"):
        write_mesh(path, pts[:, :2])
    with raises(path, "faces is empty"):
        write_mesh(path, pts, np.zeros((0, 3), dtype=int))
    csv_path = tmp_path / "w.csv"
    with raises(csv_path, r"points must have shape \(n_points, 2\)"):
        write_contour_csv(csv_path, pts)
    png = tmp_path / "w.png"
    with raises(png, "image_shape must be"):
        write_silhouette(png, [[0, 0], [5, 0], [0, 5]], (10,))
    with raises(png, "covers no pixel centre"):
        write_silhouette(png, [[0.1, 0.1], [0.2, 0.1], [0.1, 0.2]], (10, 10))
    with raises(tmp_path / "w.jpg", "unknown image extension"):
        write_silhouette(tmp_path / "w.jpg", [[0, 0], [5, 0], [0, 5]], (10, 10))
    assert list(tmp_path.iterdir()) == []


def test_shape_record_validation():
    pts, faces = tetra()
    shape = Shape(pts, faces, "mesh", "memory")
    assert shape.dim == 3 and shape.faces.dtype == np.int64
    with pytest.raises(ShapeError, match="^memory: a contour cannot have faces"):
        Shape(pts[:, :2], faces, "contour", "memory")
    with pytest.raises(ShapeError, match=r"^memory: points must have shape \(n_points, 2\)"):
        Shape(pts, None, "silhouette", "memory", image_shape=(4, 4))
    with pytest.raises(ShapeError, match="^memory: silhouette needs image_shape"):
        Shape(pts[:, :2], None, "silhouette", "memory")
    with pytest.raises(ShapeError, match="^memory: mesh with no faces"):
        Shape(pts, None, "mesh", "memory")
    with pytest.raises(ShapeError, match="^memory: silhouette needs image_shape"):
        Shape(pts[:, :2], None, "silhouette", "memory", image_shape=("a", "b"))
    with pytest.raises(ShapeError, match="^memory: unknown shape kind"):
        Shape(pts, None, "volume", "memory")
    assert issubclass(ShapeError, ValueError)
