"""Tests of intrashape.figures: every plot writes a readable, non-blank PNG; bad input fails."""

from pathlib import Path

import matplotlib
import numpy as np
import pandas as pd
import pytest
import trimesh
from PIL import Image
from scipy.cluster import hierarchy

from intrashape import figures

DATA = Path(__file__).resolve().parents[1] / "data"


def _circles(n_samples, n_points=60, seed=0):
    """Seeded circle-ish 2D contours in image coordinates (x = column, y = row)."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 2 * np.pi, n_points, endpoint=False)
    out = []
    for _ in range(n_samples):
        r = 1 + 0.15 * np.sin(3 * t + rng.uniform(0, 6)) + 0.02 * rng.standard_normal(n_points)
        out.append(np.column_stack([r * np.cos(t), r * np.sin(t)]) + rng.normal(0, 0.05, 2))
    return np.stack(out)


@pytest.fixture(scope="module")
def sphere():
    mesh = trimesh.creation.icosphere(subdivisions=2)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=np.int64)


@pytest.fixture(scope="module")
def face():
    mesh = trimesh.load(DATA / "faces" / "f18.ply", process=False)
    pts = np.asarray(mesh.vertices, dtype=float)
    pts = pts - pts.mean(0)
    return pts / np.sqrt((pts**2).sum(1).mean()), np.asarray(mesh.faces, dtype=np.int64)


def _hole(points, radius, centre_index=0):
    return np.linalg.norm(points - points[centre_index], axis=1) > radius


def _check_png(path, min_size=(200, 150), min_colours=8):
    path = Path(path)
    assert path.is_file()
    assert path.stat().st_size < 1_000_000
    with Image.open(path) as im:
        im.load()
        assert im.format == "PNG"
        rgb = np.asarray(im.convert("RGB"))
    h, w = rgb.shape[:2]
    assert w >= min_size[0] and h >= min_size[1], (w, h)
    assert w <= 6000 and h <= 6000, (w, h)
    assert rgb.std() > 5
    packed = (
        (rgb[..., 0].astype(np.int32) << 16) | (rgb[..., 1].astype(np.int32) << 8) | rgb[..., 2]
    )
    n_colours = len(np.unique(packed))
    assert n_colours > min_colours, n_colours
    return rgb


def test_backend_is_agg():
    assert matplotlib.get_backend().lower() == "agg"


def test_dendrogram(tmp_path):
    rng = np.random.default_rng(1)
    x = np.vstack([rng.normal(0, 1, (5, 4)), rng.normal(6, 1, (5, 4))])
    Z = hierarchy.linkage(x, "average")
    clusters = hierarchy.fcluster(Z, 2, "maxclust")
    ids = [f"s{i}" for i in range(10)]
    rgb = _check_png(
        figures.plot_dendrogram(Z, ids, tmp_path / "d.png", cut_height=4.0, clusters=clusters)
    )
    # two cluster colours (tab10 blue and orange) appear in the drawing
    blue = np.all(np.abs(rgb.astype(int) - [31, 119, 180]) < 30, axis=2).sum()
    orange = np.all(np.abs(rgb.astype(int) - [255, 127, 14]) < 30, axis=2).sum()
    assert blue > 50 and orange > 50
    _check_png(figures.plot_dendrogram(Z, ids, tmp_path / "d2.png", orientation="left"))
    hurt = np.zeros(10, bool)
    hurt[[1, 7]] = True
    _check_png(
        figures.plot_dendrogram(Z, ids, tmp_path / "d3.png", clusters=clusters, damaged=hurt)
    )
    with pytest.raises(ValueError, match="damaged"):
        figures.plot_dendrogram(Z, ids, tmp_path / "bad.png", damaged=hurt[:-1])
    with pytest.raises(ValueError, match="labels"):
        figures.plot_dendrogram(Z, ids[:-1], tmp_path / "bad.png")
    with pytest.raises(ValueError, match="clusters"):
        figures.plot_dendrogram(Z, ids, tmp_path / "bad.png", clusters=clusters[:-1])
    with pytest.raises(ValueError, match="linkage"):
        figures.plot_dendrogram(np.zeros((3, 3)), ids[:4], tmp_path / "bad.png")


def test_gallery_mesh_hole_visible(tmp_path, face):
    pts, faces = face
    rng = np.random.default_rng(2)
    n = 2
    obs = np.stack([pts + 0.003 * rng.standard_normal(pts.shape) for _ in range(n)])
    front = int(np.argmax(pts[:, 2]))  # nose tip, facing the viewer
    masks = np.stack([_hole(pts, 0.35, front)] * n)
    obs[~masks] = obs[~masks] * [1, 1, 0] + [0, 0, -5]  # substituted far behind
    out = figures.plot_cluster_gallery(
        ["a", "b"], obs, masks, obs.copy(), tmp_path / "g.png", faces=faces, title="cluster"
    )
    rgb = _check_png(out, min_colours=50)
    # The hole shows the white background inside the face in the top row, not in the bottom.
    h = rgb.shape[0]
    top, bottom = rgb[: h // 2], rgb[h // 2 :]
    white = lambda a: np.all(a > 250, axis=2)  # noqa: E731
    # compare white pixels within the face's bounding box: the top row has the extra hole
    assert white(top).sum() > white(bottom).sum() + 500


def test_gallery_wraps_and_2d(tmp_path):
    c = _circles(5)
    masks = np.ones(c.shape[:2], bool)
    masks[:, 10:20] = False
    out = figures.plot_cluster_gallery(
        [f"b{i}" for i in range(5)], c, masks, c, tmp_path / "g2.png", max_columns=2
    )
    rgb = _check_png(out)
    assert rgb.shape[0] > rgb.shape[1] * 2  # 3 row pairs of 2 columns: tall figure
    # red null points are drawn
    red = (rgb[..., 0] > 180) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    assert red.sum() > 20


def _green(rgb):
    """Greenish pixels: the fill of the truth row (engine.TRUTH_RGB)."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    return (g > r + 15) & (g > b + 15)


