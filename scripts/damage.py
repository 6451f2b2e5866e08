"""Rule damage: a seeded damaged copy of one sample; the original stays aside as truth."""

import zlib
from typing import TYPE_CHECKING

import numpy as np

from intrashape.damage import damage_shape
from intrashape.io import read_shape, save_npz, write_contour_csv, write_mesh, write_silhouette
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
params = snakemake.params
log = rule_logger(snakemake.log[0], f"damage[{sample}]")
shape = read_shape(snakemake.input.shape)
# One stream per sample, from the config seed and the id, so adding a sample changes no other.
rng = np.random.default_rng([params.seed, zlib.crc32(sample.encode())])
ordered = shape.dim == 2
result = damage_shape(
    shape.points, shape.faces, fraction=params.fraction, mode=params.mode, rng=rng, ordered=ordered
)
log.info(
    "sample %s: %s damage of %d of %d points",
    sample,
    params.mode,
    result.region.sum(),
    len(shape.points),
)
out = snakemake.output.shape
if out.endswith(".ply"):
    write_mesh(out, result.points, result.faces)
elif out.endswith(".csv"):
    write_contour_csv(out, result.points)
else:
    write_silhouette(out, result.points, shape.image_shape)
save_npz(snakemake.output.truth, region=result.region, kept=result.kept)
