# The paper's verification study (Sec. 3.4.1, Figs. 6-8) and the parameter study of c (Fig. 9),
# on the workflow's own high-resolution matrix: `snakemake verify`.


# Light rules run on the submitting host under a cluster executor (issue 12).
localrules:
    verify_table,
    verify_all,


rule verify:
    input:
        matrix="results/matrix/high.npz",
        template="results/template/template.npz",
        code=code_for("scripts/verify.py"),
    output:
        errors="results/verify/{variant}/errors.tsv",
        bars=report(
            "results/verify/{variant}/errors.png",
            caption="../report/verify_bars.rst",
            category="Verification",
            labels={"variant": "{variant}", "figure": "errors"},
        ),
        overview=report(
            "results/verify/{variant}/overview.png",
            caption="../report/verify_overview.rst",
            category="Verification",
            labels={"variant": "{variant}", "figure": "overview"},
        ),
    log:
        "results/logs/verify/{variant}.log",
    benchmark:
        "results/benchmarks/verify/{variant}.tsv"
    conda:
        "../envs/intrashape.yaml"
    threads: 2
    resources:
        mem_mb=mem_rpca_high,
        runtime=runtime_rpca,
    params:
        excluded=SHEET.damaged,
        n_originals=config["verify"]["n_originals"],
        n_damaged=config["verify"]["n_damaged"],
        fraction=config["verify"]["fraction"],
        mode=config["verify"]["mode"],
        c=config["verify"]["c"],
        seed=config["seed"],
    script:
        "../scripts/verify.py"


rule verify_table:
    input:
        errors=collect(
            "results/verify/{variant}/errors.tsv", variant=config["verify"]["variants"]
        ),
        code=code_for("scripts/verify_table.py"),
    output:
        "results/verify/errors.tsv",
    log:
        "results/logs/verify/table.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    script:
        "../scripts/verify_table.py"


rule c_curve:
    input:
        matrix="results/matrix/high.npz",
        code=code_for("scripts/c_curve.py"),
    output:
        table="results/verify/c_curve.tsv",
        figure=report(
            "results/verify/c_curve.png",
            caption="../report/c_curve.rst",
            category="Verification",
        ),
    log:
        "results/logs/verify/c_curve.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 2
    resources:
        mem_mb=mem_rpca_high,
        runtime=runtime_rpca,
    params:
        excluded=SHEET.damaged,
        c_values=config["c_study"]["grid"],
        n_originals=config["verify"]["n_originals"],
        n_damaged=config["verify"]["n_damaged"],
        fraction=config["verify"]["fraction"],
        mode=config["verify"]["mode"],
        seed=config["seed"],
    script:
        "../scripts/c_curve.py"


rule c_study:
    input:
        matrix="results/matrix/high.npz",
        template="results/template/template.npz",
        code=code_for("scripts/c_study.py"),
    output:
        report(
            "results/verify/c_study.png",
            caption="../report/c_study.rst",
            category="Verification",
        ),
    log:
        "results/logs/verify/c_study.log",
    conda:
        "../envs/intrashape.yaml"
    threads: 2
    resources:
        mem_mb=mem_rpca_high,
        runtime=runtime_rpca,
    params:
        c_values=config["c_study"]["values"],
        tol=config["restore"]["tol"],
        max_iter=config["restore"]["max_iter"],
    script:
        "../scripts/c_study.py"


rule verify_all:
    input:
        "results/verify/errors.tsv",
        collect(
            "results/verify/{variant}/errors.png", variant=config["verify"]["variants"]
        ),
        collect(
            "results/verify/{variant}/overview.png",
            variant=config["verify"]["variants"],
        ),
        "results/verify/c_curve.png",
        "results/verify/c_study.png",
