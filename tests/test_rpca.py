import importlib.util
from pathlib import Path

import numpy as np
import pytest

from intrashape.rpca import RPCAResult, complete_from_low_rank, masked_rpca

_REF_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "rpca_reference.py"
_spec = importlib.util.spec_from_file_location("rpca_reference", _REF_PATH)
rpca_reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rpca_reference)


def planted(m=600, n=60, rank=3, frac=0.05, block=0.2, seed=0, amp=10.0):
    """Low rank L + sparse gross errors S; one contiguous missing block per column (NaN)."""
    rng = np.random.default_rng(seed)
    L = rng.standard_normal((m, rank)) @ rng.standard_normal((rank, n)) / np.sqrt(rank)
    S = np.zeros((m, n))
    hit = rng.random((m, n)) < frac
    S[hit] = rng.uniform(-amp, amp, hit.sum())
    mask = np.ones((m, n), dtype=bool)
    size = int(block * m)
    for j in range(n):
        start = rng.integers(0, m - size)
        mask[start : start + size, j] = False
    D = L + S
    D[~mask] = np.nan
    return L, S, D, mask


def rel(X, Y, where=None):
    if where is None:
        return np.linalg.norm(X - Y) / np.linalg.norm(Y)
    return np.linalg.norm((X - Y)[where]) / np.linalg.norm(Y[where])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_masked_rpca_recovers_planted_low_rank(seed):
    L, S, D, mask = planted(seed=seed)
    res = masked_rpca(D, mask, c=2.0)
    assert isinstance(res, RPCAResult)
    assert res.converged and bool(res)
    assert res.rank == 3
    assert res.residuals[-1] < 1e-7 and res.residuals.size == res.iterations
    # Tolerance: 1e-5 relative error, on Omega and on the missing blocks (measured ~2e-7).
    assert rel(res.A, L, mask) < 1e-5
    assert rel(res.A, L, ~mask) < 1e-5
    # E holds the gross errors on Omega.
    assert rel(res.E, S, mask & (S != 0)) < 1e-5
    assert np.abs(res.E[mask & (S == 0)]).max() < 1e-4


def test_masked_beats_plain_rpca_on_zero_filled_holes():
    # Sec. 3.3.2: treating missing data as corruption gives a worse restoration.
    L, S, D, mask = planted(seed=0)
    masked = masked_rpca(D, mask, c=2.0)
    plain = masked_rpca(np.where(mask, D, 0.0), c=2.0)
    assert rel(plain.A, L, ~mask) > 100 * rel(masked.A, L, ~mask)


def test_plain_rpca_recovers_without_missing_data():
    L, S, D, _ = planted(block=0.0, seed=3)
    assert np.isfinite(D).all()
    res = masked_rpca(D, c=1.0)
    assert res.converged and res.rank == 3
    assert rel(res.A, L) < 1e-5
    # A mask that observes everything is the same problem as mask=None.
    res2 = masked_rpca(D, np.ones(D.shape, dtype=bool), c=1.0)
    np.testing.assert_array_equal(res.A, res2.A)


def test_default_lambda_uses_the_larger_dimension():
    L, S, D, mask = planted(m=300, n=40, seed=4)
    res = masked_rpca(D, mask)
    assert res.lam == pytest.approx(1.0 / np.sqrt(300))  # = c/sqrt(m), m = rows (paper)
    assert masked_rpca(D, mask, c=2.0, max_iter=2).lam == pytest.approx(2.0 / np.sqrt(300))
    assert masked_rpca(D, mask, lam=0.3, max_iter=2).lam == 0.3
    # Wide input: max(m, n) is the number of columns, and the problem is transposition-invariant.
    resT = masked_rpca(D.T, mask.T)
    assert resT.lam == res.lam
    assert resT.A.shape == D.T.shape
    np.testing.assert_allclose(resT.A, res.A.T, atol=1e-9 * np.abs(res.A).max())
    assert resT.iterations == res.iterations


@pytest.mark.parametrize("with_mask", [True, False])
def test_agrees_with_reference_full_svd_implementation(with_mask):
    L, S, D, mask = planted(m=500, n=30, seed=5)
    if not with_mask:
        D, mask = np.where(mask, D, 0.0), None
    ours = masked_rpca(D, mask, c=1.5)
    ref = rpca_reference.reference_rpca(D, mask, c=1.5)
    assert ours.iterations == ref["iterations"]
    assert ours.rank == ref["rank"]
    assert ours.lam == ref["lam"]
    np.testing.assert_allclose(ours.residuals, ref["residuals"], rtol=1e-6, atol=1e-12)
    assert rel(ours.A, ref["A"]) < 1e-9
    assert rel(ours.E, ref["E"]) < 1e-9


