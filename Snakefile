# intrashape: intra-class shape restoration, clustering and comparison (Lu et al.).
# Table of contents only; the glue lives in rules/common.smk, the algorithms in src/intrashape.

from snakemake.utils import min_version

min_version("9.0")


configfile: "config.yaml"


include: "rules/common.smk"
include: "rules/preprocess.smk"
include: "rules/correspond.smk"
include: "rules/restore.smk"
include: "rules/rounds.smk"
include: "rules/export.smk"
include: "rules/figures.smk"
include: "rules/verify.smk"
include: "rules/compare.smk"
include: "rules/groups.smk"


rule all:
    default_target: True
    input:
        all_targets,


rule paper:
    input:
        paper_figures,
