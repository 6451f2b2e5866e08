"""Every plot of the workflow, each a function taking numpy arrays and an output path.

``engine`` draws shapes (meshes, clouds, contours, null points) and writes size-capped PNGs;
one module per family of figures builds on it: ``clustering`` (dendrogram), ``restoration``
(cluster galleries, summary, confidence), ``correspondence`` (a template matched to a sample,
Fig. 20), ``verification`` (error bars, overviews, the c study and curve), ``comparison``
(distance matrix, embeddings, Alg. 3's matrices and regions) and ``groups`` (members and
representatives, dendrogram of groups, site map; Figs. 15-17). Every public name is
importable from ``intrashape.figures``.
"""

from intrashape.figures.clustering import plot_dendrogram
from intrashape.figures.comparison import (
    plot_biclusters,
    plot_distance_matrix,
    plot_embeddings,
    plot_filter_effect,
    plot_regions,
)
from intrashape.figures.correspondence import plot_matching
from intrashape.figures.engine import draw_shape
from intrashape.figures.groups import (
    plot_group_dendrogram,
    plot_group_members,
    plot_site_map,
)
from intrashape.figures.restoration import (
    plot_cluster_gallery,
    plot_confidence,
    plot_restoration_summary,
)
from intrashape.figures.verification import (
    plot_error_curve,
    plot_parameter_study,
    plot_verification_bars,
    plot_verification_overview,
)

__all__ = [
    "draw_shape",
    "plot_biclusters",
    "plot_cluster_gallery",
    "plot_confidence",
    "plot_dendrogram",
    "plot_distance_matrix",
    "plot_embeddings",
    "plot_error_curve",
    "plot_filter_effect",
    "plot_group_dendrogram",
    "plot_group_members",
    "plot_matching",
    "plot_parameter_study",
    "plot_regions",
    "plot_restoration_summary",
    "plot_site_map",
    "plot_verification_bars",
    "plot_verification_overview",
]