def test_thin_svd_fallback_for_very_small_tol_agrees_with_reference():
    # tol = 1e-12 violates the Gram accuracy bound eps * ||X|| * mu / 2 < tol / 10 late in the
    # run, so the solver switches to the SVD of the QR factor R there.
    L, S, D, mask = planted(m=400, n=30, seed=9)
    ours = masked_rpca(D, mask, c=1.5, tol=1e-12, max_iter=60)
    ref = rpca_reference.reference_rpca(D, mask, c=1.5, tol=1e-12, max_iter=60)
    assert "fallback" in ours.message
    assert ours.iterations == ref["iterations"]
    assert rel(ours.A, ref["A"]) < 1e-9


def test_float32_mode_is_close_to_float64():
    L, S, D, mask = planted(seed=0)
    r64 = masked_rpca(D, mask, c=2.0)
    r32 = masked_rpca(D, mask, c=2.0, dtype=np.float32, tol=1e-6)
    assert r32.A.dtype == np.float32 and r32.E.dtype == np.float32
    assert r32.converged and r32.rank == 3
    assert rel(r32.A.astype(np.float64), r64.A) < 1e-5
    assert rel(r32.A.astype(np.float64), L, ~mask) < 1e-5


def test_deterministic_and_input_untouched():
    L, S, D, mask = planted(seed=6)
    D0, mask0 = D.copy(), mask.copy()
    a = masked_rpca(D, mask, c=2.0)
    b = masked_rpca(D, mask, c=2.0)
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_array_equal(a.E, b.E)
    np.testing.assert_array_equal(a.residuals, b.residuals)
    np.testing.assert_array_equal(D, D0)  # NaN == NaN with assert_array_equal
    np.testing.assert_array_equal(mask, mask0)


def test_blas_runs_on_one_thread_inside_and_is_restored(monkeypatch):
    # Threaded BLAS made the solver 2-7x slower (issue 12): every BLAS call inside it runs on
    # one thread, whatever the caller set, and the caller's setting is back afterwards.
    import intrashape.rpca as rpca_module

    threadpoolctl = pytest.importorskip("threadpoolctl")
    seen = []
    gram = rpca_module._gram

    def spy(X, G, rows):
        # BLAS pools only: an OpenMP runtime loaded by another package (pymeshlab's libgomp,
        # once a test has imported it) is not what the solver limits
        seen.append(
            {
                i["filepath"]: i["num_threads"]
                for i in threadpoolctl.threadpool_info()
                if i["user_api"] == "blas"
            }
        )
        return gram(X, G, rows)

    monkeypatch.setattr(rpca_module, "_gram", spy)
    L, S, D, mask = planted(seed=1)
    with threadpoolctl.threadpool_limits(limits=2, user_api="blas"):
        before = threadpoolctl.threadpool_info()
        masked_rpca(D, mask, c=2.0, max_iter=3)
        after = threadpoolctl.threadpool_info()
    if not any(lib["user_api"] == "blas" and lib["num_threads"] == 2 for lib in before):
        pytest.skip("no BLAS library here that runs on two threads")
    assert len(seen) == 4  # the spectral norm and 3 iterations
    for call in seen:
        assert set(call.values()) == {1}, call
    assert [lib["num_threads"] for lib in after] == [lib["num_threads"] for lib in before]


def test_values_off_omega_do_not_matter():
    L, S, D, mask = planted(seed=7)
    a = masked_rpca(D, mask, c=2.0)  # NaN off Omega
    b = masked_rpca(np.where(mask, D, 1e6), mask, c=2.0)
    np.testing.assert_array_equal(a.A, b.A)


