"""Rule figure_matching: the template matched to one sample (Fig. 20)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import MatchRecord, NormalizedShape, TemplateRecord
from intrashape.logs import rule_logger
from intrashape.stages.report import matching_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample, inp = snakemake.wildcards.sample, snakemake.input
rule_logger(snakemake.log[0], f"figure_matching[{sample}]")
matching_figure(
    TemplateRecord.load(inp.template),
    NormalizedShape.load(inp.normalized),
    MatchRecord.load(inp.matched),
    sample,
    snakemake.output[0],
)
