"""Correspondence benchmark on the 12 homologous faces (issue 4; Alg. 1, Eq. 9, Sec. 5.1).

Usage:
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_correspondence.py [--faces N] [--seed S]
        [--methods none,cpd,mls,mls-landmarks] [--out benchmarks/RESULTS_correspondence.md]

Protocol, per face j (template = f18, fixed; f18 itself is also a sample):
1. truth: vertex k of every bundled face is the same anatomical point, so the true partner of
   template vertex k is vertex k of face j.
2. the sample: face j under a seeded random rotation, scale (0.5-2) and translation, re-sampled
   with trimesh.sample.sample_surface_even (vertex identity lost; each sample point keeps its
   triangle and barycentric coordinates), Gaussian noise of 0.5 % of the RMS radius, and a
   contiguous 10 % cut: the sample points nearest a random centre are removed. The true null
   points are the template vertices whose homologous vertex on face j lies in the cut ball.
3. normalise (centre, unit RMS, Eq. 8), rigid multi-start ICP to the template
   (intrashape.align.align_rigid, estimate_scale=True since the cut biases the RMS radius),
   deform the template with each method (intrashape.deform.fit_deformation), nearest
   neighbours with a threshold (intrashape.correspond.match_points).
4. metrics, in units of the template's RMS radius (the normalised frame):
   - err_vertex: |nearest sample point of deformed template vertex k - true vertex k of face j|
     (both mapped by the same motion / normalisation / alignment), over vertices not in the cut;
   - err_bary: distance on the template between vertex k and the template point homologous to
     its matched sample point (same triangle and barycentric coordinates on the template);
   - null precision / recall of the thresholded matching against the true cut;
   - wall time and peak traced memory (tracemalloc) of fit + apply + match.

Methods: "none" (rigid only), "cpd" (fit_cpd defaults, standard sigma2 initialisation),
"cpd-s0.01" (fit_cpd with initial sigma2 = 0.01, trusting the rigid pre-alignment),
"cpd-workflow" (fit_cpd with the workflow's defaults, ``match.beta, lam, w, sigma2, max_iter,
max_points`` of ``schemas/config.schema.yaml``), "mls"
(Eq. 9, fit_mls defaults: 150 farthest-point control points, q from CPD with sigma2 = 0.01,
snapped, robust rejection, 5 local rigid refinements; geodesic weights), "mls-nearest"
(Eq. 9, no CPD: q = nearest sample point of p after the rigid alignment, then 30 local rigid
refinements with patches of 3 control-point spacings),
"mls-landmarks" (Eq. 9 from 40 true landmarks with 0.5 % picking noise, landmarks inside the
cut dropped: a stand-in for the paper's manual picks, it uses the ground truth), and "oracle"
(the template deformed exactly onto the true vertices: the floor set by re-sampling, noise and
nearest-neighbour matching).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import trimesh
from bench_scale import CPD_KEYS, workflow_defaults
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from intrashape.align import align_rigid
from intrashape.correspond import match_points
from intrashape.deform import fit_deformation
from intrashape.io import read_shape
from intrashape.normalize import normalize_points

ROOT = Path(__file__).resolve().parents[1]
FACES = ROOT / "data" / "faces"
TEMPLATE = "f18"
N_SAMPLE = 20000
NOISE = 0.005
CUT = 0.10
N_LANDMARKS = 40
THRESHOLD_FACTOR = 3.0  # max_distance = factor x median nearest-neighbour spacing of the sample


def make_sample(vertices, faces, rng, n_sample=N_SAMPLE):
    """Seeded moved, re-sampled, noisy, cut copy of a face and its truth."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    pts, fidx = trimesh.sample.sample_surface_even(mesh, n_sample, seed=int(rng.integers(2**31)))
    bary = trimesh.triangles.points_to_barycentric(mesh.triangles[fidx], pts)
    radius = np.sqrt(((vertices - vertices.mean(0)) ** 2).sum(1).mean())
    pts = pts + rng.normal(scale=NOISE * radius, size=pts.shape)
    centre = pts[rng.integers(len(pts))]
    dist = np.linalg.norm(pts - centre, axis=1)
    cut_radius = np.quantile(dist, CUT)
    keep = dist > cut_radius
    true_null = np.linalg.norm(vertices - centre, axis=1) <= cut_radius
    rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    scale = float(rng.uniform(0.5, 2.0))
    shift = rng.normal(scale=100.0, size=3)

    def motion(x):
        return scale * x @ rot.T + shift

    return {
        "points": motion(pts[keep]),
        "fidx": fidx[keep],
        "bary": bary[keep],
        "true_null": true_null,
        "truth_vertices": motion(vertices),
        "n_sampled": len(pts),
    }