def test_gallery_marks_damaged_and_draws_truth_row(tmp_path):
    c = _circles(3)
    masks = np.ones(c.shape[:2], bool)
    masks[0, 10:20] = False
    plain = _check_png(
        figures.plot_cluster_gallery(["a", "b", "c"], c, masks, c, tmp_path / "p.png")
    )
    out = figures.plot_cluster_gallery(
        ["a", "b", "c"],
        c,
        masks,
        c,
        tmp_path / "t.png",
        damaged=np.array([True, False, False]),
        truth=[(c[0] * 1.05, None), None, None],
        restored_label="exported",
    )
    rgb = _check_png(out)
    assert rgb.shape[0] > plain.shape[0] + 100  # a third row: the truth
    assert _green(rgb).sum() > 200 and _green(plain).sum() == 0
    with pytest.raises(ValueError, match="truth"):
        figures.plot_cluster_gallery(["a", "b", "c"], c, masks, c, tmp_path / "x.png", truth=[None])
    with pytest.raises(ValueError, match="damaged"):
        figures.plot_cluster_gallery(
            ["a", "b", "c"], c, masks, c, tmp_path / "x.png", damaged=np.array([1, 0, 0])
        )


def test_gallery_truth_mesh_with_its_own_triangles(tmp_path, sphere):
    pts, faces = sphere
    obs = np.stack([pts, pts])
    masks = np.ones(obs.shape[:2], bool)
    big = trimesh.creation.icosphere(subdivisions=3)
    out = figures.plot_cluster_gallery(
        ["p", "q"],
        obs,
        masks,
        obs,
        tmp_path / "m.png",
        faces=faces,
        truth=[None, (np.asarray(big.vertices), np.asarray(big.faces))],
    )
    _check_png(out)


