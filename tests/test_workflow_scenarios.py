"""Workflow tests, scenarios: Snakemake on tiny data built in a temporary folder per test
(rounds, 3D faces, bad input, config errors, landmarks, matching methods).

The tests sharing one butterfly run are in test_workflow.py; the two files run in parallel
(pytest-xdist, ``--dist loadfile``)."""

import os
import re

import numpy as np
import pandas as pd
import pytest
from conftest import BUTTERFLIES, FACES
from PIL import Image
from test_workflow import BUTTERFLY_CONFIG, grey, snakemake, write_scenario

from intrashape.artifacts import MatchRecord, NormalizedShape, RoughRecord, TemplateRecord
from intrashape.geometry.curves import resample_contour
from intrashape.io import read_shape
from intrashape.matrix import unstack
from intrashape.template import group_mean

pytestmark = pytest.mark.workflow


def test_jobs_reading_the_cluster_checkpoint_are_replanned_when_it_reruns(tmp_path):
    # A rerun that changes the clusters behind the `choose_template` checkpoint (here: a kept
    # clusters.tsv with the two clusters' numbers swapped, then --forcerun template, as after
    # a changed matching setting). Jobs planned from the kept table must be replanned once the
    # checkpoint has run: before, each export was planned with the swapped cluster and failed
    # ("'b3' is not in list", Snakemake 9.27, snakemake/snakemake#3862).
    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, 8)]
    config = BUTTERFLY_CONFIG.replace("n_clusters: 1", "n_clusters: 2")
    write_scenario(tmp_path, rows, config)
    snakemake(tmp_path)
    path = tmp_path / "results" / "clusters.tsv"
    kept = pd.read_csv(path, sep="\t", dtype={"sample": str}, keep_default_na=False)
    assert sorted(kept["cluster"].unique()) == [1, 2]
    swapped = kept.assign(cluster=3 - kept["cluster"])
    mtime = path.stat().st_mtime
    swapped.to_csv(path, sep="\t", index=False)
    os.utime(path, (mtime, mtime))  # looks as current as before
    snakemake(tmp_path, "--forcerun", "template")
    rerun = pd.read_csv(path, sep="\t", dtype={"sample": str}, keep_default_na=False)
    assert rerun.equals(kept)  # the same data make the same clusters
    # every sample was exported again, from its cluster's refinement (a stale plan reads
    # the other cluster's and stops, failing the run above)
    for sample in rerun["sample"]:
        assert (tmp_path / "results" / "restored" / f"{sample}.npz").stat().st_mtime > mtime


def test_a_second_round_matches_every_sample_against_the_mean_of_the_first(tmp_path):
    # restore.iterations: 2. Round 1 matches against the chosen sample and restores roughly;
    # the workflow's template is the mean of that restored group, which every sample is
    # matched against again for the restoration that is exported.
    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, 6)]
    write_scenario(tmp_path, rows, BUTTERFLY_CONFIG + "restore: {iterations: 2}\n")
    snakemake(tmp_path)
    res = tmp_path / "results"
    choice = pd.read_csv(res / "template" / "choice.tsv", sep="\t", dtype={"sample": str})
    first = TemplateRecord.load(res / "rounds" / "1" / "template" / "template.npz")
    final = TemplateRecord.load(res / "template" / "template.npz")
    assert first.sample == choice.loc[choice["chosen"], "sample"].item()
    assert final.sample == "mean of round 1"
    rough = RoughRecord.load(res / "rounds" / "1" / "restore_rough" / "high.npz")
    assert list(rough.sample_ids) == [s for s, _ in rows]
    shapes = unstack(rough.A, 2)[~rough.flagged]
    mean = NormalizedShape.load(res / "rounds" / "1" / "mean.npz")
    assert np.allclose(mean.points, group_mean(shapes, first.high_points))
    assert np.allclose(final.high_points, resample_contour(mean.points, len(final.high_points)))
    for sample, _ in rows:
        once = MatchRecord.load(res / "rounds" / "1" / "matched" / f"{sample}.npz")
        again = MatchRecord.load(res / "matched" / f"{sample}.npz")
        assert once.high_points.shape == again.high_points.shape
        assert not np.allclose(once.high_points, again.high_points)  # matched anew
        assert (res / "restored" / f"{sample}.csv").exists()


FACES_CONFIG = """
resolution: {low: 300, high: 900}
align: {estimate_scale: true}
match: {max_points: 600, max_iter: 60}
restore: {c: 2.0, c_rough: 1.0}
cluster: {n_clusters: 1, min_cluster_size: 4}
damage: {samples: [f36], fraction: 0.15, mode: cut}
"""


