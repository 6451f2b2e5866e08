"""Scale benchmark (issue 4): a 10,000-point template matched to one ~480,000-vertex scan.

Usage:
    OPENBLAS_NUM_THREADS=2 .venv/bin/python benchmarks/bench_scale.py [--seed S] [--quick]
        [--configs REDUCER:MAX_POINTS:METHOD[+METHOD],...] [--no-tracemalloc]
        [--out benchmarks/RESULTS_scale.md]

The default run (11 configurations) takes about 6 minutes on an idle 2-core machine.

Target (issue 4, "Scale"): matching a 10,000-point template to one scan of about 500,000
points (the paper's size) takes at most 10 s and 2 GB on 2 cores. This is a benchmark, not a
test: it measures, per reduction of the scan, where the time and the memory go and whether the
reduction costs accuracy.

The scan, built honestly from real data:
1. the facefuns composite face ``f26`` (30,204 vertices, 59,697 triangles; shared data folder
   ``facefuns_3d_composite_faces``) is subdivided twice by ``trimesh.remesh.subdivide`` (each
   edge split at its midpoint): 478,998 vertices and 955,152 triangles on the same piecewise
   flat surface. The subdivision keeps the original vertices as the first 30,204 rows (checked
   below), so vertex k < 30,204 of the scan is vertex k of ``f26``, the homologue of vertex k of
   every facefuns face;
2. a seeded random rotation, scale (0.5-2) and translation (100 mm per axis), then Gaussian
   noise of ``--noise`` (default 0.001) times the moved face's RMS radius per coordinate;
3. written as a binary PLY (float32 vertices, as trimesh writes it) into a temporary folder.
The noise-free moved positions are kept only for evaluation.

The template, built as the workflow does (``scripts/normalize.py``, ``scripts/template.py``):
face ``f18`` read with ``intrashape.io.read_shape``, normalised (Eq. 8), reduced to the
workflow's ``resolution.sample_max`` only above its 30,204 vertices (kept whole so that its
vertices stay homologous to the scan's; the workflow's default 20,000 would reduce it) and
sampled by ``intrashape.template.sample_template`` at ``resolution.high`` (10,000) and
``resolution.low`` points. This one-off step is timed separately: it is done once per study.

The pipeline for the scan, each configuration in a fresh Python process (so that the peak
resident memory is that configuration's), BLAS/OpenMP limited to ``--threads`` (default 2)
threads and the process pinned to as many CPUs; every stage timed with ``time.perf_counter``:
- read: ``intrashape.io.read_shape`` of the PLY;
- normalize: ``intrashape.normalize.normalize_points`` (Eq. 8);
- reduce: one of the reducers below to ``max_points`` (``resolution.sample_max``);
- align: ``intrashape.align.align_rigid`` to the template's normalised points with the workflow's
  ``align`` defaults;
- deform: ``intrashape.deform.fit_deformation`` with ``cpd`` and the workflow's ``match``
  defaults (beta, lam, w, sigma2, max_iter, max_points), or ``mls`` with its own defaults (as
  ``scripts/match.py`` calls it), template = the normalised template vertices;
- match: as ``scripts/match.py``: the deformation applied to the ``low`` and the ``high``
  (10,000) template points, ``intrashape.correspond.match_points`` with the scan's triangles
  (``sample_faces``) and the workflow's ``max_distance``, ``grow_null_region`` and
  ``substitute_null_points``.
Both methods share the read..align stages of one process. Memory per stage: the peak resident
set size (``VmHWM`` of ``/proc/self/status``, reset before every stage through
``/proc/self/clear_refs``), which covers what pymeshlab, open3d and BLAS allocate outside
Python, and the ``tracemalloc`` peak of Python allocations; per process also the peak from its
start (``ru_maxrss`` is reset together with ``VmHWM``, so it is not used).

Reducers:
- ``none``: the full scan;
- ``pymeshlab-qem``: pymeshlab quadric edge collapse of the whole scan (the previous
  ``reduce_shape``, copied here);
- ``open3d-qem``: open3d ``simplify_quadric_decimation`` to ``2 max_points`` triangles;
- ``open3d-cluster``: open3d ``simplify_vertex_clustering`` (averaging) with the voxel edge
  ``sqrt(area / max_points)``;
- ``reduce_shape``: ``intrashape.template.reduce_shape`` as it is now (numpy vertex clustering
  for meshes of more than 100,000 triangles, boundary vertices kept apart);
- ``cluster+qem``: ``reduce_shape`` to ``2 max_points`` and then pymeshlab's quadric edge
  collapse to ``max_points``.

Accuracy, in units of the template's RMS radius (the normalised frame; 1 unit is about 81 mm
on these faces), evaluated after the timed stages:
- reduction: distance of the reduced vertices to the unreduced scan surface and of the
  unreduced scan vertices to the reduced surface (exact point-triangle distances, open3d
  ``RaycastingScene``), mean, 99th percentile and maximum;
- err10k: |matched partner of template point t - true homologue of t| over the observed
  points of the 10,000-point template: each template point is located on ``f18`` (triangle and
  barycentric coordinates of its closest surface point), and its homologue is the same
  triangle and barycentric coordinates on ``f26``, moved like the scan (noise-free) and carried
  by the pipeline's own normalisation and alignment;
- null: fraction of the 10,000 template points left null (the scan covers the whole
  template, so every null point is a miss);
- surf10k: distance of the observed matched points to the unreduced scan surface;
- err30k: as err10k for the 30,204 template vertices (deformed and matched like the 10,000
  points, not timed), against the scan's first 30,204 vertices without noise.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from contextlib import contextmanager
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data" / "facefuns_3d_composite_faces"
SCHEMA = ROOT / "schemas" / "config.schema.yaml"
TARGET_SECONDS = 10.0
TARGET_MB = 2048.0
STAGES = ("read", "normalize", "reduce", "align", "deform", "match")

#: (reducer, max_points, deformation methods); the default run.
CONFIGS = (
    ("none", 0, ("cpd",)),
    ("pymeshlab-qem", 100_000, ("cpd",)),
    ("pymeshlab-qem", 50_000, ("cpd",)),
    ("pymeshlab-qem", 20_000, ("cpd", "mls")),
    ("open3d-qem", 20_000, ("cpd",)),
    ("open3d-cluster", 20_000, ("cpd",)),
    ("cluster+qem", 20_000, ("cpd",)),
    ("reduce_shape", 100_000, ("cpd",)),
    ("reduce_shape", 50_000, ("cpd",)),
    ("reduce_shape", 20_000, ("cpd", "mls")),
    ("reduce_shape", 10_000, ("cpd",)),
)
QUICK = (
    ("pymeshlab-qem", 20_000, ("cpd",)),
    ("reduce_shape", 20_000, ("cpd",)),
)


# ----------------------------------------------------------------------------- helpers


def workflow_defaults(schema_path: Path = SCHEMA) -> dict:
    """The workflow's defaults of the keys this benchmark uses, read from the config schema.

    Parameters
    ----------
    schema_path : Path
        ``schemas/config.schema.yaml``.

    Returns
    -------
    dict
        ``{"resolution": {...}, "align": {...}, "match": {...}, "roi": ...}``.
    """
    import yaml

    schema = yaml.safe_load(schema_path.read_text())["properties"]

    def section(name):
        return {k: v.get("default") for k, v in schema[name]["properties"].items()}

    return {
        "resolution": section("resolution"),
        "align": section("align"),
        "match": section("match"),
        "roi": schema["roi"].get("default"),
    }


def proc_status_mb(field: str) -> float:
    """A ``/proc/self/status`` memory field (e.g. ``VmHWM``, ``VmRSS``) in MB (NaN if absent).

    Parameters
    ----------
    field : str

    Returns
    -------
    float
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def reset_peak_rss() -> bool:
    """Reset ``VmHWM`` to the current resident set size (Linux ``clear_refs`` value 5).

    Returns
    -------
    bool
        Whether the reset worked; if not, per-stage peaks are cumulative.
    """
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def busy_cpu_seconds() -> tuple[float, float]:
    """CPU seconds the whole machine has spent busy, and stolen by the hypervisor, since boot.

    Returns
    -------
    busy : float
        user + nice + system + irq + softirq of ``/proc/stat`` (NaN if unreadable).
    steal : float
    """
    try:
        with open("/proc/stat") as fh:
            ticks = [int(x) for x in fh.readline().split()[1:]]
    except OSError:
        return float("nan"), float("nan")
    hz = os.sysconf("SC_CLK_TCK")
    busy = ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6]
    return busy / hz, (ticks[7] if len(ticks) > 7 else 0) / hz


