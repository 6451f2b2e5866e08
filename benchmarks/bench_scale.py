"""Scale benchmark (issue 4): a 10,000-point template matched to one ~480,000-vertex scan.

Usage:
    OPENBLAS_NUM_THREADS=2 .venv/bin/python benchmarks/bench_scale.py [--seed S] [--quick]
        [--configs REDUCER:MAX_POINTS:METHOD[+METHOD],...] [--no-tracemalloc]
        [--out benchmarks/RESULTS_scale.md]

Target (issue 4): matching a 10,000-point template to one scan of about 500,000 points takes
at most 10 s and 2 GB on 2 cores. The default run (11 configurations) takes about 6 minutes on
an idle 2-core machine. A benchmark, not a test: per reduction of the scan it measures where
the time and the memory go and whether the reduction costs accuracy.

The scan: face ``f26`` of the facefuns composite faces (shared data folder, 30,204 vertices)
subdivided twice by ``trimesh.remesh.subdivide`` (478,998 vertices on the same surface; the
original vertices stay the first rows, so vertex k < 30,204 is the homologue of vertex k of
every facefuns face), moved by a seeded random similarity, noised (``--noise`` x RMS radius)
and written as a binary PLY.

The pipeline is the workflow's own stage functions (``intrashape.stages``), with the
workflow's defaults read from ``schemas/config.schema.yaml``:
- template (one-off, not in the totals): ``stages.normalize.normalize`` of ``f18`` (kept whole
  so that its vertices stay homologous to the scan's) and ``stages.template.template``;
- per configuration, in a fresh process (BLAS/OpenMP limited to ``--threads``, pinned to as
  many CPUs): read (``intrashape.io.read_shape``), normalize (``stages.normalize.normalize``,
  Eq. 8) with the configuration's reducer timed apart as reduce, align
  (``stages.align.align``), deform (``stages.match.fit_template_deformation``) and match
  (``stages.match.correspond``: both resolutions, as the workflow's ``match`` rule).
Per stage: wall and CPU time, peak resident set size (``VmHWM``, reset before every stage
through ``/proc/self/clear_refs``; it covers what pymeshlab, open3d and BLAS allocate) and the
``tracemalloc`` peak.

Reducers: ``none``; ``pymeshlab-qem`` (quadric edge collapse of the whole scan,
``intrashape.geometry.meshes.decimate_quadric``); ``open3d-qem`` (open3d quadric decimation to
2 max_points triangles); ``open3d-cluster`` (open3d vertex clustering with voxels of edge
``sqrt(area / max_points)``); ``reduce_shape`` (``intrashape.geometry.sampling.reduce_shape``,
the workflow's); ``cluster+qem`` (``reduce_shape`` to 2 max_points, then quadric collapse).

Accuracy, in template RMS radii, after the timed stages: the reduction's surface error both
ways (exact point-triangle distances, open3d ``RaycastingScene``); err10k, the distance of the
partner of each observed point of the 10,000-point template to its true homologue (the same
triangle and barycentric coordinates on ``f26``, moved like the scan without noise, carried by
the pipeline's own normalisation and alignment); null10k, the fraction left null (the scan
covers the whole template: every null point is a miss); surf10k, observed partners to the
unreduced scan surface; err30k, as err10k for the 30,204 template vertices.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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
CPD_KEYS = ("beta", "lam", "w", "sigma2", "max_iter", "max_points")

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
QUICK = (("pymeshlab-qem", 20_000, ("cpd",)), ("reduce_shape", 20_000, ("cpd",)))


# ----------------------------------------------------------------------------- helpers


def workflow_defaults(schema_path: Path = SCHEMA) -> dict:
    """The defaults of the config sections this benchmark uses, from the config schema."""
    import yaml

    schema = yaml.safe_load(schema_path.read_text())["properties"]
    out = {
        name: {k: v.get("default") for k, v in schema[name]["properties"].items()}
        for name in ("resolution", "align", "match")
    }
    out["roi"] = schema["roi"].get("default")
    return out


def proc_status_mb(field: str) -> float:
    """A ``/proc/self/status`` memory field (e.g. ``VmHWM``) in MB (NaN if absent)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def reset_peak_rss() -> bool:
    """Reset ``VmHWM`` to the current resident set size (Linux ``clear_refs`` value 5)."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def busy_cpu_seconds() -> tuple[float, float]:
    """CPU seconds the machine has been busy, and stolen by the hypervisor, since boot."""
    try:
        with open("/proc/stat") as fh:
            ticks = [int(x) for x in fh.readline().split()[1:]]
    except OSError:
        return float("nan"), float("nan")
    hz = os.sysconf("SC_CLK_TCK")
    busy = ticks[0] + ticks[1] + ticks[2] + ticks[5] + ticks[6]
    return busy / hz, (ticks[7] if len(ticks) > 7 else 0) / hz


def machine() -> str:
    """Platform, Python, CPU model, CPU count and memory, one line."""
    info = {"cpu": "", "mem": float("nan")}
    for path, key, prefix in (
        ("/proc/cpuinfo", "cpu", "model name"),
        ("/proc/meminfo", "mem", "MemTotal:"),
    ):
        try:
            line = next(x for x in Path(path).read_text().splitlines() if x.startswith(prefix))
        except (OSError, StopIteration):
            continue
        info[key] = line.split(":", 1)[1].strip() if key == "cpu" else int(line.split()[1]) / 2**20
    return (
        f"{platform.platform()}, Python {platform.python_version()}, {info['cpu']}, "
        f"{os.cpu_count()} CPUs, {info['mem']:.1f} GB RAM"
    )


def summary(values) -> dict:
    """Mean, 95th and 99th percentiles and maximum (NaN when empty)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return dict.fromkeys(("mean", "p95", "p99", "max"), float("nan"))
    p95, p99 = np.percentile(v, [95, 99])
    return {"mean": float(v.mean()), "p95": float(p95), "p99": float(p99), "max": float(v.max())}


