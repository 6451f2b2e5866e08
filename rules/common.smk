# Glue: config and sample-sheet validation, input functions, target lists, code dependencies.
# Top-level code here runs for every job on a cluster, so it only reads the sheet, file headers
# and the library's import statements.

import ast
from functools import cache
from pathlib import Path

import pandas as pd
from snakemake.exceptions import WorkflowError
from snakemake.utils import validate

# The library is found one way: installed into the Python that runs Snakemake, editable
# (`pip install -e .`, done by install.sh). Snakemake hands that interpreter's sys.path to
# every `script:` (its preamble extends sys.path with it), so rule scripts import the same
# files, in conda environments (`--sdm conda`) too. A different checkout's library would
# silently run other code than the rules list as inputs, so it is refused.
import intrashape  # noqa: E402

LIBRARY = Path(workflow.basedir).resolve() / "src" / "intrashape"
if Path(intrashape.__file__).resolve().parent != LIBRARY:
    raise WorkflowError(
        f"intrashape is imported from {Path(intrashape.__file__).parent}, not from this "
        f"workflow's {LIBRARY}; run `bash install.sh` (or `pip install -e .`) in "
        f"{workflow.basedir}"
    )

from intrashape.configcheck import check_config, check_settings  # noqa: E402
from intrashape.deform import get_model  # noqa: E402
from intrashape.sheet import SampleSheet  # noqa: E402
from intrashape.stages.template import auto_resolutions  # noqa: E402

check_config(config, Path(workflow.basedir) / "schemas" / "config.schema.yaml")
validate(config, schema="../schemas/config.schema.yaml")


def resolve_sheet(path):
    """The sheet relative to the working directory, else to the workflow folder."""
    if Path(path).is_absolute() or Path(path).exists():
        return path
    beside_workflow = Path(workflow.basedir) / path
    return str(beside_workflow) if beside_workflow.exists() else path


SHEET = SampleSheet.from_tsv(
    resolve_sheet(config["samples"]),
    schema=str(Path(workflow.basedir) / "schemas" / "samples.schema.yaml"),
    damaged=config["damage"]["samples"],
    template=config["template"],
    damage_mode=config["damage"]["mode"],
)
check_settings(config, SHEET)
SAMPLES = SHEET.ids
DIM = SHEET.dim
RESTORED_FORMATS = SHEET.restored_formats
METHOD = config["match"]["method"]
if METHOD == "auto":
    METHOD = "outline" if DIM == 2 else "cpd"
if DIM not in get_model(METHOD).dims:
    raise WorkflowError(
        f"config match.method: {get_model(METHOD).dim_message}; the sheet "
        f"{config['samples']} holds {DIM}D shapes"
    )


wildcard_constraints:
    sample="|".join(map(str, SAMPLES)) if SAMPLES else "[A-Za-z0-9_.-]+",
    res="low|high",
    cluster=r"\d+",
    ext="ply|csv|png",
    variant="paper|held_out|isolated",


@cache
def _module_file(name):
    """The file of library module `intrashape.a.b` (a package's __init__.py), or None."""
    base = LIBRARY.joinpath(*name.split(".")[1:])
    for path in (base / "__init__.py", base.with_suffix(".py")):
        if path.is_file():
            return str(path)
    return None


@cache
def _imported(path):
    """Library files a Python file imports (anywhere in it), with their parent packages."""
    names = set()
    for node in ast.walk(ast.parse(Path(path).read_text(), path)):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    files = set()
    for name in names:
        parts = name.split(".")
        if parts[0] == "intrashape":
            for k in range(1, len(parts) + 1):  # importing a.b.c runs a and a.b first
                files.add(_module_file(".".join(parts[:k])))
    return frozenset(files - {None})


def code_for(script):
    """Library files a rule's script imports, directly or indirectly.

    Listed as the rule's `code` input, so that editing a module reruns exactly the rules
    whose scripts import it (tests/test_workflow.py checks this with a dry run).
    """
    seen, todo = set(), [str(Path(workflow.basedir) / script)]
    while todo:
        for path in _imported(todo.pop()) - seen:
            seen.add(path)
            todo.append(path)
    return sorted(seen)


