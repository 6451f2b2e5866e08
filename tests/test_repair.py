"""Known-answer tests of the per-region repair (intrashape.repair) on a seeded synthetic group."""

import numpy as np
import scipy.sparse as sp

from intrashape.geometry.meshes import neighbour_graph
from intrashape.repair import repair_samples, template_distances


def bumpy_group(rng, n=12, side=20):
    """n height fields on a side x side grid: a shared bump whose height and position vary,
    plus each sample's own gentle wave (an individual shape no group model holds)."""
    u, v = np.meshgrid(np.linspace(-1, 1, side), np.linspace(-1, 1, side))
    grid = np.column_stack([u.ravel(), v.ravel()])
    shapes = []
    for _ in range(n):
        h, cx = rng.uniform(0.3, 0.6), rng.uniform(-0.1, 0.1)
        z = h * np.exp(-((grid[:, 0] - cx) ** 2 + grid[:, 1] ** 2) / 0.3)
        z += 0.03 * np.sin(2.0 * grid[:, 0] + rng.uniform(0, 6)) * np.cos(1.5 * grid[:, 1])
        shapes.append(np.column_stack([grid, z]))
    return grid, np.stack(shapes)


def mean_of_trusted(P, trusted):
    """The simplest group model: the mean over the samples trusted at each point."""
    w = trusted[..., None].astype(float)
    mean = (P * w).sum(axis=0) / np.maximum(w.sum(axis=0), 1)
    return np.broadcast_to(mean, P.shape).copy()


def with_sample0_cut(truth, gap):
    """Measured points with sample 0's ``gap`` missing: (P, observed, template of the rest)."""
    P = truth.copy()
    observed = np.ones(truth.shape[:2], bool)
    observed[0, gap] = False
    P[0, gap] = 0.0
    return P, observed, truth[1:].mean(axis=0)


def repair_options(grid, truth):
    """The keyword arguments of repair_samples for a bumpy group (8-neighbour grid graph)."""
    return dict(
        graph=neighbour_graph(grid, k=8),
        distances=template_distances(truth.mean(axis=0), ordered=False, radius=0.5),
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )


def test_missing_and_corrupt_regions_are_repaired_and_a_mild_difference_kept(rng):
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    centre = np.linalg.norm(grid - [0.0, 0.0], axis=1) < 0.35  # the bump's top
    side = np.linalg.norm(grid - [0.6, 0.6], axis=1) < 0.25
    observed[0, centre] = False  # sample 0: the top of its bump is missing
    P[0, centre] = 0.0  # the substituted values must not matter
    P[1, side, 2] += 0.8  # sample 1: a gross corruption on the flat part
    confidence[1, side] = 1.0
    P[2, side, 2] += 0.002  # sample 2: flagged, but within what the group predicts
    confidence[2, side] = 1.0
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0, 1, 2, 3],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )
    # the missing top comes back close to the truth, much closer than the zeros it held
    err0 = np.linalg.norm(out[0].points[centre] - truth[0, centre], axis=1).mean()
    assert err0 < 0.05, err0
    assert all(out[0].method[centre] > 0) and out[0].regions[0].missing
    assert out[0].predicted_error > 0
    # the gross corruption is replaced, the measured rest untouched
    err1 = np.linalg.norm(out[1].points[side] - truth[1, side], axis=1).mean()
    assert err1 < 0.05, err1
    assert np.array_equal(out[1].points[~side], P[1, ~side])
    # a flagged difference below twice the validated error of the fills is kept as measured
    assert [r.fill for r in out[2].regions] == ["kept"]
    assert np.array_equal(out[2].points, P[2])
    # an intact sample has no region and is returned as measured
    assert out[3].regions == [] and np.array_equal(out[3].points, P[3])
    # seeded: the same call gives the same numbers
    again = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )
    assert np.array_equal(again[0].points, out[0].points)