def raycasting_scene(points, faces):
    """An open3d ``RaycastingScene`` of a triangle mesh (exact point-triangle queries)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(points.astype(np.float32)), o3d.core.Tensor(faces.astype(np.uint32))
    )
    return scene, o3d.core.Tensor


def surface_distance(query, points, faces) -> np.ndarray:
    """Exact distance of each query point to a triangle mesh."""
    scene, tensor = raycasting_scene(points, faces)
    return scene.compute_distance(tensor(query.astype(np.float32))).numpy()


def closest_barycentric(query, points, faces):
    """Triangle, barycentric coordinates and distance of each query point's closest point."""
    scene, tensor = raycasting_scene(points, faces)
    ans = scene.compute_closest_points(tensor(query.astype(np.float32)))
    tri = ans["primitive_ids"].numpy().astype(np.int64)
    uv = ans["primitive_uvs"].numpy().astype(float)
    bary = np.column_stack([1.0 - uv.sum(axis=1), uv])
    on_surface = np.einsum("nkd,nk->nd", points[faces[tri]], bary)
    if np.abs(on_surface - ans["points"].numpy()).max() > 1e-4:
        raise SystemExit("open3d barycentric convention differs from the one assumed")
    return tri, bary, np.linalg.norm(on_surface - query, axis=1)


# ----------------------------------------------------------------------------- reducers


def _open3d(points, faces):
    import open3d as o3d

    return o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(points), o3d.utility.Vector3iVector(faces.astype(np.int32))
    )


def _surface(mesh):
    from intrashape.geometry.surface import Surface

    mesh.remove_unreferenced_vertices()
    return Surface(np.asarray(mesh.vertices, float), np.asarray(mesh.triangles, np.int64))


def reduce_none(points, faces, max_points):
    """The full scan."""
    from intrashape.geometry.surface import Surface

    return Surface(points, faces)


def reduce_pymeshlab_qem(points, faces, max_points):
    """Pymeshlab quadric edge collapse of the whole mesh."""
    from intrashape.geometry.meshes import decimate_quadric

    return (
        reduce_none(points, faces, 0)
        if len(points) <= max_points
        else (decimate_quadric(points, faces, max_points))
    )


