"""Reference masked Robust PCA: Algorithm 2 of Lu et al. with a full thin SVD per iteration.

A deliberately plain numpy transcription (temporaries everywhere, ``np.linalg.svd`` with
``full_matrices=False`` each iteration), with the same parameters as
``intrashape.rpca.masked_rpca``: inexact ALM of Lin, Chen and Ma (2009), ``Y0 = D / J(D)``,
``J(D) = max(||D||_2, ||D||_inf / lam)``, ``mu0 = 1.25 / ||D||_2``, ``rho = 1.5``,
``mu_bar = 1e7 mu0``, stop when ``||D - A - E||_F / ||D||_F < tol``; norms of ``P_Omega(D)``.
"""

from __future__ import annotations

import time

import numpy as np


def reference_rpca(D, mask=None, *, c=1.0, lam=None, tol=1e-7, max_iter=1000, max_time=None):
    """Return dict(A, E, iterations, converged, residuals, rank, lam, timed_out)."""
    D = np.array(D, dtype=np.float64)
    m, n = D.shape
    if mask is None:
        mask = np.ones(D.shape, dtype=bool)
    D[~mask] = 0.0
    if lam is None:
        lam = c / np.sqrt(max(m, n))
    norm2 = np.linalg.norm(D, 2)
    normF = np.linalg.norm(D, "fro")
    J = max(norm2, np.abs(D).max() / lam)
    Y = D / J
    E = np.zeros_like(D)
    A = np.zeros_like(D)
    mu = 1.25 / norm2
    mu_bar = mu * 1e7
    rho = 1.5
    residuals = []
    converged = False
    timed_out = False
    rank = 0
    start = time.perf_counter()
    k = 0
    for k in range(1, max_iter + 1):  # noqa: B007 (k is returned)
        U, S, Vt = np.linalg.svd(D - E + Y / mu, full_matrices=False)
        keep = S > 1.0 / mu
        rank = int(keep.sum())
        A = (U[:, keep] * (S[keep] - 1.0 / mu)) @ Vt[keep]
        T = D - A + Y / mu
        shrunk = np.sign(T) * np.maximum(np.abs(T) - lam / mu, 0.0)
        E = np.where(mask, shrunk, T)
        Z = D - A - E
        Y = Y + mu * Z
        mu = min(mu * rho, mu_bar)
        rel = np.linalg.norm(Z, "fro") / normF
        residuals.append(rel)
        if rel < tol:
            converged = True
            break
        if max_time is not None and time.perf_counter() - start > max_time:
            timed_out = True
            break
    return dict(
        A=A,
        E=E,
        iterations=k,
        converged=converged,
        residuals=np.asarray(residuals),
        rank=rank,
        lam=lam,
        timed_out=timed_out,
    )
