"""Workflow tests: Snakemake runs the whole DAG on tiny data in a temporary folder."""

import json
import os
import re
import shutil
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from conftest import BUTTERFLIES, ROOT
from PIL import Image

from intrashape.io import read_shape

pytestmark = pytest.mark.workflow


def snakemake(workdir, *args, check=True, root=ROOT):
    """Run the workflow of the checkout ``root`` (its own library first on the path)."""
    env = dict(os.environ)
    if root != ROOT:
        env["PYTHONPATH"] = os.pathsep.join([str(root / "src"), env.get("PYTHONPATH", "")])
    cmd = [
        sys.executable,
        "-m",
        "snakemake",
        "--snakefile",
        str(root / "Snakefile"),
        "--directory",
        str(workdir),
        "--configfile",
        str(workdir / "config.yaml"),
        "--cores",
        "2",
        *args,
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900, env=env)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed:\n{proc.stdout[-4000:]}\n{proc.stderr[-6000:]}")
    return proc


def grey(path):
    with Image.open(path) as image:
        return np.array(image.convert("L"))


def write_scenario(workdir, rows, config, labels=None, columns=None):
    """Sheet and config in ``workdir``; ``columns``: more sheet columns, name -> {sample: value}."""
    workdir.mkdir(parents=True, exist_ok=True)
    sheet = workdir / "samples.tsv"
    columns = dict(columns or {})
    if labels is not None:
        columns = {"label": labels, **columns}
    header = "\t".join(["sample", "path", *columns])
    lines = "".join(
        "\t".join([s, str(p), *(str(c[s]) for c in columns.values())]) + "\n" for s, p in rows
    )
    sheet.write_text(header + "\n" + lines)
    (workdir / "config.yaml").write_text(f"samples: {sheet}\n{config}")
    return sheet


BUTTERFLY_CONFIG = """
resolution: {low: 60, high: 160}
align: {estimate_scale: true}
match: {max_points: 400, max_iter: 60, beta: 0.5, lam: 0.5}
cluster: {n_clusters: 1, min_cluster_size: 4}
damage: {samples: [b3], fraction: 0.12, mode: cut}
"""


# Pose of the bundled butterflies (a visual annotation: "closed" = lateral view, wings folded)
POSE = {f"b{k}": "closed" if k in (2, 6) else "open" for k in range(1, 8)}


# Groups without positions (no site map): the 2D representatives are contours and silhouettes.
BUTTERFLY_GROUPS = {f"b{k}": g for k, g in zip(range(1, 8), "AABACCB", strict=True)}


@pytest.fixture(scope="module")
def butterfly_run(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("butterflies")
    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, 8)]
    write_scenario(
        workdir, rows, BUTTERFLY_CONFIG, labels=POSE, columns={"group": BUTTERFLY_GROUPS}
    )
    snakemake(workdir)
    return workdir, rows


def test_2d_run_writes_every_output(butterfly_run):
    workdir, rows = butterfly_run
    res = workdir / "results"
    clusters = pd.read_csv(res / "clusters.tsv", sep="\t")
    assert sorted(clusters["sample"]) == sorted(s for s, _ in rows)
    for sample, path in rows:
        contour = read_shape(res / "restored" / f"{sample}.csv")
        arrays = np.load(res / "restored" / f"{sample}.npz", allow_pickle=False)
        assert arrays["points"].shape == (160, 2)
        # the shape files hold the outline: the template-order points, joined along the
        # measured outline where both neighbours are kept measurements; every kept
        # measurement is in it, in template order
        assert np.allclose(contour.points, arrays["outline"])
        outline, kept = arrays["outline"], arrays["method"] == 0
        rows = [
            np.flatnonzero(np.all(np.isclose(outline, p), axis=1)) for p in arrays["points"][kept]
        ]
        assert all(len(r) for r in rows) and np.all(np.diff([r[0] for r in rows]) > 0)
        assert np.all((arrays["confidence"] >= 0) & (arrays["confidence"] <= 1))
        # measured points are exported as measured; repaired ones say which fill made them
        kept = arrays["method"] == 0
        assert np.allclose(arrays["points"][kept], arrays["measured"][kept])
        assert set(np.unique(arrays["method"])) <= {0, 1, 2, 3}
        assert arrays["reliable"].dtype == bool and arrays["predicted_error"] >= 0
        image = grey(res / "restored" / f"{sample}.png")
        assert image.shape == grey(path).shape  # the input image's size
        # The restored silhouette covers most of the input's foreground.
        original = grey(path) > 127
        overlap = (image > 0)[original].mean()
        assert overlap > 0.85
    summary = pd.read_csv(res / "summary.tsv", sep="\t").set_index("sample")
    assert summary.loc["b3", "repaired_fraction"] > 0.03  # b3's cut arc was repaired
    intact = summary.drop(index="b3")
    assert (intact["missing_fraction"] == 0).all()  # closed outlines get no null point
    for fig in ["dendrogram.png", "summary.png", "clusters/cluster_1.png", "confidence/b3.png"]:
        img = grey(res / "figures" / fig)
        assert img.shape[1] > 200 and img.std() > 5
    # the cluster figure shows b3's undamaged original (green truth row) under its restoration
    with Image.open(res / "figures" / "clusters" / "cluster_1.png") as image:
        r, g, b = np.asarray(image.convert("RGB")).astype(int).transpose(2, 0, 1)
    assert ((g > r + 15) & (g > b + 15)).sum() > 500