def run(args):
    names = sorted(p.stem for p in FACES.glob("*.ply"))
    if args.faces:
        names = names[: args.faces]
    tpl_shape = read_shape(FACES / f"{TEMPLATE}.ply", need_faces=True)
    tpl_norm = normalize_points(tpl_shape.points)
    tpl = tpl_norm.points
    tri = tpl_shape.faces
    methods = args.methods.split(",")
    workflow_cpd = {k: workflow_defaults()["match"][k] for k in CPD_KEYS}
    rng = np.random.default_rng(args.seed)
    rows = []
    for name in names:
        shape = read_shape(FACES / f"{name}.ply", need_faces=True)
        if not np.array_equal(shape.faces, tri):
            raise SystemExit(f"{name}: triangles differ from the template; not homologous")
        smp = make_sample(shape.points, shape.faces, rng, args.n_sample)
        t0 = time.perf_counter()
        norm = normalize_points(smp["points"])
        ali = align_rigid(norm.points, tpl, estimate_scale=True)
        t_align = time.perf_counter() - t0
        to_frame = ali.transform.compose(norm.transform)
        sample = to_frame.apply(smp["points"])
        truth = to_frame.apply(smp["truth_vertices"])
        spacing = float(np.median(cKDTree(sample).query(sample, k=2)[0][:, 1]))
        max_distance = THRESHOLD_FACTOR * spacing
        true_null = smp["true_null"]
        tree = cKDTree(sample)
        bary_on_tpl = np.einsum("nij,ni->nj", tpl[tri[smp["fidx"]]], smp["bary"])
        for method in methods:
            tracemalloc.start()
            t0 = time.perf_counter()
            if method == "oracle":
                deformation = None
            elif method == "mls-landmarks":
                lrng = np.random.default_rng([args.seed, len(rows)])
                cand = np.flatnonzero(~true_null)
                k = lrng.choice(cand, N_LANDMARKS, replace=False)
                q = truth[k] + lrng.normal(scale=NOISE, size=(len(k), 3))
                deformation = fit_deformation(
                    "mls", tpl, sample, source_faces=tri, landmarks=(tpl[k], q), seed=args.seed
                )
            elif method == "mls-nearest":
                deformation = fit_deformation(
                    "mls",
                    tpl,
                    sample,
                    source_faces=tri,
                    seed=args.seed,
                    init="nearest",
                    refine_iter=30,
                    patch_radius=3.0,
                )
            elif method == "cpd-s0.01":
                deformation = fit_deformation("cpd", tpl, sample, seed=args.seed, sigma2=0.01)
            elif method == "cpd-workflow":
                deformation = fit_deformation("cpd", tpl, sample, seed=args.seed, **workflow_cpd)
            else:
                deformation = fit_deformation(
                    method,
                    tpl,
                    sample,
                    source_faces=tri if method == "mls" else None,
                    seed=args.seed,
                )
            deformed = truth.copy() if deformation is None else deformation(tpl)
            corr = match_points(deformed, sample, max_distance=max_distance)
            elapsed = time.perf_counter() - t0
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            _, nn = tree.query(deformed)
            ok = ~true_null
            err_v = np.linalg.norm(sample[nn] - truth, axis=1)[ok]
            err_b = np.linalg.norm(bary_on_tpl[nn] - tpl, axis=1)[ok]
            pred_null = ~corr.observed
            tp = int(np.sum(pred_null & true_null))
            precision = tp / max(int(pred_null.sum()), 1)
            recall = tp / max(int(true_null.sum()), 1)
            row = {
                "face": name,
                "method": method,
                "err_mean": float(err_v.mean()),
                "err_p95": float(np.percentile(err_v, 95)),
                "bary_mean": float(err_b.mean()),
                "bary_p95": float(np.percentile(err_b, 95)),
                "null_precision": precision,
                "null_recall": recall,
                "n_true_null": int(true_null.sum()),
                "n_pred_null": int(pred_null.sum()),
                "time_s": elapsed,
                "peak_mb": peak / 1024**2,
                "align_s": t_align,
                "align_rms": float(ali.rms),
                "converged": deformation is None or bool(deformation),
                "max_distance": max_distance,
            }
            rows.append(row)
            print(
                f"{name:4s} {method:14s} thr {max_distance:.4f} err {row['err_mean']:.4f} "
                f"p95 {row['err_p95']:.4f} "
                f"bary {row['bary_mean']:.4f} null P/R {precision:.2f}/{recall:.2f} "
                f"t {elapsed:5.1f}s mem {row['peak_mb']:5.0f}MB align_rms {ali.rms:.4f} "
                f"conv {row['converged']}",
                flush=True,
            )
    return rows, methods


