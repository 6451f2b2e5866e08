"""Rule refine: masked RPCA of one cluster's refinement group at high resolution (Sec. 4.1)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import ClusterRecord, MatrixRecord, RoughRecord, TemplateRecord
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.restore import refine

if TYPE_CHECKING:
    from snakemake.script import snakemake

cluster, params = int(snakemake.wildcards.cluster), snakemake.params
log = rule_logger(snakemake.log[0], f"refine[{cluster}]")
inp = snakemake.input
with stage_errors(log, f"refinement of cluster {cluster}"):
    record = refine(
        MatrixRecord.load(inp.matrix),
        RoughRecord.load(inp.rough),
        ClusterRecord.load(inp.clusters),
        TemplateRecord.load(inp.template),
        cluster,
        c=params.c,
        tol=params.tol,
        max_iter=params.max_iter,
        max_error=params.max_error,
        seed=params.seed,
        log=log,
    )
record.save(snakemake.output[0])
