"""Rules figure_compare_*: one figure of the comparison (Figs. 18, 19, 23, 24 after the paper)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import ComparisonRecord
from intrashape.logs import rule_logger
from intrashape.stages.compare_figures import comparison_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

name = snakemake.params.figure
rule_logger(snakemake.log[0], f"figure_compare[{name}]")
comparison_figure(name, ComparisonRecord.load(snakemake.input.record), snakemake.output[0])
