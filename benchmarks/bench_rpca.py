"""Benchmark of masked Robust PCA: reference (full SVD), tensorly.robust_pca, intrashape.

One script, one run. Prints a Markdown table. Usage::

    .venv/bin/python benchmarks/bench_rpca.py [--quick] [--threads default,1] [--ns 36,161]
        [--repeat R] [--no-tensorly] [--ref-max-time S]

Threads: ours and the reference run at every BLAS thread setting of ``--threads`` (``default``
is the BLAS library's own, one thread per core for OpenBLAS; a number goes through
threadpoolctl), interleaved in one process (for each repeat: every setting in turn), so a
change of load affects all settings alike; the time is the median over ``--repeat`` runs. The
speed-up of a method is the reference's time at the same setting over the method's. tensorly
and the memory runs use the first setting only.

Synthetic D (m x n) = planted rank-3 L + 5% sparse gross errors (uniform in [-10, 10]) with one
contiguous missing block (20% of the rows) per column, m = 30,000 and n in {36, 161, 1000};
plus ``results/matrix/high.npz`` (keys D, observed) when it exists. Errors are relative
Frobenius errors of A against L on Omega and on its complement. Memory is the tracemalloc peak
of each call (numpy/scipy arrays; LAPACK workspace malloc'ed inside numpy.linalg is not seen),
as a multiple of the size of D in float64.

tensorly's robust_pca solves ``sum_i reg_J ||A_(i)||_* + reg_E ||E||_1`` over the two
unfoldings of a matrix, i.e. ``2 reg_J ||A||_* + reg_E ||E||_1``: reg_J = 0.5 and reg_E = lam
give Eq. (15). Its mask is 1/True where observed (threshold ``mask * reg_E / mu`` is 0 off
Omega, so E is free there, as in Eq. 15); missing entries of X are passed as 0. Its stopping
rule is absolute, ``||X - D - E||_F <= tol`` and ``max_i ||J_i - D||_F <= tol``, so we pass
``tol = 1e-7 * ||P_Omega(D)||_F``. "tensorly (matched)" also uses our mu schedule
(mu_init = 1.25/||D||_2, learning_rate = 1.5, mu_max = 1e7 mu_init); "tensorly (default)"
keeps its defaults (mu_init = 1e-4, learning_rate = 1.1, mu_max = 1e10).
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from rpca_reference import reference_rpca  # noqa: E402
from threadpoolctl import threadpool_info, threadpool_limits  # noqa: E402

from intrashape.rpca import masked_rpca  # noqa: E402

TOL = 1e-7


def planted(m, n, rank=3, frac=0.05, block=0.2, seed=0):
    rng = np.random.default_rng(seed)
    L = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n)) / np.sqrt(rank)
    S = np.zeros((m, n))
    hit = rng.random((m, n)) < frac
    S[hit] = rng.uniform(-10, 10, hit.sum())
    mask = np.ones((m, n), dtype=bool)
    size = int(block * m)
    for j in range(n):
        start = rng.integers(0, m - size)
        mask[start : start + size, j] = False
    D = L + S
    D[~mask] = np.nan
    return L, D, mask


MEM_ITERS = 2


def measure(fn, mem_fn):
    """Time fn() without tracing; then the tracemalloc peak of mem_fn() (MEM_ITERS iterations).

    tracemalloc slows every Python-level allocation, which distorts small, fast problems, so
    the timed run is untraced; every method allocates its working arrays in the first
    iteration, so a short traced run gives the same peak.
    """
    t0 = time.perf_counter()
    out = fn()
    elapsed = time.perf_counter() - t0
    tracemalloc.start()
    mem_fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return out, elapsed, peak


def run_tensorly(D0, mask, lam, n_iter_max, matched):
    import tensorly
    from tensorly.decomposition import robust_pca

    tensorly.set_backend("numpy")
    normF = np.linalg.norm(D0)
    kw = dict(mask=mask, reg_E=lam, reg_J=0.5, tol=TOL * normF, n_iter_max=n_iter_max)
    if matched:
        mu0 = 1.25 / np.linalg.norm(D0, 2)
        kw.update(mu_init=mu0, learning_rate=1.5, mu_max=1e7 * mu0)
    A, E, errs = robust_pca(D0, return_errors=True, verbose=0, **kw)
    res = np.asarray(errs) / normF
    return dict(A=A, iterations=len(errs), residual=float(res[-1]))


def row(name, n, A, elapsed, peak, nbytes, iters, resid, L, mask, note=""):
    if L is not None:
        eo = np.linalg.norm((A - L)[mask]) / np.linalg.norm(L[mask])
        ec = np.linalg.norm((A - L)[~mask]) / np.linalg.norm(L[~mask])
        errs = f"{eo:.1e} | {ec:.1e}"
    else:
        errs = "n/a | n/a"
    return dict(
        name=name,
        n=n,
        time=elapsed,
        iters=iters,
        per_iter=elapsed / max(iters, 1),
        mem=peak / nbytes,
        resid=resid,
        errs=errs,
        note=note,
    )


def blas_setting(threads):
    """Context of one BLAS thread setting: ``"default"`` (untouched) or a number of threads."""
    return threadpool_limits(None if threads == "default" else int(threads), user_api="blas")


def timed(fn, threads, times):
    """Run fn() at the thread setting, append the wall time to times; return fn's result."""
    with blas_setting(threads):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out


