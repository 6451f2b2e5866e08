"""Rule figure_cluster: a cluster's matched inputs beside their restorations."""

from typing import TYPE_CHECKING

from intrashape.figures import plot_cluster_gallery
from intrashape.io import load_npz
from intrashape.logs import rule_logger
from intrashape.matrix import point_mask, unstack

if TYPE_CHECKING:
    from snakemake.script import snakemake

cluster = snakemake.wildcards.cluster
rule_logger(snakemake.log[0], f"figure_cluster[{cluster}]")
refined = load_npz(snakemake.input.refined, required=("A", "sample_ids"))
mat = load_npz(snakemake.input.matrix, required=("D", "observed", "sample_ids", "dim"))
tpl = load_npz(snakemake.input.template, required=("high_faces",))
dim = int(mat["dim"])
ids = mat["sample_ids"].tolist()
cols = [ids.index(s) for s in refined["sample_ids"]]
plot_cluster_gallery(
    refined["sample_ids"].tolist(),
    unstack(mat["D"][:, cols], dim),
    point_mask(mat["observed"][:, cols], dim),
    unstack(refined["A"], dim),
    snakemake.output[0],
    faces=tpl["high_faces"] if len(tpl["high_faces"]) else None,
    title=f"Cluster {cluster}: inputs above restorations",
)
