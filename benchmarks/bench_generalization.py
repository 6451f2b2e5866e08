"""Generalization benchmark (issue 8, item 6): the public workflow on dozens of untuned groups.

Usage:
    nice -n 10 .venv/bin/python benchmarks/bench_generalization.py [--workflow DIR]
        [--groups NAME|GLOB,...] [--seed S] [--cores N] [--work DIR] [--results FILE.md]
        [--keep] [--evaluate-only] [--timeout SECONDS] [--set key=value ...]

One command runs every group through the workflow (``snakemake --snakefile WORKFLOW/Snakefile
--directory GROUP --configfile GROUP/config.yaml --cores N``) with a config that holds only
``samples:``, one group after the other, and writes the per-sample rows (TSV), the per-class
table and the summary of the issue's targets (Markdown, default
``benchmarks/RESULTS_generalization.md``). ``--workflow`` runs another checkout (e.g. the frozen
``/work/baseline``); its jobs import that checkout's library (``PYTHONPATH=WORKFLOW/src``, which
comes before the editable install of the virtual environment). ``--set key=value`` appends a key
to every group's config (dev experiments only; the results file then lists it).

Groups (built in ``--work``, default ``benchmarks/out/generalization``; the shared data folder
is only read):
- ``mpeg7-<class>``: the 36 classes of ``mpeg7_ce_shape1`` (20 GIF silhouettes each);
- ``k216-<class>``: the 18 classes of Kimia216 (12 PNG silhouettes each);
- ``k99-<class>``: Kimia99 groups with real occlusions whose intact original exists
  (`KIMIA99`): the occluded images enter the group as they are, the original is left out of
  the group (it is the truth), and so are other copies of it; these groups get no synthetic
  damage (with it, hands would keep 4 intact samples of 10);
- ``wings-<genus>``: the mosquito wing outlines of each genus with at least 7 specimens,
  written as one contour CSV (header ``x,y``, coordinates as in the data set) per specimen;
- ``faces-mesh``: the 12 facefuns composite faces (meshes); ``faces-cloud``: the same faces as
  point clouds (PLY without faces), each vertex moved by seeded Gaussian noise of
  `CLOUD_NOISE` times the face's RMS radius per coordinate.

Synthetic damage (every group but ``k99-*``), seeded by ``--seed`` and the group's name: a
seeded permutation of the samples; its first samples get one damage kind each, in the order
gap, bite, refill, gap, ... with one sample per kind in groups of at most 15 samples and two
above. ``intrashape.damage.damage_shape`` makes the copy (fraction `FRACTION_2D` of the outline
points in 2D, `FRACTION_3D` of the points in 3D) with its own seeded stream per sample; a
sample for which a kind is impossible (a bite needs a centre whose disk clips the outline once)
passes to the next sample of the permutation. A damage that changes the shape by less than
`MIN_DAMAGE` (its "before" error below a third of what target 3 lets an intact sample change:
1 - IoU 0.01 for silhouettes, 0.33 % of the RMS radius otherwise) is no test of a restoration
and is drawn again on the same sample from the next seeded stream (up to `DAMAGE_ATTEMPTS`
draws; the results' damage notes list every redraw). Kinds: ``gap`` = mode ``cut`` (2D: an ordered
contour CSV with a gap, as the workflow's 2D cut writes it; 3D: a hole), ``bite`` = mode
``bite`` (2D: a disk-shaped notch, written as a silhouette PNG for image groups and as a CSV
for contour groups; 3D: a smooth dent), ``refill`` = mode ``smooth`` (2D: a smooth curve across
the arc, PNG for image groups; 3D: a harmonic patch). The originals stay aside as the truth.

Metrics per sample, from the workflow's outputs (``results/restored/``, ``results/summary.tsv``,
``results/template/``, ``results/normalized/``); ``np.load(..., allow_pickle=False)`` only:
- silhouettes: 1 - IoU against the original's mask. A mask is the filled polygon of the
  outline ``read_shape`` gives (pixel centres inside it, as ``write_silhouette`` draws), i.e.
  the largest foreground component without holes; the restored PNG is used as written. Before:
  the damaged input's mask (a gapped CSV closes along its chord); after: the restored PNG. A
  real occlusion lives in a different image frame from its original: the original's mask is
  placed at the integer offset that maximises its overlap with the occluded mask (FFT cross
  correlation). Masks of different image sizes share the pixel origin;
- contours, meshes, clouds: ``intrashape.evaluate.symmetric_distance`` (gap-aware in 2D,
  triangles for meshes) divided by the original's RMS radius (Eq. 8,
  ``intrashape.normalize.rms_radius``); before: damaged input vs original; after: the
  exported ``results/restored/{sample}.csv`` / ``.ply`` (a cloud when the template is a cloud)
  vs original. For a damaged cloud the original is the noise-free mesh it was drawn from;
- ratio after / before per damaged sample;
- intact samples ("do no harm"): output against its own input (IoU, or distance / RMS radius),
  and the fraction of the template points marked null (1 - mean of ``observed``);
- flags: every boolean ``flag*`` column of ``results/summary.tsv``;
- faces: correspondence error of the intact samples other than the template: the template's
  high-resolution points, mapped back to the template's input frame (inverse of
  ``to_normalized``), are located on the template's noise-free mesh (closest triangle,
  barycentric coordinates); their true homologues on face j are the same triangles and
  barycentric coordinates on face j's noise-free mesh (homologous meshes). Error: mean
  distance of the observed ``measured`` points (restored npz, input coordinates) to their
  homologues, in % of face j's RMS radius. On clouds it includes the noise of the matched
  point itself (mean norm about 1.6 x `CLOUD_NOISE` = 0.8 % of the RMS radius). The target
  uses the intact faces other than the template; the template's own row (the template matched
  to itself) is in the TSV for reference.
A group whose run fails (or times out) keeps its rows: every "after" is infinite (ratio inf,
IoU 0) and the row fails every target.
"""