def peak_of(fn):
    """tracemalloc peak of fn() (see :func:`measure`)."""
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak


def bench(label, D, mask, L, args, tl_default_iters):
    m, n = D.shape
    nbytes = m * n * 8
    rows = []
    D0 = np.where(mask, D, 0.0)
    print(f"# {label}: m={m} n={n} load={os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)

    methods = {
        "ours float64": (
            lambda: masked_rpca(D, mask),
            lambda: masked_rpca(D, mask, max_iter=MEM_ITERS),
        ),
        "ours float32 (tol 1e-6)": (
            lambda: masked_rpca(D, mask, dtype=np.float32, tol=1e-6),
            lambda: masked_rpca(D, mask, dtype=np.float32, tol=1e-6, max_iter=MEM_ITERS),
        ),
        "reference (full SVD)": (
            lambda: reference_rpca(D, mask, tol=TOL, max_time=args.ref_max_time),
            lambda: reference_rpca(D, mask, tol=TOL, max_iter=MEM_ITERS),
        ),
    }
    times = {(name, th): [] for name in methods for th in args.threads}
    last = {}
    for rep in range(args.repeat):
        for th in args.threads:
            for name, (fn, _) in methods.items():
                last[name, th] = timed(fn, th, times[name, th])
            got = ", ".join(f"{k[0]} {v[-1]:.2f}s" for k, v in times.items() if k[1] == th)
            print(
                f"  repeat {rep} threads {th}: {got}; load={os.getloadavg()[0]:.1f}",
                file=sys.stderr,
                flush=True,
            )
    with blas_setting(args.threads[0]):
        peaks = {name: peak_of(mem_fn) for name, (_, mem_fn) in methods.items()}

    for th in args.threads:
        res, r32, ref = (last[name, th] for name in methods)
        A64 = res.A
        t = {name: statistics.median(times[name, th]) for name in methods}
        d32 = np.linalg.norm(r32.A - A64) / np.linalg.norm(A64)
        note = f"stopped by --ref-max-time {args.ref_max_time:.0f}s" if ref["timed_out"] else ""
        dref = np.linalg.norm(ref["A"] - A64) / np.linalg.norm(ref["A"])
        note = (note + "; " if note else "") + f"rel. diff ours vs ref A {dref:.1e}"
        for name, A, iters, resid, extra in (
            ("ours float64", A64, res.iterations, res.residuals[-1], ""),
            (
                "ours float32 (tol 1e-6)",
                r32.A.astype(np.float64),
                r32.iterations,
                r32.residuals[-1],
                f"rel. diff to float64 A {d32:.1e}",
            ),
            ("reference (full SVD)", ref["A"], ref["iterations"], ref["residuals"][-1], note),
        ):
            r = row(name, n, A, t[name], peaks[name], nbytes, iters, resid, L, mask, extra)
            r["threads"] = th
            r["runs"] = ", ".join(f"{x:.2f}" for x in times[name, th])
            rows.append(r)
        del res, r32, ref
    del last
    print(f"  ours and reference done load={os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)
    if args.no_tensorly:
        return rows

    tl_iters = args.tl_matched_iters if n >= 1000 else 1000
    lam = 1 / np.sqrt(max(m, n))
    runs = [
        (
            "tensorly (matched)",
            tl_iters,
            True,
            f"n_iter_max={tl_iters} (per-iteration timing only)" if n >= 1000 else "",
        )
    ]
    if tl_default_iters:
        runs.append(
            ("tensorly (default)", tl_default_iters, False, f"n_iter_max={tl_default_iters}")
        )
    for name, iters, matched, note in runs:
        with blas_setting(args.threads[0]):
            out, el, pk = measure(
                lambda it=iters, mt=matched: run_tensorly(D0, mask, lam, it, mt),
                lambda mt=matched: run_tensorly(D0, mask, lam, MEM_ITERS, mt),
            )
        r = row(
            name, n, out["A"], el, pk, nbytes, out["iterations"], out["residual"], L, mask, note
        )
        r["threads"], r["runs"] = args.threads[0], f"{el:.2f}"
        rows.append(r)
        del out
        print(f"  {name} done load={os.getloadavg()[0]:.1f}", file=sys.stderr, flush=True)
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="m=3000, n in {36, 161, 300}")
    p.add_argument(
        "--threads",
        default="default,1",
        help="comma-separated BLAS thread settings, 'default' or a number (threadpoolctl)",
    )
    p.add_argument("--ns", default=None, help="comma-separated column counts (default 36,161,1000)")
    p.add_argument("--repeat", type=int, default=1, help="timed runs per method and setting")
    p.add_argument("--no-tensorly", action="store_true", help="ours and the reference only")
    p.add_argument("--no-faces", action="store_true", help="skip results/matrix/high.npz")
    p.add_argument("--ref-max-time", type=float, default=300.0)
    p.add_argument("--tl-matched-iters", type=int, default=2, help="tensorly iters at n>=1000")
    p.add_argument("--tl-default-iters", type=int, default=300)
    args = p.parse_args()
    args.threads = [t.strip() for t in args.threads.split(",")]
    for th in args.threads:
        if th != "default" and not th.isdigit():
            p.error(f"--threads: 'default' or a number, got {th!r}")

    blas = ", ".join(
        f"{i['internal_api']} {i['version']} ({Path(i['filepath']).name}) "
        f"{i['num_threads']} threads"
        for i in threadpool_info()
    )
    m, ns = (3000, (36, 161, 300)) if args.quick else (30000, (36, 161, 1000))
    if args.ns:
        ns = tuple(int(x) for x in args.ns.split(","))
    print(f"command: {' '.join(sys.argv)}")
    print(f"BLAS at its default: {blas}; cpus: {os.cpu_count()}; load at start: {os.getloadavg()}")
    print(
        f"numpy {np.__version__}; tol {TOL}; lam = 1/sqrt(max(m, n)); time: untraced full run, "
        f"median of {args.repeat}; memory: tracemalloc peak of a separate {MEM_ITERS}-iteration "
        f"run / (m*n*8 bytes)\n"
    )
    all_rows = []
    for n in ns:
        L, D, mask = planted(m, n)
        all_rows += bench(
            f"synthetic {m}x{n}", D, mask, L, args, args.tl_default_iters if n <= 161 else 0
        )
    real = Path("results/matrix/high.npz")
    if args.no_faces:
        pass
    elif real.exists():
        with np.load(real, allow_pickle=False) as z:
            D, obs = z["D"].astype(np.float64), z["observed"].astype(bool)
        if obs.shape != D.shape and obs.shape[0] * 3 == D.shape[0]:
            obs = np.repeat(obs, 3, axis=0)
        all_rows += bench(f"faces {real}", D, obs, None, args, args.tl_default_iters)
    else:
        print(f"note: {real} not found; real faces matrix skipped\n")

    print(
        "| n | method | BLAS threads | time s | runs s | iters | s/iter | peak mem / D | "
        "final resid | err A on Omega | err A off Omega | speed-up vs reference | notes |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in all_rows:
        base = next(
            x
            for x in all_rows
            if x["n"] == r["n"]
            and x["name"] == "reference (full SVD)"
            and x["threads"] == r["threads"]
        )
        ratio = base["time"] / r["time"]
        pratio = base["per_iter"] / r["per_iter"]
        print(
            f"| {r['n']} | {r['name']} | {r['threads']} | {r['time']:.2f} | {r['runs']} "
            f"| {r['iters']} | {r['per_iter']:.3f} | {r['mem']:.2f} | {r['resid']:.1e} "
            f"| {r['errs']} | {ratio:.1f}x (per iter {pratio:.1f}x) | {r['note']} |"
        )
    if len(args.threads) > 1:
        print(f"\nTime at each setting over the time at {args.threads[-1]}:\n")
        print(
            "| n | method | "
            + " | ".join(f"{t} / {args.threads[-1]}" for t in args.threads[:-1])
            + " |"
        )
        print("|---|---|" + "---|" * (len(args.threads) - 1))
        for r in all_rows:
            if r["threads"] != args.threads[-1]:
                continue
            others = [
                next(
                    x
                    for x in all_rows
                    if x["n"] == r["n"] and x["name"] == r["name"] and x["threads"] == t
                )
                for t in args.threads[:-1]
            ]
            print(
                f"| {r['n']} | {r['name']} | "
                + " | ".join(f"{o['time'] / r['time']:.2f}" for o in others)
                + " |"
            )
    print(f"\nload at end: {os.getloadavg()}")


if __name__ == "__main__":
    main()