def reduce_open3d_qem(points, faces, max_points):
    """Open3d quadric decimation to ``2 max_points`` triangles."""
    mesh = _open3d(points, faces)
    return _surface(mesh.simplify_quadric_decimation(target_number_of_triangles=2 * max_points))


def reduce_open3d_cluster(points, faces, max_points):
    """Open3d vertex clustering (averaging) with voxels of edge sqrt(area / max_points)."""
    import open3d as o3d

    from intrashape.geometry.meshes import mesh_area

    out = _open3d(points, faces).simplify_vertex_clustering(
        voxel_size=float(np.sqrt(mesh_area(points, faces) / max_points)),
        contraction=o3d.geometry.SimplificationContraction.Average,
    )
    out.remove_degenerate_triangles()
    return _surface(out)


def reduce_library(points, faces, max_points):
    """``intrashape.geometry.sampling.reduce_shape``, the workflow's reducer."""
    from intrashape.geometry.sampling import reduce_shape

    return reduce_shape(points, faces, max_points)


def reduce_cluster_qem(points, faces, max_points):
    """``reduce_shape`` to ``2 max_points``, then pymeshlab's quadric edge collapse."""
    pre = reduce_library(points, faces, 2 * max_points)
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
    """Write the scan (PLY), the template record and the truth (npz) into ``folder``."""
    import trimesh
    from scipy.spatial.transform import Rotation

    from intrashape.io import read_shape
    from intrashape.normalize import rms_radius
    from intrashape.stages.normalize import normalize
    from intrashape.stages.template import template

    rng = np.random.default_rng(args.seed)
    face = read_shape(args.data / f"{args.scan}.ply", need_faces=True)
    tpl_shape = read_shape(args.data / f"{args.template}.ply", need_faces=True)
    if not np.array_equal(face.faces, tpl_shape.faces):
        raise SystemExit(f"{args.scan} and {args.template} do not share their triangles")
    n0 = len(face.points)
    t0 = time.perf_counter()
    verts, tris = trimesh.remesh.subdivide(*trimesh.remesh.subdivide(face.points, face.faces))
    t_subdivide = time.perf_counter() - t0
    if not np.array_equal(verts[:n0], face.points):
        raise SystemExit("subdivision did not keep the original vertices as the first rows")
    rot = Rotation.random(random_state=int(rng.integers(2**31))).as_matrix()
    scale, shift = float(rng.uniform(0.5, 2.0)), rng.normal(scale=100.0, size=3)
    moved = scale * verts @ rot.T + shift
    sigma = args.noise * rms_radius(moved)
    scan = moved + rng.normal(scale=sigma, size=moved.shape)
    scan_path = folder / "scan.ply"
    trimesh.Trimesh(scan, tris, process=False).export(scan_path, encoding="binary")

    # The template as the workflow's stages build it, kept whole for the homologous truth.
    t0 = time.perf_counter()
    res = defaults["resolution"]
    tpl_norm = normalize(tpl_shape, scale=None, max_points=max(res["sample_max"], n0))
    tpl = template(
        tpl_norm,
        sample=args.template,
        low=res["low"],
        high=res["high"],
        roi=defaults["roi"],
        seed=args.seed,
    )
    t_template = time.perf_counter() - t0
    tpl.save(folder / "template.npz")
    tri_id, bary, _ = closest_barycentric(tpl.high_points, tpl.points, tpl.faces)
    high = np.einsum("nkd,nk->nd", face.points[face.faces[tri_id]], bary)
    np.savez(folder / "truth.npz", high=scale * high @ rot.T + shift, vertices=moved[:n0])
    return {
        "scan_path": str(scan_path),
        "template_path": str(folder / "template.npz"),
        "truth_path": str(folder / "truth.npz"),
        "scan": f"`{args.scan}` ({n0:,} vertices) subdivided twice by trimesh "
        f"({t_subdivide:.2f} s) to {len(scan):,} vertices and {len(tris):,} triangles, random "
        f"similarity (scale {scale:.3f}), Gaussian noise {args.noise:g} x RMS radius "
        f"({sigma / scale:.3f} mm in face units), {scan_path.stat().st_size / 2**20:.1f} MB PLY",
        "template": f"`{args.template}`, {len(tpl.points):,} vertices, sampled at "
        f"{len(tpl.high_points):,} (high) and {len(tpl.low_points):,} (low) points in "
        f"{t_template:.1f} s (one-off, not in the totals); RMS radius {tpl_norm.rms_radius:.1f} mm",
    }


