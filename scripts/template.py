"""Rule template: crop the template to its ROI and sample it at two resolutions (Sec. 3.2.1)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger
from intrashape.template import sample_template

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "template")
tpl = load_npz(snakemake.input.template, required=("points", "faces"))
faces = tpl["faces"] if len(tpl["faces"]) else None
sampled = {
    res: sample_template(
        tpl["points"], faces, getattr(params, res), roi=params.roi, seed=params.seed
    )
    for res in ("low", "high")
}
for res, s in sampled.items():
    log.info(
        "template %s, %s resolution: %d points (asked %d)",
        params.sample,
        res,
        len(s.points),
        getattr(params, res),
    )
empty = np.zeros((0, 3), dtype=np.int64)
save_npz(
    snakemake.output[0],
    sample=np.str_(params.sample),
    points=tpl["points"],
    faces=tpl["faces"],
    low_points=sampled["low"].points,
    high_points=sampled["high"].points,
    high_faces=sampled["high"].faces if sampled["high"].faces is not None else empty,
)
