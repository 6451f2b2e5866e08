"""Rule restore_rough: masked RPCA of every sample and its confidence (Eq. 15, Sec. 4.1.1)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import MatrixRecord
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.restore import restore_rough

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], f"restore_rough[{snakemake.wildcards.res}]")
matrix = MatrixRecord.load(snakemake.input.matrix)
with stage_errors(log, "rough restoration"):
    record = restore_rough(
        matrix,
        c=params.c,
        confidence_z=params.confidence_z,
        tol=params.tol,
        max_iter=params.max_iter,
        log=log,
    )
record.save(snakemake.output[0])
