# Per-sample preprocessing (Sec. 3.2.1): synthetic damage, normalisation, and the template.


rule damage:
    input:
        shape=original_input,
        code=code_for("scripts/damage.py"),
    output:
        shape="results/damaged/{sample}.{ext}",
        truth="results/damaged/{sample}.{ext}.truth.npz",
    log:
        "results/logs/damage/{sample}.{ext}.log",
    group:
        "normalize"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=runtime_inputs,
    params:
        fraction=config["damage"]["fraction"],
        mode=config["damage"]["mode"],
        seed=config["seed"],
    script:
        "../scripts/damage.py"


rule normalize:
    input:
        shape=shape_input,
        code=code_for("scripts/normalize.py"),
    output:
        "results/normalized/{sample}.npz",
    log:
        "results/logs/normalize/{sample}.log",
    group:
        "normalize"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_inputs,
        runtime=runtime_inputs,
    params:
        scale=sample_scale,
        max_points=config["resolution"]["sample_max"],
    script:
        "../scripts/normalize.py"


checkpoint choose_template:
    input:
        normalized=collect("results/normalized/{sample}.npz", sample=SAMPLES),
        code=code_for("scripts/choose_template.py"),
    output:
        "results/template/choice.tsv",
    log:
        "results/logs/choose_template.log",
    benchmark:
        "results/benchmarks/choose_template.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_choose_template,
        runtime=runtime_choose_template,
    params:
        samples=SAMPLES,
        template=config["template"],
        seed=config["seed"],
    script:
        "../scripts/choose_template.py"


rule template:
    input:
        template=template_shape,
        code=code_for("scripts/template.py"),
    output:
        "results/template/template.npz",
    log:
        "results/logs/template.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=mem_template,
        runtime=20,
    params:
        sample=template_sample,
        low=config["resolution"]["low"],
        high=config["resolution"]["high"],
        roi=config["roi"],
        seed=config["seed"],
    script:
        "../scripts/template.py"