def test_a_group_fill_validated_worse_than_max_error_is_not_used(rng):
    """A missing bump top: a group fill validated (on held-out copies of the region) farther
    from the truth than ``max_error`` is a guess of that size, whatever it beat, so the part
    is filled smoothly from its rim instead and the sample is flagged."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    centre = np.linalg.norm(grid, axis=1) < 0.35
    observed[0, centre] = False
    P[0, centre] = 0.0
    options = repair_options(grid, truth)
    A = mean_of_trusted(P, observed)
    confidence = np.zeros(P.shape[:2])
    loose = repair_samples(P, A, observed, confidence, [0], max_error=np.inf, **options)[0]
    assert loose.reliable and loose.predicted_error > 0.005  # the bumps' heights vary
    strict = repair_samples(
        P, A, observed, confidence, [0], max_error=loose.predicted_error / 2, **options
    )[0]
    assert not strict.reliable and strict.reasons == ("max_error",)
    assert loose.method[centre].max() in (1, 2)  # a group-based fill where it is trusted
    assert np.all(strict.method[centre] == 3)  # smooth where it is not
    assert np.array_equal(strict.points[~centre], loose.points[~centre])  # measured, kept
    smooth = next(r for r in strict.regions if r.missing)
    assert smooth.fill == "smooth" and strict.predicted_error == smooth.errors["smooth"]
    # the default (0.1 of the RMS radius) is well above this fill's error
    default = repair_samples(P, A, observed, confidence, [0], **options)[0]
    assert default.reliable


def test_an_unreliable_sample_keeps_its_measurements_and_still_fills_what_is_missing(rng):
    """A sample with a missing bump top (whose fills validate worse than ``max_error``: it is
    flagged) and a gross corruption elsewhere. Reliable, the corruption is replaced; flagged,
    the evidence against a measurement is not trusted: it is kept exactly as measured, and
    the missing top is still filled (smoothly, as for any guess)."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    centre = np.linalg.norm(grid, axis=1) < 0.35
    side = np.linalg.norm(grid - [0.6, 0.6], axis=1) < 0.25
    observed[0, centre] = False
    P[0, centre] = 0.0
    P[0, side, 2] += 0.8
    confidence[0, side] = 1.0
    options = repair_options(grid, truth)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    loose = repair_samples(P, A, observed, confidence, [0], max_error=np.inf, **options)[0]
    assert loose.reliable
    assert np.all(loose.method[side] > 0)  # the corruption replaced ...
    assert np.linalg.norm(loose.points[side] - truth[0, side], axis=1).mean() < 0.05
    strict = repair_samples(
        P, A, observed, confidence, [0], max_error=loose.predicted_error / 2, **options
    )[0]
    assert strict.reasons == ("max_error",)
    assert np.array_equal(strict.points[observed[0]], P[0, observed[0]])  # ... now kept
    assert np.all(strict.method[observed[0]] == 0) and np.all(strict.method[centre] == 3)
    assert np.all(strict.confidence[side] == 0)
    kept = [r for r in strict.regions if not r.missing]
    assert any(np.array_equal(np.sort(r.points), np.flatnonzero(side)) for r in kept)
    # the missing top is filled from its rim, not left at the substituted zeros
    err = np.linalg.norm(strict.points[centre] - truth[0, centre], axis=1).mean()
    assert err < 0.5 * np.linalg.norm(P[0, centre] - truth[0, centre], axis=1).mean(), err


def test_a_corruption_over_a_third_of_the_shape_is_no_local_damage_and_is_kept(rng):
    """Eq. 15's E is sparse: a sample that departs from the group over a third of its points
    (a failed match or another shape) keeps its measurement by default (``largest`` = a
    quarter); the same region is replaced when a larger share is allowed."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    big = np.linalg.norm(grid - [0.5, 0.5], axis=1) < 0.75
    assert 0.3 < big.mean() < 0.4
    P[0, big, 2] += 0.8
    confidence[0, big] = 1.0
    options = repair_options(grid, truth)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    default = repair_samples(P, A, observed, confidence, [0], **options)[0]
    assert [r.fill for r in default.regions] == ["kept"] and default.reliable
    assert np.array_equal(default.points, P[0]) and np.all(default.method == 0)
    allowed = repair_samples(P, A, observed, confidence, [0], largest=0.5, **options)[0]
    assert [r.fill for r in allowed.regions] == ["group"]
    assert np.linalg.norm(allowed.points[big] - truth[0, big], axis=1).mean() < 0.05


def test_a_doubtful_rim_keeps_the_measurement_and_says_so(rng):
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    r = np.linalg.norm(grid, axis=1)
    hole = r < 0.25
    rim = (r >= 0.25) & (r < 0.6)
    observed[0, hole] = False
    P[0, hole] = 0.0
    # sample 0's rim around the hole is far from what the group puts there (a bad
    # correspondence), yet not flagged: fills aligned on it cannot be trusted
    P[0, rim, 2] += 0.3 * np.sin(9 * grid[rim, 0])
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )[0]
    assert not out.reliable and out.reasons == ("doubtful_rim",)
    assert np.array_equal(out.points[~hole], P[0, ~hole])  # every measured point kept
    assert np.all(out.method[hole] == 3) and np.all(out.method[~hole] == 0)  # smooth fill


def test_a_region_no_other_sample_holds_is_filled_smoothly_and_flagged(rng):
    """Where every other sample distrusts the region, no fill can be validated: the group's
    estimate there is a guess, so the missing points are interpolated from the rim (the smooth
    fill), not invented, and the sample is not reliably restored."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    centre = np.linalg.norm(grid - [0.0, 0.0], axis=1) < 0.35
    observed[0, centre] = False
    P[0, centre] = 0.0
    confidence[1:, centre] = 1.0  # the rest of the group does not trust it either
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    A = np.zeros_like(P)  # a group estimate far from anything (it would be a guess there)
    out = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )[0]
    missing = [r for r in out.regions if r.missing]
    assert [r.fill for r in missing] == ["smooth"] and not out.reliable
    assert out.reasons == ("no_better_than_smooth",)
    assert np.all(out.method[centre] == 3)
    # the smooth fill stays within the rim's heights (a harmonic interpolation)
    rim = P[0, ~centre, 2]
    assert np.all(out.points[centre, 2] >= rim.min() - 1e-9)