DAMAGED = "results/damaged/{sample}.{ext}"


def group_path(sample):
    """The file a sample enters the group with: its damaged copy, or the original."""
    return SHEET.group_path(sample, DAMAGED)


def shape_input(wildcards):
    return group_path(wildcards.sample)


def original_input(wildcards):
    return SHEET.original_path(wildcards.sample)


def template_id():
    """The template sample: configured, or chosen by the `choose_template` checkpoint."""
    if SHEET.template:
        return SHEET.template
    table = pd.read_csv(
        checkpoints.choose_template.get().output[0], sep="\t", dtype={"sample": str}
    )
    return table.loc[table["chosen"], "sample"].iloc[0]


ITERATIONS = config["restore"]["iterations"]


def template_round(wildcards):
    """The round a template belongs to: the `round` wildcard of rules/rounds.smk, or the last
    round (`restore.iterations`) for results/template/template.npz."""
    return int(wildcards.get("round", ITERATIONS))


def template_sample(wildcards):
    """The template's name: the chosen sample in round 1, the previous round's mean after."""
    r = template_round(wildcards)
    return template_id() if r == 1 else f"mean of round {r - 1}"


def template_normalized(wildcards):
    """The chosen sample, normalised: round 1's template and the frame of every round."""
    return f"results/normalized/{template_id()}.npz"


def template_shape(wildcards):
    """What a round's template is sampled from: the chosen sample in round 1, after it the
    mean of the previous round's restored group (rule mean_template)."""
    r = template_round(wildcards)
    return (
        template_normalized(wildcards) if r == 1 else f"results/rounds/{r - 1}/mean.npz"
    )


def template_record(wildcards):
    """The template record of the per-sample rules' round (results/template/template.npz for
    the last), asked for only once the template is known. Were the path a plain input, every
    align and match job would be planned before the `choose_template` checkpoint ran and stay
    planned after it, so adding a scan would rerun every correspondence even when the
    consensus keeps its template. Only waits for the checkpoint (no read of its table: this
    runs for every job at DAG build).
    """
    if not SHEET.template:
        checkpoints.choose_template.get()
    if "round" in wildcards.keys():
        return f"results/rounds/{wildcards.round}/template/template.npz"
    return "results/template/template.npz"


def template_original(wildcards):
    return SHEET.original_path(template_id())


def landmark_files(wildcards):
    """The sample's and the template's landmark files, when MLS can use both."""
    if METHOD != "mls":
        return {}
    template = template_id()
    sample, marks = SHEET.landmarks(wildcards.sample), SHEET.landmarks(template)
    if not (sample and marks):
        return {}
    return {
        "landmarks": sample,
        "template_landmarks": marks,
        "template_normalized": f"results/normalized/{template}.npz",
    }


def sample_scale(wildcards):
    return SHEET.scale(wildcards.sample)


def cluster_ids():
    """Cluster numbers, known once the `cluster` checkpoint has run."""
    table = pd.read_csv(checkpoints.cluster.get().output.clusters, sep="\t")
    return sorted(table["cluster"].unique().tolist())


def cluster_of(wildcards):
    """The refinement of the sample's cluster. A rule using this (or any function reading the
    `cluster` checkpoint) must also name results/clusters.tsv as an input: a job planned from a
    kept clusters.tsv is otherwise not replanned when the checkpoint reruns behind an upstream
    checkpoint (`choose_template`), and would read a cluster its sample has left (Snakemake
    9.27, snakemake/snakemake#3862: after `--forcerun template`, export failed with "'b3' is not
    in list"). Named as an input, the job depends on the checkpoint and is replanned once it
    has run.
    """
    table = pd.read_csv(
        checkpoints.cluster.get().output.clusters,
        sep="\t",
        dtype={"sample": str},
        keep_default_na=False,
    )
    cluster = int(table.loc[table["sample"] == wildcards.sample, "cluster"].iloc[0])
    return f"results/refine/cluster_{cluster}.npz"


