"""Rule figure_summary: per-sample missing fraction and residual."""

from typing import TYPE_CHECKING

import pandas as pd

from intrashape.logs import rule_logger
from intrashape.stages.report import summary_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

rule_logger(snakemake.log[0], "figure_summary")
table = pd.read_csv(
    snakemake.input.summary, sep="\t", dtype={"sample": str}, keep_default_na=False, na_values=[""]
)
summary_figure(table, snakemake.output[0], damaged=snakemake.params.damaged)