def test_a_doubtful_rim_around_a_kept_region_does_not_flag_the_sample(rng):
    """An intact sample whose flagged region sits in a rim the group does not fit is returned
    as measured; nothing was restored, so nothing is reported as unreliably restored."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    r = np.linalg.norm(grid, axis=1)
    spot = r < 0.25
    rim = (r >= 0.25) & (r < 0.6)
    confidence[0, spot] = 1.0  # screened as doubtful, but measured
    P[0, rim, 2] += 0.3 * np.sin(9 * grid[rim, 0])  # a rim the aligned group does not fit
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )[0]
    assert [r.fill for r in out.regions] == ["kept"]
    assert np.array_equal(out.points, P[0]) and np.all(out.method == 0)
    assert out.reliable


def test_the_checks_of_many_regions_share_few_group_restorations(rng):
    # 40 samples, 10 of them missing a disc each at its own place: 10 regions x 5 held-out
    # copies. Validating region by region costs 10 restorations of the group; packed, a
    # restoration holds a copy for each sample (one region each), so a few do (4: first fit),
    # one more holds the 10 own checks (each sample's rim hidden around its own disc), and
    # where a group-based fill predicts a sample's own rim worse than the smooth fill, one
    # more holds the same rim's check on that region's 5 validation samples.
    grid, truth = bumpy_group(rng, n=40)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    angles = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    discs = [np.linalg.norm(grid - 0.55 * np.array([np.cos(a), np.sin(a)]), axis=1) < 0.2
             for a in angles]  # fmt: skip
    for j, disc in enumerate(discs):
        observed[j, disc] = False
        P[j, disc] = 0.0
    calls = []

    def counting(points, trusted):
        calls.append(observed & ~trusted)  # what the call hides beyond the samples' losses
        return mean_of_trusted(points, trusted)

    out = repair_samples(
        P,
        mean_of_trusted(P, observed),
        observed,
        np.zeros(P.shape[:2]),
        range(40),
        graph=neighbour_graph(grid, k=8),
        distances=template_distances(truth.mean(axis=0), ordered=False, radius=0.5),
        restore=counting,
        ring_width=0.3,
        seed=0,
    )
    assert 3 <= len(calls) <= 6, len(calls)
    for hidden in calls:
        # no point hidden in more than a quarter of the group
        assert hidden.sum(axis=0).max() <= (40 - 1) // 4
    # every check was made: 5 held-out copies of each region, each region's own check, and
    # 5 validation rims of each region whose own check needed them, which not every one did
    made = sum(h.any(axis=1).sum() for h in calls)
    assert 10 * 5 + 10 <= made < 10 * 5 + 10 + 10 * 5 and (made - 60) % 5 == 0, made
    for j, disc in enumerate(discs):
        assert [r.fill for r in out[j].regions] != ["kept"]
        err = np.linalg.norm(out[j].points[disc] - truth[j, disc], axis=1).mean()
        assert err < 0.05, (j, err)


def test_the_measured_flanks_of_a_missing_region_are_kept(rng):
    """Screening often doubts the measured points beside a gap (the group fits them worse
    because of the gap next to them). They are measurements: only the missing points are
    filled, meeting them, even where the group's estimate disagrees with the flanks."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    r = np.linalg.norm(grid, axis=1)
    hole, flank = r < 0.25, (r >= 0.25) & (r < 0.45)
    observed[0, hole] = False
    P[0, hole] = 0.0
    confidence[0, flank] = 1.0  # screened as corrupt, yet measured right
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    A[0, :, 2] += 0.3  # the group's estimate of sample 0 is far off everywhere
    out = repair_samples(
        P,
        A,
        observed,
        confidence,
        [0],
        graph=graph,
        distances=distances,
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )[0]
    assert np.array_equal(out.points[~hole], P[0, ~hole])  # every measured point kept
    assert np.all(out.method[flank] == 0) and np.all(out.method[hole] > 0)
    assert np.all(out.confidence[flank] == 0.0) and np.all(out.confidence[hole] == 1.0)
    kinds = sorted((r.missing, r.fill) for r in out.regions)
    assert kinds[0] == (False, "kept") and kinds[1][0] and kinds[1][1] != "kept"
    # the fill meets the kept flanks: the hole comes back close to the truth
    err = np.linalg.norm(out.points[hole] - truth[0, hole], axis=1).mean()
    assert err < 0.05, err


