"""Tests of intrashape.validate: messages name the argument and the problem."""

import numpy as np
import pytest

from intrashape.validate import (
    check_choice,
    check_faces,
    check_int,
    check_mask,
    check_nondegenerate,
    check_points,
    check_positive,
    check_stack,
)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: check_points(np.zeros(5), "src"), r"src must be a \(n_points, dim\) array"),
        (lambda: check_points(np.zeros((5, 4)), "src"), "src must have dim 2 or 3 columns"),
        (
            lambda: check_points(np.zeros((5, 2)), "tgt", dim=3),
            r"tgt must have shape \(n_points, 3\)",
        ),
        (lambda: check_points(np.zeros((1, 3)), "p", min_points=4), "p needs at least 4 points"),
        (
            lambda: check_points([[0, 0], [0, np.nan]], "q"),
            r"q contains NaN or infinite coordinates in 1 of 2 points \(first at point index 1\)",
        ),
        (lambda: check_faces([[0, 1, 5]], 4), r"face indices out of range: 1 face\(s\)"),
        (lambda: check_faces([[0.5, 1, 2]], 4), "must hold integer vertex indices"),
        (lambda: check_faces(np.zeros((0, 3), int), 4), "non-empty"),
        (lambda: check_mask(np.ones(3), (3,), "m"), "m must be a boolean array"),
        (lambda: check_mask(np.ones(2, bool), (3,), "m"), r"m must have shape \(3,\)"),
        (lambda: check_positive(0, "beta"), "beta must be a positive finite number"),
        (lambda: check_int(True, "n"), "n must be an integer >= 1"),
        (lambda: check_choice("x", "view", ("front",)), "unknown view 'x'"),
        (lambda: check_stack(np.zeros((1, 4, 3)), "P", min_items=2), "P must hold at least 2"),
        (lambda: check_nondegenerate(np.zeros((5, 3))), "degenerate: all points coincident"),
    ],
)
def test_messages_name_the_argument_and_the_problem(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_valid_input_comes_back_converted():
    pts = check_points([[0, 0, 0], [1, 0, 0]], "p")
    assert pts.dtype == np.float64 and pts.shape == (2, 3)
    faces = check_faces(np.array([[0.0, 1.0, 2.0]]), 3)
    assert faces.dtype == np.int64
    assert check_positive(np.int64(2), "c") == 2.0 and check_positive(np.array(2.5), "c") == 2.5


@pytest.mark.parametrize("value", ["2", b"2", True, None, [1.0]])
def test_check_positive_refuses_non_numbers(value):
    # a string is not silently converted: masked_rpca(c="1") must not run with c = 1
    with pytest.raises(TypeError, match="c must be a real number, got"):
        check_positive(value, "c")
