import numpy as np
import pandas as pd
import pytest

from intrashape.verification import (
    ERROR_COLUMNS,
    METHODS,
    make_damaged_set,
    parameter_study,
    run_verification,
)


def _family(n_shapes=8, nx=14, seed=0):
    """8 height-field shapes = B0 + a B1 + b B2 (3 smooth basis point sets), with their grid."""
    x, y = np.meshgrid(np.linspace(-1, 1, nx), np.linspace(-1, 1, nx), indexing="ij")
    x, y = x.ravel(), y.ravel()
    b0 = np.column_stack([x, y, 0.6 * np.exp(-(x**2 + y**2))])
    b1 = np.column_stack([0.2 * x, np.zeros_like(x), 0.3 * x * y])
    b2 = np.column_stack([np.zeros_like(x), 0.15 * y**2, 0.25 * np.sin(np.pi * x)])
    a = np.random.default_rng(seed).uniform(-1, 1, size=(n_shapes, 2))
    P = b0 + a[:, 0, None, None] * b1 + a[:, 1, None, None] * b2
    idx = np.arange(nx * nx).reshape(nx, nx)
    q = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate(
        [np.column_stack([q[0], q[1], q[2]]), np.column_stack([q[0], q[2], q[3]])]
    )
    return P, faces


@pytest.fixture(scope="module")
def family():
    return _family()


@pytest.fixture(scope="module")
def paper_cut(family):
    P, faces = family
    return run_verification(P, faces=faces, n_damaged=3, fraction=0.45, mode="cut", c=2.0)


def _mean(result, method, column="error"):
    e = result.errors
    return e.loc[e["method"] == method, column].mean()


def test_damaged_set_cut(family):
    P, faces = family
    data = make_damaged_set(P, faces=faces, n_damaged=3, fraction=0.3, mode="cut", seed=1)
    n = P.shape[1]
    assert data.damaged.shape == (24, n, 3) and data.regions.shape == (24, n)
    assert np.array_equal(data.original_index, np.repeat(np.arange(8), 3))
    assert np.array_equal(data.copy_index, np.tile(np.arange(3), 8))
    assert np.all(data.regions.sum(axis=1) == round(0.3 * n))
    assert np.array_equal(data.masks, ~data.regions) and data.known_region
    truth = P[data.original_index]
    # intact points untouched; null points on the bounding box of the intact points
    assert np.array_equal(data.damaged[~data.regions], truth[~data.regions])
    for s in range(len(data.damaged)):
        r = data.regions[s]
        lo, hi = truth[s][~r].min(0), truth[s][~r].max(0)
        on_face = np.isclose(data.damaged[s][r], lo) | np.isclose(data.damaged[s][r], hi)
        assert on_face.any(axis=1).all()
    assert not np.shares_memory(data.originals, P)


def test_damaged_set_smooth_masks(family):
    P, faces = family
    data = make_damaged_set(P, faces=faces, n_damaged=2, fraction=0.3, mode="smooth")
    assert data.masks.all() and not data.known_region  # Omega = all: corruption undetected
    known = make_damaged_set(
        P, faces=faces, n_damaged=2, fraction=0.3, mode="smooth", known_region=True
    )
    assert np.array_equal(known.masks, ~known.regions)
    assert np.array_equal(known.damaged, data.damaged)


def test_table_columns_and_values(paper_cut, family):
    P, _ = family
    e = paper_cut.errors
    assert list(e.columns) == ERROR_COLUMNS
    assert len(e) == 24 * len(METHODS)
    assert set(e["method"]) == set(METHODS) and set(e["variant"]) == {"paper"}
    assert (e["error"] >= 0).all() and (e["error_region"] >= 0).all()
    assert np.isfinite(e[["error", "error_region"]].to_numpy()).all()
    # the damage lies only in the region: for the input, error = error_region * share
    inp = e[e["method"] == "input"]
    np.testing.assert_allclose(
        inp["error"], inp["error_region"] * round(0.45 * P.shape[1]) / P.shape[1]
    )
    for name in METHODS:
        assert paper_cut.restorations[name].shape == paper_cut.damaged.shape
    # recomputed from the arrays
    truth = P[paper_cut.data.original_index]
    d = np.linalg.norm(paper_cut.restorations["masked_rpca"] - truth, axis=2).mean(axis=1)
    np.testing.assert_allclose(e.loc[e["method"] == "masked_rpca", "error"], d)
    assert paper_cut.runs["converged"].all() and len(paper_cut.runs) == 2


def test_masked_beats_plain_on_cut(paper_cut):
    # Fig. 8: Eq. (15) beats Eq. (7) on every sample, and its errors are small
    masked = _mean(paper_cut, "masked_rpca")
    plain = _mean(paper_cut, "rpca")
    assert masked < 0.2 * plain
    assert masked < 5e-3  # shapes have unit RMS size; measured 1.6e-3 (plain: 3.4e-2)
    e = paper_cut.errors.pivot(index="sample", columns="method", values="error")
    assert (e["masked_rpca"] < e["rpca"]).all()
    assert (e["masked_rpca"] < e["input"]).all() and (e["masked_rpca"] < e["mean"]).all()


