"""Rule verify: the verification study of Sec. 3.4.1 on complete samples (Figs. 7 and 8)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.figures import plot_verification_bars, plot_verification_overview
from intrashape.io import load_npz
from intrashape.logs import rule_logger
from intrashape.matrix import complete_samples, unstack
from intrashape.verification import METHODS, run_verification

if TYPE_CHECKING:
    from snakemake.script import snakemake

params = snakemake.params
variant = snakemake.wildcards.variant
log = rule_logger(snakemake.log[0], f"verify[{variant}]")
mat = load_npz(snakemake.input.matrix, required=("D", "observed", "sample_ids", "dim"))
tpl = load_npz(snakemake.input.template, required=("high_faces",))
faces = tpl["high_faces"] if len(tpl["high_faces"]) else None
dim = int(mat["dim"])
cols = complete_samples(mat["observed"], mat["sample_ids"], params.excluded, params.n_originals)
names = mat["sample_ids"][cols]
log.info("originals: %s", names.tolist())
result = run_verification(
    unstack(mat["D"][:, cols], dim),
    n_damaged=params.n_damaged,
    fraction=params.fraction,
    mode=params.mode,
    c=params.c,
    variant=variant,
    seed=params.seed,
    faces=faces,
    ordered=dim == 2,
)
errors = result.errors.assign(
    sample=[
        f"{names[o]}~{k}"
        for o, k in zip(result.errors["original"], result.errors["copy"], strict=True)
    ],
    original=names[result.errors["original"].to_numpy()],
)
errors.to_csv(snakemake.output.errors, sep="\t", index=False, float_format="%.6g")
log.info("\n%s", result.summary().to_string())
shown = errors[errors["method"] != "input"]
plot_verification_bars(
    shown[["sample", "method", "error"]],
    snakemake.output.bars,
    title=f"Verification ({variant}): mean displacement to ground truth",
)
methods = [m for m in METHODS if m != "input"]
rows = []
for o in range(len(cols)):
    s = int(np.flatnonzero(result.data.original_index == o)[0])
    rows.append(
        [(result.originals[o], None), (result.damaged[s], result.masks[s])]
        + [(result.restorations[m][s], None) for m in methods]
    )
plot_verification_overview(
    rows,
    snakemake.output.overview,
    faces=faces,
    column_titles=["original", "damaged input", *methods],
)
