# Per-sample preprocessing (Sec. 3.2.1): synthetic damage, normalisation, and the template.


rule damage:
    input:
        shape=original_input,
        code=code("damage", "io"),
    output:
        shape="results/damaged/{sample}.{ext}",
        truth="results/damaged/{sample}.{ext}.truth.npz",
    params:
        fraction=config["damage"]["fraction"],
        mode=config["damage"]["mode"],
        seed=config["seed"],
    log:
        "results/logs/damage/{sample}.{ext}.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/damage.py"


rule normalize:
    input:
        shape=shape_input,
        code=code("io", "normalize"),
    output:
        "results/normalized/{sample}.npz",
    params:
        scale=sample_scale,
    log:
        "results/logs/normalize/{sample}.log",
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/normalize.py"


rule template:
    input:
        template=f"results/normalized/{TEMPLATE}.npz",
        code=code("io", "template"),
    output:
        "results/template/template.npz",
    params:
        sample=TEMPLATE,
        low=config["resolution"]["low"],
        high=config["resolution"]["high"],
        roi=config["roi"],
        seed=config["seed"],
    log:
        "results/logs/template.log",
    threads: 1
    resources:
        mem_mb=4000,
        runtime=20,
    conda:
        "../envs/intrashape.yaml"
    script:
        "../scripts/template.py"
