"""Known-answer tests of the cyclic outline correspondence (match.method: outline)."""

import numpy as np
import pytest

from intrashape.cyclic import cyclic_dp
from intrashape.deform.outline import match_outline
from intrashape.geometry.curves import contour_arclength, points_at_arclength, resample_contour
from intrashape.geometry.polygons import is_simple_polygon, points_in_polygon, segments_cross
from intrashape.geometry.transforms import fit_similarity


def lobed(n=1200):
    """A hand-like closed outline: a body with five fingers of different lengths and widths."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1.0
    for c, amp, wid in [
        (0.3, 0.9, 0.1),
        (0.95, 1.3, 0.09),
        (1.5, 1.1, 0.09),
        (2.1, 0.7, 0.11),
        (3.6, 0.5, 0.25),
    ]:
        d = np.angle(np.exp(1j * (t - c)))
        r = r + amp * np.exp(-0.5 * (d / wid) ** 4)
    return np.column_stack([r * np.cos(t), 0.8 * r * np.sin(t)])


def horseshoe(gap=0.03, n=800, width=0.35):
    """A thick arc whose arm tips are ``gap`` apart: closest points jump between the arms."""
    r_out, r_in = 1.0, 1.0 - width
    half = np.arcsin(min(0.99, gap / (r_out + r_in)))
    t0, t1 = -np.pi / 2 + half, 1.5 * np.pi - half
    k = n // 2 - 20
    outer = r_out * np.column_stack(
        [np.cos(np.linspace(t0, t1, k)), np.sin(np.linspace(t0, t1, k))]
    )
    inner = r_in * np.column_stack([np.cos(np.linspace(t1, t0, k)), np.sin(np.linspace(t1, t0, k))])
    return np.vstack(
        [
            outer,
            np.linspace(outer[-1], inner[0], 12)[1:-1],
            inner,
            np.linspace(inner[-1], outer[0], 12)[1:-1],
        ]
    )


def articulate(points, degrees, centre=0.95, width=0.35):
    """Bend the lobed outline's longest finger (polar angle ``centre``) about its base."""
    angle = np.arctan2(points[:, 1] / 0.8, points[:, 0])
    w = np.clip(1.0 - np.abs(np.angle(np.exp(1j * (angle - centre)))) / width, 0.0, 1.0)
    w = np.clip(2.0 * w, 0.0, 1.0)  # the whole finger turns, its flanks blend into the palm
    base = 1.2 * np.array([np.cos(centre), 0.8 * np.sin(centre)])
    t = np.deg2rad(degrees) * w
    rel = points - base
    return base + np.column_stack(
        [
            np.cos(t) * rel[:, 0] - np.sin(t) * rel[:, 1],
            np.sin(t) * rel[:, 0] + np.cos(t) * rel[:, 1],
        ]
    )


def copy_of(base, s_template, rng, *, n_points, mirror=True, cut=None, bend=0.0):
    """A rotated, mirrored, scaled, restarted, resampled (and articulated) copy, and the truth
    of each template point's partner."""
    _, length = contour_arclength(base)
    rot = np.array([[np.cos(1.1), -np.sin(1.1)], [np.sin(1.1), np.cos(1.1)]])
    if mirror:
        rot = rot @ np.diag([-1.0, 1.0])

    def truth(s):
        return 3.0 * articulate(points_at_arclength(base, s), bend) @ rot.T + [5.0, -2.0]

    u = np.mod(0.37 * length + np.arange(n_points) * length / n_points, length)
    if cut is not None:  # drop an arc: the outline closes across its chord
        u = u[~(np.mod(u - cut[0], length) < cut[1] - cut[0])]
    u = np.roll(u, -123)
    radius = 3.0 * np.sqrt(np.mean(np.sum((base - base.mean(0)) ** 2, axis=1)))
    return truth(u) + rng.normal(0, 0.002, (len(u), 2)), truth(s_template), radius


def template_of(base, m):
    _, length = contour_arclength(base)
    s = np.arange(m) * length / m
    return points_at_arclength(base, s), s, length


def test_mirrored_restarted_copy_is_matched_in_order():
    rng = np.random.default_rng(1)
    template, s, _ = template_of(lobed(), 300)
    sample, truth, radius = copy_of(lobed(), s, rng, n_points=1700, mirror=True)
    match = match_outline(template, sample)
    assert match and match.reflected and match.observed.all()
    err = np.linalg.norm(match.points - truth, axis=1) / radius
    assert err.mean() < 0.01 and err.max() < 0.05
    # partners go once around the sample in one direction: order is kept
    d = np.mod(np.diff(np.r_[match.parameter, match.parameter[:1]]) + 0.5, 1.0) - 0.5
    assert np.all(d * np.sign(np.median(d)) >= 0)
    assert is_simple_polygon(match.points)
    assert match.transform.reflection and abs(match.transform.scale * 3.0 - 1.0) < 0.05


