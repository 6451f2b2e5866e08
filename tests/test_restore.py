import numpy as np
import pytest

from intrashape.normalize import Similarity
from intrashape.restore import relative_residual, restore_group, sample_restoration


def planted_group(rng, n=10, n_points=300, rank=3):
    basis = rng.normal(size=(n_points * 3, rank))
    coeffs = rng.normal(size=(rank, n)) * [[3.0], [1.0], [0.5]]
    return basis @ coeffs


def test_missing_block_and_flagged_sample_are_restored(rng):
    # With c = 1 the group must not be too small: at 10 samples the nuclear norm already
    # shrinks a planted rank-3 signal into E (see the verification study); 20 suffice.
    A = planted_group(rng, n=20)
    D = A.copy()
    observed = np.ones_like(D, dtype=bool)
    observed[:150, 2] = False  # a contiguous missing block (50 points) in sample 2
    observed[300:750, 9] = False  # sample 9: half its points missing, flagged
    D[~observed] = 5.0  # substituted values must not matter
    flagged = np.zeros(20, bool)
    flagged[9] = True
    result = restore_group(D, observed, flagged, tol=1e-8)
    assert result.converged
    for j in (2, 9):
        miss = ~observed[:, j]
        rel = np.linalg.norm(result.A[miss, j] - A[miss, j]) / np.linalg.norm(A[miss, j])
        assert rel < 0.05, (j, rel)
    assert np.allclose(result.E, D - result.A)


def test_flagged_sample_does_not_change_the_others(rng):
    A = planted_group(rng)
    D = A.copy()
    observed = np.ones_like(D, dtype=bool)
    flagged = np.zeros(10, bool)
    flagged[0] = True
    clean = restore_group(D, observed, flagged).A[:, 1:]
    D[:, 0] = rng.normal(size=len(D)) * 100  # garbage sample
    poisoned = restore_group(D, observed, flagged).A[:, 1:]
    assert np.allclose(clean, poisoned)


def test_too_few_usable_samples(rng):
    D = planted_group(rng, n=5)
    flagged = np.array([True, True, False, False, False])
    with pytest.raises(ValueError, match=r"only 3 usable sample\(s\).*'a', 'b'"):
        restore_group(D, np.ones_like(D, bool), flagged, sample_ids=list("abcde"))


def test_sample_restoration_maps_back_to_input_coordinates(rng):
    a = rng.normal(size=30)
    d = a.copy()
    d[:3] += 1.0  # one corrupted observed point
    observed = np.ones(30, bool)
    observed[27:] = False  # one missing point
    exported = np.where(np.arange(30) < 3, a, d)  # the corrupt point replaced, the rest kept
    confidence = np.r_[1.0, np.zeros(8), 1.0]
    to_input = Similarity(np.eye(3), 10.0, np.array([1.0, 2.0, 3.0]))
    out = sample_restoration(a, d, observed, exported, confidence, 3, to_input)
    assert np.allclose(out.points, to_input.apply(exported.reshape(-1, 3)))
    assert np.allclose(out.restored, to_input.apply(a.reshape(-1, 3)))
    assert np.allclose(out.measured, to_input.apply(d.reshape(-1, 3)))
    assert out.observed.tolist() == [True] * 9 + [False]
    assert np.array_equal(out.confidence, confidence)
    res = relative_residual((d - a)[:, None], np.repeat(observed, 1)[:, None], d[:, None])
    assert res[0] > 0
