# Group ("tower") analysis (Sec. 4.2.2), when the sheet has a `group` column: restoration
# within each group from its own samples and its nearest groups', representatives, clusters
# of groups, outliers; and its figures (Figs. 15-17 after the paper).


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    figure_groups_members,
    figure_groups_dendrogram,
    figure_groups_sitemap,


rule groups:
    input:
        matrix="results/matrix/high.npz",
        rough="results/restore_rough/high.npz",
        template="results/template/template.npz",
        template_normalized=template_normalized,
        template_original=template_original,
        normalized=collect("results/normalized/{sample}.npz", sample=SHEET.damaged),
        matched=collect("results/matched/{sample}.npz", sample=SHEET.damaged),
        restored=collect("results/restored/{sample}.npz", sample=SHEET.damaged),
        originals=[SHEET.original_path(s) for s in SHEET.damaged],
        code=code_for("scripts/groups.py"),
    output:
        record="results/groups/groups.npz",
        clusters="results/groups/clusters.tsv",
        summary="results/groups/summary.tsv",
        evaluation="results/groups/evaluation.tsv",
        representatives=REPRESENTATIVES,
    log:
        "results/logs/groups.log",
    benchmark:
        "results/benchmarks/groups.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 2
    resources:
        mem_mb=mem_rpca_high,
        runtime=runtime_rpca,
    params:
        damaged=SHEET.damaged,
        settings=groups_settings(),
    script:
        "../scripts/groups.py"


rule figure_groups_members:
    input:
        record="results/groups/groups.npz",
        code=code_for("scripts/figure_groups.py"),
    output:
        report(
            "results/figures/groups/members.png",
            caption="../report/groups_members.rst",
            category="Groups",
        ),
    log:
        "results/logs/figures/groups_members.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="members",
    script:
        "../scripts/figure_groups.py"


rule figure_groups_dendrogram:
    input:
        record="results/groups/groups.npz",
        code=code_for("scripts/figure_groups.py"),
    output:
        report(
            "results/figures/groups/dendrogram.png",
            caption="../report/groups_dendrogram.rst",
            category="Groups",
        ),
    log:
        "results/logs/figures/groups_dendrogram.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="dendrogram",
    script:
        "../scripts/figure_groups.py"


rule figure_groups_sitemap:
    input:
        record="results/groups/groups.npz",
        code=code_for("scripts/figure_groups.py"),
    output:
        report(
            "results/figures/groups/sitemap.png",
            caption="../report/groups_sitemap.rst",
            category="Groups",
        ),
    log:
        "results/logs/figures/groups_sitemap.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="sitemap",
    script:
        "../scripts/figure_groups.py"