def test_2d_run_draws_the_shape_matching_figure(butterfly_run):
    workdir, _ = butterfly_run
    snakemake(workdir, "results/figures/matching/b2.png")
    img = grey(workdir / "results" / "figures" / "matching" / "b2.png")
    assert img.shape[1] > 2.5 * img.shape[0] and img.std() > 5  # five panels side by side


def test_2d_run_compares_the_restored_shapes(butterfly_run):
    workdir, rows = butterfly_run
    res = workdir / "results" / "compare"
    ids = [s for s, _ in rows]
    dist = pd.read_csv(res / "distance.tsv", sep="\t", index_col="sample")
    assert sorted(dist.index) == sorted(ids) and list(dist.columns) == list(dist.index)
    D = dist.to_numpy()
    np.testing.assert_allclose(D, D.T)
    assert np.all(np.diag(D) == 0) and np.all(D[~np.eye(len(ids), dtype=bool)] > 0)
    # template RMS radii: the butterflies differ, but not by their size (b3's restoration in
    # this tiny run is about one radius off: a failed outline match, flagged; issue 8 notes)
    assert D.max() < 1.5
    emb = pd.read_csv(res / "embedding.tsv", sep="\t")
    assert list(emb["sample"]) == ids and set(emb["label"]) == {"open", "closed"}
    assert emb.set_index("sample").loc["b3", "damaged"]
    pca = emb[[f"pca_{k}" for k in range(1, 6)]].to_numpy()
    tucker = emb[[f"tucker_{k}" for k in range(1, 6)]].to_numpy()
    # the Tucker embedding of the similarity tensor is sqrt(N) x the PCA scores (up to signs)
    np.testing.assert_allclose(
        np.abs(tucker), np.sqrt(len(ids)) * np.abs(pca), rtol=1e-4, atol=1e-5
    )
    sep = pd.read_csv(res / "separation.tsv", sep="\t").set_index("embedding")
    assert {"PCA q=5", "Tucker (6,6,5)", "CP R=10", "clusters (Sec. 4.1)"} <= set(sep.index)
    assert sep["nn_accuracy"].dropna().between(0, 1).all()
    regions = pd.read_csv(res / "regions.tsv", sep="\t")
    region_samples = pd.read_csv(res / "region_samples.tsv", sep="\t")
    assert list(regions.columns) == ["region", "point"]
    assert list(region_samples.columns) == ["region", "sample"]
    assert regions["point"].between(0, 159).all()  # template points k of the 160
    assert set(region_samples["sample"]) <= set(ids)
    assert set(regions["region"]) == set(region_samples["region"])
    for fig in ["distance", "embedding", "filter", "biclusters", "regions"]:
        img = grey(workdir / "results" / "figures" / "compare" / f"{fig}.png")
        assert img.shape[1] > 300 and img.std() > 5


def test_2d_run_writes_the_groups_outputs(butterfly_run):
    workdir, rows = butterfly_run
    res = workdir / "results"
    table = pd.read_csv(res / "groups" / "clusters.tsv", sep="\t", dtype=str, keep_default_na=False)
    assert table["group"].tolist() == ["A", "B", "C"]
    assert table["n_samples"].tolist() == ["3", "2", "2"]
    assert table["n_damaged"].tolist() == ["0", "1", "0"]  # b3 is in B
    assert (table["x"] == "").all()  # the sheet has no positions
    choice = pd.read_csv(res / "template" / "choice.tsv", sep="\t", dtype={"sample": str})
    template = choice.set_index("sample")["chosen"].idxmax()
    size = grey(dict(rows)[template]).shape  # representatives drawn at the template's size
    for group in ("A", "B", "C"):
        contour = read_shape(res / "groups" / "representatives" / f"{group}.csv")
        assert contour.points.shape == (160, 2)
        image = grey(res / "groups" / "representatives" / f"{group}.png")
        assert image.shape == size and (image > 0).mean() > 0.05
    # the representative of A is the mean of its members' restorations, in template order
    record = np.load(res / "groups" / "groups.npz", allow_pickle=False)
    members = record["groups"] == "A"
    np.testing.assert_allclose(record["reps"][0], record["shapes"][members].mean(axis=0))
    assert not (res / "figures" / "groups" / "sitemap.png").exists()
    for fig in ("members", "dendrogram"):
        img = grey(res / "figures" / "groups" / f"{fig}.png")
        assert img.shape[1] > 300 and img.std() > 5