def test_a_corruption_with_a_few_holes_is_judged_as_a_corruption_not_as_a_gap(rng):
    """A corrupted region that also holds a few missing points (a refilled patch of a scan
    with holes in it) is no gap with flanks: where it is far from the group it is replaced
    as a whole; where it is within what the group predicts it is kept as measured and only
    its holes are filled, meeting it."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    side = np.linalg.norm(grid - [0.6, 0.6], axis=1) < 0.25
    hole = np.flatnonzero(side)[[len(np.flatnonzero(side)) // 2]]  # one point of 17
    P[0, side, 2] += 0.8  # sample 0: a gross corruption...
    P[1, side, 2] += 0.002  # sample 1: a difference within what the group predicts...
    for j in (0, 1):
        confidence[j, side] = 1.0
        observed[j, hole] = False  # ...each with a point missing inside it
        P[j, hole] = 0.0
    options = repair_options(grid, truth)
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(P, A, observed, confidence, [0, 1], **options)
    # the gross corruption is replaced whole, its missing point too; the rest untouched
    err0 = np.linalg.norm(out[0].points[side] - truth[0, side], axis=1).mean()
    assert err0 < 0.05, err0
    assert np.all(out[0].method[side] > 0) and np.all(out[0].confidence[side] == 1.0)
    assert np.array_equal(out[0].points[~side], P[0, ~side])
    assert [(r.missing, r.fill != "kept") for r in out[0].regions] == [(True, True)]
    assert out[0].reliable
    # the mild one is kept as measured, and only its hole is filled, close to the truth
    kept = side.copy()
    kept[hole] = False
    assert np.array_equal(out[1].points[kept], P[1, kept])
    assert np.all(out[1].method[kept] == 0) and np.all(out[1].method[hole] > 0)
    assert np.linalg.norm(out[1].points[hole] - truth[1, hole], axis=1).max() < 0.05
    assert sorted((r.missing, r.fill) for r in out[1].regions)[0] == (False, "kept")
    assert out[1].reliable


def test_a_doubtful_rim_around_a_tiny_spot_does_not_flag_the_sample(rng):
    """A smooth fill of a missing spot narrower than half the rim width is as good as any:
    a sample with one or two missing points in a rim the group does not fit is still
    reliably restored (at scale, every damaged scan had such spots and was flagged)."""
    grid, truth = bumpy_group(rng)
    r = np.linalg.norm(grid, axis=1)
    rim = (r >= 0.1) & (r < 0.6)
    graph = neighbour_graph(grid, k=8)
    distances = template_distances(truth.mean(axis=0), ordered=False, radius=0.5)
    for spot, reliable in ((np.argsort(r)[:2], True), (np.flatnonzero(r < 0.25), False)):
        P = truth.copy()
        observed = np.ones(P.shape[:2], bool)
        observed[0, spot] = False
        P[0, spot] = 0.0
        P[0, rim, 2] += 0.3 * np.sin(9 * grid[rim, 0])  # a rim the aligned group does not fit
        P[0, spot, 2] = 0.0
        out = repair_samples(
            P,
            mean_of_trusted(P, observed),
            observed,
            np.zeros(P.shape[:2]),
            [0],
            graph=graph,
            distances=distances,
            restore=mean_of_trusted,
            ring_width=0.3,
            seed=0,
        )[0]
        assert np.all(out.method[spot] == 3)  # filled smoothly from the doubtful rim
        assert out.reliable is reliable, (len(spot), out.reliable)
        assert out.reasons == (() if reliable else ("doubtful_rim",))


def test_a_gap_fill_that_would_cross_the_outline_is_refused(rng):
    """A 2D gap sample's outline with its substituted points is no polygon, yet its repair
    must still keep the outline simple: a group estimate that runs backwards through the gap
    (a figure eight) is refused for the next best fill."""
    from intrashape.geometry.polygons import is_simple_polygon

    n, m = 10, 200
    t = np.linspace(0, 2 * np.pi, m, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    truth = np.stack([rng.uniform(0.9, 1.1) * circle + rng.normal(0, 0.05, 2) for _ in range(n)])
    gap = np.arange(20, 50)
    P = truth.copy()
    observed = np.ones((n, m), bool)
    observed[0, gap] = False
    P[0, gap] = rng.normal(0, 0.5, (len(gap), 2))  # substituted: no polygon with them
    A = truth.copy()
    A[0, gap] = truth[0, gap[::-1]]  # the group estimate runs backwards: a figure eight

    def perfect(points, trusted):  # the held-out copies restore exactly: "group" ranks first
        return truth.copy()

    out = repair_samples(
        P,
        A,
        observed,
        np.zeros((n, m)),
        [0],
        graph=neighbour_graph(truth.mean(axis=0), ordered=True),
        distances=template_distances(truth.mean(axis=0), ordered=True, radius=0.5),
        restore=perfect,
        ring_width=0.25,
        seed=0,
    )[0]
    fills = [r.fill for r in out.regions if r.missing]
    assert fills and fills[0] != "group", fills
    assert is_simple_polygon(out.points)
    assert np.linalg.norm(out.points[gap] - truth[0, gap], axis=1).mean() < 0.05


def test_a_bite_with_slid_partners_around_it_is_grown_to_a_rim_that_fits(rng):
    """A bite taken out of an outline (its core screened corrupt) whose partners slid along
    the outline beside it: the rim next to the core does not fit the group, so the old rule
    kept the bite as measured. Grown over the slid partners, the region's rim fits and the
    bite is replaced; the slid points are on the true outline and stay close to it."""
    n, m = 12, 200
    t = np.linspace(0, 2 * np.pi, m, endpoint=False)
    truth = []
    for _ in range(n):
        wobble = 0.02 * np.sin(3 * t + rng.uniform(0, 6))
        r = rng.uniform(0.9, 1.1) * (1 + wobble)
        truth.append(np.column_stack([r * np.cos(t), r * np.sin(t)]) + rng.normal(0, 0.05, 2))
    truth = np.stack(truth)
    P = truth.copy()
    centre, core = 100, np.arange(92, 109)
    # the bite: a notch 0.3 deep at its centre
    depth = 0.3 * np.cos((core - centre) / 9 * np.pi / 2)
    c0 = truth[0].mean(axis=0)
    P[0, core] = c0 + (truth[0, core] - c0) * (1 - depth)[:, None]
    # its partners slid towards the bite along the true outline, 12 points on either side
    for band, sign in ((np.arange(80, 92), 1), (np.arange(109, 121), -1)):
        slide = sign * (6 - np.abs(band - band.mean()) / 2).clip(1)
        P[0, band] = truth[0, np.round(band + slide).astype(int)]
    confidence = np.zeros((n, m))
    confidence[0, core] = 1.0
    observed = np.ones((n, m), bool)
    mean_shape = truth.mean(axis=0)

    def repair(**options):
        return repair_samples(
            P,
            mean_of_trusted(P, observed & (confidence < 0.5)),
            observed,
            confidence,
            [0, 1],
            graph=neighbour_graph(mean_shape, ordered=True),
            distances=template_distances(mean_shape, ordered=True, radius=0.25),
            restore=mean_of_trusted,
            ring_width=0.25,
            seed=0,
            **options,
        )

    out = repair()
    before = np.linalg.norm(P[0, core] - truth[0, core], axis=1).mean()
    after = np.linalg.norm(out[0].points[core] - truth[0, core], axis=1).mean()
    assert after < 0.3 * before, (after, before)
    replaced = np.flatnonzero(out[0].method > 0)
    assert set(core) <= set(replaced) and len(replaced) < 80  # grown, but only locally
    far = np.setdiff1d(np.arange(m), np.arange(70, 131))
    assert np.array_equal(out[0].points[far], P[0, far])
    assert out[1].regions == [] and np.array_equal(out[1].points, P[1])
    # the same bite with a partner lost in its core is a corruption with a hole, not a gap
    # (whose measured flanks would be kept): grown and replaced the same way
    notch = P[0, centre].copy()
    observed[0, centre], P[0, centre] = False, 0.0
    holed = repair()[0]
    observed[0, centre], P[0, centre] = True, notch
    after = np.linalg.norm(holed.points[core] - truth[0, core], axis=1).mean()
    assert after < 0.3 * before, (after, before)
    assert set(np.flatnonzero(holed.method > 0)) == set(replaced)
    assert holed.reliable
    # a grown region needs grown_factor times the evidence: asked for far more, it is kept
    strict = repair(grown_factor=100.0)[0]
    assert np.array_equal(strict.points, P[0]) and not strict.method.any()
    assert out[0].reliable and strict.reliable  # kept for want of evidence: nothing to doubt
    # a fill validated farther from the truth than max_error is a guess: the bite is kept
    # as measured and the sample flagged for it
    errors = [r.errors[r.fill] for r in out[0].regions if r.fill in ("group", "local")]
    guessed = repair(max_error=0.5 * min(errors))[0]
    assert np.array_equal(guessed.points, P[0]) and not guessed.method.any()
    assert guessed.reasons == ("max_error",)


def test_a_gap_no_fill_can_repair_simply_is_bridged_from_its_kept_flanks(rng):
    """A gap whose doubted flanks dip into a bay that a finger of the sample's own outline
    overhangs: every fill over the region (the group's arc, the locally aligned copy, the
    smooth chord from the region's rim) would cross the finger. The flanks are kept, the gap
    bridged from them, the outline stays simple and the sample says why it is unreliable."""
    from intrashape.geometry.polygons import is_simple_polygon

    n, m = 10, 200
    t = np.linspace(0, 2 * np.pi, m, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    truth = np.stack([rng.uniform(0.95, 1.05) * circle for _ in range(n)])
    radius = np.linalg.norm(truth[0, 0])

    def polar(angles, radii, k):  # k points along a polyline in (degrees, radius)
        u, s = np.linspace(0, 1, k), np.linspace(0, 1, len(angles))
        a, r = np.radians(np.interp(u, s, angles)), radius * np.interp(u, s, radii)
        return np.column_stack([r * np.cos(a), r * np.sin(a)])

    P = truth.copy()
    flanks, gap = np.r_[20:30, 51:61], np.arange(30, 51)
    P[0, 20:30] = np.linspace(truth[0, 19], polar([70], [0.3], 1)[0], 11)[1:]
    P[0, 51:61] = np.linspace(polar([76], [0.3], 1)[0], truth[0, 61], 11)[:-1]
    P[0, 71:80] = polar([126.0, 115, 52], [1.0, 1.06, 0.76], 10)[1:]  # the finger, out
    P[0, 80:88] = polar([52.0, 140], [0.86, 1.2], 8)  # and back above the arc
    observed = np.ones((n, m), bool)
    observed[0, gap] = False
    P[0, gap] = rng.normal(0, 0.5, (len(gap), 2))  # substituted values say nothing
    confidence = np.zeros((n, m))
    confidence[0, flanks] = 1.0
    assert not is_simple_polygon(
        np.where(np.isin(np.arange(m), np.r_[flanks, gap])[:, None], truth[0], P[0])
    )  # the group's arc crosses

    out = repair_samples(
        P,
        truth.copy(),
        observed,
        confidence,
        [0],
        graph=neighbour_graph(truth.mean(axis=0), ordered=True),
        distances=template_distances(truth.mean(axis=0), ordered=True, radius=0.5),
        restore=lambda points, trusted: truth.copy(),
        ring_width=0.25,
        seed=0,
    )[0]
    assert "bridged" in out.reasons and not out.reliable
    assert is_simple_polygon(out.points)
    assert np.array_equal(out.points[flanks], P[0, flanks])  # measured, kept
    assert np.all(out.method[flanks] == 0) and np.all(out.method[gap] == 3)
    # the gap is the straight bridge between the flanks' ends
    a, b = P[0, 29], P[0, 51]
    along = (out.points[gap] - a) @ (b - a) / np.sum((b - a) ** 2)
    assert np.all((along > 0) & (along < 1)) and np.all(np.diff(along) > 0)
    assert np.allclose(out.points[gap], a + along[:, None] * (b - a), atol=1e-9)
    assert [(r.fill, r.missing) for r in out.regions] == [("kept", False), ("smooth", True)]


def test_a_floating_piece_of_the_template_takes_the_group_estimate_not_zero(rng):
    """A remeshed scan's template can hold floating triangles: pieces of the graph with no
    rim. Missing beside a rim that fits badly, such a piece gets the smooth fill, which does
    not exist there (the harmonic extension gives 0): the repair must not put it at the
    origin, nor flag the sample for that non-fill's held-out error (about one radius)."""
    grid, truth = bumpy_group(rng)
    tri = np.array([[0.5, 0.5, 0.15], [0.55, 0.5, 0.15], [0.5, 0.55, 0.15]])  # hovering
    truth = np.concatenate([truth, np.broadcast_to(tri, (len(truth), 3, 3))], axis=1)
    truth[:, -3:, 2] += rng.normal(0, 0.002, (len(truth), 3))
    m = truth.shape[1]
    base = neighbour_graph(grid, k=8).tocoo()
    rows = np.r_[base.row, [m - 3, m - 2, m - 1, m - 2, m - 1, m - 3]]
    cols = np.r_[base.col, [m - 2, m - 1, m - 3, m - 3, m - 2, m - 1]]
    graph = sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(m, m))
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    observed[0, -3:] = False
    P[0, -3:] = 0.0
    near = np.r_[np.linalg.norm(grid - [0.5, 0.5], axis=1) < 0.45, np.zeros(3, bool)]
    P[0, near, 2] += 0.3 * np.sin(9 * truth[0, near, 0])  # a rim that fits badly
    A = mean_of_trusted(P, observed)
    out = repair_samples(
        P,
        A,
        observed,
        np.zeros(P.shape[:2]),
        [0],
        graph=graph,
        distances=template_distances(truth.mean(axis=0), ordered=False, radius=0.3),
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )[0]
    assert np.all(out.method[-3:] == 3)  # the doubtful rim's smooth fill...
    assert np.abs(out.points[-3:] - truth[0, -3:]).max() < 0.02  # ...is the group's here
    assert out.predicted_error < 0.05 and out.reliable, (out.predicted_error, out.reasons)