def children_cpu_seconds() -> float:
    """User + system CPU seconds of this process's waited-for children."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def machine() -> dict:
    """Platform, CPU model, CPU count and memory of this machine.

    Returns
    -------
    dict
    """
    cpu = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem_gb = float("nan")
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                mem_gb = int(line.split()[1]) / 1024**2
    except OSError:
        pass
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu": cpu,
        "cpu_count": os.cpu_count(),
        "mem_gb": mem_gb,
    }


def mesh_area(points: np.ndarray, faces: np.ndarray) -> float:
    """Total triangle area.

    Parameters
    ----------
    points : (n, 3) float array
    faces : (n_faces, 3) int array

    Returns
    -------
    float
    """
    tri = points[faces]
    return float(
        0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum()
    )


# ----------------------------------------------------------------------------- reducers


def reduce_none(points, faces, max_points):
    """The full scan."""
    from intrashape.template import SampledTemplate

    return SampledTemplate(points, faces)


def reduce_pymeshlab_qem(points, faces, max_points):
    """Pymeshlab quadric edge collapse of the whole mesh (the previous ``reduce_shape``)."""
    from intrashape.template import SampledTemplate, decimate_quadric

    if len(points) <= max_points:
        return SampledTemplate(points, faces)
    return decimate_quadric(points, faces, max_points)


def _open3d_mesh(points, faces):
    import open3d as o3d

    return o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(points), o3d.utility.Vector3iVector(faces.astype(np.int32))
    )


def _from_open3d(mesh):
    from intrashape.template import SampledTemplate

    mesh.remove_unreferenced_vertices()
    return SampledTemplate(
        np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.triangles, dtype=np.int64)
    )


def reduce_open3d_qem(points, faces, max_points):
    """Open3d quadric decimation to ``2 max_points`` triangles."""
    mesh = _open3d_mesh(points, faces)
    return _from_open3d(mesh.simplify_quadric_decimation(target_number_of_triangles=2 * max_points))


def reduce_open3d_cluster(points, faces, max_points):
    """Open3d vertex clustering (vertex averaging) with voxels of edge sqrt(area / max_points)."""
    import open3d as o3d

    voxel = np.sqrt(mesh_area(points, faces) / max_points)
    mesh = _open3d_mesh(points, faces)
    out = mesh.simplify_vertex_clustering(
        voxel_size=float(voxel), contraction=o3d.geometry.SimplificationContraction.Average
    )
    out.remove_degenerate_triangles()
    return _from_open3d(out)


def reduce_library(points, faces, max_points):
    """``intrashape.template.reduce_shape`` as it is now."""
    from intrashape.template import reduce_shape

    return reduce_shape(points, faces, max_points)


def reduce_cluster_qem(points, faces, max_points):
    """``reduce_shape`` to ``2 max_points``, then pymeshlab's quadric edge collapse."""
    from intrashape.template import reduce_shape

    pre = reduce_shape(points, faces, 2 * max_points)
    return reduce_pymeshlab_qem(pre.points, pre.faces, max_points)


