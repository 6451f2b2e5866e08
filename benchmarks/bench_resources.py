"""Peak memory and CPU of the group rules at more samples: a finished run's records, tiled.

Calibration of the cluster requests in ``rules/common.smk`` (issue 12) for ``choose_template``,
``restore_rough`` and ``refine``. It runs one stage function, as the rule script does, on a
finished run's records with every sample repeated ``--k`` times (``restore_rough`` and
``refine``: the columns of D, Omega and the rough restoration tiled, plus 1 % noise, all in
one cluster; ``choose_template``: the normalized shapes listed k times, which scales the CPU
but not the memory, the repeats being the same objects). Run each mode in its own process
under ``/usr/bin/time -v`` and read "Maximum resident set size"; ``base`` only loads and tiles,
for the baseline of ``rough`` (``refine`` also holds the tiled rough restoration)::

    .venv/bin/snakemake --cores 2 --directory /tmp/faces      # the faces demo
    /usr/bin/time -v .venv/bin/python benchmarks/bench_resources.py rough 8 \
        --results /tmp/faces/results

The numbers of issue 12 are in benchmarks/README.md, "Cluster resources".
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

from intrashape.artifacts import (
    ClusterRecord,
    MatrixRecord,
    NormalizedShape,
    RoughRecord,
    TemplateRecord,
)
from intrashape.stages.restore import refine, restore_rough
from intrashape.stages.template import choose_template


def tiled(results, k, rng, with_rough):
    """The high-resolution matrix, every sample k times; with_rough: also the rough
    restoration and the clusters (one cluster of all), else None for those."""
    mat = MatrixRecord.load(results / "matrix" / "high.npz")
    ids = np.array([f"s{j:04d}" for j in range(len(mat.sample_ids) * k)])
    noise = 0.01 * np.nanstd(mat.D)
    D = np.tile(mat.D, (1, k))
    D += rng.standard_normal(D.shape) * noise
    mat = dataclasses.replace(
        mat,
        D=D,
        observed=np.tile(mat.observed, (1, k)),
        sample_ids=ids,
        missing_fraction=np.tile(mat.missing_fraction, k),
        flagged=np.tile(mat.flagged, k),
    )
    if not with_rough:
        return mat, None, None
    rough = RoughRecord.load(results / "restore_rough" / "high.npz")
    clusters = ClusterRecord.load(results / "cluster" / "clusters.npz")
    rough = dataclasses.replace(
        rough,
        A=np.tile(rough.A, (1, k)),
        E=np.tile(rough.E, (1, k)),
        confidence=np.tile(rough.confidence, (1, k)),
        sample_ids=ids,
        flagged=np.tile(rough.flagged, k),
    )
    one = np.ones(len(ids), dtype=int)
    clusters = dataclasses.replace(
        clusters,
        sample_ids=ids,
        labels=one,
        flagged=np.tile(clusters.flagged, k),
        known=np.tile(clusters.known, k),
        group_clusters=one,
        group_samples=ids,
    )
    return mat, rough, clusters


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=["base", "choose", "rough", "refine"])
    p.add_argument("k", type=int, help="repeats of every sample")
    p.add_argument("--results", type=Path, default=Path("results"))
    args = p.parse_args()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    if args.mode == "choose":
        files = sorted((args.results / "normalized").glob("*.npz"))
        shapes = [NormalizedShape.load(f) for f in files] * args.k
        ids = [f"s{j:04d}" for j in range(len(shapes))]
        choose_template(shapes, ids, template="auto", seed=0)
        size = f"{len(ids)} samples"
    else:
        with_rough = args.mode == "refine"
        mat, rough, clusters = tiled(args.results, args.k, np.random.default_rng(0), with_rough)
        size = f"D {mat.D.shape}, {mat.D.nbytes / 2**20:.1f} MB"
        if args.mode == "rough":
            restore_rough(mat, c=1.0, confidence_z=(3.0, 6.0), tol=1e-7, max_iter=1000)
        elif args.mode == "refine":
            template = TemplateRecord.load(args.results / "template" / "template.npz")
            refine(
                mat,
                rough,
                clusters,
                template,
                1,
                c="auto",
                tol=1e-7,
                max_iter=1000,
                max_error=0.1,
                seed=0,
            )
    print(
        f"{args.mode} k={args.k}: {size}; CPU {time.process_time() - cpu0:.1f} s, "
        f"wall {time.perf_counter() - wall0:.1f} s",
        file=sys.stderr,
    )


if __name__ == "__main__":
    main()
