"""Rule normalize: read and validate one sample, centre it and scale it to unit RMS (Eq. 8)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.io import ShapeError, read_shape, save_npz
from intrashape.logs import rule_logger
from intrashape.normalize import normalize_points
from intrashape.template import reduce_shape

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
log = rule_logger(snakemake.log[0], f"normalize[{sample}]")
try:
    shape = read_shape(snakemake.input.shape)
except ShapeError as err:
    log.error("sample %s: %s", sample, err)
    raise SystemExit(f"sample {sample!r}: {err}") from None
norm = normalize_points(shape.points, scale=snakemake.params.scale)
# Eq. (8) on the full scan; only then reduce what alignment and matching work on.
reduced = reduce_shape(norm.points, shape.faces, snakemake.params.max_points)
if len(reduced.points) < len(norm.points):
    log.info(
        "reduced %d points to %d for alignment and matching", len(norm.points), len(reduced.points)
    )
log.info(
    "%s: %d points, %s, RMS radius %.6g",
    shape.source,
    len(shape.points),
    shape.kind,
    norm.rms_radius,
)
save_npz(
    snakemake.output[0],
    points=reduced.points,
    faces=reduced.faces if reduced.faces is not None else np.zeros((0, 3), dtype=np.int64),
    to_normalized=norm.transform.as_matrix(),
    rms_radius=np.float64(norm.rms_radius),
    kind=np.str_(shape.kind),
    image_shape=np.array(shape.image_shape or (0, 0), dtype=np.int64),
    source=np.str_(shape.source),
)
