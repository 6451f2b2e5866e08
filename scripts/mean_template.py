"""Rule mean_template: the next round's template, the mean of a round's restored group."""

from typing import TYPE_CHECKING

from intrashape.artifacts import NormalizedShape, RoughRecord, TemplateRecord
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.template import mean_template

if TYPE_CHECKING:
    from snakemake.script import snakemake

inp = snakemake.input
log = rule_logger(snakemake.log[0], f"mean_template[{snakemake.wildcards.round}]")
with stage_errors(log, f"mean template of round {snakemake.wildcards.round}"):
    record = mean_template(
        TemplateRecord.load(inp.template),
        RoughRecord.load(inp.rough),
        NormalizedShape.load(inp.frame),
        log=log,
    )
record.save(snakemake.output[0])
