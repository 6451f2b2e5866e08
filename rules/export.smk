# Per-sample export in the sample's own input coordinates, the evaluation against the
# undamaged originals, and the per-sample summary table.


rule export:
    input:
        refined=cluster_of,
        matched="results/matched/{sample}.npz",
        aligned="results/aligned/{sample}.npz",
        sample="results/normalized/{sample}.npz",
        template="results/template/template.npz",
        code=code("io", "merge", "normalize", "restore"),
    output:
        shapes=expand("results/restored/{{sample}}.{fmt}", fmt=RESTORED_FORMATS),
        arrays="results/restored/{sample}.npz",
    params:
        merge=config["restore"]["merge"],
    log:
        "results/logs/export/{sample}.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/export.py"


rule evaluate:
    input:
        restored=collect("results/restored/{sample}.npz", sample=SHEET.damaged),
        originals=[SHEET.original_path(s) for s in SHEET.damaged],
        code=code("io", "evaluate"),
    output:
        "results/evaluation/restoration_error.tsv",
    params:
        samples=SHEET.damaged,
    log:
        "results/logs/evaluate.log",
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/evaluate.py"


rule summary:
    input:
        matrix="results/matrix/high.npz",
        refined=refined_all,
        clusters="results/clusters.tsv",
        aligned=collect("results/aligned/{sample}.npz", sample=SAMPLES),
        code=code("io", "restore"),
    output:
        "results/summary.tsv",
    params:
        samples=SAMPLES,
    log:
        "results/logs/summary.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/summary.py"