def test_not_converged_is_falsy_with_message():
    L, S, D, mask = planted(seed=0)
    res = masked_rpca(D, mask, max_iter=3)
    assert not res and not res.converged
    assert res.iterations == 3 and "not converged" in res.message


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        (dict(D=np.ones(10)), "D must be a 2-D array"),
        (dict(D=np.ones((10, 1))), "at least 2 columns"),
        (dict(D=np.array([[1.0, np.nan], [2.0, 3.0], [1.0, 1.0]])), "must be finite"),
        (dict(D=np.ones((4, 3)), mask=np.ones((4, 3), dtype=int)), "mask must be a boolean"),
        (dict(D=np.ones((4, 3)), mask=np.ones((3, 4), dtype=bool)), r"mask shape \(3, 4\)"),
        (dict(D=np.ones((4, 3)), mask=np.zeros((4, 3), dtype=bool)), "no observed entries"),
        (dict(D=np.ones((4, 3)), c=0.0), "c must be a positive"),
        (dict(D=np.ones((4, 3)), c=-1.0), "c must be a positive"),
        (dict(D=np.ones((4, 3)), lam=-0.1), "lam must be a positive"),
        (dict(D=np.ones((4, 3)), tol=0.0), "tol must be a positive"),
        (dict(D=np.ones((4, 3)), max_iter=0), "max_iter must be a positive integer"),
        (dict(D=np.ones((4, 3)), dtype=np.int32), "dtype must be"),
        (dict(D=np.zeros((4, 3))), "D is zero on the observed entries"),
        (dict(D=np.array([["a", "b"], ["c", "d"]])), "real numeric array"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    D = kwargs.pop("D")
    with pytest.raises(ValueError, match=match):
        masked_rpca(D, **kwargs)


def test_nan_on_omega_reports_position():
    D = np.ones((5, 3))
    mask = np.ones((5, 3), dtype=bool)
    D[2, 1] = np.nan
    with pytest.raises(ValueError, match=r"D\[2, 1\] is not"):
        masked_rpca(D, mask)
    mask[2, 1] = False
    masked_rpca(D, mask, max_iter=2)  # NaN off Omega is allowed


def _group_and_holdout(seed=8):
    L, S, D, mask = planted(m=600, n=61, seed=seed)
    group = masked_rpca(D[:, :60], mask[:, :60], c=2.0)
    rng = np.random.default_rng(seed)
    d = L[:, 60].copy()
    observed = np.ones(600, dtype=bool)
    observed[100:400] = False  # half of the sample is missing
    bad = rng.choice(np.flatnonzero(observed), 15, replace=False)
    d[bad] += rng.choice([-1.0, 1.0], 15) * 8.0  # gross errors on observed entries
    d[~observed] = np.nan
    return group, L, d, observed


def test_complete_from_low_rank_restores_held_out_column():
    group, L, d, observed = _group_and_holdout()
    out = complete_from_low_rank(group.A, d, observed)
    assert out.shape == (600,)
    assert rel(out, L[:, 60]) < 1e-6
    assert rel(out[~observed], L[~observed, 60]) < 1e-6
    # Plain least squares is dragged by the gross errors; the Huber IRLS is not.
    out_ls = complete_from_low_rank(group.A, d, observed, irls_iter=0)
    assert rel(out_ls, L[:, 60]) > 1e-2


def test_complete_from_low_rank_several_columns_and_rank():
    group, L, d, observed = _group_and_holdout()
    d2 = np.stack([d, np.where(observed, L[:, 60], np.nan)], axis=1)
    obs2 = np.stack([observed, observed], axis=1)
    out = complete_from_low_rank(group.A, d2, obs2, rank=3)
    assert out.shape == (600, 2)
    assert rel(out[:, 0], L[:, 60]) < 1e-6 and rel(out[:, 1], L[:, 60]) < 1e-6


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((np.ones(5), np.ones(5), np.ones(5, dtype=bool)), "A_group must be a 2-D"),
        ((np.ones((5, 2)), np.ones(4), np.ones(4, dtype=bool)), "d has 4 rows"),
        ((np.ones((5, 2)), np.ones(5), np.ones(5)), "observed must be a boolean"),
        ((np.ones((5, 2)), np.ones(5), np.ones((5, 1), dtype=bool)), "observed shape"),
        ((np.ones((5, 2)), np.full(5, np.nan), np.ones(5, dtype=bool)), "finite on the obs"),
        ((np.ones((5, 2)), np.ones(5), np.eye(5, dtype=bool)[0]), "fewer than rank"),
        ((np.zeros((5, 2)), np.ones(5), np.ones(5, dtype=bool)), "numerical rank 0"),
    ],
)
def test_complete_from_low_rank_bad_inputs(args, match):
    with pytest.raises(ValueError, match=match):
        complete_from_low_rank(*args, rank=2 if match == "fewer than rank" else None)
