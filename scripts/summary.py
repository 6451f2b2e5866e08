"""Rule summary: what was restored per sample (missing fraction, residual, flags)."""

from typing import TYPE_CHECKING

import numpy as np
import pandas as pd

from intrashape.io import load_npz
from intrashape.logs import rule_logger
from intrashape.restore import relative_residual

if TYPE_CHECKING:
    from snakemake.script import snakemake

log = rule_logger(snakemake.log[0], "summary")
mat = load_npz(
    snakemake.input.matrix, required=("D", "observed", "sample_ids", "missing_fraction", "flagged")
)
ids = mat["sample_ids"].tolist()
clusters = pd.read_csv(snakemake.input.clusters, sep="\t", dtype={"sample": str})
residual = {}
for path in snakemake.input.refined:
    ref = load_npz(path, required=("E", "sample_ids"))
    cols = [ids.index(s) for s in ref["sample_ids"]]
    res = relative_residual(ref["E"], mat["observed"][:, cols], mat["D"][:, cols])
    residual.update(zip(ref["sample_ids"].tolist(), res, strict=True))
aligned = {
    s: load_npz(p, required=("rms", "converged"))
    for s, p in zip(snakemake.params.samples, snakemake.input.aligned, strict=True)
}
table = pd.DataFrame(
    {
        "sample": ids,
        "cluster": clusters.set_index("sample").loc[ids, "cluster"].to_numpy(),
        "missing_fraction": mat["missing_fraction"],
        "residual": [residual[s] for s in ids],
        "flagged": mat["flagged"],
        "align_rms": [float(aligned[s]["rms"]) for s in ids],
        "align_converged": [bool(aligned[s]["converged"]) for s in ids],
    }
)
log.info("\n%s", table.to_string())
table.to_csv(snakemake.output[0], sep="\t", index=False, float_format="%.6g")
assert np.all(np.isfinite(table["residual"]))