REDUCERS = {
    "none": reduce_none,
    "pymeshlab-qem": reduce_pymeshlab_qem,
    "open3d-qem": reduce_open3d_qem,
    "open3d-cluster": reduce_open3d_cluster,
    "reduce_shape": reduce_library,
    "cluster+qem": reduce_cluster_qem,
}


# ----------------------------------------------------------------------------- inputs


def build_inputs(args, defaults: dict, folder: Path) -> dict:
    """Write the scan (PLY), the template (npz) and the truth (npz) into ``folder``.

    Parameters
    ----------
    args : argparse.Namespace
        ``data``, ``scan``, ``template``, ``noise``, ``seed``.
    defaults : dict
        :func:`workflow_defaults`.
    folder : Path

    Returns
    -------
    dict
        Paths and a description of the scan and the template, with the times of their
        construction.
    """
    import trimesh
    from scipy.spatial.transform import Rotation

    from intrashape.io import read_shape
    from intrashape.normalize import normalize_points, rms_radius
    from intrashape.template import reduce_shape, sample_template

    rng = np.random.default_rng(args.seed)
    face = read_shape(args.data / f"{args.scan}.ply", need_faces=True)
    tpl_shape = read_shape(args.data / f"{args.template}.ply", need_faces=True)
    if not np.array_equal(face.faces, tpl_shape.faces):
        raise SystemExit(f"{args.scan} and {args.template} do not share their triangles")
    n0 = len(face.points)

    t0 = time.perf_counter()
    verts, tris = trimesh.remesh.subdivide(face.points, face.faces)
    verts, tris = trimesh.remesh.subdivide(verts, tris)
    t_subdivide = time.perf_counter() - t0
    if not np.array_equal(verts[:n0], face.points):
        raise SystemExit("subdivision did not keep the original vertices as the first rows")
    rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    scale = float(rng.uniform(0.5, 2.0))
    shift = rng.normal(scale=100.0, size=3)

    def motion(x):
        return scale * x @ rot.T + shift

    moved = motion(verts)
    sigma = args.noise * rms_radius(moved)
    scan = moved + rng.normal(scale=sigma, size=moved.shape)
    scan_path = folder / "scan.ply"
    trimesh.Trimesh(scan, tris, process=False).export(scan_path, encoding="binary")

    # Template, as scripts/normalize.py and scripts/template.py build it.
    t0 = time.perf_counter()
    tpl_norm = normalize_points(tpl_shape.points)
    # Kept whole (the workflow would reduce a template above sample_max too): its vertices must
    # stay homologous to the scan's for the error against the truth.
    keep_all = max(defaults["resolution"]["sample_max"], len(tpl_norm.points))
    tpl = reduce_shape(tpl_norm.points, tpl_shape.faces, keep_all)
    sampled = {
        res: sample_template(
            tpl.points,
            tpl.faces,
            defaults["resolution"][res],
            roi=defaults["roi"],
            seed=args.seed,
        )
        for res in ("low", "high")
    }
    t_template = time.perf_counter() - t0
    tpl_path = folder / "template.npz"
    np.savez(
        tpl_path,
        points=tpl.points,
        faces=tpl.faces,
        low_points=sampled["low"].points,
        high_points=sampled["high"].points,
    )

    # Truth: the homologue on the scan (noise-free) of every 10,000-point template point and of
    # every template vertex.
    if len(tpl.points) != n0:
        raise SystemExit("the template was reduced; its vertices are no longer homologous")
    tri_id, bary, gap = closest_barycentric(sampled["high"].points, tpl.points, tpl.faces)
    truth_path = folder / "truth.npz"
    np.savez(
        truth_path,
        high=motion(np.einsum("nkd,nk->nd", face.points[face.faces[tri_id]], bary)),
        vertices=moved[:n0],
    )
    return {
        "scan_path": str(scan_path),
        "template_path": str(tpl_path),
        "truth_path": str(truth_path),
        "scan": {
            "source": args.scan,
            "n_original": n0,
            "n_vertices": len(scan),
            "n_faces": len(tris),
            "subdivide_s": t_subdivide,
            "scale": scale,
            "noise_mm": float(sigma / scale),
            "noise_rel": args.noise,
            "ply_mb": scan_path.stat().st_size / 1024**2,
        },
        "template": {
            "source": args.template,
            "n_vertices": len(tpl.points),
            "n_high": len(sampled["high"].points),
            "n_low": len(sampled["low"].points),
            "build_s": t_template,
            "rms_mm": float(tpl_norm.rms_radius),
            "high_gap_max": float(gap.max()),
        },
    }


