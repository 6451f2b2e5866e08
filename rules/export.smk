# Per-sample export in the sample's own input coordinates, the evaluation against the
# undamaged originals, and the per-sample summary table.


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    summary,


rule export:
    input:
        refined=cluster_of,
        # the checkpoint's output, named although cluster_of reads it: see cluster_of
        clusters="results/clusters.tsv",
        matched="results/matched/{sample}.npz",
        sample="results/normalized/{sample}.npz",
        template="results/template/template.npz",
        original=original_input,
        code=code_for("scripts/export.py"),
    output:
        shapes=expand("results/restored/{{sample}}.{fmt}", fmt=RESTORED_FORMATS),
        arrays="results/restored/{sample}.npz",
    log:
        "results/logs/export/{sample}.log",
    group:
        "export"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=runtime_inputs,
    params:
        merge=config["restore"]["merge"],
    script:
        "../scripts/export.py"


rule evaluate:
    input:
        restored=collect("results/restored/{sample}.npz", sample=SHEET.damaged),
        originals=[SHEET.original_path(s) for s in SHEET.damaged],
        damaged=[group_path(s) for s in SHEET.damaged],
        template="results/template/template.npz",
        code=code_for("scripts/evaluate.py"),
    output:
        "results/evaluation/restoration_error.tsv",
    log:
        "results/logs/evaluate.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_evaluate,
        runtime=runtime_evaluate,
    params:
        samples=SHEET.damaged,
    script:
        "../scripts/evaluate.py"


rule summary:
    input:
        matrix="results/matrix/high.npz",
        refined=refined_all,
        clusters="results/cluster/clusters.npz",
        aligned=collect("results/aligned/{sample}.npz", sample=SAMPLES),
        code=code_for("scripts/summary.py"),
    output:
        "results/summary.tsv",
    log:
        "results/logs/summary.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_matrix,
        runtime=10,
    params:
        samples=SAMPLES,
    script:
        "../scripts/summary.py"