def test_articulated_copy_is_matched_in_order():
    rng = np.random.default_rng(11)
    template, s, _ = template_of(lobed(), 300)
    sample, truth, radius = copy_of(lobed(), s, rng, n_points=1700, mirror=True, bend=30.0)
    assert is_simple_polygon(sample)
    match = match_outline(template, sample)
    assert match.reflected and match.observed.all()
    err = np.linalg.norm(match.points - truth, axis=1) / radius
    # rigid matching cannot follow the bent finger; the partners stay on it, in order
    assert err.mean() < 0.02 and np.percentile(err, 95) < 0.06, (err.mean(), err.max())
    d = np.mod(np.diff(np.r_[match.parameter, match.parameter[:1]]) + 0.5, 1.0) - 0.5
    assert np.all(d * np.sign(np.median(d)) >= 0)
    assert is_simple_polygon(match.points)


def test_a_cut_arc_gets_null_points_and_a_closed_copy_none():
    rng = np.random.default_rng(3)
    template, s, length = template_of(lobed(), 300)
    closed, _, _ = copy_of(lobed(), s, rng, n_points=1500)
    assert match_outline(template, closed).observed.all()
    cut = (0.55 * length, 0.65 * length)
    sample, truth, radius = copy_of(lobed(), s, rng, n_points=1500, cut=cut)
    match = match_outline(template, sample)
    true_null = np.mod(s - cut[0], length) < cut[1] - cut[0]
    found = ~match.observed
    assert np.sum(found & true_null) / found.sum() > 0.9  # precision
    assert np.sum(found & true_null) / true_null.sum() > 0.75  # recall
    kept = match.observed & ~true_null
    assert np.mean(np.linalg.norm(match.points - truth, axis=1)[kept]) / radius < 0.01
    assert np.isnan(match.parameter[found]).all()


def test_a_bite_is_matched_completely_and_found_by_the_group(rng):
    from intrashape.damage import damage_shape
    from intrashape.matrix import stack
    from intrashape.restore import screen_group

    template, _, _ = template_of(lobed(), 200)
    t = np.linspace(0, 2 * np.pi, 1200, endpoint=False)
    shapes = [  # a group: gently different copies of the same outline, evenly resampled
        resample_contour(lobed() * (1.0 + 0.03 * np.sin(3 * t + k))[:, None], 1200)
        * rng.uniform(0.9, 1.1)
        for k in range(12)
    ]
    bite = damage_shape(
        shapes[4], fraction=0.08, mode="bite", ordered=True, rng=np.random.default_rng(2)
    )
    shapes[4] = bite.points
    matches = [match_outline(template, shape, allow_reflection=False) for shape in shapes]
    assert all(m.observed.all() for m in matches)  # a bite leaves the outline closed
    partners = [m.transform.apply(m.points) for m in matches]
    matrix = stack(partners, [np.ones(len(template), bool)] * 12, [f"s{k}" for k in range(12)])
    _, confidence = screen_group(matrix.D, matrix.observed, None, dim=2)
    doubtful = confidence[:, 4] >= 0.5
    centre, radius = bite.disk
    on_bite = np.linalg.norm(matches[4].points - centre, axis=1) < radius
    assert on_bite.sum() >= 5 and doubtful[on_bite].all()  # the bite is found
    others = [k for k in range(12) if k != 4]
    assert np.mean(confidence[:, others] >= 0.5) < 0.03  # few points of intact samples (1.7 %)
    # Known limitation (issue 8 note): the bitten sample's partners slide along its outline
    # around the bite, so much of that sample is doubtful too, not only the bite.


def test_horseshoe_arms_do_not_jump():
    rng = np.random.default_rng(4)
    template, s, _ = template_of(horseshoe(), 300)
    sample, truth, radius = copy_of(horseshoe(), s, rng, n_points=900, mirror=False)
    match = match_outline(template, sample, allow_reflection=False)  # symmetric: mirror is a tie
    # a partner on the other arm would be at least the arm width (0.35 x 3) from its truth
    assert np.max(np.linalg.norm(match.points - truth, axis=1)) / radius < 0.05
    assert is_simple_polygon(match.points)