def test_2d_damaged_butterfly_is_restored_closer_to_its_original(butterfly_run):
    workdir, _ = butterfly_run
    table = pd.read_csv(workdir / "results" / "evaluation" / "restoration_error.tsv", sep="\t")
    row = table.set_index("sample").loc["b3"]
    assert row["missing_fraction"] > 0.03
    assert row["after_missing"] < 0.5 * row["before_missing"]
    assert row["after_all"] < row["before_all"]
    assert row["unit"] == "px"  # image silhouettes: distances in pixels


def jobs_by_rule(dry_run_stdout):
    """(rule, sample) pairs of the jobs a dry run would execute."""
    jobs = []
    for block in re.split(r"\n(?=\s*(?:local)?(?:rule|checkpoint) )", dry_run_stdout):
        head = re.match(r"\s*(?:local)?(?:rule|checkpoint) (\w+):", block)
        if head:
            sample = re.search(r"wildcards:.*?sample=([\w.-]+)", block)
            jobs.append((head.group(1), sample.group(1) if sample else None))
    return jobs


def rule_scripts():
    """{rule: script path} of every script rule in rules/*.smk."""
    scripts = {}
    for smk in sorted((ROOT / "rules").glob("*.smk")):
        for block in re.split(r"(?m)^(?=(?:rule|checkpoint) )", smk.read_text()):
            head = re.match(r"(?:rule|checkpoint) (\w+):", block)
            script = re.search(r'script:\s+"\.\./(scripts/\w+\.py)"', block)
            if head and script:
                scripts[head.group(1)] = ROOT / script.group(1)
    return scripts


# Runs each script's top-level imports in this interpreter (from a clean slate of intrashape
# modules) and reports the library files Python actually loaded: the truth that the static
# `code_for` of rules/common.smk must reproduce.
LOADED_BY_IMPORTS = """
import ast, json, sys
loaded = {}
for script in sys.argv[1:]:
    for name in [n for n in sys.modules if n.split(".")[0] == "intrashape"]:
        del sys.modules[name]
    for node in ast.parse(open(script).read()).body:
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            exec(compile(ast.Module([node], []), script, "exec"), {})
    loaded[script] = sorted(
        m.__file__ for n, m in sys.modules.items() if n.split(".")[0] == "intrashape"
    )
print(json.dumps(loaded))
"""


def updated_by(dry_run_stdout, path):
    """Rules of the jobs whose reason is that ``path`` (an input) was updated."""
    rules = set()
    for block in re.split(r"\n(?=\s*(?:local)?(?:rule|checkpoint) )", dry_run_stdout):
        head = re.match(r"\s*(?:local)?(?:rule|checkpoint) (\w+):", block)
        reason = re.search(r"reason: (.*)", block)
        if head and reason and "Updated input files" in reason.group(1):
            if str(path) in reason.group(1):
                rules.add(head.group(1))
    return rules


@pytest.fixture(scope="module")
def copied_run(tmp_path_factory):
    """A copy of the workflow and its library, run once on the tiny butterfly scenario.

    Editing a module of the copy cannot disturb anyone using this checkout meanwhile.
    """
    root = tmp_path_factory.mktemp("checkout")
    for part in ("Snakefile", "rules", "scripts", "src", "schemas", "envs", "report", "profiles"):
        source = ROOT / part
        if source.is_dir():
            shutil.copytree(source, root / part, ignore=shutil.ignore_patterns("*.egg-info"))
        else:
            shutil.copy2(source, root / part)
    workdir = tmp_path_factory.mktemp("copied_run")
    rows = [(f"b{k}", BUTTERFLIES / f"butterfly-{k}.gif") for k in range(1, 8)]
    write_scenario(workdir, rows, BUTTERFLY_CONFIG)
    proc = snakemake(workdir, root=root)
    ran = {rule for rule, _ in jobs_by_rule(proc.stdout + proc.stderr)}
    return root, workdir, ran


