# Glue: config and sample-sheet validation, input functions and target lists.
# Top-level code here runs for every job on a cluster, so it only reads the sheet and file headers.

import sys
from pathlib import Path

import pandas as pd
from snakemake.utils import validate

# The library of this checkout: imported here for the sheet, and by every rule script through the
# link scripts/intrashape -> ../src/intrashape (Snakemake puts a script's folder on sys.path), so
# the workflow runs with or without `pip install`, in conda environments too.
LIBRARY_ROOT = Path(workflow.basedir) / "src"
sys.path.insert(0, str(LIBRARY_ROOT))

from intrashape.sheet import SampleSheet  # noqa: E402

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
SAMPLES = SHEET.ids
TEMPLATE = SHEET.template
DIM = SHEET.dim
RESTORED_FORMATS = ["ply"] if DIM == 3 else ["csv", "png"]
if config["match"]["method"] == "contour" and DIM != 2:
    raise ValueError(
        f"config match.method: 'contour' registers 2D contours, but the sheet "
        f"{config['samples']} holds {DIM}D shapes; use 'cpd' or 'mls'"
    )


wildcard_constraints:
    sample="|".join(map(str, SAMPLES)) if SAMPLES else "[A-Za-z0-9_.-]+",
    res="low|high",
    cluster=r"\d+",
    ext="ply|csv|png",
    variant="paper|held_out|isolated",


def code(*modules):
    """Library modules a rule depends on, so that editing one reruns exactly its rules."""
    return [str(LIBRARY_ROOT / "intrashape" / f"{m}.py") for m in modules]


def shape_input(wildcards):
    """The file a sample enters the group with: its damaged copy, or the original."""
    return SHEET.group_path(wildcards.sample)


def original_input(wildcards):
    return SHEET.original_path(wildcards.sample)


def landmark_files(wildcards):
    """The sample's and the template's landmark files, when MLS can use both."""
    if config["match"]["method"] != "mls":
        return {}
    sample, template = SHEET.landmarks(wildcards.sample), SHEET.landmarks(TEMPLATE)
    if not (sample and template):
        return {}
    return {
        "landmarks": sample,
        "template_landmarks": template,
        "template_normalized": f"results/normalized/{TEMPLATE}.npz",
    }


def sample_scale(wildcards):
    return SHEET.scale(wildcards.sample)


def cluster_ids():
    """Cluster numbers, known once the `cluster` checkpoint has run."""
    table = pd.read_csv(checkpoints.cluster.get().output.clusters, sep="\t")
    return sorted(table["cluster"].unique().tolist())


def cluster_of(wildcards):
    table = pd.read_csv(
        checkpoints.cluster.get().output.clusters, sep="\t", dtype={"sample": str}
    )
    cluster = int(table.loc[table["sample"] == wildcards.sample, "cluster"].iloc[0])
    return f"results/refine/cluster_{cluster}.npz"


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
    return targets