def test_matching_is_deterministic_and_rejects_bad_input():
    rng = np.random.default_rng(7)
    template, s, _ = template_of(lobed(), 200)
    sample, _, _ = copy_of(lobed(), s, rng, n_points=800)
    a, b = match_outline(template, sample), match_outline(template, sample)
    np.testing.assert_array_equal(a.parameter, b.parameter)
    with pytest.raises(ValueError):
        match_outline(np.zeros((3, 2)), sample)
    with pytest.raises(ValueError):
        match_outline(template, np.full((10, 2), np.nan))


def test_cyclic_dp_finds_the_shifted_diagonal():
    cost = np.ones((12, 12))
    cost[np.arange(12), (np.arange(12) + 3) % 12] = 0.0
    cols, total, start = cyclic_dp(cost, max_step=2)
    assert start == 3 and total == 0.0
    np.testing.assert_array_equal(cols, np.arange(12) + 3)


def test_similarity_fit_with_and_without_reflection(rng):
    x = rng.normal(size=(30, 2))
    rot = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]]) @ np.diag([-1, 1])
    y = 2.5 * x @ rot.T + [1.0, 2.0]
    free = fit_similarity(x, y, estimate_scale=True, reflection=None)
    np.testing.assert_allclose(free.apply(x), y, atol=1e-10)
    assert free.reflection and abs(free.scale - 2.5) < 1e-10
    proper = fit_similarity(x, y, estimate_scale=True)  # the default never mirrors
    assert not proper.reflection and np.abs(proper.apply(x) - y).max() > 0.1


def test_polygon_predicates():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    assert is_simple_polygon(square)
    assert not is_simple_polygon(np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float))
    inside = points_in_polygon(np.array([[0.5, 0.5], [1.5, 0.5]]), square)
    assert inside.tolist() == [True, False]
    assert segments_cross(
        np.array([[0, 0]]), np.array([[1, 1]]), np.array([[0, 1]]), np.array([[1, 0]])
    ).tolist() == [True]


def test_kept_stretches_are_exported_along_the_measured_outline():
    """A template row every 1/10 of the lobed outline skips its fingers' tips; joined along
    the measured outline the export keeps every measured vertex, in order, as a simple polygon.
    """
    from intrashape.geometry.curves import insert_measured_arcs, signed_area

    outline = lobed(600)
    rows = outline[::10]  # row k sits on the outline: a kept measurement
    kept = np.ones(len(rows), bool)
    chords = rows.copy()
    joined = insert_measured_arcs(rows, kept, outline)
    assert len(joined) == len(outline) and np.allclose(joined, outline)
    assert abs(signed_area(chords)) < 0.97 * abs(signed_area(outline))  # chords cut the tips
    # travelled the other way round (a mirrored match), the same vertices come back reversed
    back = insert_measured_arcs(rows[::-1], kept, outline)
    index = np.argmin(np.linalg.norm(back[:, None] - outline[None], axis=2), axis=1)
    assert len(back) == len(outline) and np.all(np.diff(index) % len(outline) == len(outline) - 1)
    # a repaired row is not joined to its neighbours: its stretch is left to the fill
    kept[5] = False
    partial = insert_measured_arcs(rows, kept, outline)
    assert len(partial) == len(outline) - 2 * 9
    assert is_simple_polygon(partial)
    # rows that do not follow each other along the outline are never joined by a long arc
    jumbled = rows[[0, 30, 1, 31]]
    assert len(insert_measured_arcs(jumbled, np.ones(4, bool), outline)) == 4


def test_a_gap_only_interpolated_is_closed_by_its_own_chord():
    """Rows smoothly interpolated across a gap are replaced by the measured outline between
    the kept rows around it: the stretches up to the gap's ends stay, the gap keeps its chord."""
    from intrashape.geometry.curves import insert_measured_arcs

    full = lobed(600)
    outline = np.delete(full, np.arange(100, 160), axis=0)  # a missing arc: one long segment
    rows = full[::10].copy()
    kept = np.ones(len(rows), bool)
    kept[9:17] = False  # rows 9..16 lie in or near the gap (arc 90..160): not measured there
    rows[9:17] = np.linspace(rows[8], rows[17], 10)[1:-1]  # a smooth (straight) fill
    without = insert_measured_arcs(rows, kept, outline)
    assert len(without) < len(outline)  # the fill's rows cut across the measured 81..99
    joined = insert_measured_arcs(rows, kept, outline, bridged=~kept)
    assert len(joined) == len(outline) and np.allclose(joined, outline)
    assert is_simple_polygon(joined)
