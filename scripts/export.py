"""Rule export: one sample's restored shape in its own input coordinates."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.io import (
    load_npz,
    read_shape,
    save_npz,
    write_contour_csv,
    write_mesh,
    write_silhouette,
)
from intrashape.logs import rule_logger
from intrashape.normalize import Similarity
from intrashape.restore import sample_restoration

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
inp = snakemake.input
log = rule_logger(snakemake.log[0], f"export[{sample}]")
refined = load_npz(inp.refined, required=("A", "E", "sample_ids"))
col = refined["sample_ids"].tolist().index(sample)
matched = load_npz(inp.matched, required=("high_points", "high_observed"))
norm = load_npz(inp.sample, required=("to_normalized", "image_shape"))
aligned = load_npz(inp.aligned, required=("to_template",))
tpl = load_npz(inp.template, required=("high_faces",))
dim = matched["high_points"].shape[1]
to_input = (
    Similarity.from_matrix(norm["to_normalized"])
    .inverse()
    .compose(Similarity.from_matrix(aligned["to_template"]).inverse())
)
a = refined["A"][:, col]
observed = np.repeat(matched["high_observed"], dim)
out = sample_restoration(
    a, matched["high_points"].reshape(-1), observed, dim, to_input, merge=snakemake.params.merge
)
log.info(
    "sample %s: %d points, %.1f%% restored from the group, mean confidence %.3f",
    sample,
    len(out.points),
    100 * (1 - out.observed.mean()),
    out.confidence.mean(),
)
for path in snakemake.output.shapes:
    if path.endswith(".ply"):
        write_mesh(path, out.points, tpl["high_faces"] if len(tpl["high_faces"]) else None)
    elif path.endswith(".csv"):
        write_contour_csv(path, out.points)
    else:
        shape = tuple(int(v) for v in norm["image_shape"])
        if shape == (0, 0):  # a damaged copy may be a contour file: the original's size
            shape = read_shape(inp.original).image_shape or (0, 0)
        if shape == (0, 0):
            shape = tuple(int(np.ceil(v)) + 2 for v in out.points.max(axis=0)[::-1])
        write_silhouette(path, out.points, shape)
save_npz(
    snakemake.output.arrays,
    points=out.points,
    restored=out.restored,
    measured=out.measured,
    observed=out.observed,
    confidence=out.confidence,
)