from __future__ import annotations

import argparse
import datetime as dt
import fnmatch
import json
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import time
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from intrashape.damage import damage_shape
from intrashape.evaluate import symmetric_distance
from intrashape.io import read_shape, write_contour_csv, write_mesh, write_silhouette
from intrashape.normalize import rms_radius

ROOT = Path(__file__).resolve().parents[1]
FRACTION_2D = 0.12
FRACTION_3D = 0.15
CLOUD_NOISE = 0.005
MODE = {"gap": "cut", "bite": "bite", "refill": "smooth"}
KINDS = ("gap", "bite", "refill", "occlusion")
IOU_TARGET, DIST_TARGET, RATIO_TARGET, CORR_TARGET = 0.97, 0.01, 0.5, 2.0
#: Smallest damage that is a test ("before" error: 1 - IoU for silhouettes, distance / RMS
#: radius otherwise): a third of what target 3 lets an intact sample change. Below it the
#: ratio after / before measures the matching floor, not a restoration (a cut along a
#: straight edge changes nothing; a smooth refill of an arc that is already smooth, 0.02 %).
MIN_DAMAGE = {"silhouette": (1 - IOU_TARGET) / 3, "distance": DIST_TARGET / 3}
DAMAGE_ATTEMPTS = 10
#: Kimia99 groups with real occlusions: members, and occluded image -> its intact original.
KIMIA99 = {
    "hand": (
        ["hand", "hand3", "hand90", "handbent1", "handbent2", "handdeform", "handdeform2"],
        {"hand2occ1": "hand2", "hand2occ2": "hand2", "hand2occ3": "hand2"},
    ),
    "airplane": (
        ["f15", "f16", "phantom", "skyhawk"],
        {"harrierocc1": "harrier", "harrierocc2": "harrier", "harrierocc3": "harrier"},
    ),
    "rabbit": (
        ["bunny04", "desertcottontail", "easterncottontail", "marshrabbit", "pygmyrabbit"]
        + ["swamprabbit"],
        {
            "mountaincottontailocc1": "mountaincottontail",
            "mountaincottontailocc2": "mountaincottontail",
        },
    ),
    "fish": (
        ["dogfishsharks", "fish14", "fish23", "fish28", "fish30", "herrings", "mullets"]
        + ["swordfishes", "whalesharks"],
        {"bonefishesocc1": "bonefishes"},
    ),
}


@dataclass
class Sample:
    """One sample of a group: its intact original and what it enters the group as."""

    name: str
    source: Path  # the intact original (for generated data: the file written from `points`)
    kind: str = "intact"  # intact | gap | bite | refill | occlusion
    input: Path | None = None  # the file in the sheet (default: source)
    truth: Path | None = None  # what a damaged sample is judged against (default: source)
    clean: Path | None = None  # clouds: the noise-free mesh the sample was drawn from
    points: np.ndarray | None = None  # generated data, written to `source` when prepared
    shift: tuple[int, int] = (0, 0)  # silhouettes: truth mask offset in the input's frame
    attempts: int = 1  # synthetic damage: draws until it was at least MIN_DAMAGE


@dataclass
class Group:
    name: str
    data: str  # silhouette | contour | mesh | cloud
    samples: list[Sample] = field(default_factory=list)
    synthetic: bool = True


# ------------------------------------------------------------------------------ groups


def build_groups(data: Path, work: Path, seed: int) -> list[Group]:
    """Every group of the benchmark (inputs of generated groups are written when prepared)."""
    groups = []
    gifs = sorted((data / "mpeg7_ce_shape1" / "gif").glob("*.gif"))
    for cls in sorted({g.stem.rsplit("-", 1)[0] for g in gifs}):
        files = sorted(
            (g for g in gifs if g.stem.rsplit("-", 1)[0] == cls),
            key=lambda g: int(g.stem.rsplit("-", 1)[1]),
        )
        groups.append(Group(f"mpeg7-{cls}", "silhouette", [Sample(f.stem, f) for f in files]))
    k216 = sorted((data / "kimia_lems" / "Kimia216").glob("*.png"))
    for cls in sorted({re.sub(r"\d+$", "", f.stem) for f in k216}):
        files = [f for f in k216 if re.sub(r"\d+$", "", f.stem) == cls]
        groups.append(Group(f"k216-{cls}", "silhouette", [Sample(f.stem, f) for f in files]))
    k99 = data / "kimia_lems" / "Kimia99"
    for cls, (members, occluded) in KIMIA99.items():
        samples = [Sample(m, k99 / f"{m}.png") for m in members]
        samples += [
            Sample(o, k99 / f"{t}.png", "occlusion", input=k99 / f"{o}.png")
            for o, t in occluded.items()
        ]
        groups.append(Group(f"k99-{cls}", "silhouette", samples, synthetic=False))
    groups += wing_groups(data / "ktch_mosquito_wing_outlines_2d", work)
    groups += face_groups(data / "facefuns_3d_composite_faces", work, seed)
    return groups


def wing_groups(folder: Path, work: Path, min_size: int = 7) -> list[Group]:
    """One contour group per mosquito genus with at least `min_size` specimens."""
    coords = pd.read_csv(folder / "data_outline_mosquito_wings.csv")
    genus = pd.read_csv(folder / "meta_outline_mosquito_wings.csv").set_index("specimen_id")
    coords = coords.sort_values(["specimen_id", "coord_id"])
    groups = []
    for g, ids in genus.groupby("genus").groups.items():
        if len(ids) < min_size:
            continue
        name = f"wings-{g}"
        samples = []
        for i in sorted(ids):
            pts = coords.loc[coords["specimen_id"] == i, ["x", "y"]].to_numpy(float)
            sid = f"{g}-{i:03d}"
            samples.append(Sample(sid, work / name / "data" / f"{sid}.csv", points=pts))
        groups.append(Group(name, "contour", samples))
    return groups