def closest_barycentric(query, points, faces):
    """Triangle and barycentric coordinates of the closest surface point of each query point.

    Parameters
    ----------
    query : (k, 3) float array
    points : (n, 3) float array
    faces : (n_faces, 3) int array

    Returns
    -------
    tri : (k,) int array
    bary : (k, 3) float array
    gap : (k,) float array
        Distance of each query point to its closest surface point.
    """
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(points.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32))
    )
    ans = scene.compute_closest_points(o3d.core.Tensor(query.astype(np.float32)))
    tri = ans["primitive_ids"].numpy().astype(np.int64)
    uv = ans["primitive_uvs"].numpy().astype(float)
    bary = np.column_stack([1.0 - uv.sum(axis=1), uv])
    on_surface = np.einsum("nkd,nk->nd", points[faces[tri]], bary)
    if np.abs(on_surface - ans["points"].numpy()).max() > 1e-4:
        raise SystemExit("open3d barycentric convention differs from the one assumed")
    return tri, bary, np.linalg.norm(on_surface - query, axis=1)


# ----------------------------------------------------------------------------- child process


class StageMeter:
    """Wall time, CPU time and peak memory of named stages.

    Parameters
    ----------
    trace : bool
        Also record the ``tracemalloc`` peak (tracemalloc must be running).
    """

    def __init__(self, trace: bool):
        self.trace = trace
        self.stages: dict[str, dict] = {}
        self.hwm_reset = True
        self.process_peak = 0.0

    def peak_so_far(self) -> float:
        """Peak resident set size of the process since it started, in MB."""
        self.process_peak = max(self.process_peak, proc_status_mb("VmHWM"))
        return self.process_peak

    @contextmanager
    def __call__(self, name: str):
        """Measure the enclosed block as stage ``name``."""
        if self.trace:
            tracemalloc.reset_peak()
        self.peak_so_far()  # before the reset, which also resets ru_maxrss
        self.hwm_reset &= reset_peak_rss()
        cpu0, t0 = time.process_time(), time.perf_counter()
        yield
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        self.stages[name] = {
            "s": wall,
            "cpu_s": cpu,
            "hwm_mb": proc_status_mb("VmHWM"),
            "traced_mb": tracemalloc.get_traced_memory()[1] / 1024**2 if self.trace else None,
        }


def surface_distance(query, points, faces):
    """Exact distance of each query point to a triangle mesh (open3d ``RaycastingScene``).

    Parameters
    ----------
    query : (k, 3) float array
    points : (n, 3) float array
    faces : (n_faces, 3) int array

    Returns
    -------
    (k,) float array
    """
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(points.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32))
    )
    return scene.compute_distance(o3d.core.Tensor(query.astype(np.float32))).numpy()


