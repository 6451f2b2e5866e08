"""Shared fixtures: paths of the bundled demo data."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FACES = ROOT / "data" / "faces"
BUTTERFLIES = ROOT / "data" / "butterflies"


@pytest.fixture
def rng():
    import numpy as np

    return np.random.default_rng(1234)


def random_rotation(rng, dim=3):
    """A uniformly random proper rotation."""
    import numpy as np

    q, r = np.linalg.qr(rng.normal(size=(dim, dim)))
    q = q * np.sign(np.diag(r))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q
