"""Make a seeded study of N synthetic face scans from the 12 bundled faces (issue 12).

    python benchmarks/make_scans.py --n 161 --subdivide 3 --out /tmp/faces161

Scan k is bundled face k mod 12, subdivided ``--subdivide`` times (trimesh midpoint subdivision
on the same surface: 5,355 vertices become about 21,000 / 84,000 / 335,000 at 1 / 2 / 3
levels), smoothly deformed (four Gaussian bumps of seeded centre, width 0.3-0.6 RMS radius and
displacement up to ``--bump`` RMS radius, so no two scans of one face are the same shape),
moved by a seeded similarity (rotation, scale 0.8-1.25, shift), noised (``--noise`` RMS
radius) and written as a binary PLY. The folder gets ``samples.tsv`` (one row a scan, ``label``
the face's sex, as the bundled sheet) and ``config.yaml`` (the demo's settings; every
``--damage-every``-th scan is damaged by the workflow, so its original stays the truth).
Everything follows from ``--seed``: the same arguments give the same files.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from intrashape.io import read_shape
from intrashape.io.writers import write_mesh
from intrashape.normalize import rms_radius

FACES = Path(__file__).resolve().parents[1] / "data" / "faces"
NAMES = ["f18", "f26", "f36", "f46", "f56", "f66", "m18", "m26", "m36", "m46", "m56", "m66"]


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
    parser.add_argument("--subdivide", type=int, default=3)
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
        for _ in range(args.subdivide):
            points, faces = trimesh.remesh.subdivide(points, faces)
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
        f"--subdivide {args.subdivide} --seed {args.seed}\n"
        f"samples: {args.out.resolve() / 'samples.tsv'}\n"
        "resolution: {low: 800, high: 4000}\n"
        "align: {estimate_scale: true}\n"
        "restore: {c: 2.0, c_rough: 1.0}\n"
        "cluster: {n_clusters: 2, min_cluster_size: 4}\n"
        f"damage: {{samples: [{', '.join(damaged)}], fraction: 0.15, mode: cut}}\n"
    )
    n_points = len(next(iter(bases.values()))[0])
    print(f"{args.n} scans of {n_points:,} vertices, {len(damaged)} damaged, in {args.out}")


if __name__ == "__main__":
    main()
