"""Rule export: one sample's restored shape in its own input coordinates."""

from typing import TYPE_CHECKING

from intrashape.artifacts import MatchRecord, NormalizedShape, RefinementRecord, TemplateRecord
from intrashape.io import write_shape
from intrashape.logs import rule_logger
from intrashape.stages.export import export, image_size

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample, inp = snakemake.wildcards.sample, snakemake.input
log = rule_logger(snakemake.log[0], f"export[{sample}]")
normalized, template = NormalizedShape.load(inp.sample), TemplateRecord.load(inp.template)
record = export(
    RefinementRecord.load(inp.refined),
    MatchRecord.load(inp.matched),
    normalized,
    template,
    sample=sample,
    merge=snakemake.params.merge,
    log=log,
)
faces = template.high_faces
for path in snakemake.output.shapes:
    size = (
        None
        if path.endswith((".ply", ".csv"))
        else image_size(normalized, inp.original, record.points)
    )
    write_shape(path, record.points, faces, size)
record.save(snakemake.output.arrays)
