"""Figures of the correspondence (Sec. 3.2, Fig. 20): a template matched to one sample."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection
from matplotlib.lines import Line2D

from intrashape.figures.engine import (
    NULL_RGB,
    RESTORED_RGB,
    SURFACE_RGB,
    _limits,
    _panel_size,
    _save,
    _screen,
    check_view,
    draw_shape,
    mesh_faces,
    plt,
    shape_points,
)
from intrashape.validate import check_mask

__all__ = ["plot_matching"]

TEMPLATE_COLOUR = "#1f77b4"
SAMPLE_COLOUR = "#d62728"


def plot_matching(
    template,
    sample,
    partners,
    observed,
    path,
    *,
    template_faces=None,
    sample_faces=None,
    names=("template", "sample"),
    view: str = "front",
    max_lines: int = 120,
    unit: str = "template RMS radii",
    title=None,
):
    """Plot a template matched to one sample (the paper's Fig. 20).

    Parameters
    ----------
    template : (n_points, dim) float array
        The template's points (its outline in 2D, its vertices in 3D), in the template frame.
    sample : (n_sample_points, dim) float array
        The sample, rigidly aligned into the template frame.
    partners : (n_points, dim) float array
        Each template point's partner on the sample (the correspondence; null points
        substituted).
    observed : (n_points,) bool array
        False = null point (no partner on the sample).
    path : str or path-like
        Output PNG.
    template_faces, sample_faces : (n_faces, 3) int arrays or None
        Triangles of 3D meshes (template and sample).
    names : (str, str)
        Names of the template and the sample, for the panel titles.
    view : {"front", "side"}
        Projection of 3D shapes.
    max_lines : int
        At most this many correspondence lines, evenly spaced over the template's points.
    unit : str
        The unit of the coordinates, for the axis labels.
    title : str or None

    Returns
    -------
    str
        The path written.

    Notes
    -----
    Panels after Fig. 20: (a) template, (b) sample, (c) both after the rigid alignment,
    (d) the template's partners on the sample (what the data matrix D holds for this sample),
    (e) the matching: a line from template point k to its partner.
    """
    tpl = shape_points(template, "template")
    dim = tpl.shape[1]
    smp = shape_points(sample, "sample", dim=dim)
    par = shape_points(partners, "partners", dim=dim)
    if par.shape != tpl.shape:
        raise ValueError(f"partners must have the template's shape {tpl.shape}, got {par.shape}")
    obs = check_mask(observed, (len(tpl),), "observed")
    tf = mesh_faces(template_faces, dim, len(tpl))
    sf = mesh_faces(sample_faces, dim, len(smp))
    check_view(view)
    if max_lines < 1:
        raise ValueError(f"max_lines must be >= 1, got {max_lines}")
    uv_t, uv_s, uv_p = (_screen(p, view) for p in (tpl, smp, par))
    limits = _limits([uv_t, uv_s, uv_p[obs] if obs.sum() >= 2 else uv_p])
    w, h = _panel_size(limits, height=2.6)
    fig_h = h + 1.6
    fig, axes = plt.subplots(1, 5, figsize=(5 * w + 0.6, fig_h))
    fig.subplots_adjust(
        left=0.03, right=0.99, bottom=0.7 / fig_h, top=1 - 0.75 / fig_h, wspace=0.08
    )
    a, b, c, d, e = axes
    draw_shape(a, tpl, faces=tf, view=view, color=SURFACE_RGB, limits=limits)
    draw_shape(b, smp, faces=sf, view=view, color=RESTORED_RGB, limits=limits)
    for ax in (c, d, e):
        ax.set_xlim(*limits[0])
        ax.set_ylim(*(limits[1][::-1] if dim == 2 else limits[1]))  # 2D: image rows go down
        ax.set_aspect("equal")
        ax.set_axis_off()
    _outline(c, uv_t, dim, TEMPLATE_COLOUR)
    _outline(c, uv_s, dim, SAMPLE_COLOUR)
    _outline(d, uv_s, dim, SAMPLE_COLOUR, alpha=0.6)
    dot = float(np.clip(1500.0 / len(tpl), 0.8, 6.0))
    d.scatter(*uv_p[obs].T, s=dot, color=TEMPLATE_COLOUR, linewidths=0)
    d.scatter(*uv_p[~obs].T, s=8, color=NULL_RGB, linewidths=0)
    _outline(e, uv_t, dim, TEMPLATE_COLOUR, alpha=0.6)
    _outline(e, uv_s, dim, SAMPLE_COLOUR, alpha=0.6)
    picked = np.unique(np.linspace(0, len(tpl) - 1, min(max_lines, len(tpl))).round().astype(int))
    picked = picked[obs[picked]]
    segments = np.stack([uv_t[picked], uv_p[picked]], axis=1)
    e.add_collection(LineCollection(segments, colors="0.25", linewidths=0.6))
    e.scatter(*uv_p[picked].T, s=5, color="0.1", linewidths=0)
    tname, sname = names
    for ax, text in zip(
        axes,
        (
            f"(a) template {tname}",
            f"(b) sample {sname}",
            "(c) before matching:\nrigidly aligned",
            "(d) after matching:\ntemplate points on the sample",
            f"(e) matching result\n({len(picked)} of {len(tpl)} pairs)",
        ),
        strict=True,
    ):
        ax.set_title(text, fontsize=9)
    handles = [
        Line2D([], [], color=TEMPLATE_COLOUR, label=f"template ({len(tpl)} points)"),
        Line2D([], [], color=SAMPLE_COLOUR, label="sample"),
        Line2D([], [], color="0.25", linewidth=0.8, label="template point -> its partner"),
    ]
    if (~obs).any():
        handles.append(
            Line2D(
                [],
                [],
                color=NULL_RGB,
                marker="o",
                linestyle="none",
                markersize=3,
                label=f"null points ({int((~obs).sum())}): no partner, on the bounding box",
            )
        )
    fig.legend(
        handles=handles,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.25 / fig_h),
        ncol=len(handles),
        fontsize=8,
        frameon=False,
    )
    fig.text(
        0.5,
        0.08 / fig_h,
        f"all panels in the template frame, one scale ({unit}); partners from the workflow's "
        "correspondence (results/matched/{sample}.npz)",
        ha="center",
        fontsize=7,
    )
    if title:
        fig.suptitle(title, fontsize=11)
    return _save(fig, path)


def _outline(ax, uv: np.ndarray, dim: int, colour, alpha: float = 1.0) -> None:
    """A closed 2D outline as a line; the projected points of a 3D shape as dots."""
    if dim == 2:
        closed = np.vstack([uv, uv[:1]])
        ax.plot(*closed.T, color=colour, linewidth=0.9, alpha=alpha)
    else:
        ax.scatter(*uv.T, s=0.5, color=colour, alpha=0.5 * alpha, linewidths=0)
