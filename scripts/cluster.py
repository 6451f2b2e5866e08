"""Checkpoint cluster: hierarchical clustering of the rough restorations (Sec. 4.1)."""

from typing import TYPE_CHECKING

import pandas as pd

from intrashape.cluster import cluster_restorations
from intrashape.figures import plot_dendrogram
from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
out = snakemake.output
log = rule_logger(snakemake.log[0], "cluster")
rough = load_npz(snakemake.input.rough, required=("A", "sample_ids", "flagged"))
ids = rough["sample_ids"]
result = cluster_restorations(
    rough["A"].T,
    rough["flagged"],
    method=params.linkage,
    n_clusters=params.n_clusters,
    height=params.height,
    min_size=params.min_cluster_size,
)
pd.DataFrame(
    {
        "sample": ids,
        "cluster": result.labels,
        "flagged": rough["flagged"],
        "label": [params.labels.get(s, "") for s in ids],
    }
).to_csv(out.clusters, sep="\t", index=False)
pd.DataFrame(
    [(k, ids[i]) for k, idx in sorted(result.groups.items()) for i in idx],
    columns=["cluster", "sample"],
).to_csv(out.groups, sep="\t", index=False)
for k, idx in sorted(result.groups.items()):
    log.info(
        "cluster %d: members %s; refined with %s",
        k,
        ids[result.labels == k].tolist(),
        ids[idx].tolist(),
    )
save_npz(
    out.linkage,
    linkage=result.clustering.linkage,
    leaves=ids[result.members],
    cut_height=result.clustering.cut_height,
)
plot_dendrogram(
    result.clustering.linkage,
    list(ids[result.members]),
    out.dendrogram,
    cut_height=result.clustering.cut_height,
    clusters=result.clustering.labels,
)
