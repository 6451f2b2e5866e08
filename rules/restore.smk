# Group stages (Secs. 3.3 and 4.1): the data matrices, rough restoration of all samples,
# clustering, and per-cluster refinement at high resolution. (A group-level calibration of the
# null threshold would go between match and assemble; `compare` and `groups` stages get their
# own rule files after export.)


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    assemble,
    cluster,


rule assemble:
    input:
        matched=collect("results/matched/{sample}.npz", sample=SAMPLES),
        code=code_for("scripts/assemble.py"),
    output:
        "results/matrix/{res}.npz",
    log:
        "results/logs/assemble/{res}.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_matrix,
        runtime=10,
    params:
        samples=SAMPLES,
        max_missing_fraction=config["restore"]["max_missing_fraction"],
    script:
        "../scripts/assemble.py"


rule restore_rough:
    input:
        matrix="results/matrix/{res}.npz",
        code=code_for("scripts/restore_rough.py"),
    output:
        "results/restore_rough/{res}.npz",
    log:
        "results/logs/restore_rough/{res}.log",
    benchmark:
        "results/benchmarks/restore_rough/{res}.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_rpca_rough,
        runtime=runtime_rpca,
    params:
        c=config["restore"]["c_rough"],
        confidence_z=config["restore"]["confidence_z"],
        tol=config["restore"]["tol"],
        max_iter=config["restore"]["max_iter"],
    script:
        "../scripts/restore_rough.py"


checkpoint cluster:
    input:
        rough="results/restore_rough/low.npz",
        code=code_for("scripts/cluster.py"),
    output:
        clusters="results/clusters.tsv",
        groups="results/cluster/refine_groups.tsv",
        record="results/cluster/clusters.npz",
    log:
        "results/logs/cluster.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_matrix,
        runtime=10,
    params:
        linkage=config["cluster"]["linkage"],
        n_clusters=config["cluster"]["n_clusters"],
        height=config["cluster"]["height"],
        min_cluster_size=config["cluster"]["min_cluster_size"],
        labels=dict(zip(SAMPLES, SHEET.column("label"))),
    script:
        "../scripts/cluster.py"


rule refine:
    input:
        matrix="results/matrix/high.npz",
        rough="results/restore_rough/high.npz",
        clusters="results/cluster/clusters.npz",
        template="results/template/template.npz",
        code=code_for("scripts/refine.py"),
    output:
        "results/refine/cluster_{cluster}.npz",
    log:
        "results/logs/refine/cluster_{cluster}.log",
    benchmark:
        "results/benchmarks/refine/cluster_{cluster}.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_refine,
        runtime=runtime_refine,
    params:
        c=config["restore"]["c"],
        tol=config["restore"]["tol"],
        max_iter=config["restore"]["max_iter"],
        max_error=config["restore"]["max_predicted_error"],
        seed=config["seed"],
    script:
        "../scripts/refine.py"
