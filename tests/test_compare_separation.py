import numpy as np
import pytest

from intrashape.compare.separation import label_separation


def test_separated_clusters_score_one_and_noise_scores_chance():
    rng = np.random.default_rng(0)
    y = np.repeat(["a", "b", "c"], 15)
    centres = {"a": (0, 0), "b": (10, 0), "c": (0, 10)}
    X = np.array([centres[v] for v in y]) + rng.normal(size=(45, 2))
    s = label_separation(X, y)
    assert s.kmeans_ari == s.ward_ari == s.average_ari == 1.0
    assert s.nn_accuracy == 1.0 and s.n_labels == 3
    assert s.majority == pytest.approx(1 / 3)
    noise = label_separation(rng.normal(size=(45, 2)), y)
    assert abs(noise.kmeans_ari) < 0.15 and noise.nn_accuracy < 0.6


def test_separation_validates():
    with pytest.raises(ValueError, match="distinct labels"):
        label_separation(np.zeros((5, 2)), ["a"] * 5)
    with pytest.raises(ValueError, match="labels has shape"):
        label_separation(np.zeros((5, 2)), ["a", "b"])