def test_gallery_cloud_and_side(tmp_path, sphere):
    pts, faces = sphere
    masks = np.stack([pts[:, 0] < 0.5, pts[:, 1] < 0.5])
    obs = np.stack([pts, pts])
    _check_png(figures.plot_cluster_gallery(["p", "q"], obs, masks, obs, tmp_path / "c.png"))
    _check_png(
        figures.plot_cluster_gallery(
            ["p", "q"],
            obs,
            masks,
            obs,
            tmp_path / "s.png",
            faces=faces,
            view="side",
            null_style="red",
        )
    )


def test_gallery_bad_inputs(tmp_path, sphere):
    pts, faces = sphere
    obs = np.stack([pts, pts])
    masks = np.ones(obs.shape[:2], bool)
    with pytest.raises(ValueError, match="restored"):
        figures.plot_cluster_gallery(["a", "b"], obs, masks, obs[:, :-1], tmp_path / "x.png")
    with pytest.raises(ValueError, match="masks"):
        figures.plot_cluster_gallery(["a", "b"], obs, masks[:, :-1], obs, tmp_path / "x.png")
    with pytest.raises(ValueError, match="masks"):
        figures.plot_cluster_gallery(["a", "b"], obs, masks.astype(int), obs, tmp_path / "x.png")
    with pytest.raises(ValueError, match="sample_ids"):
        figures.plot_cluster_gallery(["a"], obs, masks, obs, tmp_path / "x.png")
    with pytest.raises(ValueError, match="faces"):
        figures.plot_cluster_gallery(
            ["a", "b"], obs, masks, obs, tmp_path / "x.png", faces=faces + len(pts)
        )
    with pytest.raises(ValueError, match="view"):
        figures.plot_cluster_gallery(["a", "b"], obs, masks, obs, tmp_path / "x.png", view="top")
    with pytest.raises(ValueError, match="2D"):
        c = _circles(2)
        figures.plot_cluster_gallery(
            ["a", "b"], c, np.ones(c.shape[:2], bool), c, tmp_path / "x.png", faces=faces
        )
    assert not (tmp_path / "x.png").exists()


def test_restoration_summary(tmp_path):
    rng = np.random.default_rng(3)
    ids = [f"s{i}" for i in range(7)]
    flagged = np.array([0, 0, 1, 0, 0, 1, 0], bool)
    rgb = _check_png(
        figures.plot_restoration_summary(
            ids, rng.random(7) * 0.5, rng.random(7), flagged, tmp_path / "r.png"
        )
    )
    red = (rgb[..., 0] > 180) & (rgb[..., 1] < 80) & (rgb[..., 2] < 80)
    assert red.sum() > 100
    hurt = np.array([1, 0, 0, 0, 0, 1, 0], bool)
    _check_png(
        figures.plot_restoration_summary(
            ids, rng.random(7) * 0.5, rng.random(7), flagged, tmp_path / "d.png", damaged=hurt
        )
    )
    with pytest.raises(ValueError, match="damaged"):
        figures.plot_restoration_summary(
            ids, rng.random(7), rng.random(7), flagged, tmp_path / "x.png", damaged=hurt[:2]
        )
    with pytest.raises(ValueError, match="residual"):
        figures.plot_restoration_summary(
            ids, rng.random(7), rng.random(6), flagged, tmp_path / "x.png"
        )
    with pytest.raises(ValueError, match="flagged"):
        figures.plot_restoration_summary(
            ids, rng.random(7), rng.random(7), flagged[:3], tmp_path / "x.png"
        )
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        figures.plot_restoration_summary(
            ids, rng.random(7) + 1, rng.random(7), flagged, tmp_path / "x.png"
        )


def test_confidence(tmp_path, face):
    pts, faces = face
    conf = np.clip(1 - np.linalg.norm(pts - pts[np.argmax(pts[:, 2])], axis=1), 0, 1)
    rgb = _check_png(
        figures.plot_confidence(pts, conf, tmp_path / "c3.png", faces=faces, title="conf"),
        min_colours=50,
    )
    # viridis yellow (high confidence) and purple (low) both present
    yellow = (rgb[..., 0] > 150) & (rgb[..., 1] > 150) & (rgb[..., 2] < 90)
    assert yellow.sum() > 30
    c = _circles(1, 200)[0]
    _check_png(figures.plot_confidence(c, np.linspace(0, 1, 200), tmp_path / "c2.png"))
    _check_png(figures.plot_confidence(pts, conf, tmp_path / "cp.png"))  # point cloud
    with pytest.raises(ValueError, match="confidence"):
        figures.plot_confidence(pts, conf[:-1], tmp_path / "x.png", faces=faces)
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        figures.plot_confidence(pts, conf + 2, tmp_path / "x.png", faces=faces)


