"""Rule assemble: the data matrix D and the observed mask Omega at one resolution (Eq. 13)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger
from intrashape.matrix import stack

if TYPE_CHECKING:
    from snakemake.script import snakemake

res = snakemake.wildcards.res
log = rule_logger(snakemake.log[0], f"assemble[{res}]")
matched = [
    load_npz(p, required=(f"{res}_points", f"{res}_observed")) for p in snakemake.input.matched
]
matrix = stack(
    [m[f"{res}_points"] for m in matched],
    [m[f"{res}_observed"] for m in matched],
    snakemake.params.samples,
)
missing = np.array([1.0 - m[f"{res}_observed"].mean() for m in matched])
flagged = missing > snakemake.params.max_missing_fraction
for sid, frac in zip(matrix.sample_ids[flagged], missing[flagged], strict=True):
    log.warning(
        "sample %s: %.0f%% of the template is missing (more than max_missing_fraction "
        "%.2f); it is restored from the rest of the group but kept out of the group's "
        "own restoration and clustering",
        sid,
        100 * frac,
        snakemake.params.max_missing_fraction,
    )
log.info(
    "D is %d x %d, %.2f%% of entries missing", *matrix.D.shape, 100 * (1 - matrix.observed.mean())
)
save_npz(
    snakemake.output[0],
    D=matrix.D,
    observed=matrix.observed,
    sample_ids=matrix.sample_ids,
    dim=np.int64(matrix.dim),
    missing_fraction=missing,
    flagged=flagged,
)