def face_groups(folder: Path, work: Path, seed: int) -> list[Group]:
    """The 12 faces as meshes, and as noisy point clouds (noise seeded per face)."""
    files = sorted(folder.glob("*.ply"))
    meshes = Group("faces-mesh", "mesh", [Sample(f.stem, f) for f in files])
    clouds = Group("faces-cloud", "cloud")
    for f in files:
        pts = read_shape(f).points
        rng = np.random.default_rng([seed, zlib.crc32(b"cloud"), zlib.crc32(f.stem.encode())])
        noisy = pts + rng.normal(scale=CLOUD_NOISE * rms_radius(pts), size=pts.shape)
        path = work / "faces-cloud" / "data" / f"{f.stem}.ply"
        clouds.samples.append(Sample(f.stem, path, clean=f, points=noisy))
    return [meshes, clouds]


def select(groups: list[Group], patterns: str | None) -> list[Group]:
    if not patterns:
        return groups
    pats = [p.strip() for p in patterns.split(",") if p.strip()]
    chosen = [g for g in groups if any(fnmatch.fnmatchcase(g.name, p) for p in pats)]
    if not chosen:
        raise SystemExit(f"--groups {patterns!r} matches none of {[g.name for g in groups]}")
    return chosen


# ------------------------------------------------------------------------------ preparation


def damage_size(group: Group, s: Sample, path: Path) -> float:
    """The "before" error of damaged copy `path` of `s` (the metric of the module docstring)."""
    truth = s.clean if s.clean is not None else s.source
    if group.data == "silhouette":
        return 1 - iou(mask_of(path), mask_of(truth))
    return shape_distance(path, truth)


def damage_copy(group: Group, s: Sample, kind: str, seed: int, out: Path) -> Path:
    """Write a damaged copy of sample `s` (see the module docstring); return its path.

    A copy whose damage is smaller than `MIN_DAMAGE` is drawn again (attempt k >= 1 seeded by
    ``[seed, group, sample, k]``; attempt 0 by ``[seed, group, sample]``), at most
    `DAMAGE_ATTEMPTS` times; then ValueError.
    """
    shape = read_shape(s.source)
    floor = MIN_DAMAGE["silhouette" if group.data == "silhouette" else "distance"]
    sizes = []
    for attempt in range(DAMAGE_ATTEMPTS):
        key = [seed, zlib.crc32(group.name.encode()), zlib.crc32(s.name.encode())]
        dmg = damage_shape(
            shape.points,
            shape.faces,
            fraction=FRACTION_2D if shape.dim == 2 else FRACTION_3D,
            mode=MODE[kind],
            rng=np.random.default_rng(key + [attempt] if attempt else key),
            ordered=shape.dim == 2,
        )
        if shape.dim == 3:
            path = out / f"{s.name}.{kind}.ply"
            write_mesh(path, dmg.points, dmg.faces)
        elif kind == "gap" or shape.kind == "contour":
            path = out / f"{s.name}.{kind}.csv"
            write_contour_csv(path, dmg.points)
        else:
            path = out / f"{s.name}.{kind}.png"
            write_silhouette(path, dmg.points, shape.image_shape)
        sizes.append(damage_size(group, s, path))
        if sizes[-1] >= floor:
            s.attempts = attempt + 1
            return path
        path.unlink()
    raise ValueError(
        f"{DAMAGE_ATTEMPTS} draws changed the shape by at most {max(sizes):.3g}, "
        f"below the floor {floor:g}"
    )


def assign_damage(group: Group, seed: int, out: Path) -> list[str]:
    """Seeded synthetic damage of the group's samples (rule in the module docstring)."""
    notes = []
    rng = np.random.default_rng([seed, zlib.crc32(group.name.encode())])
    per_kind = 1 if len(group.samples) <= 15 else 2
    queue = [group.samples[i] for i in rng.permutation(len(group.samples))]
    for kind in ["gap", "bite", "refill"] * per_kind:
        while queue:
            s = queue.pop(0)
            try:
                s.input = damage_copy(group, s, kind, seed, out)
            except ValueError as err:
                notes.append(f"{s.name}: no {kind} ({err}); next sample")
                continue
            s.kind = kind
            if s.attempts > 1:
                notes.append(
                    f"{s.name}: {kind} drawn {s.attempts} times (the earlier draws changed "
                    "the shape by less than MIN_DAMAGE)"
                )
            break
    return notes


def occlusion_shift(s: Sample) -> tuple[int, int]:
    """Offset (rows, cols) placing the original's mask best on the occluded image's mask."""
    from scipy.signal import fftconvolve

    occ, orig = mask_of(s.input), mask_of(s.source)
    corr = fftconvolve(occ.astype(float), orig[::-1, ::-1].astype(float), mode="full")
    iy, ix = np.unravel_index(int(np.argmax(corr)), corr.shape)
    return int(iy - (orig.shape[0] - 1)), int(ix - (orig.shape[1] - 1))


def prepare(group: Group, gdir: Path, seed: int) -> list[str]:
    """Write the group's inputs, damaged copies, sheet and manifest; return notes."""
    if gdir.exists():
        shutil.rmtree(gdir)
    (gdir / "data").mkdir(parents=True)
    for s in group.samples:
        if s.points is not None:
            if group.data == "contour":
                write_contour_csv(s.source, s.points)
            else:
                write_mesh(s.source, s.points)
    notes = assign_damage(group, seed, gdir / "data") if group.synthetic else []
    for s in group.samples:
        s.input = s.input or s.source
        if s.kind == "occlusion":
            s.shift = occlusion_shift(s)
        s.truth = s.clean if (s.clean is not None and s.kind != "intact") else s.source
    pd.DataFrame(
        {"sample": [s.name for s in group.samples], "path": [s.input for s in group.samples]}
    ).to_csv(gdir / "samples.tsv", sep="\t", index=False)
    manifest = pd.DataFrame(
        {
            "sample": [s.name for s in group.samples],
            "kind": [s.kind for s in group.samples],
            "input": [str(s.input) for s in group.samples],
            "source": [str(s.source) for s in group.samples],
            "truth": [str(s.truth) for s in group.samples],
            "clean": [str(s.clean or "") for s in group.samples],
            "shift_rows": [s.shift[0] for s in group.samples],
            "shift_cols": [s.shift[1] for s in group.samples],
        }
    )
    manifest.to_csv(gdir / "manifest.tsv", sep="\t", index=False)
    (gdir / "damage_notes.txt").write_text("".join(f"{n}\n" for n in notes))
    return notes


