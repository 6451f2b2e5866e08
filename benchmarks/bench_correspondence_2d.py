"""2D correspondence benchmark on the 20 bundled butterflies with a known warp (issue 4).

Usage:
    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_correspondence_2d.py [--shapes N] [--seed S]
        [--methods oracle,none,cpd,mls,contour] [--out benchmarks/RESULTS_correspondence_2d.md]

Protocol, per butterfly j (the template is butterfly j itself, so the truth is the warp):
1. truth: a seeded smooth warp W (five Gaussian bumps of width 0.4 RMS radius and displacement
   of standard deviation 0.06 RMS radius per axis, scaled down until its Jacobian determinant
   stays above 0.3 on the contour) maps every point of the original contour C to its true
   partner W(x). A point is described by its fractional index u along C.
2. the sample: W(C) under a random rotation, scale (0.5-2) and translation, re-sampled at 1.3x
   the original point count from a random start (point identity lost; each sample point keeps
   its u), Gaussian noise of 0.3 % of the RMS radius, and a contiguous 10 % cut: with
   ``--closure gap`` (default) the outline keeps a gap there, as the workflow's 2D ``cut``
   damage writes it; with ``--closure chord`` the gap is closed by points along the chord, as
   in a silhouette image of the cut shape (chord points have no partner). The true null
   points are the template points whose u lies in the cut.
3. normalise (Eq. 8), rigid multi-start ICP to the template (``align_rigid``,
   ``estimate_scale=True``), deform the template (``fit_deformation``), then correspondences of
   the template's 1,000 high-resolution points: nearest neighbours with the threshold
   (``match_points``) for none / cpd / mls, the order-preserving alignment
   (``match_points(..., ordered=True)``) for contour.
4. metrics in units of the template's RMS radius (the normalised frame):
   - err: |partner of template point k - its true position W(x_k)| (both mapped by the same
     motion / normalisation / alignment), over the truly observed points; a point the method
     leaves null is scored by the nearest sample point of its deformed position;
   - arc err: |x_k - C(u)| with u the fractional index of the partner (chord partners, which
     have no u, are scored by err): how far along the template the partner's homologous point
     lies from x_k;
   - null precision / recall against the true cut; wall time and tracemalloc peak of
     fit + apply + match.

Methods: "oracle" (the template deformed exactly onto W: the floor of re-sampling, noise and
matching), "none" (rigid only), "cpd" (``fit_cpd`` with the workflow's CPD defaults from
``schemas/config.schema.yaml``: beta, lam, w, sigma2), "cpd-soft" (the same with beta 0.5,
lam 0.5: the butterfly demo's former setting), "mls" (``fit_mls``, arc-length weights, 48
automatic control points from that CPD) and "contour" (``intrashape.deform.contour.fit_contour``
started from that CPD: order-preserving matching guiding MLS with arc-length weights,
Sec. 5.1).
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
from bench_scale import workflow_defaults
from scipy.spatial import cKDTree

from intrashape.align import align_rigid
from intrashape.correspond import match_points
from intrashape.deform import fit_deformation
from intrashape.io import read_shape
from intrashape.normalize import normalize_points

ROOT = Path(__file__).resolve().parents[1]
SHAPES = ROOT / "data" / "butterflies"
N_HIGH = 1000
NOISE = 0.003
CUT = 0.10
MAX_DISTANCE = 0.05  # the workflow's match.max_distance default (RMS-radius units)
METHODS = "oracle,none,cpd,cpd-soft,mls,contour"


def _param_resample(points: np.ndarray, n: int, phase: float) -> tuple[np.ndarray, np.ndarray]:
    """Arc-length resampling of a closed contour from a start ``phase`` in [0, 1).

    Returns the points and their fractional indices u into ``points``.
    """
    closed = np.vstack([points, points[:1]])
    seg = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    t = np.concatenate([[0.0], np.cumsum(seg)])
    s = (np.arange(n) / n + phase) % 1.0 * t[-1]
    u = np.interp(s, t, np.arange(len(closed), dtype=float))
    xy = np.column_stack([np.interp(s, t, closed[:, k]) for k in range(2)])
    return xy, u % len(points)


def _at(points: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Points of the closed polygon ``points`` at fractional indices ``u``."""
    n = len(points)
    i = np.floor(u).astype(int) % n
    f = (u - np.floor(u))[:, None]
    return (1 - f) * points[i] + f * points[(i + 1) % n]