# Groups of the 3D run (Sec. 4.2.2): one of one sample (it keeps its shape), two of more.
FACE_GROUPS = {"f18": "G1", "f26": "G2", "f36": "G2", "f46": "G2", "f56": "G3", "f66": "G3"}
GROUP_XY = {"G1": (0, 10), "G2": (-5, 0), "G3": (5, 0)}


def test_3d_faces_run_restores_damaged_face(tmp_path):
    rows = [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:6]]
    columns = {
        "group": FACE_GROUPS,
        "x": {s: GROUP_XY[g][0] for s, g in FACE_GROUPS.items()},
        "y": {s: GROUP_XY[g][1] for s, g in FACE_GROUPS.items()},
    }
    write_scenario(
        tmp_path, rows, FACES_CONFIG + "groups: {n_clusters: 2, min_pool: 4}\n", columns=columns
    )
    snakemake(tmp_path)
    res = tmp_path / "results"
    check_groups_outputs(res)
    mesh = read_shape(res / "restored" / "f36.ply")
    assert mesh.kind == "mesh" and len(mesh.points) > 800
    assert mesh.faces.max() < len(mesh.points)
    table = pd.read_csv(res / "evaluation" / "restoration_error.tsv", sep="\t")
    row = table.set_index("sample").loc["f36"]
    assert row["missing_fraction"] > 0.05
    assert row["after_missing"] < 0.5 * row["before_missing"]
    assert row["symmetric_after"] < row["symmetric_before"]
    # Restored shapes come back in the input coordinates (mm), not the normalised frame.
    original = read_shape(FACES / "f36.ply").points
    assert np.abs(mesh.points.mean(0) - original.mean(0)).max() < 10
    assert row["after_all"] < 2.0  # mm, on faces about 170 x 224 mm


def check_groups_outputs(res):
    """The groups stage's outputs of the 3D faces run (groups G1 of one, G2 of 3, G3 of 2)."""
    groups = res / "groups"
    table = pd.read_csv(groups / "clusters.tsv", sep="\t", dtype=str, keep_default_na=False)
    assert list(table.columns) == [
        "group",
        "cluster",
        "outlier",
        "x",
        "y",
        "n_samples",
        "n_damaged",
    ]
    table = table.set_index("group")
    assert table["n_samples"].to_dict() == {"G1": "1", "G2": "3", "G3": "2"}
    assert table["n_damaged"].to_dict() == {"G1": "0", "G2": "1", "G3": "0"}  # f36 is in G2
    assert table.loc["G1", ["x", "y"]].astype(float).tolist() == [0, 10]
    assert set(table["outlier"]) <= {"true", "false"}
    outlier = table["outlier"] == "true"
    assert (table.loc[outlier, "cluster"] == "").all()
    assert set(table.loc[~outlier, "cluster"].astype(int)) <= {1, 2}
    restored = read_shape(res / "restored" / "f36.ply")
    for group in ("G1", "G2", "G3"):
        rep = read_shape(groups / "representatives" / f"{group}.ply")
        assert rep.kind == "mesh" and rep.points.shape == restored.points.shape  # template order
        np.testing.assert_array_equal(rep.faces, restored.faces)
    # a group of one keeps its shape: G1's representative is f18 as measured, in mm
    f18 = read_shape(FACES / "f18.ply").points
    g1 = read_shape(groups / "representatives" / "G1.ply").points
    assert np.abs(g1.mean(0) - f18.mean(0)).max() < 10 and 150 < np.ptp(g1[:, 0]) < 200
    record = np.load(groups / "groups.npz", allow_pickle=False)
    i = record["sample_ids"].tolist().index("f18")
    np.testing.assert_array_equal(record["reps"][0], record["shapes"][i])
    obs = record["observed"][i]
    same = np.all(record["shapes"][i][obs] == record["measured"][i][obs], axis=1)
    assert same.mean() > 0.9  # measured points kept (all but those that did not fit the set)
    summary = pd.read_csv(groups / "summary.tsv", sep="\t").set_index("statistic")
    assert 0 < summary.loc["permutation_p_value", "value"] <= 1
    assert summary.loc["within_group_spread", "unit"] == "mm RMS"
    assert summary.loc["within_group_spread", "value"] > 0
    evaluation = pd.read_csv(groups / "evaluation.tsv", sep="\t").set_index("sample")
    row = evaluation.loc["f36"]
    assert row["group"] == "G2"
    for restored in ("workflow", "whole_set", "within_group"):
        assert row[f"{restored}_after_missing"] < 0.5 * row["before_missing"]
    for fig in ("members", "dendrogram", "sitemap"):
        img = grey(res / "figures" / "groups" / f"{fig}.png")
        assert img.shape[1] > 300 and img.std() > 5


