"""Make a seeded study of N synthetic face scans from the 12 bundled faces (issue 12).

    python benchmarks/make_scans.py --n 161 --out /tmp/faces161

Scan k is bundled face k mod 12 with every triangle split into ``--split`` ** 2 (each edge cut
into ``--split`` equal steps, shared by the two triangles of an edge, so the mesh stays
conforming and lies on the same surface: 5,355 vertices become 322,812 at 8 and 503,505 at the
default 10, the paper's "about 500,000 points"), smoothly deformed (four Gaussian bumps of
seeded centre, width 0.3-0.6 RMS radius and displacement up to ``--bump`` RMS radius, so no two
scans of one face are the same shape), moved by a seeded similarity (rotation, scale 0.8-1.25,
shift), noised (``--noise`` RMS radius) and written as a binary PLY. The folder gets
``samples.tsv`` (one row a scan, ``label`` the face's sex, as the bundled sheet) and
``config.yaml`` (only ``samples:`` and ``damage:``, so the run has the defaults a user's first
run has; every ``--damage-every``-th scan is damaged by the workflow, so its original stays the
truth).
Everything follows from ``--seed``: the same arguments give the same files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from intrashape.io import read_shape
from intrashape.io.writers import write_mesh
from intrashape.normalize import rms_radius

FACES = Path(__file__).resolve().parents[1] / "data" / "faces"
NAMES = ["f18", "f26", "f36", "f46", "f56", "f66", "m18", "m26", "m36", "m46", "m56", "m66"]


def split_triangles(points, faces, n):
    """Split every triangle into n**2 by cutting each edge into n equal steps (conforming).

    Returns the new (V + E (n - 1) + F (n - 1)(n - 2) / 2, 3) points and (F n**2, 3) faces;
    each triangle keeps the orientation of the one it came from.
    """
    faces = np.asarray(faces, dtype=np.int64)
    V, F = len(points), len(faces)
    pairs = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges, inverse = np.unique(np.sort(pairs, axis=1), axis=0, return_inverse=True)
    edge_of = inverse.reshape(3, F).T  # (F, 3): edges v0v1, v1v2, v2v0
    steps = np.arange(1, n) / n
    on_edges = (
        points[edges[:, 0], None]
        + steps[None, :, None] * (points[edges[:, 1]] - points[edges[:, 0]])[:, None]
    )

    def edge_point(e, u, k):
        """Index of the point k/n of the way from vertex u along edge e (per face)."""
        forward = edges[e, 0] == u
        return V + e * (n - 1) + np.where(forward, k, n - k) - 1

    grid = [(i, j) for j in range(n + 1) for i in range(n + 1 - j)]
    interior = [(i, j) for i, j in grid if i > 0 and j > 0 and i + j < n]
    slot = {ij: s for s, ij in enumerate(interior)}
    base = V + len(edges) * (n - 1)
    v0, v1, v2 = faces.T
    index = {}
    for i, j in grid:
        if (i, j) == (0, 0):
            index[i, j] = v0
        elif (i, j) == (n, 0):
            index[i, j] = v1
        elif (i, j) == (0, n):
            index[i, j] = v2
        elif j == 0:
            index[i, j] = edge_point(edge_of[:, 0], v0, i)
        elif i + j == n:
            index[i, j] = edge_point(edge_of[:, 1], v1, j)
        elif i == 0:
            index[i, j] = edge_point(edge_of[:, 2], v2, n - j)
        else:
            index[i, j] = base + np.arange(F) * len(interior) + slot[i, j]
    a, b, c = (points[v][:, None] for v in (v0, v1, v2))
    ij = np.array(interior, dtype=float).reshape(-1, 2) / n
    inside = a + ij[None, :, :1] * (b - a) + ij[None, :, 1:] * (c - a)
    tris = []
    for i, j in grid:
        if i + j <= n - 1:
            tris.append(np.stack([index[i, j], index[i + 1, j], index[i, j + 1]], axis=1))
        if i + j <= n - 2:
            tris.append(np.stack([index[i + 1, j], index[i + 1, j + 1], index[i, j + 1]], axis=1))
    new_points = np.concatenate([points, on_edges.reshape(-1, 3), inside.reshape(-1, 3)])
    return new_points, np.concatenate(tris)


def deform(points, rng, radius, bump):
    """Four smooth Gaussian bumps: x + sum_j a_j exp(-|x - c_j|^2 / (2 w_j^2))."""
    out = points.copy()
    centre = points.mean(axis=0)
    for _ in range(4):
        c = points[rng.integers(len(points))]
        width = rng.uniform(0.3, 0.6) * radius
        amplitude = rng.uniform(-bump, bump) * radius * (c - centre) / np.linalg.norm(c - centre)
        weight = np.exp(-np.sum((points - c) ** 2, axis=1) / (2 * width**2))
        out += weight[:, None] * amplitude[None, :]
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=161)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--split", type=int, default=10)
    parser.add_argument("--bump", type=float, default=0.03)
    parser.add_argument("--noise", type=float, default=0.001)
    parser.add_argument("--damage-every", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    bases = {}
    for name in NAMES:
        face = read_shape(FACES / f"{name}.ply", need_faces=True)
        points, faces = face.points, face.faces
        points, faces = split_triangles(points, faces, args.split)
        bases[name] = (points, faces, rms_radius(points))
    rows, damaged = [], []
    for k in range(args.n):
        name = NAMES[k % len(NAMES)]
        points, faces, radius = bases[name]
        moved = deform(points, rng, radius, args.bump)
        rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
        scale, shift = rng.uniform(0.8, 1.25), rng.normal(scale=50.0, size=3)
        moved = scale * moved @ rot.T + shift
        moved += rng.normal(scale=args.noise * radius * scale, size=moved.shape)
        sample = f"s{k:03d}_{name}"
        write_mesh(args.out / f"{sample}.ply", moved, faces)
        rows.append(f"{sample}\t{sample}.ply\t{name[0]}\n")
        if args.damage_every and k % args.damage_every == args.damage_every - 1:
            damaged.append(sample)
    (args.out / "samples.tsv").write_text("sample\tpath\tlabel\n" + "".join(rows))
    (args.out / "config.yaml").write_text(
        f"# {args.n} synthetic scans: benchmarks/make_scans.py --n {args.n} "
        f"--split {args.split} --seed {args.seed}\n"
        f"samples: {args.out.resolve() / 'samples.tsv'}\n"
        f"damage: {{samples: [{', '.join(damaged)}], fraction: 0.15, mode: cut}}\n"
    )
    n_points = len(next(iter(bases.values()))[0])
    print(f"{args.n} scans of {n_points:,} vertices, {len(damaged)} damaged, in {args.out}")


if __name__ == "__main__":
    main()