def summarise(rows, methods):
    lines = [
        "| method | err mean | err p95 | bary err mean | bary err p95 | null precision | "
        "null recall | time / sample (s) | peak mem (MB) | converged |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        r = [x for x in rows if x["method"] == m]

        def mean(key, r=r):
            return float(np.mean([x[key] for x in r]))

        lines.append(
            f"| {m} | {mean('err_mean'):.4f} | {mean('err_p95'):.4f} | {mean('bary_mean'):.4f} | "
            f"{mean('bary_p95'):.4f} | {mean('null_precision'):.2f} | {mean('null_recall'):.2f} | "
            f"{mean('time_s'):.1f} | {max(x['peak_mb'] for x in r):.0f} | "
            f"{sum(x['converged'] for x in r)}/{len(r)} |"
        )
    return "\n".join(lines)


def per_face(rows):
    lines = [
        "| face | method | err mean | err p95 | null P | null R | time (s) | align rms |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for x in rows:
        lines.append(
            f"| {x['face']} | {x['method']} | {x['err_mean']:.4f} | {x['err_p95']:.4f} | "
            f"{x['null_precision']:.2f} | {x['null_recall']:.2f} | {x['time_s']:.1f} | "
            f"{x['align_rms']:.4f} |"
        )
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--faces", type=int, default=0, help="first N faces only (0: all 12)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--methods",
        default="oracle,none,cpd,cpd-s0.01,cpd-workflow,mls,mls-nearest,mls-landmarks",
    )
    parser.add_argument("--n-sample", type=int, default=N_SAMPLE, help="surface samples per face")
    parser.add_argument("--out", type=Path, default=None, help="write a Markdown report here")
    args = parser.parse_args()
    t0 = time.perf_counter()
    rows, methods = run(args)
    table = summarise(rows, methods)
    print()
    print(table)
    if args.out:
        cmd = "OPENBLAS_NUM_THREADS=1 python benchmarks/bench_correspondence.py " + " ".join(
            sys.argv[1:]
        )
        text = [
            "# Correspondence benchmark (issue 4)",
            "",
            f"Command: `{cmd}`",
            "",
            f"Machine: {platform.platform()}, Python {platform.python_version()}; "
            f"total wall time {time.perf_counter() - t0:.0f} s.",
            "",
            f"{len({r['face'] for r in rows})} faces, template {TEMPLATE}; sample: "
            f"sample_surface_even({args.n_sample}), noise {NOISE:.3f} RMS radius, {CUT:.0%} "
            "contiguous cut, random rotation/scale/translation; null threshold "
            f"{THRESHOLD_FACTOR:g} x median point spacing "
            f"(mean {np.mean([r['max_distance'] for r in rows]):.4f}). "
            "Errors in units of the RMS radius, averaged over faces (p95 = mean over faces of "
            "the per-face 95th percentile). Peak memory: tracemalloc peak of one sample's "
            "fit + apply + match, max over faces.",
            "",
            table,
            "",
            "## Per face",
            "",
            per_face(rows),
            "",
        ]
        args.out.write_text("\n".join(text))


if __name__ == "__main__":
    main()