# ----------------------------------------------------------------------------- child process


class StageMeter:
    """Wall time, CPU time and peak memory of named stages; a stage may hold one inner stage."""

    def __init__(self, trace: bool):
        self.trace, self.stages, self.open, self.process_peak = trace, {}, [], 0.0

    def peak_so_far(self) -> float:
        """Peak resident set size of the process since it started, in MB."""
        self.process_peak = max(self.process_peak, proc_status_mb("VmHWM"))
        return self.process_peak

    @contextmanager
    def __call__(self, name: str):
        """Measure the enclosed block as stage ``name`` (an enclosing stage excludes it)."""
        if self.open:
            self.open[-1]["hwm_mb"] = proc_status_mb("VmHWM")  # the outer stage's peak so far
        if self.trace:
            tracemalloc.reset_peak()
        self.peak_so_far()
        reset_peak_rss()
        entry = {"cpu0": time.process_time(), "t0": time.perf_counter(), "inner": None}
        self.open.append(entry)
        yield
        self.open.pop()
        wall, cpu = time.perf_counter() - entry["t0"], time.process_time() - entry["cpu0"]
        inner = self.stages.get(entry["inner"], {"s": 0.0, "cpu_s": 0.0})
        self.stages[name] = {
            "s": wall - inner["s"],
            "cpu_s": cpu - inner["cpu_s"],
            "hwm_mb": entry.get("hwm_mb", proc_status_mb("VmHWM")),
            "traced_mb": tracemalloc.get_traced_memory()[1] / 2**20 if self.trace else None,
        }
        if self.open:
            self.open[-1]["inner"] = name

    def wrap(self, name: str, func):
        """``func`` measured as stage ``name`` whenever it is called."""

        def measured(*args, **kwargs):
            with self(name):
                return func(*args, **kwargs)

        return measured


