"""Rule figure_dendrogram: the hierarchy of the rough restorations and its cut (Sec. 4.1),
synthetically damaged samples marked."""

from typing import TYPE_CHECKING

from intrashape.artifacts import ClusterRecord
from intrashape.logs import rule_logger
from intrashape.stages.report import dendrogram_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

rule_logger(snakemake.log[0], "figure_dendrogram")
dendrogram_figure(
    ClusterRecord.load(snakemake.input.clusters),
    snakemake.output[0],
    damaged=snakemake.params.damaged,
)
