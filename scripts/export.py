"""Rule export: one sample's restored shape in its own input coordinates."""

from typing import TYPE_CHECKING

from intrashape.artifacts import MatchRecord, NormalizedShape, RefinementRecord, TemplateRecord
from intrashape.io import write_shape
from intrashape.io.writers import ORIGIN_KEY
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
shape = record.points if record.outline is None else record.outline
for path in snakemake.output.shapes:
    size, origin = (
        (None, (0.0, 0.0))
        if path.endswith((".ply", ".csv"))
        else image_size(normalized, inp.original, shape)
    )
    if origin != (0.0, 0.0):
        log.info("%s: pixel (0, 0) is the point %s (PNG text %s)", path, origin, ORIGIN_KEY)
    write_shape(path, shape, faces, size, origin)
record.save(snakemake.output.arrays)