def test_verification_bars(tmp_path):
    rng = np.random.default_rng(4)
    table = pd.DataFrame(
        [(f"s{i}", m, rng.random()) for i in range(6) for m in ("RPCA", "masked RPCA")],
        columns=["sample", "method", "error"],
    )
    _check_png(figures.plot_verification_bars(table, tmp_path / "b.png"))
    with pytest.raises(ValueError, match="error"):
        figures.plot_verification_bars(table.drop(columns="error"), tmp_path / "x.png")
    with pytest.raises(ValueError, match="repeated"):
        figures.plot_verification_bars(pd.concat([table, table.iloc[:1]]), tmp_path / "x.png")
    with pytest.raises(ValueError, match="DataFrame"):
        figures.plot_verification_bars(table.to_numpy(), tmp_path / "x.png")


def test_verification_overview(tmp_path, sphere):
    pts, faces = sphere
    mask = pts[:, 2] < 0.3
    rows = [[(pts, None), (pts, mask), (pts * 0.9, None), (pts, None)] for _ in range(2)]
    titles = ["original", "input", "RPCA", "ours"]
    _check_png(
        figures.plot_verification_overview(
            rows, tmp_path / "o.png", faces=faces, column_titles=titles
        ),
        min_colours=30,
    )
    c = _circles(1)[0]
    m2 = np.ones(len(c), bool)
    m2[:15] = False
    _check_png(
        figures.plot_verification_overview([[(c, None), (c, m2), (c, None)]], tmp_path / "o2.png")
    )
    with pytest.raises(ValueError, match="rows\\[1\\]"):
        figures.plot_verification_overview([rows[0], rows[1][:3]], tmp_path / "x.png")
    with pytest.raises(ValueError, match="column_titles"):
        figures.plot_verification_overview(rows, tmp_path / "x.png", column_titles=titles[:2])
    with pytest.raises(ValueError, match="mask"):
        figures.plot_verification_overview([[(pts, mask[:-1])]], tmp_path / "x.png")


def test_parameter_study(tmp_path, sphere):
    pts, faces = sphere
    rng = np.random.default_rng(5)
    R = np.stack(
        [[pts + s * 0.05 * rng.standard_normal(pts.shape) for _ in range(2)] for s in (0, 1)]
    )
    out = figures.plot_parameter_study(
        [2.0, 1.0],
        R,
        tmp_path / "p.png",
        faces=faces,
        sample_ids=["a", "b"],
        inputs=R[0],
        input_masks=np.ones(R.shape[1:3], bool),
    )
    rgb = _check_png(out, min_colours=30)
    assert rgb.shape[0] > rgb.shape[1]  # 3 rows x 2 columns
    c = _circles(2)
    _check_png(figures.plot_parameter_study([1.0], c[None], tmp_path / "p2.png"))
    with pytest.raises(ValueError, match="c_values"):
        figures.plot_parameter_study([1.0, 2.0, 3.0], R, tmp_path / "x.png", faces=faces)
    with pytest.raises(ValueError, match="restorations"):
        figures.plot_parameter_study([1.0], R[0], tmp_path / "x.png")


def test_error_curve(tmp_path):
    c = np.array([0.5, 1.0, 1.6, 2.0])
    errors = np.array([[0.4, 0.2, 0.25, 0.3], [0.5, 0.45, 0.3, 0.35]])
    _check_png(
        figures.plot_error_curve(
            c, errors, tmp_path / "e.png", labels=["a", "b"], spread=0.05 * np.ones_like(errors)
        )
    )
    _check_png(figures.plot_error_curve(c, errors[0], tmp_path / "e1.png"))
    with pytest.raises(ValueError, match="errors"):
        figures.plot_error_curve(c, errors[:, :3], tmp_path / "x.png")
    with pytest.raises(ValueError, match="labels"):
        figures.plot_error_curve(c, errors, tmp_path / "x.png", labels=["a"])