def summary(values) -> dict:
    """Mean, 95th and 99th percentiles and maximum of an array (NaN when empty)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"mean": float("nan"), "p95": float("nan"), "p99": float("nan"), "max": np.nan}
    return {
        "mean": float(values.mean()),
        "p95": float(np.percentile(values, 95)),
        "p99": float(np.percentile(values, 99)),
        "max": float(values.max()),
    }


def run_child(spec_path: Path) -> None:
    """Run one configuration (the ``--child`` mode) and write its result as JSON.

    Parameters
    ----------
    spec_path : Path
        JSON written by the parent: input paths, reducer, ``max_points``, methods, workflow
        defaults, seed, ``trace``, ``result`` (output path).
    """
    spec = json.loads(spec_path.read_text())
    os.sched_setaffinity(0, spec["cpus"])
    load_start = os.getloadavg()
    # Import everything first: imports are part of the baseline, not of any stage.
    import open3d  # noqa: F401
    import pymeshlab  # noqa: F401
    import trimesh  # noqa: F401
    from threadpoolctl import threadpool_info

    from intrashape.align import align_rigid
    from intrashape.correspond import grow_null_region, match_points, substitute_null_points
    from intrashape.deform import fit_deformation
    from intrashape.io import read_shape
    from intrashape.normalize import normalize_points

    defaults, seed = spec["defaults"], spec["seed"]
    match_cfg = defaults["match"]
    tpl = dict(np.load(spec["template_path"]))
    reducer = REDUCERS[spec["reducer"]]
    baseline_rss = proc_status_mb("VmRSS")
    if spec["trace"]:
        tracemalloc.start()
    meter = StageMeter(spec["trace"])
    t_all = time.perf_counter()

    with meter("read"):
        shape = read_shape(spec["scan_path"], need_faces=True)
    with meter("normalize"):
        norm = normalize_points(shape.points)
    with meter("reduce"):
        max_points = spec["max_points"] or len(norm.points)
        reduced = reducer(norm.points, shape.faces, max_points)
    with meter("align"):
        alignment = align_rigid(
            reduced.points,
            tpl["points"],
            estimate_scale=defaults["align"]["estimate_scale"],
            trim=defaults["align"]["trim"],
            max_iter=defaults["align"]["max_iter"],
            symmetry=defaults["align"]["symmetry"],
            seed=seed,
        )
        target = alignment.transform.apply(reduced.points)
    deform_keys = ("beta", "lam", "w", "sigma2", "max_iter", "max_points")
    fits, matches = {}, {}
    for method in spec["methods"]:
        options = {k: match_cfg[k] for k in deform_keys} if method == "cpd" else {}
        with meter(f"deform:{method}"):
            deformation = fit_deformation(
                method,
                tpl["points"],
                target,
                source_faces=tpl["faces"],
                seed=seed,
                **options,
            )
        with meter(f"match:{method}"):
            out = {}
            for res in ("low", "high"):
                deformed = deformation(tpl[f"{res}_points"])
                corr = match_points(
                    deformed,
                    target,
                    max_distance=match_cfg["max_distance"],
                    sample_faces=reduced.faces,
                )
                observed = grow_null_region(
                    tpl[f"{res}_points"], corr.observed, match_cfg["null_margin"]
                )
                points = substitute_null_points(
                    corr.points, observed, target, match_cfg["substitute"]
                )
                out[res] = (points, observed)
        fits[method], matches[method] = deformation, out
    t_pipeline = time.perf_counter() - t_all
    process_peak = meter.peak_so_far()
    if spec["trace"]:
        tracemalloc.stop()
    load_end = os.getloadavg()

    # ---- evaluation (not timed)
    truth = np.load(spec["truth_path"])
    to_frame = alignment.transform.compose(norm.transform)
    scan_aligned = alignment.transform.apply(norm.points)
    d_red_to_scan = surface_distance(reduced.points, norm.points, shape.faces)
    d_scan_to_red = surface_distance(norm.points, reduced.points, reduced.faces)
    true_high = to_frame.apply(truth["high"])
    true_vertices = to_frame.apply(truth["vertices"])
    methods = {}
    for method in spec["methods"]:
        points, observed = matches[method]["high"]
        err = np.linalg.norm(points - true_high, axis=1)[observed]
        surf = surface_distance(points[observed], scan_aligned, shape.faces)
        deformation = fits[method]
        corr = match_points(
            deformation(tpl["points"]),
            target,
            max_distance=match_cfg["max_distance"],
            sample_faces=reduced.faces,
        )
        seen = grow_null_region(tpl["points"], corr.observed, match_cfg["null_margin"])
        err_vertices = np.linalg.norm(corr.points - true_vertices, axis=1)[seen]
        methods[method] = {
            "converged": bool(deformation),
            "iterations": int(deformation.iterations),
            "message": deformation.message,
            "err10k": summary(err),
            "null10k": float(1.0 - observed.mean()),
            "surf10k": summary(surf),
            "err30k": summary(err_vertices),
            "null30k": float(1.0 - seen.mean()),
        }
    blas = [{k: info.get(k) for k in ("internal_api", "num_threads")} for info in threadpool_info()]
    result = {
        "reducer": spec["reducer"],
        "max_points": spec["max_points"],
        "n_reduced": len(reduced.points),
        "n_reduced_faces": len(reduced.faces),
        "stages": meter.stages,
        "hwm_reset": meter.hwm_reset,
        "pipeline_s": t_pipeline,
        "baseline_rss_mb": baseline_rss,
        "process_peak_mb": process_peak,
        "load_start": load_start,
        "load_end": load_end,
        "affinity": sorted(os.sched_getaffinity(0)),
        "blas": blas,
        "align": alignment.message,
        "align_converged": bool(alignment.converged),
        "reduction": {
            "red_to_scan": summary(d_red_to_scan),
            "scan_to_red": summary(d_scan_to_red),
        },
        "methods": methods,
    }
    Path(spec["result"]).write_text(json.dumps(result))


# ----------------------------------------------------------------------------- parent


def child_env(threads: int) -> dict:
    """Environment of a configuration's process: BLAS and OpenMP limited to ``threads``."""
    env = dict(os.environ)
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = str(threads)
    src = str(ROOT / "src")
    env["PYTHONPATH"] = src + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    return env