# ------------------------------------------------------------------------------ running


def parse_sets(items: list[str]) -> dict:
    """``["a.b=1", ...]`` -> nested config dict (values parsed as YAML)."""
    cfg: dict = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--set expects key=value, got {item!r}")
        node = cfg
        *parents, last = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[last] = yaml.safe_load(value)
    return cfg


def job_env(workflow: Path) -> dict:
    """Environment of the workflow: its own library first on the jobs' import path."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(workflow / "src"), env.get("PYTHONPATH", "")) if p
    )
    return env


def job_library(workflow: Path, cwd: Path) -> str:
    """The intrashape package a job of this workflow imports (same interpreter and env)."""
    probe = "import intrashape; print(intrashape.__file__)"
    out = subprocess.run(
        [sys.executable, "-c", probe],
        env=job_env(workflow),
        cwd=cwd,
        capture_output=True,
        text=True,
        check=False,
    )
    return str(Path(out.stdout.strip()).parent) if out.returncode == 0 else f"? ({out.stderr})"


GENERIC = re.compile(
    r"^(CalledProcessError in file|WorkflowError:$|At least one job|Exiting because|Shutting down|"
    r"Error in rule|RuleException|Complete log|Command )"
)


def error_lines(log: str, n: int = 3) -> str:
    """The specific error messages of a Snakemake log (the failing rule and what it said)."""
    lines = [line.strip() for line in log.splitlines()]
    hits = []
    for i, line in enumerate(lines):
        if line.startswith("Error in rule"):
            hits.append(line.rstrip(":"))
        elif line.startswith("RuleException") and i and not GENERIC.match(lines[i - 1]):
            hits.append(lines[i - 1])  # what the failing script printed last
        elif re.match(r"^\w+(Error|Exception)\b", line) and not GENERIC.match(line):
            # "SheetError in file ...:" puts its message on the next line
            nxt = lines[i + 1] if line.endswith(":") and i + 1 < len(lines) else ""
            hits.append(f"{line} {nxt}".strip())
    # long lists (e.g. every flagged sample) shrink to their length
    hits = [
        re.sub(r"\[([^\[\]]{80,})\]", lambda m: f"[{m[1].count(',') + 1} items]", h) for h in hits
    ]
    hits = list(dict.fromkeys(h[:400] for h in hits if h))
    return " | ".join(hits[-n:]) if hits else " | ".join(x for x in lines[-n:] if x)


def run_group(
    gdir: Path, workflow: Path, cores: int, extra: dict, timeout: float, rerun_from=None
) -> dict:
    """Run the workflow on one group; return rc, seconds and error lines (also in run.json).

    With ``rerun_from`` (a rule name) the group's kept outputs are reused: every output is
    first marked up to date (``--touch``), then that rule and everything after it rerun
    (``--forcerun RULE --rerun-triggers mtime``), so a change to the group stages is scored
    without rerunning the per-sample correspondence.
    """
    if not rerun_from:  # a rerun keeps the config the kept outputs were made with
        config = {"samples": str((gdir / "samples.tsv").resolve()), **extra}
        (gdir / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    snakemake = Path(sys.executable).parent / "snakemake"
    cmd = [str(snakemake), "--snakefile", str(workflow / "Snakefile"), "--directory", str(gdir)]
    cmd += ["--configfile", str(gdir / "config.yaml"), "--cores", str(cores)]
    if rerun_from:
        touched = subprocess.run(
            [*cmd, "--touch"], capture_output=True, text=True, env=job_env(workflow)
        )
        if touched.returncode != 0:
            raise RuntimeError(f"{gdir.name}: --touch failed: {error_lines(touched.stdout)}")
        cmd += ["--forcerun", rerun_from, "--rerun-triggers", "mtime"]
    start = time.perf_counter()
    with open(gdir / "snakemake.log", "w") as log:
        proc = subprocess.Popen(
            cmd,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=job_env(workflow),
            start_new_session=True,
        )
        try:
            rc = proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait()
            rc = "timeout"
    run = {"rc": rc, "seconds": time.perf_counter() - start, "command": " ".join(cmd)}
    if rerun_from:
        run["rerun_from"] = rerun_from
    if rc != 0:
        text = (gdir / "snakemake.log").read_text(errors="replace")
        run["error"] = f"timeout after {timeout:.0f} s" if rc == "timeout" else error_lines(text)
    (gdir / "run.json").write_text(json.dumps(run, indent=1))
    return run


# ------------------------------------------------------------------------------ metrics


def load(path: Path) -> dict:
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def raster(points: np.ndarray, shape_hw=None) -> np.ndarray:
    """Mask of the pixel centres inside a closed polygon (x = column, y = row)."""
    from skimage.draw import polygon

    if shape_hw is None:
        shape_hw = tuple(int(np.ceil(v)) + 2 for v in points.max(axis=0)[::-1])
    mask = np.zeros(shape_hw, dtype=bool)
    rr, cc = polygon(points[:, 1], points[:, 0], shape=shape_hw)
    mask[rr, cc] = True
    return mask


def mask_of(path: Path) -> np.ndarray:
    """The filled outline ``read_shape`` gives, rasterised (see the module docstring)."""
    shape = read_shape(path)
    return raster(shape.points, shape.image_shape)


def png_mask(path: Path) -> tuple[np.ndarray, tuple[int, int]]:
    """A restored silhouette as written (non-zero pixels) and its origin (rows, cols).

    The origin is the input-frame position of pixel (0, 0), which the writer stores in the
    PNG text chunk ``intrashape:origin`` (x y) when the outline reaches negative
    coordinates (a contour input: its pixel-boundary outline starts at -0.5).
    """
    from PIL import Image

    from intrashape.io.writers import ORIGIN_KEY

    with Image.open(path) as im:
        x0, y0 = (float(v) for v in im.info.get(ORIGIN_KEY, "0 0").split())
        return np.asarray(im.convert("L")) > 0, (int(round(y0)), int(round(x0)))


def iou(a: np.ndarray, b: np.ndarray, shift=(0, 0)) -> float:
    """IoU of mask `a` and mask `b` placed at offset `shift` (rows, cols) in a's frame."""
    ya, xa = np.nonzero(a)
    yb, xb = np.nonzero(b)
    yb, xb = yb + shift[0], xb + shift[1]
    if not (len(ya) and len(yb)):
        return 0.0
    y0, x0 = min(ya.min(), yb.min()), min(xa.min(), xb.min())
    width = max(xa.max(), xb.max()) - x0 + 1
    ka, kb = (ya - y0) * width + (xa - x0), (yb - y0) * width + (xb - x0)
    inter = np.intersect1d(ka, kb, assume_unique=True).size
    return inter / (ka.size + kb.size - inter)


