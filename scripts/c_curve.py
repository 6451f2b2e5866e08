"""Rule c_curve: verification error against c over a grid (choose c from data)."""

from typing import TYPE_CHECKING

from intrashape.figures import plot_error_curve
from intrashape.io import load_npz
from intrashape.logs import rule_logger
from intrashape.matrix import complete_samples, unstack
from intrashape.verification import parameter_study

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
log = rule_logger(snakemake.log[0], "c_curve")
mat = load_npz(snakemake.input.matrix, required=("D", "observed", "sample_ids", "dim"))
dim = int(mat["dim"])
cols = complete_samples(mat["observed"], mat["sample_ids"], params.excluded, params.n_originals)
study = parameter_study(
    unstack(mat["D"][:, cols], dim),
    list(params.c_values),
    n_damaged=params.n_damaged,
    fraction=params.fraction,
    mode=params.mode,
    variant="held_out",  # with its own original in the group, PCA completion is exact
    seed=params.seed,
    ordered=dim == 2,
)
study.table.to_csv(snakemake.output.table, sep="\t", index=False, float_format="%.6g")
log.info("best c for masked RPCA: %s\n%s", study.best_c(), study.table.to_string())
methods = ["masked_rpca", "rpca", "mean", "pca"]
curves = study.table.pivot(index="method", columns="c", values="mean_error")
plot_error_curve(
    list(params.c_values),
    curves.loc[methods, list(params.c_values)].to_numpy(),
    snakemake.output.figure,
    labels=methods,
    title="Verification error against c (held-out originals)",
)
