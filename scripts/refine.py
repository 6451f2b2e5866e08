"""Rule refine: masked RPCA of one cluster's refinement group at high resolution (Sec. 4.1)."""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger
from intrashape.restore import restore_group

if TYPE_CHECKING:
    from snakemake.script import snakemake

cluster = int(snakemake.wildcards.cluster)
params = snakemake.params
log = rule_logger(snakemake.log[0], f"refine[{cluster}]")
mat = load_npz(snakemake.input.matrix, required=("D", "observed", "sample_ids", "flagged"))
ids = mat["sample_ids"].tolist()
groups = pd.read_csv(snakemake.input.groups, sep="\t", dtype={"sample": str})
clusters = pd.read_csv(snakemake.input.clusters, sep="\t", dtype={"sample": str})
members = clusters.loc[clusters["cluster"] == cluster, "sample"].tolist()
group = groups.loc[groups["cluster"] == cluster, "sample"].tolist()
# The refinement group plus the cluster's flagged members, which are completed from it.
columns = [ids.index(s) for s in dict.fromkeys(group + members)]
try:
    result = restore_group(
        mat["D"][:, columns],
        mat["observed"][:, columns],
        mat["flagged"][columns],
        c=params.c,
        tol=params.tol,
        max_iter=params.max_iter,
        sample_ids=[ids[k] for k in columns],
    )
except ValueError as err:
    raise SystemExit(f"refinement of cluster {cluster}: {err}") from None
log.info(
    "cluster %d: %d members, group of %d; %d iterations, converged %s, rank %d",
    cluster,
    len(members),
    len(group),
    result.iterations,
    result.converged,
    result.rank,
)
keep = [columns.index(ids.index(s)) for s in members]
save_npz(
    snakemake.output[0],
    A=result.A[:, keep],
    E=result.E[:, keep],
    sample_ids=np.array(members),
    group=np.array(group),
    iterations=np.int64(result.iterations),
    converged=np.bool_(result.converged),
    rank=np.int64(result.rank),
)
