# Per-sample correspondence (Sec. 3.2, Algorithm 1): rigid alignment, then template deformation
# and nearest neighbours with a threshold.


rule align:
    input:
        sample="results/normalized/{sample}.npz",
        template=template_record,
        code=code_for("scripts/align.py"),
    output:
        "results/aligned/{sample}.npz",
    log:
        "results/logs/align/{sample}.log",
    benchmark:
        "results/benchmarks/align/{sample}.tsv"
    group:
        "correspond"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_align,
        runtime=20,
    params:
        estimate_scale=config["align"]["estimate_scale"],
        symmetry=config["align"]["symmetry"],
        trim=config["align"]["trim"],
        max_iter=config["align"]["max_iter"],
        seed=config["seed"],
    script:
        "../scripts/align.py"


rule match:
    input:
        unpack(landmark_files),
        aligned="results/aligned/{sample}.npz",
        sample="results/normalized/{sample}.npz",
        template=template_record,
        code=code_for("scripts/match.py"),
    output:
        "results/matched/{sample}.npz",
    log:
        "results/logs/match/{sample}.log",
    benchmark:
        "results/benchmarks/match/{sample}.tsv"
    group:
        "correspond"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_match,
        runtime=30,
    params:
        method=METHOD,
        max_distance=config["match"]["max_distance"],
        substitute=config["match"]["substitute"],
        null_margin=config["match"]["null_margin"],
        deform={
            k: config["match"][k]
            for k in ("beta", "lam", "w", "sigma2", "max_iter", "max_points")
        },
        seed=config["seed"],
    script:
        "../scripts/match.py"
