"""Benchmark of the comparison stage (Sec. 5): embeddings, identifiable regions, costs.

1. Label separation of the tensor embeddings (Tucker, CP) against PCA and the raw coordinates:
   the butterflies demo's restored shapes (its compare record, labels: pose, a visual
   annotation) and the 126 mosquito wing outlines by genus (shared data; 100 ordered points a
   wing, aligned by generalised Procrustes).
2. Identifiable regions (Alg. 3) on a planted case with a known answer (a subgroup with a smooth
   local bulge on the butterflies demo's template outline): point and sample precision and
   recall, with the default settings and the paper's (mean, RPCA filter A, Otsu).
3. Cost of the similarity tensor and of the region detection at N = 161, M = 10,000 (3D).

    python benchmarks/bench_compare.py --butterflies results-butterflies \
        --data ../shared/data --out benchmarks/RESULTS_compare.md

The butterflies folder is the `--directory` of a run with config.butterflies.yaml.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pandas as pd

from intrashape.artifacts import ComparisonRecord
from intrashape.compare.coclustering import CrossAssociations
from intrashape.compare.distances import common_frame
from intrashape.compare.planted import planted_blocks, planted_bulge, planted_low_rank_shapes
from intrashape.compare.regions import detect_regions, match_regions
from intrashape.compare.separation import label_separation
from intrashape.compare.spatial import contiguity, cycle_graph
from intrashape.compare.tensor import cp_embedding, hosvd, pca_embedding, tucker_embedding

# Visual annotation of the 20 bundled butterflies (not ground truth): "closed" = lateral view,
# wings folded on one side of the body; "open" = dorsal or oblique view.
CLOSED = {2, 6, 9, 13, 15, 16, 17}
POSE = {f"butterfly-{k}": ("closed" if k in CLOSED else "open") for k in range(1, 21)}


def wings(data: Path):
    """The 126 mosquito wing outlines (100 ordered points), Procrustes-aligned, and genera."""
    folder = data / "ktch_mosquito_wing_outlines_2d"
    coords = pd.read_csv(folder / "data_outline_mosquito_wings.csv")
    genus = pd.read_csv(folder / "meta_outline_mosquito_wings.csv").set_index("specimen_id")
    coords = coords.sort_values(["specimen_id", "coord_id"])
    ids = sorted(coords["specimen_id"].unique())
    P = np.stack([coords.loc[coords.specimen_id == i, ["x", "y"]].to_numpy(float) for i in ids])
    return common_frame(P).P, genus.loc[ids, "genus"].to_numpy(str)


def embeddings(P, q, seed):
    yield "all coordinates", P.reshape(len(P), -1)
    yield f"PCA q={q}", pca_embedding(P, q)
    yield f"Tucker ({q + 1},{q + 1},{q}), scaled", tucker_embedding(P, q)[:, 1:]
    yield f"Tucker ({q + 1},{q + 1},{q}), whitened", tucker_embedding(P, q, scaled=False)[:, 1:]
    for R in (q, 2 * q):
        yield f"CP R={R}", cp_embedding(P, R, compress=q, random_state=seed)[0]


def separation_rows(name, P, y, seed, qs=(2, 5, 10)):
    rows = []
    for q in qs:
        for emb, X in embeddings(P, min(q, len(P) - 1), seed):
            if emb == "all coordinates" and q != qs[0]:
                continue
            s = label_separation(X, y, random_state=seed).as_dict()
            rows.append({"data": name, "embedding": emb, **s})
    return rows


def planted_regions(template_outline, seed):
    """Alg. 3 on a subgroup of 10 of 40 samples with a smooth bulge (known answer)."""
    pb = planted_bulge(template_outline, n_samples=40, bulges=((10, 0.3, 0.03, 0.12),), seed=seed)
    graph = cycle_graph(template_outline.shape[0])
    settings = {
        "default (median, no filter, robust z, components)": dict(spatial="components"),
        "default without spatial constraint": dict(spatial=None),
        "potts": dict(spatial="potts"),
        "paper (mean, RPCA A, Otsu)": dict(
            reference="mean", part="A", threshold="otsu", spatial=None
        ),
    }
    rows = []
    for name, kw in settings.items():
        kw = {"reference": "median", "part": "none", "threshold": "robust_z", **kw}
        kw["min_points"] = 3  # the workflow's default (compare.regions.min_points)
        start = time.perf_counter()
        res = detect_regions(pb.P, graph=graph if kw["spatial"] else None, random_state=seed, **kw)
        sec = time.perf_counter() - start
        sc = match_regions(res, pb.region, pb.members, ignore=pb.support)
        best = sc["per_region"][0]
        labels = np.full(pb.P.shape[1], -1)
        for t, r in enumerate(res.regions):
            labels[r.points] = t
        contig = (
            contiguity(labels[labels >= 0], graph[labels >= 0][:, labels >= 0])["weighted"]
            if (labels >= 0).any()
            else float("nan")
        )
        rows.append(
            {
                "setting": name,
                "regions": sc["n_found"],
                "point_precision": best["points"]["precision"],
                "point_recall": best["points"]["recall"],
                "sample_precision": best["samples"]["precision"],
                "sample_recall": best["samples"]["recall"],
                "union_point_precision": sc["union"]["precision"],
                "union_point_recall": sc["union"]["recall"],
                "contiguity": contig,
                "seconds": sec,
            }
        )
    return rows


def peak(fn):
    """(result, seconds, peak traced MB) of fn()."""
    tracemalloc.start()
    start = time.perf_counter()
    out = fn()
    sec = time.perf_counter() - start
    mb = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    return out, sec, mb


def costs(seed, q=10):
    n, m, dim = 161, 10_000, 3
    P, _, _ = planted_low_rank_shapes(n, m, dim, 12, noise=0.01, seed=seed)
    rows = [
        {
            "step": "dense tensor T (never formed)",
            "seconds": float("nan"),
            "peak_mb": n * n * m * dim * 8 / 1e6,
        }
    ]
    _, sec, mb = peak(lambda: hosvd(P, (q + 1, q + 1, q)))
    rows.append({"step": f"HOSVD ({q + 1},{q + 1},{q}), factored", "seconds": sec, "peak_mb": mb})
    _, sec, mb = peak(lambda: tucker_embedding(P, q, method="hooi"))
    rows.append({"step": f"HOOI ({q + 1},{q + 1},{q}), factored", "seconds": sec, "peak_mb": mb})
    _, sec, mb = peak(lambda: cp_embedding(P, 2 * q, compress=q, random_state=seed))
    rows.append({"step": f"CP R={2 * q} on the HOSVD core", "seconds": sec, "peak_mb": mb})
    _, sec, mb = peak(lambda: pca_embedding(P, q))
    rows.append({"step": f"PCA q={q}", "seconds": sec, "peak_mb": mb})
    pb = planted_blocks([40, 60, 61], [2000, 3000, 2500, 1500, 1000], _blocks(), noise=0.05)
    est, sec, mb = peak(lambda: CrossAssociations(random_state=seed).fit(pb.B))
    rows.append(
        {
            "step": f"CrossAssociations 161 x 10,000 (found {est.n_row_clusters_} x "
            f"{est.n_column_clusters_}, planted 3 x 5)",
            "seconds": sec,
            "peak_mb": mb,
        }
    )
    return rows


def _blocks():
    return np.array(
        [
            [0.8, 0.1, 0.5, 0.1, 0.3],
            [0.1, 0.8, 0.1, 0.6, 0.3],
            [0.5, 0.1, 0.9, 0.9, 0.05],
        ]
    )


def markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, row in df.iterrows():
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in row]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--butterflies", type=Path, required=True, help="run folder of the demo")
    ap.add_argument("--data", type=Path, default=Path("../shared/data"))
    ap.add_argument("--out", type=Path, default=Path("benchmarks/RESULTS_compare.md"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-costs", action="store_true")
    args = ap.parse_args(argv)
    sections = []

    rec = ComparisonRecord.load(args.butterflies / "results" / "compare" / "compare.npz")
    y = np.array([POSE[s] for s in rec.sample_ids])
    rows = separation_rows("butterflies demo, pose (7 closed / 13 open)", rec.points, y, args.seed)
    P, genus = wings(args.data)
    rows += separation_rows("mosquito wings, 11 genera (126)", P, genus, args.seed)
    names, counts = np.unique(genus, return_counts=True)
    keep = np.isin(genus, names[counts >= 7])
    rows += separation_rows(
        f"mosquito wings, {keep.sum()} of the {np.sum(counts >= 7)} genera with >= 7",
        P[keep],
        genus[keep],
        args.seed,
    )
    sep = pd.DataFrame(rows).drop(columns="n_labels")
    sections.append(("Label separation (ARI of clusters; leave-one-out 1-NN accuracy)", sep))
    print(markdown(sep), flush=True)

    gen_rows = []
    wing_regions = detect_regions(
        P, graph=cycle_graph(P.shape[1]), spatial="components", min_points=3
    )
    for t, r in enumerate(wing_regions.regions):
        g, c = np.unique(genus[r.samples], return_counts=True)
        mix = ", ".join(f"{a} {b}" for a, b in sorted(zip(g, c, strict=True), key=lambda x: -x[1]))
        pts = ",".join(map(str, r.points)) if r.points.size <= 8 else f"{r.points.size} points"
        gen_rows.append(
            {"region": f"wings {t}", "points": pts, "samples": f"{r.samples.size}: {mix}"}
        )
    totals = sorted(zip(names, counts, strict=True), key=lambda x: -x[1])
    totals = ", ".join(f"{a} {b}" for a, b in totals)
    title = f"Regions of the mosquito wings (default settings; all wings: {totals})"
    sections.append((title, pd.DataFrame(gen_rows)))

    planted = pd.DataFrame(planted_regions(rec.reference, args.seed))
    sections.append(
        (
            "Planted bulge on the butterflies template outline (10 of 40 samples, "
            "height 0.12 RMS radii)",
            planted,
        )
    )
    print(markdown(planted), flush=True)

    if not args.skip_costs:
        cost = pd.DataFrame(costs(args.seed))
        sections.append(("Cost at N = 161, M = 10,000, dim = 3 (one process)", cost))
        print(markdown(cost), flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    text = [f"# Comparison benchmark (`benchmarks/bench_compare.py`)\n\n`{' '.join(sys.argv)}`\n"]
    for title, df in sections:
        text.append(f"## {title}\n\n{markdown(df)}\n")
    text.append(f"Peak resident memory of the whole script: {rss:.0f} MB.\n")
    args.out.write_text("\n".join(text))


if __name__ == "__main__":
    main()
