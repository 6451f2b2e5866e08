"""Tests of intrashape.deform: CPD and MLS (Eq. 9) recover known smooth warps."""

from pathlib import Path

import numpy as np
import pytest
import trimesh

from intrashape.deform import Deformation, fit_cpd, fit_deformation, mls_affine

FACES = Path(__file__).resolve().parents[1] / "data" / "faces"


def _normalise(points):
    c = points.mean(0)
    s = np.sqrt(((points - c) ** 2).sum(1).mean())
    return (points - c) / s, c, s


@pytest.fixture(scope="module")
def face():
    mesh = trimesh.load(FACES / "f18.ply", process=False)
    v, _, _ = _normalise(np.asarray(mesh.vertices, dtype=float))
    return v, np.asarray(mesh.faces)


def warp3(p):
    return (
        p
        + np.c_[
            0.08 * np.sin(1.5 * p[:, 1]),
            0.06 * np.cos(1.3 * p[:, 0]),
            0.08 * np.sin(1.2 * p[:, 0] + 0.5),
        ]
    )


def warp2(p):
    return p + np.c_[0.1 * np.sin(1.2 * p[:, 1] + 0.3), 0.08 * np.cos(1.1 * p[:, 0])]


def _contour(phase, n=240):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False) + phase
    r = 1 + 0.25 * np.cos(3 * t) + 0.1 * np.sin(5 * t)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def _err(a, b):
    return float(np.linalg.norm(a - b, axis=1).mean())


def test_cpd_recovers_warp_of_2d_contour():
    raw = _contour(0.0)
    src, c, s = _normalise(raw)
    # the sample is the warped contour re-sampled half a step further along the curve
    tgt = warp2((_contour(np.pi / 240) - c) / s)
    d = fit_cpd(src, tgt)
    assert isinstance(d, Deformation) and d.method == "cpd" and d.dim == 2
    rigid = _err(src, warp2(src))
    err = _err(d(src), warp2(src))
    assert rigid > 0.08
    assert err < 0.03, (err, rigid)  # measured 0.016


def test_cpd_recovers_warp_of_3d_face_and_applies_to_any_points(face):
    v, _ = face
    rng = np.random.default_rng(1)
    tgt = warp3(v)[rng.permutation(len(v))] + rng.normal(scale=0.005, size=v.shape)
    d = fit_cpd(v, tgt, max_points=800, seed=3)
    assert d and d.converged and d.iterations >= 1
    assert d.details["n_fit_source"] == 800
    # applied to all 5355 vertices, not only the 800 fitted ones
    err = _err(d(v), warp3(v))
    assert err < 0.04, err  # measured 0.023; rigid-only error 0.088
    assert _err(v, warp3(v)) > 0.08
    # points slightly off the template are also mapped smoothly
    off = v[:50] + 0.01
    assert _err(d(off), warp3(off)) < 0.06


def test_cpd_is_deterministic_and_low_rank_matches_full_solve(face):
    v, _ = face
    src = v[::9]
    tgt = warp3(v[4::9])
    a = fit_cpd(src, tgt, seed=0, max_iter=15)
    b = fit_cpd(src, tgt, seed=0, max_iter=15)
    np.testing.assert_array_equal(a(src), b(src))
    full = fit_cpd(src, tgt, seed=0, max_iter=15, rank=None)
    assert a.details["rank"] < len(src)
    np.testing.assert_allclose(a(src), full(src), atol=1e-6)


def test_cpd_sparse_e_step_gives_the_dense_fit_and_is_used_once_the_gmm_is_narrow(
    face, monkeypatch
):
    import intrashape.deform.cpd as cpd

    v, _ = face
    rng = np.random.default_rng(2)
    tgt = warp3(v)[rng.permutation(len(v))] + rng.normal(scale=0.005, size=v.shape)
    calls = {"sparse": 0, "dense": 0}
    for name in calls:
        step = getattr(cpd, f"_{name}_e_step")

        def counted(*args, _step=step, _name=name):
            calls[_name] += 1
            return _step(*args)

        monkeypatch.setattr(cpd, f"_{name}_e_step", counted)
    fits = {}
    for fraction in (-1.0, cpd.SPARSE_FRACTION):  # never sparse; the shipped rule
        monkeypatch.setattr(cpd, "SPARSE_FRACTION", fraction)
        fits[fraction] = fit_cpd(v, tgt, max_points=1200, sigma2=0.05, seed=1)
    dense, shipped = fits[-1.0], fits[cpd.SPARSE_FRACTION]
    # the shipped fit started dense (sigma2 0.05 is wide) and went sparse as the GMM narrowed
    assert calls["dense"] > dense.iterations and calls["sparse"] >= dense.iterations // 2
    assert shipped.iterations == dense.iterations
    assert np.isclose(shipped.details["sigma2"], dense.details["sigma2"], rtol=1e-6)
    np.testing.assert_allclose(shipped(v), dense(v), atol=1e-7)


def test_cpd_outlier_weight_handles_cut_target(face):
    v, _ = face
    tgt = warp3(v)
    centre = tgt[np.argmax(tgt[:, 0])]
    keep = np.linalg.norm(tgt - centre, axis=1) > np.quantile(
        np.linalg.norm(tgt - centre, axis=1), 0.1
    )
    d = fit_cpd(v, tgt[keep], max_points=800)
    assert _err(d(v)[keep], warp3(v)[keep]) < 0.04