def run_child(spec_path: Path) -> None:
    """Run one configuration (``--child``) through the stage functions; write JSON."""
    spec = json.loads(spec_path.read_text())
    os.sched_setaffinity(0, spec["cpus"])
    load_start = os.getloadavg()
    import open3d  # noqa: F401  (imports belong to the baseline, not to a stage)
    import pymeshlab  # noqa: F401
    import trimesh  # noqa: F401  (the PLY reader imports it on first use)
    from threadpoolctl import threadpool_info

    from intrashape.artifacts import TemplateRecord
    from intrashape.correspond import grow_null_region, match_points
    from intrashape.io import read_shape
    from intrashape.stages.align import align
    from intrashape.stages.match import correspond, fit_template_deformation
    from intrashape.stages.normalize import normalize

    d, seed = spec["defaults"], spec["seed"]
    m = d["match"]
    tpl = TemplateRecord.load(spec["template_path"])
    baseline_rss = proc_status_mb("VmRSS")
    if spec["trace"]:
        tracemalloc.start()
    meter = StageMeter(spec["trace"])
    with meter("read"):
        shape = read_shape(spec["scan_path"], need_faces=True)
    reducer = meter.wrap("reduce", REDUCERS[spec["reducer"]])
    with meter("normalize"):
        normalized = normalize(
            shape, scale=None, max_points=spec["max_points"] or len(shape.points), reduce=reducer
        )
    with meter("align"):
        aligned = align(
            normalized,
            tpl,
            sample="scan",
            seed=seed,
            **{k: d["align"][k] for k in ("estimate_scale", "trim", "max_iter", "symmetry")},
        )
    common = {"sample": "scan", "max_distance": m["max_distance"]}
    fits, matches = {}, {}
    for method in spec["methods"]:
        with meter(f"deform:{method}"):
            fits[method] = fit_template_deformation(
                tpl,
                aligned.points,
                method=method,
                deform={k: m[k] for k in CPD_KEYS},
                seed=seed,
                **common,
            )
        with meter(f"match:{method}"):
            matches[method] = correspond(
                fits[method],
                tpl,
                aligned.points,
                normalized.faces,
                alignment=aligned.transform,
                method=method,
                substitute=m["substitute"],
                null_margin=m["null_margin"],
                **common,
            )
    process_peak = meter.peak_so_far()
    if spec["trace"]:
        tracemalloc.stop()

    # ---- evaluation (not timed), in the template frame
    truth = np.load(spec["truth_path"])
    to_frame = aligned.transform.compose(normalized.transform)
    scan_norm = normalized.transform.apply(shape.points)
    true_high, true_vertices = to_frame.apply(truth["high"]), to_frame.apply(truth["vertices"])
    methods = {}
    for method, fit in fits.items():
        rec = matches[method]
        seen = rec.high_observed
        corr = match_points(
            fit(tpl.points),
            aligned.points,
            max_distance=m["max_distance"],
            sample_faces=normalized.faces,
        )
        seen30k = grow_null_region(tpl.points, corr.observed, m["null_margin"])
        methods[method] = {
            "converged": bool(fit),
            "iterations": int(fit.iterations),
            "err10k": summary(np.linalg.norm(rec.high_points - true_high, axis=1)[seen]),
            "null10k": float(1.0 - seen.mean()),
            "surf10k": summary(
                surface_distance(
                    rec.high_points[seen], aligned.transform.apply(scan_norm), shape.faces
                )
            ),
            "err30k": summary(np.linalg.norm(corr.points - true_vertices, axis=1)[seen30k]),
        }
    result = {
        "n_reduced": len(normalized.points),
        "n_reduced_faces": len(normalized.faces),
        "stages": meter.stages,
        "baseline_rss_mb": baseline_rss,
        "process_peak_mb": process_peak,
        "load_start": load_start,
        "affinity": sorted(os.sched_getaffinity(0)),
        "blas": [{k: i.get(k) for k in ("internal_api", "num_threads")} for i in threadpool_info()],
        "align_converged": aligned.converged,
        "reduction": {
            "red_to_scan": summary(surface_distance(normalized.points, scan_norm, shape.faces)),
            "scan_to_red": summary(
                surface_distance(scan_norm, normalized.points, normalized.faces)
            ),
        },
        "methods": methods,
    }
    Path(spec["result"]).write_text(json.dumps(result))


# ----------------------------------------------------------------------------- parent


def run_config(inputs, reducer, max_points, methods, args, defaults, folder, index) -> dict:
    """Run one configuration in a fresh Python process; its result or ``{"error": ...}``."""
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
    env = dict(os.environ)
    env.update(
        dict.fromkeys(
            ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"), str(args.threads)
        )
    )
    busy0, steal0 = busy_cpu_seconds()
    own0, wall0 = os.times(), time.perf_counter()
    cmd = [sys.executable, str(Path(__file__).resolve()), "--child", str(spec_path)]
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {args.timeout} s"}
    if proc.returncode != 0:
        return {"error": proc.stderr.strip().splitlines()[-1] if proc.stderr else "failed"}
    busy1, steal1 = busy_cpu_seconds()
    own1, wall = os.times(), time.perf_counter() - wall0
    result = json.loads(Path(spec["result"]).read_text())
    own = (own1.children_user + own1.children_system) - (own0.children_user + own0.children_system)
    # CPU that other processes used meanwhile, in cores (0: the configuration had the machine).
    result["others_cores"] = ((busy1 - busy0) - own) / wall
    result["steal_cores"] = (steal1 - steal0) / wall
    return result


def label(reducer: str, max_points: int) -> str:
    """Configuration label, e.g. ``reduce_shape 20k``."""
    return "none" if reducer == "none" else f"{reducer} {max_points // 1000}k"


