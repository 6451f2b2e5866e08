"""Figures of the restoration (Secs. 3.3, 4.1): cluster galleries, the summary, confidence."""

from __future__ import annotations

import numpy as np
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.patches import Patch

from intrashape.figures.engine import (
    RESTORED_RGB,
    SURFACE_RGB,
    TRUTH_RGB,
    _limits,
    _panel_size,
    _save,
    _screen,
    _shape_grid,
    _wrap,
    check_view,
    damaged_flags,
    draw_shape,
    mesh_faces,
    plt,
    shape_points,
)
from intrashape.validate import check_ids, check_stack

__all__ = ["plot_cluster_gallery", "plot_confidence", "plot_restoration_summary"]


def plot_cluster_gallery(
    sample_ids,
    observed,
    masks,
    restored,
    path,
    *,
    faces=None,
    title=None,
    view: str = "front",
    max_columns: int = 12,
    null_style: str = "auto",
    damaged=None,
    truth=None,
    restored_label: str = "restored",
    restored_note: str = "the masked-RPCA restorations (Eq. 15)",
):
    """Plot the inputs and restorations of one cluster (the paper's Figs. 13-14).

    Parameters
    ----------
    sample_ids : sequence of str, length n_samples
        Column titles.
    observed : (n_samples, n_points, dim) float array
        Matched inputs (null points already substituted).
    masks : (n_samples, n_points) bool array
        True = observed; False = null (missing) point.
    restored : (n_samples, n_points, dim) float array
        Restored shapes.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Template triangles (3D meshes) shared by all samples.
    title : str or None
        Figure title.
    view : {"front", "side"}
        Projection of 3D shapes.
    max_columns : int
        Columns per row pair; more samples wrap into further (input, restored) row pairs.
    null_style : {"auto", "omit", "points", "red"}
        How null points of the inputs are shown (default: omitted on meshes, so the hole shows
        the background; red dots on contours and clouds).
    damaged : (n_samples,) bool array or None
        Samples known to be damaged copies; their column titles say so.
    truth : sequence of length n_samples of None or (points, faces), or None
        Known undamaged originals (ground truth) in the same frame as the shapes, drawn in a
        third row under the restorations; ``faces`` None for contours and clouds. A sample
        without one leaves its panel empty; no row is drawn when no sample has one.
    restored_label : str
        Row label of the restorations.
    restored_note : str
        What the restored row shows, for the note under the grid.

    Returns
    -------
    str
        The path written.

    Notes
    -----
    Top row of each pair: the columns of D with Omega (Eqs. 12-14); bottom row: the
    restorations (e.g. the columns of A, Eq. 15, or the exported repaired shapes).
    """
    obs = check_stack(observed, "observed", finite=False)
    res = check_stack(restored, "restored", finite=False)
    if res.shape != obs.shape:
        raise ValueError(f"restored has shape {res.shape} but observed has shape {obs.shape}")
    m = np.asarray(masks)
    if m.dtype != bool or m.shape != obs.shape[:2]:
        raise ValueError(
            f"masks must be a bool array of shape {obs.shape[:2]}, got {m.dtype} {m.shape}"
        )
    n, n_pts, dim = obs.shape
    if n == 0:
        raise ValueError("no samples to plot")
    ids = check_ids(sample_ids, n)
    faces = mesh_faces(faces, dim, n_pts)
    check_view(view)
    if max_columns < 1:
        raise ValueError(f"max_columns must be >= 1, got {max_columns}")
    hurt = damaged_flags(damaged, n)
    truth = _truth_panels(truth, n, dim)
    n_cols = min(n, max_columns)
    style = "omit" if null_style == "auto" and faces is not None else null_style
    if style == "omit":
        note = "holes in the inputs: null points (no partner within match.max_distance)"
    elif style == "red":
        note = "red in the inputs: null points (no partner within match.max_distance)"
    else:
        note = (
            "red dots: null points (template points with no partner within match.max_distance), "
            "drawn where D holds them: on the sample's bounding box (match.substitute)"
        )
    note += f"\n'{restored_label}' rows: {restored_note}"
    if hurt.any():
        note += "\n(damaged): a synthetically damaged copy (damage.samples) entered the group"
    if any(t is not None for t in truth):
        note += (
            "; 'truth' rows: its undamaged original, never seen by the restoration, in the same"
            " frame"
        )
    note += "\nall shapes in the template frame, in template RMS radii (one scale for all panels)"
    panels, labels, titles = [], [], []
    for start in range(0, n, n_cols):
        idx = range(start, min(start + n_cols, n))
        panels.append([(obs[j], m[j], SURFACE_RGB) for j in idx])
        panels.append([(res[j], None, RESTORED_RGB) for j in idx])
        labels += ["input", restored_label]
        titles.append(
            [
                f"{ids[j]}{' (damaged)' if hurt[j] else ''}\n{100 * (1 - m[j].mean()):.0f}% missing"
                for j in idx
            ]
        )
        titles.append([None] * len(idx))
        if any(truth[j] is not None for j in idx):
            panels.append(
                [
                    None if truth[j] is None else (*truth[j][:1], None, TRUTH_RGB, truth[j][1])
                    for j in idx
                ]
            )
            labels.append("truth")
            titles.append([None] * len(idx))
    return _shape_grid(
        panels,
        path,
        n_cols=n_cols,
        faces=faces,
        view=view,
        row_labels=labels,
        col_titles=titles,
        title=title,
        null_style=null_style,
        note=note,
    )