def shape_distance(path: Path, reference: Path) -> float:
    """Symmetric surface distance of two shape files over the reference's RMS radius."""
    a, ref = read_shape(path), read_shape(reference)
    return symmetric_distance(a.points, a.faces, ref.points, ref.faces) / rms_radius(ref.points)


def read_flags(path: Path) -> dict[str, list[str]]:
    """Sample -> names of its true boolean ``flag*`` columns in summary.tsv."""
    table = pd.read_csv(path, sep="\t", dtype={"sample": str})
    cols = [c for c in table.columns if c.startswith("flag")]
    out = {}
    for _, row in table.iterrows():
        out[row["sample"]] = [c for c in cols if str(row[c]).lower() in ("true", "1")]
    return out


def matrix_nulls(res: Path) -> dict[str, tuple[float, bool]]:
    """Sample -> (missing fraction, flagged) of the assembled matrix (high, else low)."""
    for level in ("high", "low"):
        path = res / "matrix" / f"{level}.npz"
        if path.exists():
            m = load(path)
            ids = [str(x) for x in m["sample_ids"]]
            return {
                s: (float(f), bool(g))
                for s, f, g in zip(ids, m["missing_fraction"], m["flagged"], strict=True)
            }
    return {}


def correspondence(res: Path, manifest: pd.DataFrame, template: str) -> dict[str, float]:
    """Faces: mean error of observed matched points to their true homologues (% RMS radius)."""
    import open3d as o3d

    tpl = load(res / "template" / "template.npz")
    inv = np.linalg.inv(load(res / "normalized" / f"{template}.npz")["to_normalized"])
    pts = tpl["high_points"] @ inv[:3, :3].T + inv[:3, 3]
    clean = {
        r.sample: Path(r.clean) if isinstance(r.clean, str) and r.clean else Path(r.source)
        for r in manifest.itertuples()
    }
    ref = read_shape(clean[template])
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(ref.points.astype(np.float32)), o3d.core.Tensor(ref.faces.astype(np.uint32))
    )
    hit = scene.compute_closest_points(o3d.core.Tensor(pts.astype(np.float32)))
    tri, uv = hit["primitive_ids"].numpy().astype(np.int64), hit["primitive_uvs"].numpy()
    bary = np.column_stack([1 - uv.sum(axis=1), uv]).astype(float)
    out = {}
    for r in manifest.itertuples():
        if r.kind != "intact":
            continue
        face = read_shape(clean[r.sample])
        homologue = np.einsum("nk,nkd->nd", bary, face.points[ref.faces[tri]])
        arr = load(res / "restored" / f"{r.sample}.npz")
        obs = arr["observed"].astype(bool)
        err = np.linalg.norm(arr["measured"][obs] - homologue[obs], axis=1)
        out[r.sample] = 100 * float(err.mean()) / rms_radius(face.points)
    return out


def evaluate(group: Group, gdir: Path, run: dict) -> list[dict]:
    """Per-sample rows of one group (see the module docstring for the metrics)."""
    res = gdir / "results"
    text = {c: str for c in ("sample", "kind", "input", "source", "truth", "clean")}
    manifest = pd.read_csv(gdir / "manifest.tsv", sep="\t", dtype=text, keep_default_na=False)
    ok = run["rc"] == 0
    flags, nulls = read_flags(res / "summary.tsv") if ok else {}, matrix_nulls(res)
    if not ok:  # a failed run: what the assembled matrix said, if the run got that far
        flags = {s: ["flagged"] for s, (_, flagged) in nulls.items() if flagged}
    tpl = res / "template" / "template.npz"
    template = str(load(tpl)["sample"]) if tpl.exists() else ""
    corr = correspondence(res, manifest, template) if ok and group.data in ("mesh", "cloud") else {}
    ext = {"silhouette": "png", "contour": "csv", "mesh": "ply", "cloud": "ply"}[group.data]
    rows = []
    for r in manifest.itertuples():
        damaged = r.kind != "intact"
        out = res / "restored" / f"{r.sample}.{ext}"
        row = {
            "group": group.name,
            "data": group.data,
            "sample": r.sample,
            "damage": r.kind,
            "template": r.sample == template,
            "before": np.nan,
            "after": np.inf if damaged else np.nan,
            "ratio": np.inf if damaged else np.nan,
            "intact_iou": 0.0 if not damaged and group.data == "silhouette" else np.nan,
            "intact_dist": np.inf if not damaged and group.data != "silhouette" else np.nan,
            "null_fraction": np.nan,
            "flags": ",".join(flags.get(r.sample, [])),
            "corr_pct": corr.get(r.sample, np.nan),
            "status": "ok" if ok else "failed",
        }
        shift = (int(r.shift_rows), int(r.shift_cols))
        if group.data == "silhouette":
            truth = mask_of(Path(r.truth))
            if damaged:
                row["before"] = 1 - iou(mask_of(Path(r.input)), truth, shift)
            if ok and out.exists():
                mask, (oy, ox) = png_mask(out)
                value = iou(mask, truth, (shift[0] - oy, shift[1] - ox))
                row["after" if damaged else "intact_iou"] = 1 - value if damaged else value
        else:
            if damaged:
                row["before"] = shape_distance(Path(r.input), Path(r.truth))
            if ok and out.exists():
                dist = shape_distance(out, Path(r.truth if damaged else r.input))
                row["after" if damaged else "intact_dist"] = dist
        if r.sample in nulls:
            row["null_fraction"] = nulls[r.sample][0]
        if ok and out.exists():
            row["null_fraction"] = 1 - float(
                load(res / "restored" / f"{r.sample}.npz")["observed"].mean()
            )
            if damaged:
                row["ratio"] = row["after"] / row["before"] if row["before"] > 0 else np.inf
        elif ok:
            row["status"] = "missing output"
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------ tables