def rows_of(results) -> list[dict]:
    """One row per (configuration, method): its stages, total time and peak memory."""
    rows = []
    for res in results:
        for method, acc in res.get("methods", {}).items():
            st = {s: res["stages"][s] for s in STAGES[:4]}
            st["deform"], st["match"] = (res["stages"][f"{s}:{method}"] for s in STAGES[4:])
            traced = [v["traced_mb"] for v in st.values() if v["traced_mb"] is not None]
            rows.append(
                {
                    "config": label(res["reducer"], res["max_points"]),
                    "method": method,
                    "res": res,
                    "acc": acc,
                    "st": st,
                    "total": sum(v["s"] for v in st.values()),
                    "cpu": sum(v["cpu_s"] for v in st.values()),
                    "peak": max(v["hwm_mb"] for v in st.values()),
                    "traced": max(traced) if traced else float("nan"),
                }
            )
    return rows


def _stage(key, fmt):
    return [(s, lambda r, s=s: format(r["st"][s][key], fmt)) for s in STAGES]


def _red(key, q, fmt=".5f"):
    return lambda r: format(r["res"]["reduction"][key][q], fmt)


def _acc(key, q=None, fmt=".4f"):
    return lambda r: format(r["acc"][key] if q is None else r["acc"][key][q], fmt)


ROW = [("configuration", lambda r: r["config"]), ("method", lambda r: r["method"])]
TIME = [
    *ROW,
    ("points after reduce", lambda r: f"{r['res']['n_reduced']:,}"),
    *_stage("s", ".2f"),
    ("total", lambda r: f"**{r['total']:.2f}**"),
    ("CPU s", lambda r: f"{r['cpu']:.1f}"),
    (f"total / {TARGET_SECONDS:g} s", lambda r: f"{r['total'] / TARGET_SECONDS:.2f}"),
    ("load at start", lambda r: f"{r['res']['load_start'][0]:.2f}"),
    ("other jobs", lambda r: f"{r['res']['others_cores']:.2f}"),
    ("steal", lambda r: f"{r['res']['steal_cores']:.2f}"),
]
MEMORY = [
    *ROW,
    ("baseline", lambda r: f"{r['res']['baseline_rss_mb']:.0f}"),
    *_stage("hwm_mb", ".0f"),
    ("peak", lambda r: f"**{r['peak']:.0f}**"),
    ("process", lambda r: f"{r['res']['process_peak_mb']:.0f}"),
    ("tracemalloc", lambda r: f"{r['traced']:.0f}"),
    (f"peak / {TARGET_MB:g} MB", lambda r: f"{r['peak'] / TARGET_MB:.2f}"),
]
ACCURACY = [
    *ROW,
    ("faces after reduce", lambda r: f"{r['res']['n_reduced_faces']:,}"),
    ("red->scan mean", _red("red_to_scan", "mean")),
    ("red->scan p99", _red("red_to_scan", "p99")),
    ("scan->red mean", _red("scan_to_red", "mean")),
    ("scan->red p99", _red("scan_to_red", "p99")),
    ("scan->red max", _red("scan_to_red", "max", ".4f")),
    ("err10k mean", _acc("err10k", "mean")),
    ("err10k p95", _acc("err10k", "p95")),
    ("null10k", _acc("null10k", fmt=".1%")),
    ("surf10k mean", _acc("surf10k", "mean", ".5f")),
    ("err30k mean", _acc("err30k", "mean")),
    ("err30k p95", _acc("err30k", "p95")),
    ("ICP converged", lambda r: "yes" if r["res"]["align_converged"] else "no"),
    (
        "deform converged",
        lambda r: f"{'yes' if r['acc']['converged'] else 'no'} ({r['acc']['iterations']} it)",
    ),
]


def md_table(columns, rows) -> list[str]:
    """A Markdown table of ``rows`` with ``columns`` = [(header, row -> cell), ...]."""
    return [
        "| " + " | ".join(h for h, _ in columns) + " |",
        "|" + "---|" * len(columns),
        *("| " + " | ".join(cell(r) for _, cell in columns) + " |" for r in rows),
    ]