def make_warp(contour: np.ndarray, rng: np.random.Generator):
    """A seeded smooth warp x -> x + sum_k a_k exp(-|x - c_k|^2 / (2 s^2)) without folds."""
    centre = contour.mean(0)
    radius = float(np.sqrt(((contour - centre) ** 2).sum(1).mean()))
    c = contour[rng.choice(len(contour), 5, replace=False)]
    s = 0.4 * radius
    a = rng.normal(scale=0.06 * radius, size=(5, 2))

    def warp(x, a=a):
        g = np.exp(-((x[:, None, :] - c[None]) ** 2).sum(-1) / (2 * s * s))
        return x + g @ a

    def min_jacobian(a):
        x = contour
        g = np.exp(-((x[:, None, :] - c[None]) ** 2).sum(-1) / (2 * s * s))  # (n, 5)
        d = -(x[:, None, :] - c[None]) / (s * s)  # (n, 5, 2) d g / d x
        jac = np.eye(2)[None] + np.einsum("nk,nkj,ki->nij", g, d, a)
        return float(np.linalg.det(jac).min())

    while min_jacobian(a) < 0.3:
        a = a * 0.8
    return lambda x: warp(x, a)


def make_sample(contour: np.ndarray, rng: np.random.Generator, closure: str = "gap") -> dict:
    """Warped, moved, re-sampled, noisy, cut copy of a contour and its truth."""
    warp = make_warp(contour, rng)
    warped = warp(contour)
    radius = float(np.sqrt(((warped - warped.mean(0)) ** 2).sum(1).mean()))
    pts, u = _param_resample(warped, int(1.3 * len(contour)), float(rng.uniform()))
    angle = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    scale = float(rng.uniform(0.5, 2.0))
    shift = rng.normal(scale=100.0, size=2)

    def motion(x):
        return scale * x @ rot.T + shift

    pts = motion(pts) + rng.normal(scale=NOISE * radius * scale, size=pts.shape)
    m = len(pts)
    n_cut = int(round(CUT * m))
    start = int(rng.integers(m))
    keep = np.ones(m, bool)
    keep[(start + np.arange(n_cut)) % m] = False
    order = (start + n_cut + np.arange(m - n_cut)) % m  # kept points, from the cut's end on
    a, b = pts[order[-1]], pts[order[0]]
    spacing = float(np.median(np.linalg.norm(np.diff(pts, axis=0), axis=1)))
    k = max(int(np.linalg.norm(b - a) / spacing), 1)
    chord = a + (np.arange(1, k) / k)[:, None] * (b - a)
    if closure == "gap":
        chord = chord[:0]
    sample = np.vstack([pts[order], chord])
    sample_u = np.concatenate([u[order], np.full(len(chord), np.nan)])
    cut_u = u[~keep]
    return {
        "points": sample,
        "u": sample_u,
        "cut_u": cut_u,
        "truth": lambda x: motion(warp(x)),
        "n_original": len(contour),
    }


def _in_cut(u: np.ndarray, cut_u: np.ndarray, n: int) -> np.ndarray:
    """True for fractional indices u within the cut arc (cyclic, from its sorted samples)."""
    # the cut is a contiguous arc: find its cyclic extent from the gaps between its u values
    c = np.sort(cut_u)
    gaps = np.diff(np.concatenate([c, [c[0] + n]]))
    j = int(np.argmax(gaps))
    lo, hi = c[(j + 1) % len(c)], c[j]  # the arc runs from lo forward to hi
    return (u - lo) % n <= (hi - lo) % n


def run(args) -> tuple[list[dict], list[str]]:
    names = sorted((p.stem for p in SHAPES.glob("*.gif")), key=lambda s: int(s.split("-")[1]))
    if args.shapes:
        names = names[: args.shapes]
    methods = args.methods.split(",")
    rng = np.random.default_rng(args.seed)
    match = workflow_defaults()["match"]
    cpd_defaults = {k: match[k] for k in ("beta", "lam", "w", "sigma2")}
    rows = []
    for name in names:
        contour = read_shape(SHAPES / f"{name}.gif").points
        tpl_norm = normalize_points(contour)
        tpl = tpl_norm.points
        high, u_high = _param_resample(tpl, N_HIGH, 0.0)
        smp = make_sample(contour, rng, args.closure)
        t0 = time.perf_counter()
        norm = normalize_points(smp["points"])
        ali = align_rigid(norm.points, tpl, estimate_scale=True, seed=args.seed)
        t_align = time.perf_counter() - t0
        to_frame = ali.transform.compose(norm.transform)
        sample = to_frame.apply(smp["points"])
        truth = to_frame.apply(smp["truth"](_at(contour, u_high)))
        true_null = _in_cut(u_high, smp["cut_u"], len(contour))
        tree = cKDTree(sample)
        for method in methods:
            tracemalloc.start()
            t0 = time.perf_counter()
            deformation = None
            if method == "oracle":
                deformed = truth.copy()
            else:
                base = "cpd" if method == "cpd-soft" else method
                options = {
                    "none": {},
                    "cpd": cpd_defaults,
                    "cpd-soft": cpd_defaults | {"beta": 0.5, "lam": 0.5},
                    "mls": {"distance": "arclength", "cpd_params": cpd_defaults},
                    "contour": {"null_cost": MAX_DISTANCE, "cpd_params": cpd_defaults},
                }[method]
                deformation = fit_deformation(base, tpl, sample, seed=args.seed, **options)
                deformed = deformation(high)
            corr = match_points(
                deformed, sample, max_distance=MAX_DISTANCE, ordered=method == "contour"
            )
            elapsed = time.perf_counter() - t0
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            ok = ~true_null
            partner = np.where(corr.observed[:, None], corr.points, sample[tree.query(deformed)[1]])
            pidx = tree.query(partner)[1]  # the sample point the partner lies on
            err = np.linalg.norm(partner - truth, axis=1)
            pu = smp["u"][pidx]
            homolog = _at(tpl, np.nan_to_num(pu))
            arc = np.where(np.isnan(pu), err, np.linalg.norm(homolog - high, axis=1))
            pred_null = ~corr.observed
            tp = int(np.sum(pred_null & true_null))
            row = {
                "shape": name,
                "method": method,
                "err_mean": float(err[ok].mean()),
                "err_p95": float(np.percentile(err[ok], 95)),
                "arc_mean": float(arc[ok].mean()),
                "arc_p95": float(np.percentile(arc[ok], 95)),
                "null_precision": tp / max(int(pred_null.sum()), 1),
                "null_recall": tp / max(int(true_null.sum()), 1),
                "time_s": elapsed,
                "peak_mb": peak / 1024**2,
                "align_s": t_align,
                "align_rms": float(ali.rms),
                "converged": deformation is None or bool(deformation),
            }
            rows.append(row)
            print(
                f"{name:13s} {method:9s} err {row['err_mean']:.4f} p95 {row['err_p95']:.4f} "
                f"arc {row['arc_mean']:.4f} null P/R {row['null_precision']:.2f}/"
                f"{row['null_recall']:.2f} t {elapsed:5.2f}s mem {row['peak_mb']:4.0f}MB "
                f"align_rms {ali.rms:.4f}",
                flush=True,
            )
    return rows, methods


