"""Checkpoint choose_template: the template sample, by group consensus (Sec. 3.2.1)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import NormalizedShape
from intrashape.logs import rule_logger
from intrashape.stages.template import choose_template

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "choose_template")
table = choose_template(
    [NormalizedShape.load(p) for p in snakemake.input.normalized],
    list(params.samples),
    template=params.template,
    seed=params.seed,
    log=log,
)
table.to_csv(snakemake.output[0], sep="\t", index=False, float_format="%.6g")