def tables(results) -> str:
    """The Markdown tables of time, memory and accuracy, and the verdict on the targets."""
    rows = rows_of(results)
    out = ["### Time (s, wall clock)", "", *md_table(TIME, rows), "", "### Peak memory (MB)", ""]
    out += [
        "Per stage: VmHWM during the stage (reset before each; it includes the baseline after "
        "imports). process: VmHWM of the whole process. tracemalloc: largest Python-allocation "
        "peak of the stages.",
        "",
        *md_table(MEMORY, rows),
        "",
        "### Accuracy (units of the template's RMS radius)",
        "",
        *md_table(ACCURACY, rows),
    ]
    ok = [r for r in rows if r["total"] <= TARGET_SECONDS and r["peak"] <= TARGET_MB]
    met = ", ".join(f"{r['config']} / {r['method']}" for r in ok) or "none"
    out += ["", "### Targets", "", f"- rows meeting both targets: {met}"]
    if rows:
        best = min(rows, key=lambda r: r["total"])
        out.append(
            f"- fastest row: {best['config']} / {best['method']}, {best['total']:.2f} s, "
            f"peak {best['peak']:.0f} MB"
        )
    failed = [r for r in results if "error" in r]
    out += [f"- {label(r['reducer'], r['max_points'])}: FAILED {r['error']}" for r in failed]
    return "\n".join(out)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0, help="seed of every random step")
    parser.add_argument("--out", type=Path, default=None, help="write a Markdown report here")
    parser.add_argument("--quick", action="store_true", help="two configurations only")
    parser.add_argument("--configs", default=None, help="e.g. 'reduce_shape:20000:cpd+mls'")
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
        return run_child(args.child)
    t0, started, load = time.perf_counter(), time.strftime("%Y-%m-%d %H:%M:%S %Z"), os.getloadavg()
    defaults = workflow_defaults()
    configs = QUICK if args.quick else CONFIGS
    if args.configs:
        configs = [
            (r, int(n), tuple(m.split("+")))
            for r, n, m in (c.split(":") for c in args.configs.split(","))
        ]
    results = []
    with tempfile.TemporaryDirectory(prefix="bench_scale_") as tmp:
        inputs = build_inputs(args, defaults, Path(tmp))
        print(f"scan: {inputs['scan']}\ntemplate: {inputs['template']}", flush=True)
        for index, (reducer, max_points, methods) in enumerate(configs):
            res = run_config(inputs, reducer, max_points, methods, args, defaults, Path(tmp), index)
            res.update(reducer=reducer, max_points=max_points)
            results.append(res)
            for r in rows_of([res]):
                print(
                    f"{r['config']:>22} {r['method']}: total {r['total']:.2f} s, "
                    f"err10k {r['acc']['err10k']['mean']:.4f}",
                    flush=True,
                )
    body = tables(results)
    print("\n" + body)
    if args.out:
        args.out.write_text(
            REPORT.format(
                cmd=" ".join(sys.argv[1:]),
                threads=args.threads,
                started=started,
                wall=time.perf_counter() - t0,
                load=", ".join(f"{x:.2f}" for x in load),
                machine=machine(),
                scan=inputs["scan"],
                template=inputs["template"],
                defaults=json.dumps(defaults),
                seconds=TARGET_SECONDS,
                mb=TARGET_MB,
                body=body,
            )
        )


REPORT = """# Scale benchmark (issue 4)

Written by `benchmarks/bench_scale.py`; the protocol is in its docstring.

Command: `OPENBLAS_NUM_THREADS={threads} .venv/bin/python benchmarks/bench_scale.py {cmd}`

Started {started}; total wall time {wall:.0f} s; load average at the start {load}. Machine:
{machine}; {threads} BLAS threads per configuration. `other jobs` and `steal`: CPU taken by
other processes and by the hypervisor while the configuration ran, in cores (the machine is
shared).

Scan: {scan}.

Template: {template}.

Workflow defaults (schemas/config.schema.yaml): {defaults}.

Targets: total <= {seconds:g} s and peak <= {mb:g} MB per scan.

{body}
"""

if __name__ == "__main__":
    main()
