"""Rule c_study: the workflow's most incomplete samples restored with several c (Fig. 9)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.figures import plot_parameter_study
from intrashape.io import load_npz
from intrashape.logs import rule_logger
from intrashape.matrix import point_mask, unstack
from intrashape.restore import restore_group

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "c_study")
mat = load_npz(
    snakemake.input.matrix,
    required=("D", "observed", "sample_ids", "dim", "missing_fraction", "flagged"),
)
tpl = load_npz(snakemake.input.template, required=("high_faces",))
dim = int(mat["dim"])
shown = np.argsort(-mat["missing_fraction"], kind="stable")[:6]
restorations = []
for c in params.c_values:
    result = restore_group(
        mat["D"],
        mat["observed"],
        mat["flagged"],
        c=c,
        tol=params.tol,
        max_iter=params.max_iter,
        sample_ids=mat["sample_ids"],
    )
    log.info("c = %g: %d iterations, rank %d", c, result.iterations, result.rank)
    restorations.append(unstack(result.A[:, shown], dim))
plot_parameter_study(
    list(params.c_values),
    np.array(restorations),
    snakemake.output[0],
    faces=tpl["high_faces"] if len(tpl["high_faces"]) else None,
    sample_ids=mat["sample_ids"][shown].tolist(),
    inputs=unstack(mat["D"][:, shown], dim),
    input_masks=point_mask(mat["observed"][:, shown], dim),
)