def _truth_panels(truth, n: int, dim: int) -> list:
    """``truth`` as a list of n entries None or (points, faces), validated."""
    if truth is None:
        return [None] * n
    truth = list(truth)
    if len(truth) != n:
        raise ValueError(f"truth must have one entry per sample ({n}), got {len(truth)}")
    out = []
    for j, t in enumerate(truth):
        if t is None:
            out.append(None)
            continue
        pts = shape_points(t[0], f"truth[{j}]", dim=dim)
        out.append((pts, mesh_faces(t[1], dim, len(pts))))
    return out


def plot_restoration_summary(
    sample_ids,
    missing_fraction,
    residual,
    flagged,
    path,
    *,
    title="Restoration summary",
    damaged=None,
    flag_meaning="flagged",
):
    """Plot, per sample, the missing fraction and the relative residual, flagged ones marked.

    Parameters
    ----------
    sample_ids : sequence of str, length n_samples
        Bar labels.
    missing_fraction : (n_samples,) float array
        Fraction of template points without a correspondence (null points), in [0, 1].
    residual : (n_samples,) float array
        Relative size of the sparse error E on the observed entries (e.g. RMS of E over the
        observed entries divided by the RMS of D).
    flagged : (n_samples,) bool array
        Samples to highlight (e.g. too much missing or a large residual); named in the title.
    path : str or path-like
        Output PNG.
    title : str
        Figure title (the flagged ids are appended).
    damaged : (n_samples,) bool array or None
        Synthetically damaged copies: their labels get a ``*``, explained in the legend.
    flag_meaning : str
        Legend text saying why a sample is flagged.

    Returns
    -------
    str
        The path written.

    Notes
    -----
    E is the sparse term of Eq. (15); the missing entries are the complement of Omega.
    """
    mf = np.asarray(missing_fraction, dtype=float)
    rs = np.asarray(residual, dtype=float)
    fl = np.asarray(flagged)
    if mf.ndim != 1 or mf.size == 0:
        raise ValueError(f"missing_fraction must be a non-empty 1D array, got shape {mf.shape}")
    n = mf.size
    if rs.shape != (n,):
        raise ValueError(f"residual must have shape ({n},) like missing_fraction, got {rs.shape}")
    if fl.shape != (n,) or fl.dtype != bool:
        raise ValueError(f"flagged must be a bool array of shape ({n},), got {fl.dtype} {fl.shape}")
    ids = check_ids(sample_ids, n)
    hurt = damaged_flags(damaged, n)
    names = [f"{s}*" if d else s for s, d in zip(ids, hurt, strict=True)]
    if np.any((mf < 0) | (mf > 1)):
        raise ValueError("missing_fraction must lie in [0, 1]")
    x = np.arange(n)
    width = float(np.clip(0.32 * n + 2.5, 6, 30))
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(width, 5.2), sharex=True, layout="constrained")
    normal, hot = "#4c78a8", "#d62728"
    colours = np.where(fl, hot, normal)
    a1.bar(x, mf, color=colours, edgecolor=np.where(fl, "black", "none"))
    a1.set_ylabel("missing fraction\n(of template points)")
    a1.set_ylim(0, max(1e-3, min(1.0, float(np.nanmax(mf)) * 1.15)))
    a2.bar(x, rs, color=colours, edgecolor=np.where(fl, "black", "none"))
    a2.set_ylabel("relative residual\n||E|| / ||D|| (unitless)")
    a2.set_ylim(0, max(1e-12, float(np.nanmax(rs))) * 1.1 if np.isfinite(rs).any() else 1)
    a2.set_xticks(x, names, rotation=90 if n > 8 or max(map(len, names)) > 6 else 0, fontsize=8)
    for t, f in zip(a2.get_xticklabels(), fl, strict=True):
        if f:
            t.set_color(hot)
            t.set_fontweight("bold")
    for ax in (a1, a2):
        ax.spines[["top", "right"]].set_visible(False)
        ax.grid(axis="y", alpha=0.3)
    flagged_ids = [ids[i] for i in np.flatnonzero(fl)]
    handles = [
        Patch(color=normal, label="ok"),
        Patch(color=hot, label=f"{flag_meaning} ({len(flagged_ids)})"),
    ]
    if hurt.any():
        handles.append(Patch(color="none", label="* synthetically damaged copy"))
    a1.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False
    )
    if flagged_ids:
        shown = ", ".join(flagged_ids[:12]) + (" ..." if len(flagged_ids) > 12 else "")
        title = f"{title}\nflagged: {shown}"
    else:
        title = f"{title}\nno sample flagged"
    fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def plot_confidence(
    points, confidence, path, *, faces=None, title=None, view: str = "front", cmap="viridis"
):
    """Plot a restored shape coloured by per-point confidence (Sec. 4.1.2).

    Parameters
    ----------
    points : (n_points, dim) float array
        Restored shape, dim 2 (contour) or 3.
    confidence : (n_points,) float array
        Confidence in [0, 1] of each restored point.
    path : str or path-like
        Output PNG.
    faces : (n_faces, 3) int array or None
        Triangles (3D); faces are coloured by the mean confidence of their vertices and
        Lambert-shaded so the shape stays readable.
    title : str or None
        Figure title.
    view : {"front", "side"}
        Projection of 3D shapes.
    cmap : str or Colormap
        Colour map of the confidence (colour bar from 0 to 1).

    Returns
    -------
    str
        The path written.

    Notes
    -----
    Confidence is high for restored points on missing entries (complement of Omega) and on
    observed entries with a large |e_ij| (Eq. 15, E).
    """
    pts = shape_points(points, "points")
    conf = np.asarray(confidence, dtype=float)
    if conf.shape != (len(pts),):
        raise ValueError(f"confidence must have shape ({len(pts)},), got {conf.shape}")
    if not np.all(np.isfinite(conf)) or conf.min() < 0 or conf.max() > 1:
        raise ValueError("confidence must be finite and lie in [0, 1]")
    faces = mesh_faces(faces, pts.shape[1], len(pts))
    check_view(view)
    limits = _limits([_screen(pts, view)])
    w, h = _panel_size(limits, height=4.2)
    if title:  # wrapped to the figure's width (about 11 characters an inch at 11 pt)
        title = _wrap(title, w + 1.2, 11.0)
    head = 0.25 + 0.2 * title.count("\n") + 0.2 if title else 0.15
    fig_h = h + head
    fig, ax = plt.subplots(figsize=(w + 1.2, fig_h))
    fig.subplots_adjust(left=0.02, right=0.8, bottom=0.02, top=1 - head / fig_h)
    norm = Normalize(0.0, 1.0)
    cm = plt.get_cmap(cmap)
    draw_shape(
        ax,
        pts,
        faces=faces,
        view=view,
        values=conf,
        cmap=cm,
        norm=norm,
        limits=limits,
        point_size=6.0,
        linewidth=1.5,
    )
    cax = fig.add_axes((0.84, 0.08, 0.035, max(0.3, 1 - head / fig_h - 0.14)))
    bar = fig.colorbar(ScalarMappable(norm=norm, cmap=cm), cax=cax)
    bar.set_label("confidence: 1 = restored position used, 0 = measurement kept", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11, y=1 - 0.08 / fig_h, va="top")
    return _save(fig, path)
