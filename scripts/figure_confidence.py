"""Rule figure_confidence: a restored shape coloured by its per-point confidence."""

from typing import TYPE_CHECKING

from intrashape.figures import plot_confidence
from intrashape.io import load_npz
from intrashape.logs import rule_logger

if TYPE_CHECKING:
    from snakemake.script import snakemake

sample = snakemake.wildcards.sample
rule_logger(snakemake.log[0], f"figure_confidence[{sample}]")
arrays = load_npz(snakemake.input.restored, required=("points", "confidence"))
faces = load_npz(snakemake.input.template, required=("high_faces",))["high_faces"]
plot_confidence(
    arrays["points"],
    arrays["confidence"],
    snakemake.output[0],
    faces=faces if len(faces) else None,
    title=f"{sample}: confidence of the restoration",
)
