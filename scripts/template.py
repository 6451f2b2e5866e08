"""Rule template: crop the template to its ROI and sample it at two resolutions (Sec. 3.2.1)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import NormalizedShape
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.template import template

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "template")
with stage_errors(log, f"template {params.sample!r} ({snakemake.input.template})"):
    record = template(
        NormalizedShape.load(snakemake.input.template),
        sample=params.sample,
        low=params.low,
        high=params.high,
        roi=params.roi,
        seed=params.seed,
        log=log,
    )
record.save(snakemake.output[0])
