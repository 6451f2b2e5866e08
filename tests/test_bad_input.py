"""Hardening (issue 13): bad inputs caught early and clearly, faults survived, nothing silent.

Each test is one case of the issue, on real files read by the real readers where a file is
involved; they run in a few seconds together.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from conftest import FACES, ROOT
from scipy.sparse.csgraph import connected_components

from intrashape import restore
from intrashape.artifacts import MatchRecord, NormalizedShape
from intrashape.configcheck import MIN_GROUP, ConfigError, check_config, check_settings
from intrashape.geometry.meshes import (
    DEBRIS_VERTICES,
    cluster_vertices,
    drop_debris,
    mesh_graph,
    nonmanifold_edges,
    remesh_uniform,
)
from intrashape.io import ShapeError, read_shape, write_contour_csv, write_mesh, write_shape
from intrashape.io.writers import ORIGIN_KEY
from intrashape.rpca import masked_rpca
from intrashape.sheet import SampleSheet, SheetError
from intrashape.stages.assemble import assemble
from intrashape.stages.export import image_size
from intrashape.template import sample_template

SCHEMA = ROOT / "schemas" / "config.schema.yaml"
SHEET_SCHEMA = ROOT / "schemas" / "samples.schema.yaml"
ENV = {**os.environ, "PYTHONPATH": str(ROOT / "src")}


def planted(m=60, n=8, seed=0):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(m, 2)) @ rng.normal(size=(2, n))
    mask = rng.random((m, n)) > 0.2
    return D, mask


# ---------------------------------------------------------------- 1. large scans as template


@pytest.fixture(scope="module")
def clustered_scan():
    """A noisy, vertex-clustered face: edges of more than two triangles, as a large scan gets."""
    import trimesh

    face = read_shape(FACES / "f26.ply")
    points, faces = trimesh.remesh.subdivide(face.points, face.faces)
    points = (points - points.mean(axis=0)) / np.sqrt(np.mean(np.sum(points**2, axis=1)))
    points = points + 0.01 * np.random.default_rng(0).normal(size=points.shape)
    reduced = cluster_vertices(points, np.asarray(faces), 5000)
    assert nonmanifold_edges(reduced.faces) > 100
    return reduced


@pytest.mark.parametrize("n_points", [400, 1000])
def test_remesh_of_a_clustered_scan_gives_the_configured_size(clustered_scan, n_points):
    out = remesh_uniform(clustered_scan.points, clustered_scan.faces, n_points)
    assert abs(len(out.points) - n_points) <= 0.05 * n_points
    assert nonmanifold_edges(out.faces) == 0
    # the repair of its non-manifold edges cuts tens of loose triangles off the scan (15 % of
    # the template at 400 points before they were dropped): a template point there has no rim
    _, label = connected_components(mesh_graph(out.points, out.faces), directed=False)
    sizes = np.bincount(label)
    assert sizes.min() >= DEBRIS_VERTICES
    assert sizes.max() >= 0.97 * len(out.points)


def test_loose_triangles_are_dropped_and_the_mesh_is_kept_exactly():
    face = read_shape(FACES / "f18.ply")
    n = len(face.points)
    loose = face.points[:7] + [0.0, 0.0, 500.0]  # two loose triangles sharing a vertex, far off
    points = np.vstack([face.points, loose])
    faces = np.vstack([face.faces, n + np.array([[0, 1, 2], [2, 3, 4]]), [[n + 5, n + 6, 0]]])
    kept_points, kept_faces = drop_debris(points, faces)
    # the third loose triangle touches the face (vertex 0): it is part of it, and kept
    np.testing.assert_array_equal(kept_points, np.vstack([face.points, loose[5:]]))
    np.testing.assert_array_equal(kept_faces[: len(face.faces)], face.faces)
    np.testing.assert_array_equal(kept_faces[len(face.faces) :], [[n, n + 1, 0]])
    # all pieces small: nothing to tell debris from, unchanged
    tiny_points, tiny_faces = drop_debris(loose[:5], np.array([[0, 1, 2], [2, 3, 4]]))
    assert len(tiny_points) == 5 and len(tiny_faces) == 2


# ---------------------------------------------------------------- 5. masked_rpca


def test_rpca_column_without_observed_entries_is_an_error():
    D, mask = planted()
    mask[:, 3] = False
    with pytest.raises(ValueError, match=r"column\(s\) \[3\] of D have no observed entries"):
        masked_rpca(D, mask)


def test_rpca_honours_a_masked_arrays_mask():
    D, mask = planted()
    corrupted = D.copy()
    corrupted[~mask] = 1e6  # garbage where masked: must not matter
    res = masked_rpca(np.ma.MaskedArray(corrupted, mask=~mask))
    ref = masked_rpca(D, mask)
    assert res.converged
    np.testing.assert_allclose(res.A, ref.A, atol=1e-10)


@pytest.mark.parametrize("scale", [1e300, 1e-300, 3.0e-200, 7.0e150])
def test_rpca_extreme_scales_give_the_scaled_answer(scale):
    D, mask = planted()
    ref = masked_rpca(D, mask)
    res = masked_rpca(D * scale, mask)
    assert res.converged and res.iterations == ref.iterations
    np.testing.assert_allclose(res.A / scale, ref.A, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("bad", [{"c": "1"}, {"lam": "0.1"}, {"tol": "1e-7"}])
def test_rpca_refuses_strings_for_numbers(bad):
    D, mask = planted()
    with pytest.raises(TypeError, match="must be a real number, got '"):
        masked_rpca(D, mask, **bad)


def test_point_cloud_template_smaller_than_the_resolution_is_an_error():
    cloud = np.random.default_rng(0).normal(size=(50, 3))
    with pytest.raises(ValueError, match="has 50 points .*fewer than the 80 asked; lower"):
        sample_template(cloud, None, 80)


# ---------------------------------------------------------------- 2. settings, at DAG build


def write_square(path, offset=0.0):
    t = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    write_contour_csv(path, np.column_stack([np.cos(t), np.sin(t)]) * 10 + offset)


def write_sheet(folder, rows, header="sample\tpath"):
    sheet = folder / "samples.tsv"
    sheet.write_text(header + "\n" + "".join("\t".join(r) + "\n" for r in rows))
    return sheet


@pytest.fixture
def contour_sheet(tmp_path):
    rows = []
    for k in range(5):
        write_square(tmp_path / f"s{k}.csv", offset=k)
        rows.append((f"s{k}", f"s{k}.csv"))
    return SampleSheet.from_tsv(write_sheet(tmp_path, rows))


def defaults(**changes):
    """The schema's defaults, as Snakemake's validate fills them in, with some keys changed."""
    config = {"samples": "samples.tsv"}
    for key, value in changes.items():
        section, name = key.split("__")
        config.setdefault(section, {})[name] = value
    check_config(config, SCHEMA)
    from snakemake.utils import validate

    validate(config, str(SCHEMA))
    return config


def test_top_level_config_typo_names_the_key_and_the_nearest_valid_one():
    with pytest.raises(ConfigError) as err:
        check_config({"samples": "s.tsv", "resolutoin": {"low": 400}}, SCHEMA)
    message = str(err.value)
    assert message.startswith("config: unknown key 'resolutoin'; did you mean 'resolution'?")
    assert len(message) < 400 and "\n" not in message


def test_nested_config_typo_and_bad_value_name_the_key():
    with pytest.raises(ConfigError, match=r"config key match: unknown key 'sigma'; did you mean"):
        check_config({"samples": "s.tsv", "match": {"sigma": 0.1}}, SCHEMA)
    with pytest.raises(ConfigError, match=r"^config key resolution.low: 5 is less than the min"):
        check_config({"samples": "s.tsv", "resolution": {"low": 5}}, SCHEMA)


@pytest.mark.parametrize("size", [2, 3])
def test_min_cluster_size_below_four_is_refused_at_dag_build(size):
    with pytest.raises(ConfigError, match="config key cluster.min_cluster_size: .*minimum of 4"):
        defaults(cluster__min_cluster_size=size)


def test_resolution_low_above_high_is_refused(contour_sheet):
    config = defaults(resolution__low=2000, resolution__high=1000)
    with pytest.raises(ConfigError, match="resolution.low: 2000 is above resolution.high"):
        check_settings(config, contour_sheet)


def test_more_clusters_than_samples_is_refused(contour_sheet):
    with pytest.raises(ConfigError, match="cluster.n_clusters: 6 clusters asked of 5 samples"):
        check_settings(defaults(cluster__n_clusters=6), contour_sheet)
    check_settings(defaults(cluster__n_clusters=6, cluster__height=1.0), contour_sheet)


def test_landmarks_with_rounds_matched_against_the_mean_are_refused(tmp_path):
    rows = []
    for k in range(4):
        write_square(tmp_path / f"s{k}.csv", offset=k)
        (tmp_path / f"s{k}.lm.csv").write_text("x,y\n0,10\n10,0\n0,-10\n")
        rows.append((f"s{k}", f"s{k}.csv", f"s{k}.lm.csv"))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows, "sample\tpath\tlandmarks"))
    check_settings(defaults(match__method="mls"), sheet)
    check_settings(defaults(restore__iterations=2), sheet)  # landmarks unused: fine
    with pytest.raises(ConfigError, match=r"restore.iterations: 2 rounds with match.method mls"):
        check_settings(defaults(match__method="mls", restore__iterations=2), sheet)
    plain = SampleSheet.from_tsv(write_sheet(tmp_path, [r[:2] for r in rows]))
    check_settings(defaults(match__method="mls", restore__iterations=2), plain)


def test_groups_settings_are_checked_against_the_sheets_groups(tmp_path):
    rows = []
    for k in range(5):
        write_square(tmp_path / f"s{k}.csv", offset=k)
        rows.append((f"s{k}", f"s{k}.csv", "A" if k < 3 else "B"))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows, "sample\tpath\tgroup"))
    check_settings(defaults(groups__n_clusters=2), sheet)
    with pytest.raises(ConfigError, match="groups.n_clusters: 3 clusters asked of 2 groups"):
        check_settings(defaults(groups__n_clusters=3), sheet)
    with pytest.raises(ConfigError, match="groups.n_clusters: null and groups.height null"):
        check_settings(defaults(groups__n_clusters=None), sheet)
    check_settings(defaults(groups__n_clusters=None, groups__height=1.0), sheet)
    with pytest.raises(ConfigError, match=r"config key groups: unknown key 'n_cluster'"):
        check_config({"samples": "s.tsv", "groups": {"n_cluster": 2}}, SCHEMA)
    one = write_sheet(tmp_path, [(r[0], r[1], "A") for r in rows], "sample\tpath\tgroup")
    with pytest.raises(ConfigError, match="names 1 group"):
        check_settings(defaults(), SampleSheet.from_tsv(one))


def test_resolution_high_above_a_point_clouds_size_is_refused(tmp_path):
    rng = np.random.default_rng(0)
    rows = []
    for k in range(4):
        np.savetxt(tmp_path / f"c{k}.xyz", rng.normal(size=(300 + 100 * k, 3)))
        rows.append((f"c{k}", f"c{k}.xyz"))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows), template="c3")
    config = defaults(resolution__low=100, resolution__high=500)
    config["template"] = "c3"
    with pytest.raises(ConfigError, match=r"resolution.high: 700 .* the template, 'c3' .* has 600"):
        check_settings(dict(config, resolution={**config["resolution"], "high": 700}), sheet)
    check_settings(config, sheet)
    config["template"] = "auto"
    with pytest.raises(ConfigError, match=r"a sample that may be the template, 'c0' .* has 300"):
        check_settings(config, sheet)
    with pytest.raises(ConfigError, match="above resolution.sample_max"):
        check_settings(dict(config, resolution={"low": 100, "high": 300, "sample_max": 200}), sheet)


def match_record(n_points, missing, rng):
    observed = np.ones(n_points, dtype=bool)
    observed[: int(missing * n_points)] = False
    pts = rng.normal(size=(n_points, 2))
    dist = np.zeros(n_points)
    return MatchRecord(
        deform_converged=True,
        deform_message="",
        to_template=np.eye(3),
        low_points=pts,
        low_observed=observed,
        low_distance=dist,
        high_points=pts,
        high_observed=observed,
        high_distance=dist,
    )


def test_group_of_four_with_one_flagged_sample_stops_at_assemble_naming_it():
    rng = np.random.default_rng(0)
    matches = [match_record(30, m, rng) for m in (0.0, 0.1, 0.8, 0.0)]
    ids = [str(s) for s in np.array(["a", "b", "cell236_control", "d"])]
    with pytest.raises(ValueError) as err:
        assemble(matches, ids, res="low", max_missing_fraction=0.5)
    message = str(err.value)
    assert "only 3 of 4 samples are usable" in message
    assert "cell236_control (80% missing)" in message and "restore.max_missing_fraction" in message
    assert "np.str_" not in message
    assert MIN_GROUP == restore.MIN_GROUP


def test_sample_with_nothing_matched_stops_at_assemble_naming_it():
    rng = np.random.default_rng(0)
    matches = [match_record(30, m, rng) for m in (0.0, 0.1, 1.0, 0.0, 0.0)]
    with pytest.raises(ValueError, match=r"sample\(s\) c: no template point found a partner"):
        assemble(matches, list("abcde"), res="low", max_missing_fraction=1.0)


def test_restore_group_message_has_no_numpy_reprs():
    D = np.random.default_rng(0).normal(size=(12, 4))
    with pytest.raises(ValueError) as err:
        restore.restore_group(
            D,
            np.ones_like(D, bool),
            np.array([1, 0, 0, 0], bool),
            sample_ids=np.array(list("abcd")),
        )
    assert "flagged: ['a']" in str(err.value)


# ---------------------------------------------------------------- 3. valid inputs cut or crashed


def test_contour_with_negative_coordinates_is_exported_whole(tmp_path):
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    contour = np.column_stack([150 * np.cos(t) - 60, 90 * np.sin(t) + 20])  # x in [-210, 90]
    original = tmp_path / "neg.csv"
    write_contour_csv(original, contour)
    normalized = NormalizedShape(
        points=contour,
        faces=None,
        to_normalized=np.eye(3),
        rms_radius=1.0,
        kind="contour",
        source=str(original),
        image_shape=None,
    )
    size, origin = image_size(normalized, original, contour)
    assert origin[0] < -210 and origin[1] < -70
    out = tmp_path / "restored.png"
    write_shape(out, contour, None, size, origin)
    back = read_shape(out)
    assert back.image_shape == size
    np.testing.assert_allclose(back.points.min(axis=0) + origin, contour.min(axis=0), atol=1.0)
    np.testing.assert_allclose(back.points.max(axis=0) + origin, contour.max(axis=0), atol=1.0)
    from PIL import Image

    with Image.open(out) as img:
        assert img.text[ORIGIN_KEY] == f"{origin[0]!r} {origin[1]!r}"


def test_hash_in_a_path_is_kept_and_only_leading_hash_lines_are_comments(tmp_path):
    (tmp_path / "scans #2").mkdir()
    rows = [("# a comment line", "")]
    for k in range(4):
        write_square(tmp_path / "scans #2" / f"s#{k}.csv", offset=k)
        rows.append((f"s{k}", f"scans #2/s#{k}.csv"))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows))
    assert sheet.ids == ["s0", "s1", "s2", "s3"]
    assert sheet.original_path("s2") == str(tmp_path / "scans #2" / "s#2.csv")


def test_ids_na_nan_null_stay_strings(tmp_path):
    ids = ["NA", "nan", "null", "None"]
    rows = []
    for k, sid in enumerate(ids):
        write_square(tmp_path / f"f{k}.csv", offset=k)
        rows.append((sid, f"f{k}.csv", "NA"))
    sheet = SampleSheet.from_tsv(write_sheet(tmp_path, rows, "sample\tpath\tlabel"))
    assert sheet.ids == ids
    assert sheet.column("label").tolist() == ["NA"] * 4


# ---------------------------------------------------------------- 4. messages


def test_mixed_2d_3d_names_the_samples(tmp_path):
    rows = []
    for k in range(3):
        write_square(tmp_path / f"c{k}.csv", offset=k)
        rows.append((f"flat{k}", f"c{k}.csv"))
    np.savetxt(tmp_path / "cloud.xyz", np.random.default_rng(0).normal(size=(20, 3)))
    rows.append(("solid", "cloud.xyz"))
    with pytest.raises(
        SheetError, match=r"mixes 2D and 3D shapes \(2D: flat0, flat1, flat2; 3D: solid\)"
    ):
        SampleSheet.from_tsv(write_sheet(tmp_path, rows))


SCRIPT = """
import numpy as np
from intrashape.logs import rule_logger
log = rule_logger({log!r}, "assemble[low]")
log.info("started")
raise {kind}(f"sample {{[np.str_('cell236_control')]}}: bad")
"""


@pytest.mark.parametrize("kind", ["ValueError", "RuntimeError"])
def test_the_rule_log_holds_the_error(tmp_path, kind):
    import subprocess
    import sys

    log = tmp_path / "rule.log"
    script = tmp_path / "script.py"
    script.write_text(SCRIPT.format(log=str(log), kind=kind))
    run = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, env=ENV)
    assert run.returncode == 1
    text = log.read_text()
    assert "started" in text and "ERROR" in text and "sample ['cell236_control']: bad" in text
    if kind == "ValueError":  # bad input: the message, no traceback
        assert "Traceback" not in run.stderr and "Traceback" not in text
        assert run.stderr.strip() == "assemble[low]: ERROR sample ['cell236_control']: bad"
    else:  # a bug: the traceback, in the log too
        assert "Traceback" in text and "please report it with this log file" in text


# ---------------------------------------------------------------- 5. silent wrong results


def test_one_pixel_wide_line_silhouette_is_degenerate(tmp_path):
    from PIL import Image
    from skimage.draw import line

    img = np.zeros((60, 80), np.uint8)
    for r0, c0, r1, c1 in ((10, 5, 50, 70), (50, 70, 20, 75)):
        rr, cc = line(r0, c0, r1, c1)
        img[rr, cc] = 255
    Image.fromarray(img).save(tmp_path / "line.png")
    with pytest.raises(ShapeError, match="line.png: degenerate silhouette: .* no interior pixel"):
        read_shape(tmp_path / "line.png")
    img[25:40, 20:40] = 255  # a body on the line: fine
    Image.fromarray(img).save(tmp_path / "body.png")
    assert read_shape(tmp_path / "body.png").kind == "silhouette"


# ---------------------------------------------------------------- fuzzing the readers and the sheet

FUZZ_SECONDS = 4.0  # budget of each fuzz test (seeded: the same cases every run)


def seed_files(folder):
    """One small valid file per format, written by the real writers or by hand."""
    from PIL import Image

    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    tris = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    write_mesh(folder / "m.ply", tetra, tris)
    (folder / "m.obj").write_text(
        "".join(f"v {x} {y} {z}\n" for x, y, z in tetra) + "f 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
    )
    (folder / "m.off").write_text(
        "OFF\n4 4 0\n"
        + "".join(f"{x} {y} {z}\n" for x, y, z in tetra)
        + "".join(f"3 {a} {b} {c}\n" for a, b, c in tris)
    )
    import trimesh

    trimesh.Trimesh(tetra, tris, process=False).export(folder / "m.stl")
    np.savetxt(folder / "c.xyz", np.random.default_rng(0).normal(size=(12, 3)))
    write_square(folder / "c.csv")
    img = np.zeros((24, 24), np.uint8)
    img[5:18, 6:20] = 255
    Image.fromarray(img).save(folder / "s.png")
    Image.fromarray(img).save(folder / "s.gif")
    return sorted(folder.iterdir())


def mutate(data: bytes, rng) -> bytes:
    kind = rng.integers(5)
    if kind == 0 or not data:  # random bytes
        return rng.bytes(int(rng.integers(1, 200)))
    if kind == 1:  # truncation
        return data[: int(rng.integers(1, len(data)))]
    if kind == 2:  # flipped bytes
        out = bytearray(data)
        for i in rng.integers(0, len(out), size=int(rng.integers(1, 8))):
            out[i] = int(rng.integers(256))
        return bytes(out)
    if kind == 3:  # a number replaced by an extreme or odd value
        text = data.decode("latin-1")
        odd = ["1e308", "-1e308", "nan", "inf", "-0", "1e-320", "9" * 40, "", "x", "0x10"]
        digits = [i for i, ch in enumerate(text) if ch.isdigit()]
        if digits:
            i = digits[int(rng.integers(len(digits)))]
            text = text[:i] + odd[int(rng.integers(len(odd)))] + text[i + 1 :]
        return text.encode("latin-1")
    return data + rng.bytes(int(rng.integers(1, 50)))  # trailing garbage


def test_fuzzed_shape_files_give_a_shape_or_a_shape_error(tmp_path):
    import time

    seeds = seed_files(tmp_path)
    rng = np.random.default_rng(13)
    start, cases = time.perf_counter(), 0
    while time.perf_counter() - start < FUZZ_SECONDS:
        original = seeds[cases % len(seeds)]
        bad = tmp_path / f"fuzz{cases}{original.suffix}"
        bad.write_bytes(mutate(original.read_bytes(), rng))
        try:
            shape = read_shape(bad)
        except ShapeError as err:
            assert str(err).startswith(str(bad)), err
        else:
            assert np.isfinite(shape.points).all() and shape.dim in (2, 3)
        bad.unlink()
        cases += 1
    assert cases >= 2 * len(seeds)


ODD = ["NA", "nan", "null", "None", "#x", "a b", "ä", 'a"b', "'", "-", ".", "1e5", "0", "", " x"]


def test_fuzzed_sheets_keep_valid_ids_or_raise_a_sheet_error(tmp_path):
    import re
    import time

    write_square(tmp_path / "c.csv")
    (tmp_path / "odd #dir").mkdir()
    write_square(tmp_path / "odd #dir" / "c d#.csv")
    paths = ["c.csv", "odd #dir/c d#.csv", str(tmp_path / "c.csv"), "missing.csv", "c.CSV"]
    rng = np.random.default_rng(13)
    start, cases = time.perf_counter(), 0
    while time.perf_counter() - start < FUZZ_SECONDS / 2:
        n = int(rng.integers(3, 7))
        ids = [
            ODD[int(rng.integers(len(ODD)))] if rng.random() < 0.5 else f"s{k}" for k in range(n)
        ]
        rows = [(sid, paths[int(rng.integers(len(paths)))]) for sid in ids]
        sheet_path = write_sheet(tmp_path, rows)
        try:
            sheet = SampleSheet.from_tsv(sheet_path, schema=SHEET_SCHEMA, template=ids[0])
        except SheetError as err:
            assert str(err).startswith("sample sheet") or str(err).startswith("config"), err
            assert "np.str_" not in str(err) and "None: 'sample'" not in str(err)
        else:
            assert sheet.ids == ids and all(re.fullmatch(r"[A-Za-z0-9_.-]+", s) for s in ids)
        cases += 1
    assert cases > 20
