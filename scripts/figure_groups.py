"""Rules figure_groups_*: one figure of the group analysis (Figs. 15-17 after the paper)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import GroupsRecord
from intrashape.logs import rule_logger
from intrashape.stages.groups_figures import groups_figure

if TYPE_CHECKING:
    from snakemake.script import snakemake

name = snakemake.params.figure
rule_logger(snakemake.log[0], f"figure_groups[{name}]")
groups_figure(name, GroupsRecord.load(snakemake.input.record), snakemake.output[0])