def test_a_shape_that_several_samples_share_is_kept_and_a_unique_corruption_replaced(rng):
    """Three of twelve samples share a raised patch (a variant of the class, screened as
    corrupt in each, since the group model follows the other nine); one more sample has a
    raised patch of its own elsewhere. The shared shape is a sample's measurement that
    another sample of the group holds: kept in all three. The unique one is replaced."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    shared = np.linalg.norm(grid - [0.6, 0.6], axis=1) < 0.25
    unique = np.linalg.norm(grid - [-0.6, -0.6], axis=1) < 0.25
    for j in (1, 2, 3):
        P[j, shared, 2] += 0.8
        confidence[j, shared] = 1.0
    P[4, unique, 2] += 0.8
    confidence[4, unique] = 1.0
    out = repair_samples(
        P,
        mean_of_trusted(P, observed & (confidence < 0.5)),
        observed,
        confidence,
        [1, 2, 3, 4],
        graph=neighbour_graph(grid, k=8),
        distances=template_distances(truth.mean(axis=0), ordered=False, radius=0.5),
        restore=mean_of_trusted,
        ring_width=0.3,
        seed=0,
    )
    for j in (1, 2, 3):
        assert [r.fill for r in out[j].regions] == ["kept"], j
        assert np.array_equal(out[j].points, P[j])
    err4 = np.linalg.norm(out[4].points[unique] - truth[4, unique], axis=1).mean()
    assert err4 < 0.05, err4
    assert out[4].regions[0].fill != "kept"


def test_a_gap_whose_own_rim_departs_from_the_group_is_filled_smoothly_and_flagged(rng):
    """Round outlines; sample 0's is cut flat on one side (x = 0.85, 32 degrees either way)
    and has a gap of 20 degrees either way in the middle of the flat. On the other samples'
    copies a group-based fill restores the round arc better than a chord, yet grafted onto
    sample 0 it bulges out of its flat side. The sample's own rim beside the gap, hidden with
    it, shows that the chord fits this sample better: the gap is filled smoothly (flat, as the
    truth) and the sample is said not reliably restored."""
    from intrashape.geometry.meshes import neighbour_graph

    n, m = 10, 240
    t = np.linspace(-np.pi, np.pi, m, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    truth = np.stack([rng.uniform(0.95, 1.05) * circle + rng.normal(0, 0.02, 2) for _ in range(n)])
    truth[0] = circle
    truth[0, :, 0] = np.minimum(truth[0, :, 0], 0.85)
    truth += rng.normal(0, 0.01, truth.shape)  # measurement noise
    gap = np.abs(t) < np.radians(20)
    P, observed, template = with_sample0_cut(truth, gap)
    out = repair_samples(
        P,
        mean_of_trusted(P, observed),
        observed,
        np.zeros((n, m)),
        [0],
        graph=neighbour_graph(template, ordered=True),
        distances=template_distances(template, ordered=True, radius=0.5),
        restore=mean_of_trusted,
        ring_width=0.25,
        seed=0,
    )[0]
    (region,) = [r for r in out.regions if r.missing]
    # validated on the other samples alone, a group-based fill beats the chord ...
    assert min(region.errors["group"], region.errors["local"]) < region.errors["smooth"]
    # ... but the chord is what fits this sample: the gap comes back flat (a bulging arc
    # would be 0.07 from the truth on average)
    assert region.fill == "smooth"
    assert np.linalg.norm(out.points[gap] - truth[0, gap], axis=1).mean() < 0.03
    assert out.reasons == ("unlike_group",)
    assert np.array_equal(out.points[~gap], P[0, ~gap])


def test_a_gap_whose_own_rim_the_group_predicts_as_badly_as_the_others_is_filled_by_it(rng):
    """Squares with a bump of their own height in the middle of one side; sample 0 has lost
    the bump. The group model knows every sample's bump but is off on the straight stretch
    beside it, in every sample alike. Hidden with the gap, that stretch is predicted better
    by a chord than by the group's fill, on sample 0 and on every sample that validates the
    gap: the own check says nothing about sample 0, and the group's fill (the best validated)
    restores the bump. Judged by sample 0's own rim alone, the group's fill would be refused
    and the local fill (the others' bumps, of other heights) used, 3 times farther off."""
    n, m = 10, 400
    t = np.linspace(-np.pi, np.pi, m, endpoint=False)
    unit = np.column_stack([np.cos(t), np.sin(t)])
    square = unit / np.abs(unit).max(axis=1)[:, None]
    side, y = square[:, 0] > 0.999, square[:, 1]
    truth = np.stack([square + rng.normal(0, 0.01, 2) for _ in range(n)])
    for j in range(n):
        truth[j, side, 0] += rng.uniform(0.1, 0.3) * np.exp(-0.5 * (y[side] / 0.04) ** 2)
    truth += rng.normal(0, 0.002, truth.shape)  # measurement noise
    gap = side & (np.abs(y) < 0.1)
    beside = side & (np.abs(y) >= 0.1) & (np.abs(y) < 0.35)  # the rim hidden with the gap
    model = truth.copy()
    model[:, beside, 0] += 0.05 * np.sin(np.pi * (np.abs(y[beside]) - 0.1) / 0.25)
    P, observed, template = with_sample0_cut(truth, gap)
    out = repair_samples(
        P,
        model,
        observed,
        np.zeros((n, m)),
        [0],
        graph=neighbour_graph(template, ordered=True),
        distances=template_distances(template, ordered=True, radius=0.5),
        restore=lambda points, trusted: model,
        ring_width=0.25,
        seed=0,
    )[0]
    (region,) = [r for r in out.regions if r.missing]
    assert region.errors["group"] < region.errors["local"] < region.errors["smooth"]
    assert region.fill == "group"
    assert np.linalg.norm(out.points[gap] - truth[0, gap], axis=1).mean() < 0.01
    assert out.reasons == ()
    assert np.array_equal(out.points[~gap], P[0, ~gap])


def test_a_corruption_whose_own_rim_the_fill_does_not_predict_is_kept(rng):
    """Sample 1 swells over a wide area of its own (a bend no other sample has); screening
    doubts only the swell's top. Replacing the top by the group's fill would cut the swell
    (the fill's deviation from it is far beyond the validated error), but the fill does not
    predict the sample's own rim around the top either, so the measurement is kept. Sample 2's
    confined bump in the same place, whose rim the fill predicts, is still replaced."""
    grid, truth = bumpy_group(rng)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    d2 = np.sum((grid - [0.55, 0.55]) ** 2, axis=1)
    top = np.sqrt(d2) < 0.25
    P[1, :, 2] += 0.4 * np.exp(-d2 / 0.3)
    confidence[1, top] = 1.0
    P[2, top, 2] += 0.4 * np.exp(-d2[top] / 0.02)
    confidence[2, top] = 1.0
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(P, A, observed, confidence, [1, 2], **repair_options(grid, truth))
    assert [r.fill for r in out[1].regions] == ["kept"]
    assert np.array_equal(out[1].points, P[1])
    assert out[2].regions[0].fill != "kept"
    assert np.abs(out[2].points[top] - truth[2, top]).max() < 0.02


def test_a_corruption_the_group_fills_no_better_than_a_bridge_is_kept(rng):
    """Every sample has a bump of its own height at one corner (a shape the group does not
    share): there the group's fills restore the others' held-out copies no better than a
    smooth bridge of the rim does. Sample 1's bump, five times the others' spread, is far
    from every fill, but the group knows nothing better than a bridge there, so it is kept
    as measured. A bump on sample 2's flat side, where every sample is flat and the group
    predicts it, is replaced."""
    grid, truth = bumpy_group(rng)
    d2 = np.sum((grid - [-0.6, 0.6]) ** 2, axis=1)
    corner = np.sqrt(d2) < 0.25
    heights = rng.normal(0.0, 0.2, len(truth))
    truth[:, :, 2] += heights[:, None] * np.exp(-d2 / 0.02)
    P = truth.copy()
    observed = np.ones(P.shape[:2], bool)
    confidence = np.zeros(P.shape[:2])
    P[1, :, 2] += (1.0 - heights[1]) * np.exp(-d2 / 0.02)
    confidence[1, corner] = 1.0
    e2 = np.sum((grid - [0.6, -0.6]) ** 2, axis=1)
    side = np.sqrt(e2) < 0.25
    P[2, :, 2] += 0.45 * np.exp(-e2 / 0.02)
    confidence[2, side] = 1.0
    A = mean_of_trusted(P, observed & (confidence < 0.5))
    out = repair_samples(P, A, observed, confidence, [1, 2], **repair_options(grid, truth))
    (region,) = out[1].regions
    assert region.fill == "kept"
    best = min(region.errors["group"], region.errors["local"])
    assert best > region.errors["smooth"] / 2, region.errors
    assert np.array_equal(out[1].points, P[1])
    (region,) = out[2].regions
    assert region.fill != "kept"
    assert np.abs(out[2].points[side] - truth[2, side]).max() < 0.05