def test_draw_shape_y_down_for_2d():
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    figures.draw_shape(ax, _circles(1)[0])
    y0, y1 = ax.get_ylim()
    plt.close(fig)
    assert y0 > y1  # image coordinates: y axis inverted


def test_group_figures(tmp_path, face):
    """Figs. 15-17: members above representatives, dendrogram, site map (outlier in black)."""
    points, faces = face
    rng = np.random.default_rng(0)
    groups = ["A", "A", "B", "B", "C"]
    members = np.array([points + rng.normal(scale=0.005, size=points.shape) for _ in groups])
    observed = np.ones(members.shape[:2], bool)
    observed[0] = _hole(points, 0.5)  # a damaged member
    reps = np.array([members[:2].mean(0), members[2:4].mean(0), members[4]])
    labels = np.array([1, 2, 0])  # C is the outlier
    assert figures.groups.cluster_colours(labels)[2] == "#000000"
    _check_png(
        figures.plot_group_members(
            members,
            observed,
            groups,
            reps,
            ["A", "B", "C"],
            labels,
            tmp_path / "m.png",
            faces=faces,
            damaged=np.array([True, False, False, False, False]),
        )
    )
    linkage = hierarchy.linkage(np.array([[0.0], [1.0], [9.0]]), "average")
    _check_png(
        figures.plot_group_dendrogram(
            linkage,
            ["A", "B", "C"],
            labels,
            tmp_path / "d.png",
            cut_height=2.0,
            outlier_threshold=5.0,
        )
    )
    _check_png(
        figures.plot_site_map(
            [0, 10, np.nan], [0, 5, np.nan], ["A", "B", "C"], labels, tmp_path / "s.png"
        )
    )


def test_matching_draws_both_shapes_and_the_pairs(tmp_path):
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    template = np.column_stack([np.cos(t), np.sin(t)])
    sample = np.column_stack([1.3 * np.cos(t + 0.02), 0.8 * np.sin(t + 0.02)]) + 0.1
    partners = np.column_stack([1.3 * np.cos(t), 0.8 * np.sin(t)]) + 0.1
    observed = np.ones(80, bool)
    observed[:8] = False
    rgb = _check_png(
        figures.plot_matching(
            template, sample, partners, observed, tmp_path / "m.png", names=("t", "s")
        )
    )
    assert rgb.shape[1] > 2.5 * rgb.shape[0]  # five panels side by side
    blue = np.all(np.abs(rgb.astype(int) - [31, 119, 180]) < 30, axis=2).sum()
    red = np.all(np.abs(rgb.astype(int) - [214, 39, 40]) < 30, axis=2).sum()
    assert blue > 100 and red > 100
    with pytest.raises(ValueError, match="partners"):
        figures.plot_matching(template, sample, partners[:5], observed, tmp_path / "x.png")


def test_matching_3d_mesh(tmp_path, sphere):
    pts, faces = sphere
    obs = pts[:, 0] < 0.7
    out = figures.plot_matching(
        pts,
        pts * 1.1,
        pts * 1.05,
        obs,
        tmp_path / "m3.png",
        template_faces=faces,
        sample_faces=faces,
    )
    _check_png(out)


def test_a_large_cluster_figure_shows_its_damaged_members_first():
    from intrashape.stages.report import gallery_members

    marked = np.zeros(160, bool)
    marked[[9, 19, 150, 159]] = True
    keep = gallery_members(marked, 24)
    assert len(keep) == 24 and {9, 19, 150, 159} <= set(keep.tolist())
    assert list(keep) == sorted(keep) and set(keep[:20].tolist()) <= set(range(24))
    assert list(gallery_members(np.ones(30, bool), 24)) == list(range(24))
    assert list(gallery_members(np.zeros(5, bool), 24)) == list(range(5))