def summarise(rows: list[dict], methods: list[str]) -> str:
    lines = [
        "| method | err mean | err p95 | arc err mean | arc err p95 | null precision | "
        "null recall | time / sample (s) | peak mem (MB) | converged |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for m in methods:
        r = [x for x in rows if x["method"] == m]

        def mean(key, r=r):
            return float(np.mean([x[key] for x in r]))

        lines.append(
            f"| {m} | {mean('err_mean'):.4f} | {mean('err_p95'):.4f} | {mean('arc_mean'):.4f} | "
            f"{mean('arc_p95'):.4f} | {mean('null_precision'):.2f} | {mean('null_recall'):.2f} | "
            f"{mean('time_s'):.2f} | {max(x['peak_mb'] for x in r):.0f} | "
            f"{sum(x['converged'] for x in r)}/{len(r)} |"
        )
    return "\n".join(lines)


def per_shape(rows: list[dict]) -> str:
    lines = [
        "| shape | method | err mean | err p95 | arc err mean | null P | null R | time (s) | "
        "align rms |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for x in rows:
        lines.append(
            f"| {x['shape']} | {x['method']} | {x['err_mean']:.4f} | {x['err_p95']:.4f} | "
            f"{x['arc_mean']:.4f} | {x['null_precision']:.2f} | {x['null_recall']:.2f} | "
            f"{x['time_s']:.2f} | {x['align_rms']:.4f} |"
        )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--shapes", type=int, default=0, help="first N butterflies (0: all 20)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", default=METHODS)
    parser.add_argument(
        "--closure",
        choices=("gap", "chord"),
        default="gap",
        help="the cut leaves a gap in the outline (the workflow's 2D cut) or is closed by its "
        "chord (a silhouette image of the cut shape)",
    )
    parser.add_argument("--out", type=Path, default=None, help="write a Markdown report here")
    args = parser.parse_args()
    t0 = time.perf_counter()
    rows, methods = run(args)
    table = summarise(rows, methods)
    print()
    print(table)
    if args.out:
        cmd = "OPENBLAS_NUM_THREADS=1 python benchmarks/bench_correspondence_2d.py " + " ".join(
            sys.argv[1:]
        )
        text = [
            "# 2D correspondence benchmark (issue 4)",
            "",
            f"Command: `{cmd}`",
            "",
            f"Machine: {platform.platform()}, Python {platform.python_version()}; "
            f"total wall time {time.perf_counter() - t0:.0f} s.",
            "",
            f"{len({r['shape'] for r in rows})} butterflies, each its own template, matched to a "
            f"known smooth warp of itself; {N_HIGH} template points; sample re-sampled at 1.3x, "
            f"noise {NOISE:.3f} RMS radius, {CUT:.0%} contiguous cut ({args.closure} closure), "
            f"random rotation/scale/translation; null threshold {MAX_DISTANCE} RMS radius. "
            "Errors in units of the RMS radius, averaged over shapes (p95 = mean of the "
            "per-shape 95th percentiles). Peak memory: tracemalloc peak of one sample's "
            "fit + apply + match, max over shapes.",
            "",
            table,
            "",
            "## Per shape",
            "",
            per_shape(rows),
            "",
        ]
        args.out.write_text("\n".join(text))


if __name__ == "__main__":
    main()
