"""Rule evaluate: each damaged sample's error against its undamaged original (input units)."""

from typing import TYPE_CHECKING

import pandas as pd

from intrashape.evaluate import restoration_error
from intrashape.io import load_npz, read_shape
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

log = rule_logger(snakemake.log[0], "evaluate")
faces = load_npz(snakemake.input.template, required=("high_faces",))["high_faces"]
rows = []
for sample, restored, original, damaged in zip(
    snakemake.params.samples,
    snakemake.input.restored,
    snakemake.input.originals,
    snakemake.input.damaged,
    strict=True,
):
    arrays = load_npz(restored, required=("points", "restored", "measured", "observed"))
    truth = read_shape(original)
    broken = read_shape(damaged)
    errors = restoration_error(
        arrays,
        truth.points,
        truth.faces,
        damaged_points=broken.points,
        damaged_faces=broken.faces,
        restored_faces=faces if len(faces) else None,
    )
    row = {"sample": sample, **errors}
    log.info("%s", row)
    rows.append(row)
pd.DataFrame(rows).to_csv(snakemake.output[0], sep="\t", index=False, float_format="%.6g")