def run_config(inputs, reducer, max_points, methods, args, defaults, folder, index):
    """Run one configuration in a fresh Python process (pinned to ``args.threads`` CPUs).

    Returns
    -------
    dict
        The child's result, or ``{"error": ...}``.
    """
    spec = {
        **{k: inputs[k] for k in ("scan_path", "template_path", "truth_path")},
        "reducer": reducer,
        "max_points": max_points,
        "methods": list(methods),
        "defaults": defaults,
        "seed": args.seed,
        "trace": not args.no_tracemalloc,
        "result": str(folder / f"result{index}.json"),
        "cpus": sorted(os.sched_getaffinity(0))[: args.threads],
    }
    spec_path = folder / f"spec{index}.json"
    spec_path.write_text(json.dumps(spec))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(spec_path)]
    busy0, steal0 = busy_cpu_seconds()
    own0, wall0 = children_cpu_seconds(), time.perf_counter()
    try:
        proc = subprocess.run(
            cmd,
            env=child_env(args.threads),
            capture_output=True,
            text=True,
            timeout=args.timeout,
            check=False,
        )
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {args.timeout} s"}
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    busy1, steal1 = busy_cpu_seconds()
    wall = time.perf_counter() - wall0
    result = json.loads(Path(spec["result"]).read_text())
    # CPU that other processes used meanwhile, in cores (0: the configuration had the machine).
    result["others_cores"] = ((busy1 - busy0) - (children_cpu_seconds() - own0)) / wall
    result["steal_cores"] = (steal1 - steal0) / wall
    return result


def label(res: dict) -> str:
    """Configuration label, e.g. ``reduce_shape 20k``."""
    if res["reducer"] == "none":
        return "none"
    return f"{res['reducer']} {res['max_points'] // 1000}k"


def rows_of(results):
    """One row per (configuration, method): stage times and peaks, totals and ratios."""
    rows = []
    for res in results:
        if "error" in res:
            continue
        for method, acc in res["methods"].items():
            stages = {s: res["stages"][s] for s in ("read", "normalize", "reduce", "align")}
            stages["deform"] = res["stages"][f"deform:{method}"]
            stages["match"] = res["stages"][f"match:{method}"]
            total = sum(st["s"] for st in stages.values())
            peak = max(st["hwm_mb"] for st in stages.values())
            traced = [st["traced_mb"] for st in stages.values() if st["traced_mb"] is not None]
            rows.append(
                {
                    "config": label(res),
                    "method": method,
                    "n": res["n_reduced"],
                    "stages": stages,
                    "total": total,
                    "cpu": sum(st["cpu_s"] for st in stages.values()),
                    "peak": peak,
                    "traced": max(traced) if traced else float("nan"),
                    "res": res,
                    "acc": acc,
                }
            )
    return rows


def tables(results) -> str:
    """The Markdown tables of time, memory and accuracy."""
    rows = rows_of(results)
    out = [
        "### Time (s, wall clock)",
        "",
        "| configuration | method | points after reduce | "
        + " | ".join(STAGES)
        + f" | total | CPU s | total / {TARGET_SECONDS:g} s | load at start | other jobs | steal |",
        "|---|---|---|" + "---|" * (len(STAGES) + 6),
    ]
    for r in rows:
        out.append(
            f"| {r['config']} | {r['method']} | {r['n']:,} | "
            + " | ".join(f"{r['stages'][s]['s']:.2f}" for s in STAGES)
            + f" | **{r['total']:.2f}** | {r['cpu']:.1f} | {r['total'] / TARGET_SECONDS:.2f} | "
            f"{r['res']['load_start'][0]:.2f} | {r['res']['others_cores']:.2f} | "
            f"{r['res']['steal_cores']:.2f} |"
        )
    out += [
        "",
        "### Peak memory (MB)",
        "",
        "Per stage: peak resident set size of the process during the stage (VmHWM, reset before "
        "each stage; it includes the baseline after imports, which load numpy, scipy, trimesh, "
        "pymeshlab and open3d, and whatever earlier stages left allocated). peak: the largest "
        "of the row's stages. process: VmHWM of the whole process from its start to the end of "
        "the pipeline, all methods (read before every reset; ru_maxrss is reset with VmHWM on "
        "Linux, so it is not used). tracemalloc: largest Python-allocation peak of the stages.",
        "",
        "| configuration | method | baseline | "
        + " | ".join(STAGES)
        + f" | peak | process | tracemalloc | peak / {TARGET_MB:g} MB |",
        "|---|---|---|" + "---|" * (len(STAGES) + 4),
    ]
    for r in rows:
        out.append(
            f"| {r['config']} | {r['method']} | {r['res']['baseline_rss_mb']:.0f} | "
            + " | ".join(f"{r['stages'][s]['hwm_mb']:.0f}" for s in STAGES)
            + f" | **{r['peak']:.0f}** | {r['res']['process_peak_mb']:.0f} | {r['traced']:.0f} | "
            f"{r['peak'] / TARGET_MB:.2f} |"
        )
    out += [
        "",
        "### Accuracy (units of the template's RMS radius)",
        "",
        "Reduction: reduced vertices to the unreduced scan surface, and unreduced scan vertices "
        "to the reduced surface. err10k / err30k: matched partner vs true homologue, over the "
        "observed points of the 10,000-point template / the 30,204 template vertices; surf10k: "
        "observed matched points to the unreduced scan surface.",
        "",
        "| configuration | method | faces after reduce | red->scan mean | red->scan p99 | "
        "scan->red mean | scan->red p99 | scan->red max | err10k mean | err10k p95 | "
        "null10k | surf10k mean | err30k mean | err30k p95 | ICP converged | deform converged |",
        "|---|---|---|" + "---|" * 13,
    ]
    for r in rows:
        red, acc = r["res"]["reduction"], r["acc"]
        out.append(
            f"| {r['config']} | {r['method']} | {r['res']['n_reduced_faces']:,} | "
            f"{red['red_to_scan']['mean']:.5f} | {red['red_to_scan']['p99']:.5f} | "
            f"{red['scan_to_red']['mean']:.5f} | {red['scan_to_red']['p99']:.5f} | "
            f"{red['scan_to_red']['max']:.4f} | {acc['err10k']['mean']:.4f} | "
            f"{acc['err10k']['p95']:.4f} | {acc['null10k']:.1%} | {acc['surf10k']['mean']:.5f} | "
            f"{acc['err30k']['mean']:.4f} | {acc['err30k']['p95']:.4f} | "
            f"{'yes' if r['res']['align_converged'] else 'no'} | "
            f"{'yes' if acc['converged'] else 'no'} ({acc['iterations']} it) |"
        )
    errors = [f"- {label(res)}: {res['error']}" for res in results if "error" in res]
    if errors:
        out += ["", "Failed configurations:", "", *errors]
    return "\n".join(out)