def test_deterministic(family):
    P, faces = family
    kw = dict(faces=faces, n_damaged=2, fraction=0.3, mode="cut", seed=5)
    a, b = run_verification(P, **kw), run_verification(P, **kw)
    pd.testing.assert_frame_equal(a.errors, b.errors)
    assert np.array_equal(a.damaged, b.damaged)
    c = run_verification(P, **{**kw, "seed": 6})
    assert not np.array_equal(a.regions, c.regions)


def test_held_out_excludes_original(family):
    P, faces = family
    res = run_verification(P, faces=faces, n_damaged=2, fraction=0.3, variant="held_out", c=2.0)
    idx = res.data.original_index
    expected = np.ones((16, 8), bool)
    expected[np.arange(16), idx] = False
    assert np.array_equal(res.group_originals, expected)
    assert res.group_samples.all()
    assert sorted(res.runs["held_out_original"].unique()) == list(range(8))
    assert (res.runs["n_columns"] == 7 + 16).all()
    assert set(res.errors["variant"]) == {"held_out"}
    # the mean baseline no longer contains the own original: it differs from the paper's
    paper = run_verification(P, faces=faces, n_damaged=2, fraction=0.3, c=2.0)
    assert not np.allclose(res.restorations["mean"], paper.restorations["mean"])
    assert _mean(res, "masked_rpca") < _mean(res, "rpca")


def test_isolated_excludes_siblings(family):
    P, faces = family
    res = run_verification(P, faces=faces, n_damaged=2, fraction=0.3, variant="isolated", c=2.0)
    idx = res.data.original_index
    same = idx[:, None] == idx[None, :]
    assert np.array_equal(res.group_samples, ~same | np.eye(16, dtype=bool))
    assert not res.group_originals[np.arange(16), idx].any()
    assert len(res.runs) == 2 * 16
    # the family is exactly low rank: the other originals still span it
    assert _mean(res, "masked_rpca") < 1e-2  # measured 4.3e-3 (plain: 7.3e-3)
    assert _mean(res, "masked_rpca") < _mean(res, "rpca")
    assert _mean(res, "pca") < 1e-8


def test_smooth_mode_undetected_is_the_same_for_both(family):
    P, faces = family
    res = run_verification(P, faces=faces, n_damaged=2, fraction=0.3, mode="smooth")
    # Omega = all: Eq. (15) reduces to Eq. (7)
    np.testing.assert_allclose(
        res.restorations["masked_rpca"], res.restorations["rpca"], atol=1e-12
    )


def test_parameter_study(family):
    P, faces = family
    study = parameter_study(P, [0.5, 1.0, 2.0], faces=faces, n_damaged=2, fraction=0.45, mode="cut")
    t = study.table
    assert len(t) == 3 * len(METHODS) and set(t["c"]) == {0.5, 1.0, 2.0}
    assert len(study.results) == 3
    # same damage for every c; baselines do not depend on c
    assert all(np.array_equal(r.damaged, study.results[0].damaged) for r in study.results)
    base = t[t["method"] == "mean"]["mean_error"].to_numpy()
    np.testing.assert_allclose(base, base[0])
    # the masked method's error falls with c on exactly low-rank data (nothing to discard)
    m = t[t["method"] == "masked_rpca"].set_index("c")["mean_error"]
    assert m[2.0] < m[1.0] < m[0.5]
    assert study.best_c("masked_rpca") == 2.0
    best = t.groupby("method")["mean_error"].min()
    assert best["masked_rpca"] < best["rpca"]
    with pytest.raises(ValueError, match="method"):
        study.best_c("nope")


def test_two_dimensional_contours():
    t = np.linspace(0, 2 * np.pi, 80, endpoint=False)
    coef = np.random.default_rng(0).uniform(-1, 1, size=(6, 2))
    P = np.stack(
        [
            np.column_stack(
                [
                    (1 + 0.2 * a * np.cos(2 * t)) * np.cos(t),
                    (1 + 0.2 * b * np.sin(3 * t)) * np.sin(t),
                ]
            )
            for a, b in coef
        ]
    )
    res = run_verification(P, n_damaged=2, fraction=0.3, mode="cut", ordered=True, c=2.0)
    regions = res.regions
    assert np.all((regions & ~np.roll(regions, 1, axis=1)).sum(axis=1) == 1)  # single arcs
    assert _mean(res, "masked_rpca") < _mean(res, "input")


def test_bad_inputs(family):
    P, faces = family
    with pytest.raises(ValueError, match="P must"):
        run_verification(P[0])
    with pytest.raises(ValueError, match="at least 2"):
        run_verification(P[:1])
    with pytest.raises(ValueError, match="NaN"):
        run_verification(np.full((3, 10, 3), np.nan))
    with pytest.raises(ValueError, match="variant"):
        run_verification(P, variant="loo")
    with pytest.raises(ValueError, match="mode"):
        run_verification(P, mode="erase")
    with pytest.raises(ValueError, match="c must"):
        run_verification(P, c=0)
    with pytest.raises(ValueError, match="n_damaged"):
        run_verification(P, n_damaged=0)
    with pytest.raises(ValueError, match="fraction"):
        run_verification(P, fraction=1.0)
    with pytest.raises(ValueError, match="known_region"):
        make_damaged_set(P, known_region="yes")
    with pytest.raises(ValueError, match="c_values"):
        parameter_study(P, [1.0], c=1.0)
    with pytest.raises(ValueError, match="empty"):
        parameter_study(P, [])
