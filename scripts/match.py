"""Rule match: deform the template onto one sample, then nearest neighbours (Algorithm 1)."""

from typing import TYPE_CHECKING

import numpy as np

from intrashape.correspond import grow_null_region, match_points, substitute_null_points
from intrashape.deform import fit_deformation
from intrashape.io import load_npz, read_landmarks, save_npz
from intrashape.logs import rule_logger
from intrashape.normalize import Similarity

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
params = snakemake.params
log = rule_logger(snakemake.log[0], f"match[{sample}]")
aligned = load_npz(snakemake.input.aligned, required=("points", "to_template"))
normalized = load_npz(snakemake.input.sample, required=("faces", "to_normalized"))
target = aligned["points"]
faces = normalized["faces"]
tpl = load_npz(snakemake.input.template, required=("points", "faces", "low_points", "high_points"))
tpl_faces = tpl["faces"]
options = {
    "cpd": params.deform,
    "contour": {"null_cost": params.max_distance, "cpd_params": params.deform},
}.get(params.method, {})
landmarks = None
if "landmarks" in snakemake.input.keys():
    # Control points of Eq. (9): the template's and the sample's landmarks, both carried into
    # the normalised template frame by their own normalisation (and the sample's alignment).
    dim = target.shape[1]
    to_template = Similarity.from_matrix(aligned["to_template"]).compose(
        Similarity.from_matrix(normalized["to_normalized"])
    )
    template_norm = Similarity.from_matrix(
        load_npz(snakemake.input.template_normalized, required=("to_normalized",))["to_normalized"]
    )
    p = template_norm.apply(read_landmarks(snakemake.input.template_landmarks, dim))
    q = to_template.apply(read_landmarks(snakemake.input.landmarks, dim))
    if len(p) != len(q):
        raise SystemExit(
            f"sample {sample!r}: {snakemake.input.landmarks} has {len(q)} landmarks but the "
            f"template's {snakemake.input.template_landmarks} has {len(p)}"
        )
    landmarks = (p, q)
    log.info("sample %s: MLS with %d landmarks as control points", sample, len(p))
deformation = fit_deformation(
    params.method,
    tpl["points"],
    target,
    source_faces=tpl_faces if len(tpl_faces) else None,
    landmarks=landmarks,
    seed=params.seed,
    **options,
)
(log.info if deformation else log.warning)("sample %s: %s", sample, deformation.message)
arrays = {"deform_converged": np.bool_(bool(deformation))}
for res in ("low", "high"):
    deformed = deformation(tpl[f"{res}_points"])
    corr = match_points(
        deformed,
        target,
        max_distance=params.max_distance,
        sample_faces=faces if len(faces) else None,
        ordered=params.method == "contour",
    )
    observed = grow_null_region(tpl[f"{res}_points"], corr.observed, params.null_margin)
    arrays[f"{res}_points"] = substitute_null_points(
        corr.points, observed, target, params.substitute
    )
    arrays[f"{res}_observed"] = observed
    arrays[f"{res}_distance"] = corr.distance
    log.info(
        "sample %s, %s resolution: %.1f%% of %d template points are null points "
        "(%.1f%% with the rim band)",
        sample,
        res,
        100 * corr.missing_fraction,
        len(deformed),
        100 * (1 - observed.mean()),
    )
save_npz(snakemake.output[0], **arrays)