def verdict(results) -> str:
    """Which rows meet the 10 s and 2 GB targets (mechanical, from the measured numbers)."""
    rows = rows_of(results)
    ok = [r for r in rows if r["total"] <= TARGET_SECONDS and r["peak"] <= TARGET_MB]
    lines = [
        f"- rows meeting both targets (total <= {TARGET_SECONDS:g} s and peak <= "
        f"{TARGET_MB:g} MB): " + (", ".join(f"{r['config']} / {r['method']}" for r in ok) or "none")
    ]
    if rows:
        fastest = min(rows, key=lambda r: r["total"])
        lines.append(
            f"- fastest row: {fastest['config']} / {fastest['method']}, "
            f"{fastest['total']:.2f} s ({fastest['total'] / TARGET_SECONDS:.2f} x target), "
            f"peak {fastest['peak']:.0f} MB"
        )
        lines.append(
            f"- largest peak memory: {max(r['peak'] for r in rows):.0f} MB "
            f"({max(r['peak'] for r in rows) / TARGET_MB:.2f} x the 2 GB target)"
        )
    return "\n".join(lines)


def parse_config(text: str) -> tuple[str, int, tuple[str, ...]]:
    """Parse ``reducer:max_points:method+method`` (see ``--configs``).

    Parameters
    ----------
    text : str

    Returns
    -------
    (str, int, tuple of str)
    """
    reducer, max_points, methods = text.split(":")
    if reducer not in REDUCERS:
        raise SystemExit(f"unknown reducer {reducer!r}; valid: {', '.join(REDUCERS)}")
    return reducer, int(max_points), tuple(methods.split("+"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of every random step")
    parser.add_argument("--out", type=Path, default=None, help="write a Markdown report here")
    parser.add_argument("--quick", action="store_true", help="two configurations only")
    parser.add_argument(
        "--configs",
        default=None,
        help="configurations instead of the default list, e.g. "
        "'reduce_shape:20000:cpd+mls,pymeshlab-qem:20000:cpd' (max_points 0: no reduction)",
    )
    parser.add_argument("--data", type=Path, default=DATA, help="facefuns composite faces")
    parser.add_argument("--scan", default="f26", help="face made into the scan")
    parser.add_argument("--template", default="f18", help="template face")
    parser.add_argument("--noise", type=float, default=0.001, help="noise / RMS radius")
    parser.add_argument(
        "--threads", type=int, default=int(os.environ.get("OPENBLAS_NUM_THREADS", 2))
    )
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per configuration")
    parser.add_argument("--no-tracemalloc", action="store_true", help="skip tracemalloc")
    parser.add_argument("--child", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        run_child(args.child)
        return

    t0 = time.perf_counter()
    info = machine()
    load_start = os.getloadavg()
    started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    defaults = workflow_defaults()
    configs = QUICK if args.quick else CONFIGS
    if args.configs:
        configs = [parse_config(c) for c in args.configs.split(",")]
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        folder = Path(tmp)
        inputs = build_inputs(args, defaults, folder)
        scan, tpl = inputs["scan"], inputs["template"]
        print(
            f"scan: {scan['source']} subdivided twice to {scan['n_vertices']:,} vertices "
            f"({scan['subdivide_s']:.2f} s); template {tpl['source']}: {tpl['n_high']:,} points "
            f"({tpl['build_s']:.1f} s); load {load_start[0]:.2f}",
            flush=True,
        )
        for index, (reducer, max_points, methods) in enumerate(configs):
            res = run_config(inputs, reducer, max_points, methods, args, defaults, folder, index)
            res.setdefault("reducer", reducer)
            res.setdefault("max_points", max_points)
            results.append(res)
            if "error" in res:
                print(f"{label(res)}: FAILED {res['error']}", flush=True)
                continue
            for method, acc in res["methods"].items():
                total = (
                    sum(
                        res["stages"][s]["s"]
                        for s in ("read", "normalize", "reduce", "align", f"deform:{method}")
                    )
                    + (res["stages"][f"match:{method}"]["s"])
                )
                print(
                    f"{label(res):>22} {method}: {res['n_reduced']:>7,} points, "
                    f"reduce {res['stages']['reduce']['s']:.2f} s, total {total:.2f} s, "
                    f"err10k {acc['err10k']['mean']:.4f}, load {res['load_start'][0]:.2f}, "
                    f"other jobs {res['others_cores']:.2f} cores",
                    flush=True,
                )
    load_end = os.getloadavg()
    wall = time.perf_counter() - t0
    body = tables(results)
    summary_lines = verdict(results)
    print()
    print(body)
    print()
    print(summary_lines)
    print(f"\nload average (1, 5, 15 min): start {load_start}, end {load_end}; wall {wall:.0f} s")
    if args.out:
        cmd = f"OPENBLAS_NUM_THREADS={args.threads} .venv/bin/python benchmarks/bench_scale.py"
        cmd += "".join(f" {a}" for a in sys.argv[1:])
        first = next((r for r in results if "error" not in r), {})
        res_d, align_d, match_d = defaults["resolution"], defaults["align"], defaults["match"]
        text = [
            "# Scale benchmark (issue 4)",
            "",
            "Written by `benchmarks/bench_scale.py`; the protocol is in its docstring.",
            "",
            f"Command: `{cmd}`",
            "",
            f"Started {started}; total wall time {wall:.0f} s.",
            "",
            f"Machine: {info['platform']}, Python {info['python']}, {info['cpu']}, "
            f"{info['cpu_count']} CPUs, {info['mem_gb']:.1f} GB RAM. Each configuration ran in "
            f"its own process with OPENBLAS/OMP/MKL_NUM_THREADS={args.threads} on CPUs "
            f"{first.get('affinity', '?')} (BLAS: {first.get('blas', '?')}).",
            "",
            f"Load average (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in load_start)} at the "
            f"start, {', '.join(f'{x:.2f}' for x in load_end)} at the end. The machine is "
            "shared: another engineer may have been running jobs at the same time. The time "
            "table gives, per configuration, the 1-minute load average at its start (the "
            "benchmark's own previous configuration adds up to about 1 to it) and `other jobs`: "
            "the CPU that all other processes used while the configuration ran, in cores "
            "(machine busy time from /proc/stat minus the configuration's own CPU time, over its "
            f"wall time; {info['cpu_count']} cores in all; a few hundredths either side of 0 is "
            "accounting noise) and `steal`: CPU taken by the hypervisor, in cores. Rows with "
            "`other jobs` or `steal` well above 0 were measured on a busy machine and may be "
            "slower than on an idle one. CPU s is the configuration's own CPU time over the six "
            "stages; above the wall time means some stage used both cores.",
            "",
            f"Scan: `{scan['source']}` ({scan['n_original']:,} vertices) subdivided twice by "
            f"trimesh ({scan['subdivide_s']:.2f} s) to {scan['n_vertices']:,} vertices and "
            f"{scan['n_faces']:,} triangles, random rotation, scale {scan['scale']:.3f} and "
            f"translation, Gaussian noise {scan['noise_rel']:g} x RMS radius "
            f"({scan['noise_mm']:.3f} mm in face units), {scan['ply_mb']:.1f} MB binary PLY.",
            "",
            f"Template: `{tpl['source']}`, {tpl['n_vertices']:,} vertices (kept whole for the "
            f"homologous truth; the workflow's sample_max {res_d['sample_max']:,} would reduce "
            "it), sampled at {tpl['n_high']:,} (high) and "
            f"{tpl['n_low']:,} (low) points by sample_template in {tpl['build_s']:.1f} s (one-off "
            f"per study, not in the per-scan totals); RMS radius {tpl['rms_mm']:.1f} mm, so 0.001 "
            f"units is about {tpl['rms_mm'] / 1000:.2f} mm.",
            "",
            "Workflow defaults (schemas/config.schema.yaml): "
            f"align estimate_scale={align_d['estimate_scale']}, symmetry={align_d['symmetry']}, "
            f"trim={align_d['trim']}, max_iter={align_d['max_iter']}; match "
            f"max_distance={match_d['max_distance']}, null_margin={match_d['null_margin']}, "
            f"substitute={match_d['substitute']}; cpd beta={match_d['beta']}, "
            f"lam={match_d['lam']}, w={match_d['w']}, sigma2={match_d['sigma2']}, "
            f"max_iter={match_d['max_iter']}, max_points={match_d['max_points']}; mls: "
            "fit_mls defaults (as scripts/match.py). The reduction target is "
            "`resolution.sample_max` (the configuration's number).",
            "",
            f"Targets: total <= {TARGET_SECONDS:g} s and peak resident memory <= "
            f"{TARGET_MB:g} MB for one scan (issue 4). Totals are the sum of the six stages: read "
            "+ normalize + reduce + align + deform + match (the match stage maps and matches "
            "both the 10,000-point and the low-resolution template, as scripts/match.py does); "
            "rows of one configuration share the read..align measurements of one process.",
            "",
            body,
            "",
            "### Targets",
            "",
            summary_lines,
            "",
        ]
        args.out.write_text("\n".join(text))


if __name__ == "__main__":
    main()