def fmt(v, pct=False, digits=3) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "-"
    if np.isinf(v):
        return "inf"
    return f"{100 * v:.2f}" if pct else f"{v:.{digits}g}"


def class_table(rows: pd.DataFrame, runs: dict) -> pd.DataFrame:
    """Per-class aggregates (one row per group, failed groups included)."""
    out = []
    for name, g in rows.groupby("group", sort=False):
        dmg, intact = g[g["damage"] != "intact"], g[g["damage"] == "intact"]
        sil = g["data"].iloc[0] == "silhouette"
        pct = not sil
        rec = {
            "group": name,
            "data": g["data"].iloc[0],
            "metric": "1-IoU" if sil else "d/RMS %",
            "n": len(g),
            "damaged": len(dmg),
            "before mean": fmt(dmg["before"].mean(), pct),
            "before med": fmt(dmg["before"].median(), pct),
            "after mean": fmt(dmg["after"].mean(), pct),
            "after med": fmt(dmg["after"].median(), pct),
        }
        for kind in KINDS:
            k = dmg[dmg["damage"] == kind]
            rec[f"ratio {kind}"] = fmt(k["ratio"].mean()) if len(k) else ""
        rec["ratio mean"] = fmt(dmg["ratio"].mean())
        rec["ratio med"] = fmt(dmg["ratio"].median())
        if sil:
            rec["intact"] = (
                f"IoU min {fmt(intact['intact_iou'].min())} / med "
                f"{fmt(intact['intact_iou'].median())}"
            )
        else:
            rec["intact"] = (
                f"max {fmt(intact['intact_dist'].max(), True)} / med "
                f"{fmt(intact['intact_dist'].median(), True)} %"
            )
        rec["intact null %"] = fmt(intact["null_fraction"].mean(), True)
        rec["flagged"] = int((g["flags"].fillna("") != "").sum())  # NaN: read back from a TSV
        tpl = g[g["template"]]
        rec["template"] = (
            f"{tpl['sample'].iloc[0]}{'*' if tpl['damage'].iloc[0] != 'intact' else ''}"
            if len(tpl)
            else "-"
        )
        other = g[(g["damage"] == "intact") & ~g["template"]]
        rec["corr %"] = fmt(other["corr_pct"].mean(), digits=3)
        run = runs[name]
        rec["s"] = f"{run['seconds']:.0f}"
        rec["status"] = "ok" if run["rc"] == 0 else f"FAILED ({run['rc']})"
        out.append(rec)
    return pd.DataFrame(out)


def targets(rows: pd.DataFrame, runs: dict) -> list[tuple[str, str, bool]]:
    """(target, measured value, pass) for each target of issue 8."""
    dmg = rows[rows["damage"] != "intact"]
    per_class = dmg.groupby("group")["ratio"].mean()
    failed_runs = [g for g, r in runs.items() if r["rc"] != 0]
    worse = sorted(set(per_class[~(per_class <= 1)].index) | set(failed_runs))
    n_classes = rows["group"].nunique()
    med = float(dmg["ratio"].median())
    sil = rows[(rows["damage"] == "intact") & (rows["data"] == "silhouette")]["intact_iou"]
    geo = rows[(rows["damage"] == "intact") & rows["data"].isin(["contour", "mesh"])]
    geo = geo["intact_dist"]
    cloud = rows[(rows["data"] == "cloud") & (rows["damage"] == "intact") & ~rows["template"]]
    cloud = cloud["corr_pct"].dropna()
    cloud_runs = [r for g, r in runs.items() if g == "faces-cloud"]
    corr_ok = bool(len(cloud)) and all(r["rc"] == 0 for r in cloud_runs)
    corr = float(cloud.mean()) if corr_ok else np.inf
    out = [
        (
            "1. no class restored worse than its damaged input (class mean ratio <= 1)",
            f"{len(worse)} of {n_classes} classes fail"
            + (f": {', '.join(worse)}" if worse else ""),
            not worse,
        ),
        (
            f"2. median ratio restored/damaged <= {RATIO_TARGET}",
            f"{med:.3g} over {len(dmg)} damaged samples",
            med <= RATIO_TARGET,
        ),
    ]
    if len(sil):
        frac = float((sil >= IOU_TARGET).mean())
        out.append(
            (
                f"3a. intact silhouettes IoU >= {IOU_TARGET} against their inputs",
                f"{100 * frac:.1f} % of {len(sil)} meet it, min IoU {sil.min():.3f}",
                frac == 1.0,
            )
        )
    if len(geo):
        frac = float((geo <= DIST_TARGET).mean())
        out.append(
            (
                f"3b. intact contours and meshes within {100 * DIST_TARGET:g} % of the RMS radius",
                f"{100 * frac:.1f} % of {len(geo)} meet it, max {fmt(geo.max(), True)} %",
                frac == 1.0,
            )
        )
    if cloud_runs:
        out.append(
            (
                f"4. point-cloud correspondence on the faces < {CORR_TARGET} % of the RMS radius",
                f"{fmt(corr, digits=3)} % (mean over {len(cloud)} intact non-template faces)",
                corr < CORR_TARGET,
            )
        )
    out.append(
        ("5. demos vs README", "not computed here: checked by the demos' own commands", None)
    )
    return out


