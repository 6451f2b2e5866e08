# Figures: the dendrogram, inputs beside restorations for every cluster, the per-sample
# summary and confidence, and the template matched to one sample (Fig. 20). Each figure is its own rule, so a plotting failure blocks no stage.


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    figure_dendrogram,
    figure_cluster,
    figure_summary,
    figure_matching,


rule figure_dendrogram:
    input:
        clusters="results/cluster/clusters.npz",
        code=code_for("scripts/figure_dendrogram.py"),
    output:
        report(
            "results/figures/dendrogram.png",
            caption="../report/dendrogram.rst",
            category="Clustering",
        ),
    log:
        "results/logs/figures/dendrogram.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        damaged=SHEET.damaged,
    script:
        "../scripts/figure_dendrogram.py"


rule figure_cluster:
    input:
        unpack(cluster_truth),
        clusters="results/clusters.tsv",  # see cluster_of
        refined="results/refine/cluster_{cluster}.npz",
        matrix="results/matrix/high.npz",
        template="results/template/template.npz",
        code=code_for("scripts/figure_cluster.py"),
    output:
        report(
            "results/figures/clusters/cluster_{cluster}.png",
            caption="../report/cluster.rst",
            category="Restoration",
            labels={"cluster": "{cluster}"},
        ),
    log:
        "results/logs/figures/cluster_{cluster}.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=10,
    params:
        damaged=SHEET.damaged,
        merge=config["restore"]["merge"],
    script:
        "../scripts/figure_cluster.py"


rule figure_summary:
    input:
        summary="results/summary.tsv",
        code=code_for("scripts/figure_summary.py"),
    output:
        report(
            "results/figures/summary.png",
            caption="../report/summary.rst",
            category="Restoration",
        ),
    log:
        "results/logs/figures/summary.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        damaged=SHEET.damaged,
    script:
        "../scripts/figure_summary.py"


rule figure_confidence:
    input:
        restored="results/restored/{sample}.npz",
        template="results/template/template.npz",
        code=code_for("scripts/figure_confidence.py"),
    output:
        report(
            "results/figures/confidence/{sample}.png",
            caption="../report/confidence.rst",
            category="Confidence",
            labels={"sample": "{sample}"},
        ),
    log:
        "results/logs/figures/confidence_{sample}.log",
    group:
        "export"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=runtime_inputs,
    params:
        damaged=SHEET.damaged,
    script:
        "../scripts/figure_confidence.py"


rule figure_matching:
    input:
        template="results/template/template.npz",
        normalized="results/normalized/{sample}.npz",
        matched="results/matched/{sample}.npz",
        code=code_for("scripts/figure_matching.py"),
    output:
        report(
            "results/figures/matching/{sample}.png",
            caption="../report/matching.rst",
            category="Correspondence",
            labels={"sample": "{sample}"},
        ),
    log:
        "results/logs/figures/matching_{sample}.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=10,
    script:
        "../scripts/figure_matching.py"