def test_flagged_sample_is_named_and_the_run_goes_on(tmp_path):
    rows = [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:6]]
    config = FACES_CONFIG.replace("fraction: 0.15", "fraction: 0.35").replace(
        "restore: {c: 2.0, c_rough: 1.0}",
        "restore: {c: 2.0, c_rough: 1.0, max_missing_fraction: 0.2}",
    )
    write_scenario(tmp_path, rows, config)
    proc = snakemake(tmp_path)
    summary = pd.read_csv(tmp_path / "results" / "summary.tsv", sep="\t").set_index("sample")
    assert summary.loc["f36", "missing_fraction"] > 0.2
    assert summary.loc["f36", "flagged"] and not summary.drop("f36")["flagged"].any()
    assert "f36" in proc.stderr and "max_missing_fraction" in proc.stderr
    restored = np.load(tmp_path / "results" / "restored" / "f36.npz", allow_pickle=False)
    assert np.all(np.isfinite(restored["points"]))
    table = pd.read_csv(tmp_path / "results" / "evaluation" / "restoration_error.tsv", sep="\t")
    row = table.set_index("sample").loc["f36"]
    assert row["symmetric_after"] < row["symmetric_before"]


def bad_file_scenario(tmp_path, name, writer, suffix, template):
    """Four good faces (or butterflies) and one bad file, with an explicit template."""
    good = (
        [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:4]]
        if suffix in (".ply", ".xyz")
        else [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, 5)]
    )
    bad = tmp_path / f"{name}{suffix}"
    writer(bad)
    write_scenario(tmp_path, good + [(name, bad)], f"template: {template}\n")
    return bad


def write_nan_xyz(path):
    path.write_text("0 0 0\n1 0 0\n0 1 0\n0 0 nan\n1 1 1\n")


def write_black_png(path):
    Image.fromarray(np.zeros((40, 40), np.uint8)).save(path)


@pytest.mark.parametrize(
    "writer, suffix, template, problem",
    [
        (write_nan_xyz, ".xyz", "f18", "NaN"),
        (lambda p: p.write_bytes(b""), ".ply", "f18", "empty"),
        (write_black_png, ".png", "b1", "foreground"),
    ],
)
def test_bad_file_fails_naming_sample_and_file(tmp_path, writer, suffix, template, problem):
    bad = bad_file_scenario(tmp_path, "broken", writer, suffix, template)
    before = bad.read_bytes()
    proc = snakemake(tmp_path, "results/normalized/broken.npz", check=False)
    assert proc.returncode != 0
    message = proc.stdout + proc.stderr
    assert "broken" in message and str(bad) in message
    assert re.search(problem, message, re.IGNORECASE)
    assert not (tmp_path / "results" / "normalized" / "broken.npz").exists()
    assert bad.read_bytes() == before  # inputs are never modified


@pytest.mark.parametrize(
    "config, problem",
    [
        ("resolutoin: {low: 10}\n", "unknown key 'resolutoin'; did you mean 'resolution'?"),
        ("match: {method: magic}\n", "magic"),
        ("cluster: {n_clusters: 5}\n", "cluster.n_clusters: 5 clusters asked of 4 samples"),
    ],
)
def test_config_typo_is_rejected_before_any_job(tmp_path, config, problem):
    rows = [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:4]]
    write_scenario(tmp_path, rows, config)
    proc = snakemake(tmp_path, "-n", check=False)
    assert proc.returncode != 0 and problem in proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()


def test_too_few_samples_fails_at_dag_build(tmp_path):
    rows = [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:3]]
    write_scenario(tmp_path, rows, "")
    proc = snakemake(tmp_path, "-n", check=False)
    assert proc.returncode != 0 and "at least 4" in proc.stdout + proc.stderr


def landmark_scenario(workdir, faces, picks, reverse=()):
    workdir.mkdir(parents=True, exist_ok=True)
    rows = []
    for path in faces:
        marks = workdir / f"{path.stem}.landmarks.csv"
        pts = read_shape(path).points[picks]
        if path.stem in reverse:
            pts = pts[::-1]  # wrong picks: row k is no longer the same point
        marks.write_text("x,y,z\n" + "".join(f"{a},{b},{c}\n" for a, b, c in pts))
        rows.append((path.stem, path, marks))
    (workdir / "samples.tsv").write_text(
        "sample\tpath\tlandmarks\n" + "".join(f"{s}\t{p}\t{m}\n" for s, p, m in rows)
    )
    (workdir / "config.yaml").write_text(
        f"samples: {workdir / 'samples.tsv'}\nresolution: {{low: 200, high: 600}}\n"
        "match: {method: mls}\n"
    )
    snakemake(workdir, *[f"results/matched/{p.stem}.npz" for p in faces])