def markdown_table(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(str(v) for v in rec) + " |" for rec in df.itertuples(index=False)]
    return "\n".join(lines)


def git_commit(path: Path) -> str:
    def git(*a):
        return subprocess.run(
            ["git", "-C", str(path), *a], capture_output=True, text=True, check=False
        ).stdout.strip()

    commit = git("rev-parse", "HEAD") or "unknown"
    return commit + (" (with uncommitted changes)" if git("status", "--porcelain") else "")


def machine() -> str:
    cpu = platform.processor() or "?"
    try:
        text = Path("/proc/cpuinfo").read_text()
        cpu = re.search(r"model name\s*:\s*(.*)", text).group(1)
    except (OSError, AttributeError):
        pass
    return f"{platform.node()}, {os.cpu_count()} CPUs ({cpu}), Python {platform.python_version()}"


def packages() -> str:
    """Versions of the numerical dependencies and the BLAS in use: thresholded decisions can
    flip between installs and machines on last-digit differences, so a report names both."""
    from importlib import metadata

    names = ["numpy", "scipy", "scikit-learn", "open3d", "pymeshlab", "snakemake", "pandas"]
    found = []
    for name in names:
        try:
            found.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            found.append(f"{name} absent")
    try:
        from threadpoolctl import threadpool_info

        found += [
            f"{lib['internal_api']} {lib['version']} ({lib.get('architecture') or '?'})"
            for lib in threadpool_info()
            if lib.get("user_api") == "blas"
        ]
    except ImportError:
        found.append("BLAS unknown")
    return ", ".join(found)


def write_results(path: Path, rows: pd.DataFrame, runs: dict, info: dict, notes: dict) -> None:
    """The Markdown report and, beside it, the TSV of every per-sample row."""
    rows.to_csv(path.with_suffix(".tsv"), sep="\t", index=False, float_format="%.6g")
    dmg = rows[rows["damage"] != "intact"]
    lines = [
        "# Generalization benchmark (issue 8)",
        "",
        "Written by `benchmarks/bench_generalization.py` (protocol and metrics in its "
        "docstring); per-sample rows in "
        f"`{path.with_suffix('.tsv').name}`.",
        "",
        f"- command: `{info['command']}`",
        f"- date: {info['date']}; total time {info['total'] / 60:.1f} min",
        *(
            [f"- tables re-evaluated from the kept outputs: `{info['evaluated']}`"]
            if "evaluated" in info
            else []
        ),
        *(
            [
                "- per-sample stages (normalize ... match) kept from: "
                f"`{info.get('first_run', '?')}`;"
                f" `{info['rerun_from']}` and every stage after it rerun by this command"
                " (`--rerun-from`; times are of the rerun)"
            ]
            if info.get("rerun_from")
            else []
        ),
        f"- machine: {info['machine']}",
        f"- packages: {info.get('packages', 'not recorded')}",
        f"- workflow: `{info['workflow']}` at commit {info['commit']}",
        f"- library imported by the jobs: `{info['library']}`",
        f"- benchmark: commit {info['bench_commit']}, its own library (damage, metrics) "
        f"`{info.get('bench_library', '?')}`, seed {info['seed']}, `--cores {info['cores']}`",
        "- config of every group: `samples:` only"
        + (
            f", plus --set {info['sets']} (DEV RUN, not the reported setting)"
            if info["sets"]
            else ""
        ),
        f"- damage: fraction {FRACTION_2D} (2D) / {FRACTION_3D} (3D); faces-cloud noise "
        f"{100 * CLOUD_NOISE:g} % of the RMS radius per coordinate",
        "",
        "Protocol in short: every group runs the public workflow with a config holding only "
        "`samples:`. In each group but `k99-*` a seeded permutation picks the damaged samples, "
        "one per kind (gap = `cut`, bite = `bite`, refill = `smooth` of "
        "`intrashape.damage.damage_shape`) in groups of at most 15 samples, two per kind above; "
        "the damaged copy replaces the sample in the sheet and the original is the truth. "
        "`k99-*` groups hold real occluded images instead (`occlusion`), their intact original "
        "left out of the group. Silhouettes are scored by 1 - IoU, contours, meshes and clouds "
        "by the symmetric surface distance over the original's RMS radius; ratio = after / "
        "before. A failed group counts as after = inf (IoU 0) for every sample.",
        "",
        "## Targets",
        "",
        "| target | measured | pass |",
        "|---|---|---|",
    ]
    for name, value, passed in targets(rows, runs):
        mark = "-" if passed is None else ("PASS" if passed else "FAIL")
        lines.append(f"| {name} | {value} | {mark} |")
    summary = " ; ".join(
        f"[{n.split('.')[0]}] {'-' if p is None else ('PASS' if p else 'FAIL')}"
        for n, _, p in targets(rows, runs)
    )
    lines += ["", f"Summary: {summary}", "", "Median ratio restored/damaged per damage kind:", ""]
    for kind in KINDS:
        k = dmg[dmg["damage"] == kind]["ratio"]
        if len(k):
            lines.append(
                f"- {kind}: {fmt(k.median())} over {len(k)} samples "
                f"({int((k < 1).sum())} improved, {int((k >= 1).sum())} not)"
            )
    lines += [
        "",
        "## Per class",
        "",
        "before / after: damaged samples (mean, median) in the group's metric; ratio: after / "
        "before per damaged sample, averaged per kind; intact: output vs own input; intact "
        "null %: template points marked null on intact samples; template: the template the "
        "workflow chose (`*` = a damaged sample); corr %: faces only, mean error of intact "
        "samples' matched points to their true homologues.",
        "",
        markdown_table(class_table(rows, runs)),
        "",
    ]
    failed = {g: r for g, r in runs.items() if r["rc"] != 0}
    lines += ["## Failures", ""]
    lines += [f"- {g} (rc {r['rc']}): {r.get('error', '')}" for g, r in failed.items()] or ["none"]
    broken = {g: r["eval_error"] for g, r in runs.items() if "eval_error" in r}
    if broken:
        lines += ["", "BENCHMARK ERRORS (groups missing from every table above):", ""]
        lines += [f"- {g}: {e}" for g, e in broken.items()]
    if any(notes.values()):
        lines += ["", "## Damage notes", ""]
        lines += [f"- {g}: {n}" for g, ns in notes.items() for n in ns]
    path.write_text("\n".join(lines) + "\n")


