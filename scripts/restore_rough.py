"""Rule restore_rough: masked RPCA of every sample at low resolution (Eq. 15, Sec. 4.1.1)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.io import load_npz, save_npz
from intrashape.logs import rule_logger
from intrashape.restore import restore_group

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "restore_rough")
mat = load_npz(snakemake.input.matrix, required=("D", "observed", "sample_ids", "flagged"))
try:
    result = restore_group(
        mat["D"],
        mat["observed"],
        mat["flagged"],
        c=params.c,
        tol=params.tol,
        max_iter=params.max_iter,
        sample_ids=mat["sample_ids"],
    )
except ValueError as err:
    raise SystemExit(f"rough restoration: {err}") from None
(log.info if result.converged else log.warning)(
    "masked RPCA: %d iterations, converged %s, rank %d",
    result.iterations,
    result.converged,
    result.rank,
)
save_npz(
    snakemake.output[0],
    A=result.A,
    E=result.E,
    sample_ids=mat["sample_ids"],
    flagged=mat["flagged"],
    iterations=np.int64(result.iterations),
    converged=np.bool_(result.converged),
    rank=np.int64(result.rank),
)