def cluster_truth(wildcards):
    """The damaged members of a cluster with their undamaged originals (ground truth) and the
    records that carry an original into the template frame, for the cluster figure."""
    table = pd.read_csv(
        checkpoints.cluster.get().output.clusters,
        sep="\t",
        dtype={"sample": str},
        keep_default_na=False,
    )
    members = table.loc[table["cluster"] == int(wildcards.cluster), "sample"].tolist()
    damaged = [s for s in SHEET.damaged if s in members]
    return {
        "originals": [SHEET.original_path(s) for s in damaged],
        "normalized": [f"results/normalized/{s}.npz" for s in damaged],
        "matched": [f"results/matched/{s}.npz" for s in damaged],
    }


def refined_all(wildcards):
    return [f"results/refine/cluster_{k}.npz" for k in cluster_ids()]


def cluster_figures(wildcards):
    return [f"results/figures/clusters/cluster_{k}.png" for k in cluster_ids()]


def all_targets(wildcards):
    targets = [
        "results/clusters.tsv",
        "results/summary.tsv",
        "results/figures/dendrogram.png",
        "results/figures/summary.png",
    ]
    targets += expand(
        "results/restored/{sample}.{fmt}", sample=SAMPLES, fmt=RESTORED_FORMATS
    )
    targets += expand("results/restored/{sample}.npz", sample=SAMPLES)
    targets += expand("results/figures/confidence/{sample}.png", sample=SAMPLES)
    targets += cluster_figures(wildcards)
    if SHEET.damaged:
        targets.append("results/evaluation/restoration_error.tsv")
    targets += COMPARE_OUTPUTS
    targets += GROUPS_OUTPUTS
    return targets


COMPARE_OUTPUTS = [
    f"results/compare/{name}.tsv"
    for name in ("distance", "embedding", "separation", "regions", "region_samples")
] + [
    f"results/figures/compare/{name}.png"
    for name in ("distance", "embedding", "filter", "biclusters", "regions")
]


# The groups stage (Sec. 4.2.2) runs when the sheet has a `group` column.
GROUP_NAMES = list(dict.fromkeys(SHEET.groups().values())) if SHEET.has_groups else []
REPRESENTATIVES = expand(
    "results/groups/representatives/{group}.{fmt}",
    group=GROUP_NAMES,
    fmt=RESTORED_FORMATS,
)
# the site map (Fig. 17) needs the sheet's x and y columns
PLACED = {"x", "y"} <= set(SHEET.table.columns)
GROUPS_FIGURES = [
    f"results/figures/groups/{name}.png"
    for name in ("members", "dendrogram") + (("sitemap",) if PLACED else ())
]
GROUPS_OUTPUTS = (
    [f"results/groups/{name}.tsv" for name in ("clusters", "summary", "evaluation")]
    + REPRESENTATIVES
    + GROUPS_FIGURES
    if SHEET.has_groups
    else []
)


def groups_settings():
    """The `groups` section as keyword arguments of intrashape.stages.groups.analyse_groups."""
    cfg = config["groups"]
    return {
        "groups": SHEET.groups(),
        "positions": SHEET.group_positions(),
        "c": cfg["c"],
        "weight": cfg["weight"],
        "min_pool": cfg["min_pool"],
        "linkage": cfg["linkage"],
        "n_clusters": cfg["n_clusters"],
        "height": cfg["height"],
        "outlier_z": cfg["outlier_z"],
        "n_permutations": cfg["permutations"],
        "tol": config["restore"]["tol"],
        "max_iter": config["restore"]["max_iter"],
        "seed": config["seed"],
    }


