"""Rule groups: restoration within groups, representatives, clusters of groups (Sec. 4.2.2)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import MatrixRecord, NormalizedShape, RoughRecord, TemplateRecord
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.groups import analyse_groups, load_damaged, write_representatives

if TYPE_CHECKING:
    from snakemake.script import snakemake

inp, out, params = snakemake.input, snakemake.output, snakemake.params
log = rule_logger(snakemake.log[0], "groups")
template = TemplateRecord.load(inp.template)
template_normalized = NormalizedShape.load(inp.template_normalized)
with stage_errors(log, "groups"):
    result = analyse_groups(
        MatrixRecord.load(inp.matrix),
        RoughRecord.load(inp.rough),
        template,
        template_normalized,
        damaged=load_damaged(
            params.damaged, inp.normalized, inp.matched, inp.restored, inp.originals
        ),
        log=log,
        **params.settings,
    )
write_representatives(
    result, out.representatives, template, template_normalized, inp.template_original
)
result.record.save(out.record)
for name in ("clusters", "summary", "evaluation"):
    getattr(result, name).to_csv(out[name], sep="\t", index=False, float_format="%.6g")
