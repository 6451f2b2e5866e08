"""Make the synthetic towers demo (``data/towers``) from the bundled faces (``data/faces``).

Usage: python data/towers/make_towers.py [OUT_DIR]   (default: this folder)

A planted version of the Bayon towers of Lu et al., Sec. 4.2.2: every tower carries four faces
carved by one team after one model face. Here

- three *base* faces (``f18``, ``f56``, ``m26``: the three teams) and a fourth, unlike the
  others (``m66``: the planted outlier tower, "far from all the other towers");
- 9 towers: 3 after ``f18``, 3 after ``f56``, 2 after ``m26`` and the outlier ``T9`` after
  ``m66``, each tower = its base + a smooth *tower* deformation (RMS 1.5 mm), each of its four
  faces = the tower + a smooth *face* deformation (RMS 0.15 mm);
- a smooth deformation is a sum of 6 Gaussian bumps (width 45 mm) centred at random vertices
  with random 3D amplitudes, scaled to the stated RMS displacement; every draw comes from
  ``numpy.random.default_rng(SEED)``, so the output is the same on every run;
- the meshes are the faces' homologous decimation to 2,000 triangles
  (:func:`data.faces.downsample.homologous_subset` of the 12 faces' mean): vertex k is the same
  point on every file, which is the ground-truth correspondence;
- positions (x, y) in metres on a plan: the 8 regular towers on a ring of radius 30 m at 45 deg
  steps, teams placed symmetrically about the east-west (x) axis, the outlier in the centre.

Writes ``{tower}_{face}.ply`` (binary PLY, mm), ``samples.tsv`` (``sample, path, group, x, y,
label``; label = the base face, the known answer) and ``truth.tsv`` (``group, base, outlier``).
Which faces are damaged is the config's business (``config.towers.yaml``, ``damage.samples``).
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FACES = HERE.parent / "faces"
SEED = 11
TOWER_RMS, FACE_RMS, BUMPS, WIDTH = 1.5, 0.15, 6, 45.0
# tower -> (base face, angle on the ring in degrees; None = the centre)
TOWERS = {
    "T1": ("f18", 0),
    "T2": ("f18", 90),
    "T3": ("f18", -90),
    "T4": ("f56", 45),
    "T5": ("f56", -45),
    "T6": ("f56", 180),
    "T7": ("m26", 135),
    "T8": ("m26", -135),
    "T9": ("m66", None),
}
OUTLIER = "T9"
RADIUS = 30.0


def smooth_deformation(points, rms, rng):
    """(n, 3) displacement: Gaussian bumps at random vertices, scaled to RMS ``rms``."""
    centres = points[rng.choice(len(points), size=BUMPS, replace=False)]
    amplitudes = rng.normal(size=(BUMPS, 3))
    d2 = np.sum((points[:, None, :] - centres[None]) ** 2, axis=2)
    field = np.exp(-d2 / (2 * WIDTH**2)) @ amplitudes
    return field * rms / np.sqrt(np.mean(np.sum(field**2, axis=1)))


def main(out):
    """Write the towers, their sheet and their truth into ``out``."""
    from intrashape.io import read_shape, write_shape

    spec = importlib.util.spec_from_file_location("downsample", FACES / "downsample.py")
    downsample = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(downsample)

    names = sorted(p.stem for p in FACES.glob("*.ply"))
    shapes = {n: read_shape(FACES / f"{n}.ply") for n in names}
    index, faces = downsample.homologous_subset(
        np.array([s.points for s in shapes.values()]), shapes[names[0]].faces, 2000
    )
    rng = np.random.default_rng(SEED)
    out.mkdir(parents=True, exist_ok=True)
    rows, truth = [], []
    for tower, (base, angle) in TOWERS.items():
        points = shapes[base].points[index]
        carved = points + smooth_deformation(points, TOWER_RMS, rng)
        x, y = (
            (0.0, 0.0)
            if angle is None
            else (
                RADIUS * np.cos(np.radians(angle)),
                RADIUS * np.sin(np.radians(angle)),
            )
        )
        for face in "NESW":
            sample = f"{tower}{face}"
            write_shape(
                out / f"{sample}.ply", carved + smooth_deformation(carved, FACE_RMS, rng), faces
            )
            rows.append(f"{sample}\t{sample}.ply\t{tower}\t{x:.1f}\t{y:.1f}\t{base}\n")
        truth.append(f"{tower}\t{base}\t{str(tower == OUTLIER).lower()}\n")
    (out / "samples.tsv").write_text("sample\tpath\tgroup\tx\ty\tlabel\n" + "".join(rows))
    (out / "truth.tsv").write_text("group\tbase\toutlier\n" + "".join(truth))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
