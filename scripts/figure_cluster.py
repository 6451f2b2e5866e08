"""Rule figure_cluster: a cluster's matched inputs above their exported restorations, and the
undamaged originals of its damaged members (ground truth)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import (
    MatchRecord,
    MatrixRecord,
    NormalizedShape,
    RefinementRecord,
    TemplateRecord,
)
from intrashape.io import read_shape
from intrashape.logs import rule_logger
from intrashape.stages.report import cluster_figure, truth_in_template_frame

if TYPE_CHECKING:
    from snakemake.script import snakemake

cluster, inp, par = snakemake.wildcards.cluster, snakemake.input, snakemake.params
rule_logger(snakemake.log[0], f"figure_cluster[{cluster}]")
damaged = [s for s in par.damaged if f"results/matched/{s}.npz" in inp.matched]
truth = {
    s: truth_in_template_frame(read_shape(o), NormalizedShape.load(n), MatchRecord.load(m))
    for s, o, n, m in zip(damaged, inp.originals, inp.normalized, inp.matched, strict=True)
}
cluster_figure(
    RefinementRecord.load(inp.refined),
    MatrixRecord.load(inp.matrix),
    TemplateRecord.load(inp.template),
    cluster,
    snakemake.output[0],
    merge=par.merge,
    damaged=par.damaged,
    truth=truth,
)
