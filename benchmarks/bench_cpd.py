"""CPD fit size and E-step benchmark on the bundled homologous faces (issue 8, item 2).

Usage:
    python benchmarks/bench_cpd.py [--faces N] [--points 1500,4000] [--threads default,1]
        [--out benchmarks/RESULTS_cpd.md]

Protocol: template f18 (the bundled 5,355-vertex face, normalised, Eq. 8); each other face j
normalised and rigidly aligned to it (``intrashape.align.align_rigid``), with Gaussian noise of
0.5 % of the RMS radius. Vertex k of every bundled face is the same anatomical point, so the
true partner of template vertex k is vertex k of face j. ``fit_cpd`` (the workflow's CPD
defaults from ``schemas/config.schema.yaml`` but ``max_points``) at each ``max_points``, with the
E-step as shipped (sparse once the GMM is narrow) and forced dense (the E-step of every pair,
as before the sparse E-step: the baseline). Reported per setting, mean over faces:

- err: mean distance of the deformed template vertex k to the true vertex k of face j, in %
  of the RMS radius (the correspondence error before the partner is projected on the sample);
- time: wall seconds of the fit; speed-up: dense time / shipped time, same max_points;
- the largest difference of the deformed template between the dense and the shipped fit;
- peak MB: the largest memory traced (``tracemalloc``: numpy's and Python's allocations, not
  the KD-tree's own) during one fit (the first face), in a separate pass so that tracing
  does not slow the timed fits; the dense E-step holds the M x N responsibilities.

``--threads default`` leaves the BLAS thread pools as they are; ``1`` limits them to one
thread (threadpoolctl). ``fit_cpd`` limits BLAS to one thread during the fit either way
(measured faster on a shared machine), so the two rows differ only outside the EM loop.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import tracemalloc
from contextlib import nullcontext
from pathlib import Path

import numpy as np
from bench_scale import CPD_KEYS, workflow_defaults
from threadpoolctl import threadpool_limits

import intrashape.deform.cpd as cpd
from intrashape.align import align_rigid
from intrashape.io import read_shape
from intrashape.normalize import normalize_points

ROOT = Path(__file__).resolve().parents[1]
FACES = ROOT / "data" / "faces"
#: The workflow's CPD defaults, but the fit size, which the benchmark varies.
SETTINGS = {k: workflow_defaults()["match"][k] for k in CPD_KEYS if k != "max_points"}
NOISE = 0.005


def load_group(n_faces: int, seed: int):
    """The template and the aligned, noisy faces (truth: the same vertex index)."""
    names = sorted(p.stem for p in FACES.glob("*.ply"))
    template = normalize_points(read_shape(FACES / "f18.ply").points).points
    rng = np.random.default_rng(seed)
    faces = []
    for name in [n for n in names if n != "f18"][:n_faces]:
        points = normalize_points(read_shape(FACES / f"{name}.ply").points).points
        aligned = align_rigid(points, template, seed=seed).transform.apply(points)
        noisy = aligned + rng.normal(scale=NOISE, size=aligned.shape)
        faces.append((name, aligned, noisy))
    return template, faces


def run(template, faces, max_points: int, sparse: bool, seed: int) -> dict:
    """One setting over all faces: mean error (% RMS radius), mean time, the fits."""
    fraction = cpd.SPARSE_FRACTION if sparse else -1.0
    saved, cpd.SPARSE_FRACTION = cpd.SPARSE_FRACTION, fraction
    try:
        errors, seconds, deformed = [], [], []
        for _, truth, noisy in faces:
            start = time.perf_counter()
            fit = cpd.fit_cpd(template, noisy, max_points=max_points, seed=seed, **SETTINGS)
            seconds.append(time.perf_counter() - start)
            moved = fit(template)
            deformed.append(moved)
            errors.append(100 * float(np.linalg.norm(moved - truth, axis=1).mean()))
        name, _, noisy = faces[0]
        tracemalloc.start()
        cpd.fit_cpd(template, noisy, max_points=max_points, seed=seed, **SETTINGS)
        peak_mb = tracemalloc.get_traced_memory()[1] / 1e6
        tracemalloc.stop()
    finally:
        cpd.SPARSE_FRACTION = saved
    return {
        "err": float(np.mean(errors)),
        "s": float(np.mean(seconds)),
        "deformed": deformed,
        "peak_mb": peak_mb,
    }


def main(argv=None) -> int:
    """Run the benchmark and write the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, default=11)
    parser.add_argument("--points", default="1500,4000")
    parser.add_argument("--threads", default="default,1")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "RESULTS_cpd.md")
    args = parser.parse_args(argv)
    template, faces = load_group(args.faces, args.seed)
    rows = []
    for threads in args.threads.split(","):
        limit = nullcontext() if threads == "default" else threadpool_limits(int(threads))
        with limit:
            for max_points in (int(p) for p in args.points.split(",")):
                dense = run(template, faces, max_points, False, args.seed)
                shipped = run(template, faces, max_points, True, args.seed)
                diff = max(
                    float(np.abs(a - b).max())
                    for a, b in zip(dense["deformed"], shipped["deformed"], strict=True)
                )
                rows.append((threads, max_points, dense, shipped, diff))
                print(
                    f"threads {threads}, max_points {max_points}: err {shipped['err']:.2f} % "
                    f"(dense {dense['err']:.2f} %), {shipped['s']:.2f} s (dense "
                    f"{dense['s']:.2f} s, x{dense['s'] / shipped['s']:.1f}), diff {diff:.1e}, "
                    f"peak {shipped['peak_mb']:.0f} MB (dense {dense['peak_mb']:.0f} MB)",
                    flush=True,
                )
    lines = [
        "# CPD fit size and sparse E-step (issue 8)",
        "",
        f"Command: `python benchmarks/bench_cpd.py {' '.join(argv or sys.argv[1:])}`".rstrip(),
        "",
        f"Machine: {platform.platform()}, Python {platform.python_version()}. "
        f"{len(faces)} faces aligned to f18 (5,355 vertices), noise {100 * NOISE:g} % of the "
        "RMS radius; errors: deformed template vertex to its true homologue, % of the RMS "
        "radius, mean over faces; time: wall seconds per fit, mean over faces. Baseline: the "
        "dense E-step (every pair, every iteration).",
        "",
        "| BLAS threads | max_points | err % | err % (dense) | s / fit | s / fit (dense) "
        "| speed-up | largest difference | peak MB | peak MB (dense) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for threads, max_points, dense, shipped, diff in rows:
        lines.append(
            f"| {threads} | {max_points} | {shipped['err']:.2f} | {dense['err']:.2f} | "
            f"{shipped['s']:.2f} | {dense['s']:.2f} | {dense['s'] / shipped['s']:.1f} | "
            f"{diff:.1e} | {shipped['peak_mb']:.0f} | {dense['peak_mb']:.0f} |"
        )
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