# ------------------------------------------------------------------------------ main


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workflow", type=Path, default=ROOT, help="checkout to run")
    parser.add_argument("--data", type=Path, default=ROOT.parent / "shared" / "data")
    parser.add_argument("--work", type=Path, default=ROOT / "benchmarks" / "out" / "generalization")
    parser.add_argument(
        "--results", type=Path, default=ROOT / "benchmarks" / "RESULTS_generalization.md"
    )
    parser.add_argument("--groups", help="comma-separated names or globs (default: all)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--cores", "--jobs", dest="cores", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=3600, help="seconds per group")
    parser.add_argument("--keep", action="store_true", help="keep each group's results/")
    parser.add_argument(
        "--evaluate-only", action="store_true", help="re-evaluate kept runs, run nothing"
    )
    parser.add_argument(
        "--rerun-from",
        metavar="RULE",
        help="reuse the kept outputs of each group (--keep) and rerun RULE and what follows "
        "(e.g. refine: score a change to the restoration without rerunning the correspondence)",
    )
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--list", action="store_true", help="list the groups and exit")
    args = parser.parse_args(argv)
    workflow, work = args.workflow.resolve(), args.work.resolve()
    groups = select(build_groups(args.data, work, args.seed), args.groups)
    if args.list:
        print("\n".join(f"{g.name}\t{g.data}\t{len(g.samples)}" for g in groups))
        return
    if args.rerun_from and args.sets:
        parser.error("--set cannot change the config of kept outputs (--rerun-from)")
    extra = parse_sets(args.sets)
    start = time.perf_counter()
    all_rows, runs, notes = [], {}, {}
    for i, group in enumerate(groups, 1):
        gdir = work / group.name
        if args.evaluate_only:
            run = json.loads((gdir / "run.json").read_text())
            if run["rc"] != 0 and run["rc"] != "timeout":
                run["error"] = error_lines((gdir / "snakemake.log").read_text(errors="replace"))
            kept = gdir / "damage_notes.txt"  # written by prepare
            notes[group.name] = kept.read_text().splitlines() if kept.exists() else []
        else:
            notes[group.name] = [] if args.rerun_from else prepare(group, gdir, args.seed)
            run = run_group(gdir, workflow, args.cores, extra, args.timeout, args.rerun_from)
        runs[group.name] = run
        try:
            rows = evaluate(group, gdir, run)
        except Exception as err:  # a benchmark bug must not cost the other groups' runs
            run["eval_error"] = f"{type(err).__name__}: {err}"
            print(f"{group.name}: evaluation failed ({run['eval_error']}); results kept")
            notes[group.name].append(f"evaluation error, rerun with --evaluate-only: {err}")
            runs[group.name] = run
            continue
        all_rows += rows
        if not args.keep and not args.evaluate_only and not args.rerun_from:
            for sub in ("results", ".snakemake"):
                shutil.rmtree(gdir / sub, ignore_errors=True)
        ratios = [r["ratio"] for r in rows if r["damage"] != "intact"]
        print(
            f"[{i}/{len(groups)}] {group.name}: rc {run['rc']}, {run['seconds']:.0f} s, "
            f"median ratio {np.median(ratios) if ratios else float('nan'):.3g}"
            + (f", {run['error']}" if "error" in run else ""),
            flush=True,
        )
    info = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "date": dt.datetime.now().isoformat(timespec="seconds"),
        "total": time.perf_counter() - start,
        "machine": machine(),
        "packages": packages(),
        "workflow": workflow,
        "commit": git_commit(workflow),
        "library": job_library(workflow, work),
        "bench_commit": git_commit(ROOT),
        "bench_library": str(Path(sys.modules["intrashape"].__file__).parent),
        "seed": args.seed,
        "cores": args.cores,
        "sets": " ".join(args.sets),
    }
    if args.rerun_from:
        info["rerun_from"] = args.rerun_from
        if (work / "info.json").exists():
            first = json.loads((work / "info.json").read_text())
            info["first_run"] = (
                first.get("first_run") or f"{first['command']} (workflow commit {first['commit']})"
            )
    if args.evaluate_only and (work / "info.json").exists():
        stored = json.loads((work / "info.json").read_text())
        info = {
            **stored,
            "library": stored.get("library", info["library"]),  # what the runs' jobs imported
            "evaluated": f"{info['command']} on {info['date']}",
        }
    else:
        (work / "info.json").write_text(json.dumps(info, indent=1, default=str))
    args.results.parent.mkdir(parents=True, exist_ok=True)
    write_results(args.results, pd.DataFrame(all_rows), runs, info, notes)
    print(f"wrote {args.results} and {args.results.with_suffix('.tsv')}")


if __name__ == "__main__":
    main()