@pytest.mark.parametrize(
    "module",
    [
        "rpca.py",
        "figures/clustering.py",
        "stages/export.py",
        "deform/base.py",
        "geometry/curves.py",
        "compare/coclustering.py",
    ],
)
def test_editing_a_module_reruns_exactly_the_rules_that_import_it(copied_run, module):
    root, workdir, ran = copied_run
    scripts = {rule: root / script.relative_to(ROOT) for rule, script in rule_scripts().items()}
    loaded = json.loads(
        subprocess.run(
            [sys.executable, "-c", LOADED_BY_IMPORTS, *map(str, scripts.values())],
            capture_output=True,
            text=True,
            check=True,
            env={**os.environ, "PYTHONPATH": str(root / "src")},
        ).stdout
    )
    path = root / "src" / "intrashape" / module
    expected = {r for r, s in scripts.items() if str(path) in loaded[str(s)]} & ran
    assert expected, f"no rule of the run imports {module}"
    original = path.read_bytes()
    try:
        # A real edit: Snakemake keeps checksums of small inputs, so a mere touch (a newer
        # mtime, same content) reruns nothing.
        path.write_bytes(original + b"\n# edited by a test\n")
        stdout = snakemake(workdir, "-n", root=root).stdout
    finally:
        path.write_bytes(original)
    listed = {rule for rule, _ in jobs_by_rule(stdout)} - {"all"}
    updated = updated_by(stdout, path)
    assert updated <= expected  # the edit reruns no rule that does not import the module
    # every importing rule reruns; rules after a rerun checkpoint are planned once it has run
    assert expected <= listed or "cluster" in listed
    for rule in listed - updated:  # the others rerun only because an upstream job does
        block = re.search(rf"(?:rule|checkpoint) {rule}:.*?reason: (.*)", stdout, re.S)
        assert "updated by another job" in block.group(1), (rule, block.group(1))
    assert updated  # at least the first importers in the DAG name the edited module


def test_adding_a_sample_reruns_only_its_jobs_and_the_group_stages(butterfly_run):
    # The last test of this module's run: it adds samples for real. With `template: auto` the
    # new scan reruns the consensus; when it keeps its template, only the new scan's
    # correspondence and the group stages rerun (until issue 12's paper-scale run every align
    # and match job reran, since they were planned before the checkpoint). b8 is a second scan
    # of butterfly-6, which keeps the consensus on this group (other bundled butterflies move
    # it, and then every correspondence reruns, rightly).
    workdir, rows = butterfly_run
    proc = snakemake(workdir, "-n")
    assert "Nothing to be done" in proc.stdout + proc.stderr

    def chosen():
        choice = pd.read_csv(workdir / "results" / "template" / "choice.tsv", sep="\t")
        return choice.set_index("sample")["chosen"].idxmax()

    before = chosen()
    template_mtime = (workdir / "results" / "template" / "template.npz").stat().st_mtime
    sheet = workdir / "samples.tsv"
    sheet.write_text(sheet.read_text() + f"b8\t{BUTTERFLIES / 'butterfly-6.gif'}\n")
    proc = snakemake(workdir)
    assert chosen() == before
    jobs = jobs_by_rule(proc.stdout + proc.stderr)
    per_sample = {(r, s) for r, s in jobs if r in {"damage", "normalize", "align", "match"}}
    assert per_sample == {("normalize", "b8"), ("align", "b8"), ("match", "b8")}
    rules = {r for r, _ in jobs}
    assert {"choose_template", "assemble", "restore_rough", "cluster"} <= rules
    assert "template" not in rules
    assert (workdir / "results" / "template" / "template.npz").stat().st_mtime == template_mtime
    assert (workdir / "results" / "restored" / "b8.csv").exists()
    # Pinned (what README advises for a growing study), the consensus is not even rerun:
    # a dry run then knows the whole plan.
    config = workdir / "config.yaml"
    config.write_text(config.read_text() + f"template: {before}\n")
    pinned = snakemake(workdir, "-n")
    assert "Nothing to be done" in pinned.stdout + pinned.stderr  # pinning reruns nothing
    sheet.write_text(sheet.read_text() + f"b9\t{BUTTERFLIES / 'butterfly-9.gif'}\n")
    dry = snakemake(workdir, "-n")
    plan = jobs_by_rule(dry.stdout + dry.stderr)
    per_sample = {(r, s) for r, s in plan if r in {"damage", "normalize", "align", "match"}}
    assert per_sample == {("normalize", "b9"), ("align", "b9"), ("match", "b9")}
    assert {"assemble", "restore_rough"} <= {r for r, _ in plan}
    assert not {"template", "choose_template"} & {r for r, _ in plan}
