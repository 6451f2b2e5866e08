"""Rule figure_summary: per-sample missing fraction and residual."""

from typing import TYPE_CHECKING

import pandas as pd

from intrashape.figures import plot_restoration_summary
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

rule_logger(snakemake.log[0], "figure_summary")
table = pd.read_csv(snakemake.input.summary, sep="\t", dtype={"sample": str})
plot_restoration_summary(
    table["sample"].tolist(),
    table["missing_fraction"].to_numpy(),
    table["residual"].to_numpy(),
    table["flagged"].to_numpy(bool),
    snakemake.output[0],
)