def compare_settings():
    """The `compare` section as keyword arguments of intrashape.stages.compare.compare."""
    cfg, regions = config["compare"], config["compare"]["regions"]
    return {
        "linkage": cfg["linkage"],
        "components": cfg["components"],
        "cp_rank": cfg["cp_rank"],
        "reference": regions["reference"],
        "part": regions["filter"],
        "c": regions["c"],
        "threshold": regions["threshold"],
        "z": regions["z"],
        "spatial": None if regions["spatial"] == "none" else regions["spatial"],
        "min_density": regions["min_density"],
        "min_lift": regions["min_lift"],
        "min_samples": regions["min_samples"],
        "min_points": regions["min_points"],
    }


def matching_example():
    """The sample of the shape-matching figure (Fig. 20): the first undamaged sample of the
    sheet that is not the template (else the first that is not the template)."""
    template = template_id()
    others = [s for s in SAMPLES if s != template] or [template]
    return next((s for s in others if s not in SHEET.damaged), others[0])


def paper_figures(wildcards):
    """Every figure after the paper that the bundled data can make (target `paper`).

    Figs. 7-9 (verification), 11-14 (dendrogram, clusters and restorations), 15-17 (groups,
    with a `group` column), 18 (distance matrix), 19/24 (identifiable regions), 20 (shape
    matching, for 2D outlines: on a 3D surface the pairs are too short to read in a
    projection) and 23 (the RPCA filter).
    """
    verify = [
        f"results/verify/{variant}/{name}.png"
        for variant in config["verify"]["variants"]
        for name in ("overview", "errors")
    ]
    return (
        verify
        + ["results/verify/c_study.png", "results/verify/c_curve.png"]
        + ["results/figures/dendrogram.png", "results/clusters.tsv"]  # see cluster_of
        + cluster_figures(wildcards)
        + ([f"results/figures/matching/{matching_example()}.png"] if DIM == 2 else [])
        + [t for t in COMPARE_OUTPUTS if t.endswith(".png")]
        + (GROUPS_FIGURES if SHEET.has_groups else [])
    )


# Cluster resources (issue 12): what a job asks SLURM for grows with what it holds. Peaks
# measured by sampling each rule's process on the faces demo and on 20 scans of 322,812
# vertices (benchmarks/README.md, "Cluster resources"): the interpreter with the library is
# about 100 MB; reading and cutting a 16 MB scan peaks at 210-330 MB; evaluate holds all its
# scans (1.2 GB for 2 damaged scans); masked RPCA peaks at 4.2 x D (RESULTS_rpca.md). Requests
# are above every measured peak, and double on the one retry (`attempt`).
BASE_MB = 350


def template_points(res):
    """resolution.low / .high as a number: `auto` resolves per template at run time, so a
    request takes its upper bound over templates (stages.template.auto_resolutions)."""
    low, high = auto_resolutions(
        DIM, config["resolution"]["low"], config["resolution"]["high"]
    )
    return {"low": low, "high": high}[res]


def _matrix_mb(res):
    """Size of D (float64) at a resolution, in MB: dim x points rows, one column a sample."""
    return 8 * DIM * template_points(res) * len(SAMPLES) / 2**20


def mem_inputs(wildcards, input, attempt):
    """Rules that read a scan (damage, normalize, export, figures): 20 x its files."""
    return int((BASE_MB + 20 * input.size_mb) * attempt)


def runtime_inputs(wildcards, input, attempt):
    return int((10 + input.size_mb) * attempt)


def mem_align(wildcards, attempt):
    """ICP on a scan reduced to resolution.sample_max points (KD-trees, the starts)."""
    return int((BASE_MB + 0.015 * config["resolution"]["sample_max"]) * attempt)


def mem_match(wildcards, attempt):
    """CPD's (max_points, max_points) kernel G and its E-step matrix P (float64), and the
    template (282 MB peak RSS for one face-cloud fit at the default 4000, measured once outside
    the benchmarks).
    """
    fit = config["match"]["max_points"]
    kernel = 8 * fit * min(fit, config["resolution"]["sample_max"])
    return int(
        (BASE_MB + 2 * kernel / 2**20 + 0.02 * template_points("high")) * attempt
    )


