# Comparison of the restored group (Sec. 5): the distance matrix, the similarity tensor's
# embeddings and the identifiable regions of Algorithm 3, from earlier results only (the
# exported restorations in template order, the clusters, the sheet's labels); and its figures.


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    figure_compare_distance,
    figure_compare_embedding,
    figure_compare_filter,
    figure_compare_biclusters,
    figure_compare_regions,


rule compare:
    input:
        restored=collect("results/restored/{sample}.npz", sample=SAMPLES),
        template="results/template/template.npz",
        clusters="results/cluster/clusters.npz",
        code=code_for("scripts/compare.py"),
    output:
        record="results/compare/compare.npz",
        distance="results/compare/distance.tsv",
        embedding="results/compare/embedding.tsv",
        separation="results/compare/separation.tsv",
        regions="results/compare/regions.tsv",
        region_samples="results/compare/region_samples.tsv",
    log:
        "results/logs/compare.log",
    benchmark:
        "results/benchmarks/compare.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    params:
        samples=SAMPLES,
        labels=dict(zip(SAMPLES, SHEET.column("label"))),
        damaged=SHEET.damaged,
        seed=config["seed"],
        settings=compare_settings(),
    script:
        "../scripts/compare.py"


rule figure_compare_distance:
    input:
        record="results/compare/compare.npz",
        code=code_for("scripts/figure_compare.py"),
    output:
        report(
            "results/figures/compare/distance.png",
            caption="../report/compare_distance.rst",
            category="Comparison",
        ),
    log:
        "results/logs/figures/compare_distance.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="distance",
    script:
        "../scripts/figure_compare.py"


rule figure_compare_embedding:
    input:
        record="results/compare/compare.npz",
        code=code_for("scripts/figure_compare.py"),
    output:
        report(
            "results/figures/compare/embedding.png",
            caption="../report/compare_embedding.rst",
            category="Comparison",
        ),
    log:
        "results/logs/figures/compare_embedding.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="embedding",
    script:
        "../scripts/figure_compare.py"


rule figure_compare_filter:
    input:
        record="results/compare/compare.npz",
        code=code_for("scripts/figure_compare.py"),
    output:
        report(
            "results/figures/compare/filter.png",
            caption="../report/compare_filter.rst",
            category="Comparison",
        ),
    log:
        "results/logs/figures/compare_filter.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="filter",
    script:
        "../scripts/figure_compare.py"


rule figure_compare_biclusters:
    input:
        record="results/compare/compare.npz",
        code=code_for("scripts/figure_compare.py"),
    output:
        report(
            "results/figures/compare/biclusters.png",
            caption="../report/compare_biclusters.rst",
            category="Comparison",
        ),
    log:
        "results/logs/figures/compare_biclusters.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="biclusters",
    script:
        "../scripts/figure_compare.py"


rule figure_compare_regions:
    input:
        record="results/compare/compare.npz",
        code=code_for("scripts/figure_compare.py"),
    output:
        report(
            "results/figures/compare/regions.png",
            caption="../report/compare_regions.rst",
            category="Comparison",
        ),
    log:
        "results/logs/figures/compare_regions.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    params:
        figure="regions",
    script:
        "../scripts/figure_compare.py"
