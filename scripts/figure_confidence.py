"""Rule figure_confidence: a restored shape coloured by its per-point confidence."""

from typing import TYPE_CHECKING

from intrashape.artifacts import RestoredRecord, TemplateRecord
from intrashape.logs import rule_logger
from intrashape.stages.report import confidence_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
rule_logger(snakemake.log[0], f"figure_confidence[{sample}]")
confidence_figure(
    RestoredRecord.load(snakemake.input.restored),
    TemplateRecord.load(snakemake.input.template),
    sample,
    snakemake.output[0],
    damaged=sample in snakemake.params.damaged,
)