def test_mls_recovers_warp_from_exact_landmarks_geodesic(face):
    v, f = face
    rng = np.random.default_rng(0)
    k = rng.choice(len(v), 60, replace=False)
    d = fit_deformation("mls", v, warp3(v), source_faces=f, landmarks=(v[k], warp3(v[k])))
    assert d and d.method == "mls" and d.details["distance"] == "geodesic"
    out = d(v)
    err = np.linalg.norm(out - warp3(v), axis=1)
    assert err.mean() < 0.01, err.mean()  # measured 0.005 (warp 0.088)
    # Eq. (9) interpolates: control points map to their targets
    np.testing.assert_allclose(d(v[k]), warp3(v[k]), atol=1e-6)


def test_mls_automatic_control_points(face):
    v, f = face
    rng = np.random.default_rng(2)
    tgt = warp3(v)[rng.permutation(len(v))]
    d = fit_deformation("mls", v, tgt, source_faces=f, n_control=80, cpd_params={"max_points": 800})
    assert d.details["control_source"].shape[1] == 3
    assert _err(d(v), warp3(v)) < 0.04


def test_mls_affine_reproduces_affine_maps_2d_arclength():
    src, _, _ = _normalise(_contour(0.0))
    a = np.array([[1.1, 0.2], [-0.1, 0.9]])
    t = np.array([0.05, -0.02])
    k = np.arange(0, len(src), 12)
    d = fit_deformation(
        "mls",
        src,
        src @ a + t,
        landmarks=(src[k], src[k] @ a + t),
        distance="arclength",
        regularization=0.0,
    )
    np.testing.assert_allclose(d(src), src @ a + t, atol=1e-9)
    # the same closed form directly
    dist = np.linalg.norm(src[:, None] - src[k][None], axis=2)
    out = mls_affine(src, src[k], src[k] @ a + t, dist, regularization=0.0)
    np.testing.assert_allclose(out, src @ a + t, atol=1e-9)


def test_mls_automatic_on_2d_contour_with_arclength():
    raw = _contour(0.0)
    src, c, s = _normalise(raw)
    tgt = warp2((_contour(np.pi / 240) - c) / s)
    d = fit_deformation("mls", src, tgt, distance="arclength", n_control=40)
    assert d.details["distance"] == "arclength"
    err = _err(d(src), warp2(src))
    assert err < 0.035, err  # rigid-only error 0.088


def test_cpd_memory_guard():
    big = np.random.default_rng(0).normal(size=(4500, 2))
    with pytest.raises(ValueError, match="exceed 300 MB"):
        fit_cpd(big, big, max_points=4500)


def test_none_is_identity():
    pts = np.random.default_rng(0).normal(size=(30, 3))
    d = fit_deformation("none", pts, pts + 1.0)
    assert d and d.method == "none"
    np.testing.assert_array_equal(d(pts), pts)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"method": "tps"}, "valid: none, cpd, mls"),
        ({"source": np.zeros((5, 4))}, "dim 2 or 3"),
        ({"source": np.zeros(5)}, r"\(n_points, dim\)"),
        ({"target": np.zeros((5, 2))}, "expected 3"),
        ({"target": np.full((5, 3), np.nan)}, "NaN"),
        ({"source_faces": np.array([[0, 1, 99]])}, "out of range"),
        ({"method": "cpd", "w": 1.0}, "0 <= w < 1"),
        ({"method": "cpd", "beta": -1.0}, "beta must be a positive"),
        ({"method": "mls", "distance": "geodesic"}, "needs source_faces"),
        ({"method": "mls", "landmarks": (np.zeros((5, 3)), np.zeros((4, 3)))}, "differ in shape"),
        ({"method": "none", "beta": 1.0}, "takes no parameters"),
        ({"method": "cpd", "subsample": "grid"}, "'fps' or 'random'"),
        ({"method": "cpd", "sigma2": -1.0}, "sigma2 must be a positive"),
        ({"method": "mls", "init": "magic"}, "'cpd' or 'nearest'"),
        ({"method": "mls", "n_control": 2}, "n_control must be >= 4"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    rng = np.random.default_rng(0)
    args = {
        "method": "none",
        "source": rng.normal(size=(20, 3)),
        "target": rng.normal(size=(20, 3)),
    }
    args.update(kwargs)
    method = args.pop("method")
    with pytest.raises(ValueError, match=match):
        fit_deformation(method, args.pop("source"), args.pop("target"), **args)


def test_call_validates_points():
    d = fit_deformation("none", np.zeros((4, 2)), np.ones((4, 2)))
    with pytest.raises(ValueError, match="expected 2"):
        d(np.zeros((3, 3)))
    assert d(np.zeros((0, 2))).shape == (0, 2)


def test_a_new_model_plugs_in_through_the_registry():
    from intrashape.deform import DeformationModel, register, registered
    from intrashape.deform.base import _REGISTRY

    class Shift(DeformationModel):
        name = "shift-test"
        dims = (2,)
        dim_message = "shift-test is 2D only"

        def fit(self, source, target, *, source_faces=None, landmarks=None, seed=0):
            delta = target.mean(axis=0) - source.mean(axis=0)
            return Deformation("shift-test", True, 0, "mean shift", 2, lambda x: x + delta)

    register(Shift)
    try:
        assert registered()[:4] == ("none", "cpd", "mls", "contour")
        assert "shift-test" in registered()
        src = np.random.default_rng(0).normal(size=(10, 2))
        d = fit_deformation("shift-test", src, src + 3.0)
        np.testing.assert_allclose(d(src), src + 3.0)
        with pytest.raises(ValueError, match="2D only"):
            fit_deformation("shift-test", np.zeros((4, 3)), np.ones((4, 3)))
        with pytest.raises(ValueError, match="does not use landmarks"):
            fit_deformation("shift-test", src, src, landmarks=(src[:3], src[:3]))
        with pytest.raises(ValueError, match="already registered"):
            register(Shift)
    finally:
        del _REGISTRY["shift-test"]