def homologous_error(workdir, sample):
    """Median distance of each template point's match to its true homologous point."""
    from scipy.spatial import cKDTree

    from intrashape.normalize import Similarity

    res = workdir / "results"
    tpl = np.load(res / "template" / "template.npz", allow_pickle=False)
    vertex = cKDTree(tpl["points"]).query(tpl["high_points"])[1]
    matched = np.load(res / "matched" / f"{sample}.npz", allow_pickle=False)
    norm = np.load(res / "normalized" / f"{sample}.npz", allow_pickle=False)
    aligned = np.load(res / "aligned" / f"{sample}.npz", allow_pickle=False)
    to_template = Similarity.from_matrix(aligned["to_template"]).compose(
        Similarity.from_matrix(norm["to_normalized"])
    )
    truth = to_template.apply(read_shape(FACES / f"{sample}.ply").points)[vertex]
    return float(np.median(np.linalg.norm(matched["high_points"] - truth, axis=1)))


def test_mls_uses_sheet_landmarks_as_control_points(tmp_path):
    faces = sorted(FACES.glob("*.ply"))[:5]
    picks = np.random.default_rng(0).choice(5355, size=40, replace=False)
    landmark_scenario(tmp_path / "right", faces, picks)
    log = (tmp_path / "right" / "results" / "logs" / "match" / "f36.log").read_text()
    assert "MLS with 40 landmarks" in log
    right = homologous_error(tmp_path / "right", "f36")
    assert right < 0.03  # RMS-radius units
    # The landmarks really drive the deformation: wrong picks give wrong correspondences.
    landmark_scenario(tmp_path / "wrong", faces, picks, reverse=("f36",))
    assert homologous_error(tmp_path / "wrong", "f36") > 3 * right


@pytest.mark.parametrize(
    "method, message",
    [("contour", "registers ordered 2D contours"), ("outline", "matches closed 2D outlines")],
)
def test_2d_methods_are_rejected_for_3d_at_dag_build(tmp_path, method, message):
    rows = [(p.stem, p) for p in sorted(FACES.glob("*.ply"))[:4]]
    write_scenario(tmp_path, rows, f"match: {{method: {method}}}\n")
    proc = snakemake(tmp_path, "-n", check=False)
    assert proc.returncode != 0
    out = proc.stdout + proc.stderr
    assert message in out and "holds 3D shapes" in out


def partners_on_the_refill(workdir, method):
    """Observed template points whose partner lies on b3's smooth refill, not on its outline."""
    from scipy.spatial import cKDTree

    from intrashape.normalize import Similarity

    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in (1, 2, 3, 5)]
    config = (
        # the template fixed: this compares two matchers, not the consensus choice
        "template: b2\nresolution: {low: 60, high: 300}\nalign: {estimate_scale: true}\n"
        f"match: {{method: {method}, beta: 0.5, lam: 0.5}}\n"
        "damage: {samples: [b3], fraction: 0.12, mode: smooth}\n"
    )
    write_scenario(workdir, rows, config)
    snakemake(workdir, "results/matched/b3.npz")
    res = workdir / "results"
    assert (res / "damaged" / "b3.png").is_file()  # refilled: written as a silhouette
    matched = np.load(res / "matched" / "b3.npz", allow_pickle=False)
    norm = np.load(res / "normalized" / "b3.npz", allow_pickle=False)
    aligned = np.load(res / "aligned" / "b3.npz", allow_pickle=False)
    to_template = Similarity.from_matrix(aligned["to_template"]).compose(
        Similarity.from_matrix(norm["to_normalized"])
    )
    partners = to_template.inverse().apply(matched["high_points"][matched["high_observed"]])
    original = read_shape(BUTTERFLIES / "butterfly-3.gif").points
    off_outline = cKDTree(original).query(partners)[0] > 3.0  # pixels
    return int(off_outline.sum())


def test_contour_method_leaves_a_refilled_cut_unmatched_where_cpd_takes_it(tmp_path):
    contour = partners_on_the_refill(tmp_path / "contour", "contour")
    cpd = partners_on_the_refill(tmp_path / "cpd", "cpd")
    print(f"partners on the refill of a 12 % cut: contour {contour}, cpd {cpd}")
    assert cpd > 10 and contour < 0.3 * cpd