def mem_template(wildcards, attempt):
    """Remeshing the template at resolution.high (pymeshlab)."""
    return int((BASE_MB + 0.05 * template_points("high")) * attempt)


def mem_choose_template(wildcards, input, attempt):
    """choose_template holds every normalized sample: their arrays take 2.0 x the (compressed)
    files (4.0 MB for the faces demo's 1.96 MB; peak 111 MB in all), asked for as 3 x.
    """
    return int((BASE_MB + 3 * input.size_mb) * attempt)


def runtime_choose_template(wildcards, attempt):
    """Minutes: about 1.2 s of CPU a sample (12.6 s at 12 faces, 59.7 s at 48), so 3 s."""
    return int((10 + 0.05 * len(SAMPLES)) * attempt)


def mem_matrix(wildcards, attempt):
    """assemble: D and Omega at both resolutions while they are written."""
    return int((BASE_MB + 3 * (_matrix_mb("low") + _matrix_mb("high"))) * attempt)


# Peak RSS of the whole job per MB of D (the matrix it reads), measured on the faces demo's
# records tiled to more samples (benchmarks/README.md, "Cluster resources"): restore_rough
# 7.0 x D (D of 11.8 to 35.4 MB: RPCA's 4.2 x D, the matrix itself, A and E saved, the
# confidence); refine 14 x D (1.5 to 11.8 MB: it also reads the rough A and E, chooses c by
# held-out restorations and repairs each member with more). Asked for with 1.5x headroom.
ROUGH_PEAK_PER_D = 7.0
REFINE_PEAK_PER_D = 14.0


def mem_rpca_rough(wildcards, attempt):
    """Masked RPCA of all samples at the job's resolution (restore_rough runs at both)."""
    return int((BASE_MB + 1.5 * ROUGH_PEAK_PER_D * _matrix_mb(wildcards.res)) * attempt)


def mem_refine(wildcards, attempt):
    """refine: a cluster's group at high resolution (all samples: an upper bound)."""
    return int((BASE_MB + 1.5 * REFINE_PEAK_PER_D * _matrix_mb("high")) * attempt)


def runtime_refine(wildcards, attempt):
    """Minutes. CPU grows with D x samples (c auto, the repair's held-out restorations, which
    share group restorations since issue 12): 282 s for the 160-member cluster of the
    161-scan run (D 38.6 MB; benchmarks/RESULTS_paper_scale.md), 0.046 s per MB x sample;
    asked for as 3 x that."""
    return int((10 + 0.0025 * _matrix_mb("high") * len(SAMPLES)) * attempt)


def mem_evaluate(wildcards, input, attempt):
    """evaluate holds one damaged sample's original and damaged copy at a time: 1.8 GB for a
    24 MB scan and its 20 MB copy (161-scan run), asked for as 60 x that pair."""
    pair = max(map(_size_mb, input.originals), default=0) + max(
        map(_size_mb, input.damaged), default=0
    )
    return int((BASE_MB + 60 * pair) * attempt)


def runtime_evaluate(wildcards, attempt):
    """Minutes: 6.7 s of CPU a damaged 500,000-vertex scan (161-scan run), asked for as 3 x."""
    return int((10 + 0.35 * len(SHEET.damaged)) * attempt)


def _size_mb(path):
    return Path(path).stat().st_size / 2**20


def mem_rpca_high(wildcards, attempt):
    """verify, c_curve, c_study: masked RPCA of the high-resolution matrix (not re-measured)."""
    return int((BASE_MB + 1.5 * 4.2 * _matrix_mb("high")) * attempt)


def runtime_rpca(wildcards, attempt):
    """Minutes: 38 s measured for 30,000 x 1,000 (240 MB); 10 min plus 1 min per 10 MB of D."""
    return int((10 + _matrix_mb("high") / 10) * attempt)
