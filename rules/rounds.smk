# Earlier rounds of correspondence and restoration (`restore.iterations` > 1; beyond the paper,
# whose Sec. 6 notes that its joint method "works not iteratively"). Round r matches every
# sample against its template and restores the group roughly (Eq. 15, high resolution); the
# mean of that restored group (rule mean_template) is the template of round r + 1, and the
# mean of the last of these rounds is the workflow's template (results/template/template.npz),
# which the rules of correspond.smk and restore.smk use as in a single round.


wildcard_constraints:
    round=r"\d+",


localrules:
    assemble_round,
    mean_template,


use rule template as template_round with:
    output:
        "results/rounds/{round}/template/template.npz",
    log:
        "results/logs/rounds/{round}/template.log",


use rule align as align_round with:
    input:
        sample="results/normalized/{sample}.npz",
        template=template_record,
        code=code_for("scripts/align.py"),
    output:
        "results/rounds/{round}/aligned/{sample}.npz",
    log:
        "results/logs/rounds/{round}/align/{sample}.log",
    benchmark:
        "results/benchmarks/rounds/{round}/align/{sample}.tsv"


use rule match as match_round with:
    input:
        unpack(landmark_files),
        aligned="results/rounds/{round}/aligned/{sample}.npz",
        sample="results/normalized/{sample}.npz",
        template=template_record,
        code=code_for("scripts/match.py"),
    output:
        "results/rounds/{round}/matched/{sample}.npz",
    log:
        "results/logs/rounds/{round}/match/{sample}.log",
    benchmark:
        "results/benchmarks/rounds/{round}/match/{sample}.tsv"


use rule assemble as assemble_round with:
    input:
        matched=collect("results/rounds/{{round}}/matched/{sample}.npz", sample=SAMPLES),
        code=code_for("scripts/assemble.py"),
    output:
        "results/rounds/{round}/matrix/{res}.npz",
    log:
        "results/logs/rounds/{round}/assemble/{res}.log",


use rule restore_rough as restore_rough_round with:
    input:
        matrix="results/rounds/{round}/matrix/{res}.npz",
        code=code_for("scripts/restore_rough.py"),
    output:
        "results/rounds/{round}/restore_rough/{res}.npz",
    log:
        "results/logs/rounds/{round}/restore_rough/{res}.log",
    benchmark:
        "results/benchmarks/rounds/{round}/restore_rough/{res}.tsv"


rule mean_template:
    input:
        template="results/rounds/{round}/template/template.npz",
        rough="results/rounds/{round}/restore_rough/high.npz",
        frame=template_normalized,
        code=code_for("scripts/mean_template.py"),
    output:
        "results/rounds/{round}/mean.npz",
    log:
        "results/logs/rounds/{round}/mean_template.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_matrix,
        runtime=10,
    script:
        "../scripts/mean_template.py"
