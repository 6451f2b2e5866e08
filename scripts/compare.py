"""Rule compare: distance matrix, similarity-tensor embeddings, identifiable regions (Sec. 5)."""

from typing import TYPE_CHECKING

from intrashape.artifacts import ClusterRecord, RestoredRecord, TemplateRecord
from intrashape.logs import rule_logger, stage_errors
from intrashape.stages.compare import compare

if TYPE_CHECKING:
    from snakemake.script import snakemake

inp, out, params = snakemake.input, snakemake.output, snakemake.params
log = rule_logger(snakemake.log[0], "compare")
with stage_errors(log, "compare"):
    result = compare(
        [RestoredRecord.load(p) for p in inp.restored],
        TemplateRecord.load(inp.template),
        ClusterRecord.load(inp.clusters),
        sample_ids=params.samples,
        labels=params.labels,
        damaged=params.damaged,
        seed=params.seed,
        log=log,
        **params.settings,
    )
result.record.save(out.record)
result.distance.to_csv(out.distance, sep="\t", float_format="%.6g")
result.embedding.to_csv(out.embedding, sep="\t", index=False, float_format="%.6g")
result.separation.to_csv(out.separation, sep="\t", index=False, float_format="%.4f")
result.regions.to_csv(out.regions, sep="\t", index=False)
result.region_samples.to_csv(out.region_samples, sep="\t", index=False)
