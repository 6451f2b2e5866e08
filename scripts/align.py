"""Rule align: multi-start rigid ICP of one sample to the template (Sec. 3.2.1)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.align import align_rigid
from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
params = snakemake.params
log = rule_logger(snakemake.log[0], f"align[{sample}]")
moving = load_npz(snakemake.input.sample, required=("points",))["points"]
fixed = load_npz(snakemake.input.template, required=("points",))["points"]
result = align_rigid(
    moving,
    fixed,
    estimate_scale=params.estimate_scale,
    trim=params.trim,
    max_iter=params.max_iter,
    symmetry=params.symmetry,
    seed=params.seed,
)
(log.info if result else log.warning)("sample %s: %s", sample, result.message)
save_npz(
    snakemake.output[0],
    to_template=result.transform.as_matrix(),
    points=result.transform.apply(moving),
    rms=np.float64(result.rms),
    overlap=np.float64(result.overlap),
    converged=np.bool_(result.converged),
    message=np.str_(result.message),
)
