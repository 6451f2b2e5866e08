"""The verification study (Sec. 3.4.1, Figs. 7-8) and the studies of c (Sec. 3.4.2, Fig. 9).

All three run on the workflow's own high-resolution matrix, on its complete samples.
"""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd

from intrashape.artifacts import MatrixRecord, TemplateRecord
from intrashape.figures.verification import (
    plot_error_curve,
    plot_parameter_study,
    plot_verification_bars,
    plot_verification_overview,
)
from intrashape.matrix import complete_samples, point_mask, unstack
from intrashape.restore import restore_group
from intrashape.verification import METHODS, parameter_study, run_verification

__all__ = ["c_curve", "c_study", "verify"]

LOG = logging.getLogger("intrashape")


def verify(
    matrix: MatrixRecord,
    template: TemplateRecord,
    *,
    variant: str,
    excluded: list[str],
    n_originals: int,
    n_damaged: int,
    fraction: float,
    mode: str,
    c: float,
    seed: int,
    bars,
    overview,
    log=LOG,
) -> pd.DataFrame:
    """Damaged copies of the complete samples restored by each method (Figs. 7, 8).

    Parameters
    ----------
    matrix : MatrixRecord
    template : TemplateRecord
    variant : {"paper", "held_out", "isolated"}
    excluded : list of str
        Samples that may not serve as originals (the synthetically damaged ones).
    n_originals, n_damaged, fraction, mode, c, seed
        ``verify.*`` and ``restore.c``.
    bars, overview : str
        Paths of the error-bar figure and of the overview figure.
    log : logging.Logger

    Returns
    -------
    pandas.DataFrame
        The errors per damaged copy and method, copies named ``<original>~<k>``.
    """
    cols = complete_samples(matrix.observed, matrix.sample_ids, excluded, n_originals)
    names = matrix.sample_ids[cols]
    log.info("originals: %s", names.tolist())
    result = run_verification(
        unstack(matrix.D[:, cols], matrix.dim),
        n_damaged=n_damaged,
        fraction=fraction,
        mode=mode,
        c=c,
        variant=variant,
        seed=seed,
        faces=template.high_faces,
        ordered=matrix.dim == 2,
    )
    errors = result.errors.assign(
        sample=[
            f"{names[o]}~{k}"
            for o, k in zip(result.errors["original"], result.errors["copy"], strict=True)
        ],
        original=names[result.errors["original"].to_numpy()],
    )
    log.info("\n%s", result.summary().to_string())
    shown = errors[errors["method"] != "input"].replace({"method": METHOD_NAMES})
    plot_verification_bars(
        shown[["sample", "method", "error"]],
        bars,
        title=f"Verification ({variant}: {VARIANT_NOTES[variant]}): mean displacement to the truth",
        ylabel="mean displacement to the truth\n(template RMS radii)",
        xlabel="damaged copy (original ~ copy number)",
    )
    methods = [m for m in METHODS if m != "input"]
    rows = []
    for o in range(len(cols)):
        s = int(np.flatnonzero(result.data.original_index == o)[0])
        rows.append(
            [(result.originals[o], None), (result.damaged[s], result.masks[s])]
            + [(result.restorations[m][s], None) for m in methods]
        )
    plot_verification_overview(
        rows,
        overview,
        faces=template.high_faces,
        column_titles=["original (truth)", "damaged input", *(METHOD_NAMES[m] for m in methods)],
        title=f"Verification ({variant}): one damaged copy of each original, restored (Fig. 7)",
        note=(
            f"{variant}: {VARIANT_NOTES[variant]}; damaged input: a cut of verify.fraction of the"
            " points; null points: holes (meshes) or red dots on the bounding box\nall shapes"
            " in the template frame (template RMS"
            " radii); errors per copy in errors.png and errors.tsv"
        ),
    )
    return errors


METHOD_NAMES = {
    "rpca": "plain RPCA (Eq. 7)",
    "masked_rpca": "masked RPCA (Eq. 15)",
    "mean": "group mean",
    "pca": "PCA completion",
    "input": "damaged input",
}
VARIANT_NOTES = {
    "paper": "the group holds every original and copy",
    "held_out": "the copy's own original left out",
    "isolated": "own original and sibling copies left out",
}


def c_curve(
    matrix: MatrixRecord,
    *,
    c_values: list[float],
    excluded: list[str],
    n_originals: int,
    n_damaged: int,
    fraction: float,
    mode: str,
    seed: int,
    figure,
    log=LOG,
) -> pd.DataFrame:
    """Verification error against c over a grid (held-out originals): choose c from data.

    Returns
    -------
    pandas.DataFrame
        :attr:`intrashape.verification.ParameterStudy.table`; the curves are drawn to
        ``figure``.
    """
    cols = complete_samples(matrix.observed, matrix.sample_ids, excluded, n_originals)
    study = parameter_study(
        unstack(matrix.D[:, cols], matrix.dim),
        list(c_values),
        n_damaged=n_damaged,
        fraction=fraction,
        mode=mode,
        variant="held_out",  # with its own original in the group, PCA completion is exact
        seed=seed,
        ordered=matrix.dim == 2,
    )
    log.info("best c for masked RPCA: %s\n%s", study.best_c(), study.table.to_string())
    methods = ["masked_rpca", "rpca", "mean", "pca"]
    curves = study.table.pivot(index="method", columns="c", values="mean_error")
    plot_error_curve(
        list(c_values),
        curves.loc[methods, list(c_values)].to_numpy(),
        figure,
        labels=[METHOD_NAMES[m] for m in methods],
        title="Verification error against c (held-out originals)",
        ylabel="mean displacement to the truth (template RMS radii)",
    )
    return study.table


def c_study(
    matrix: MatrixRecord,
    template: TemplateRecord,
    *,
    c_values: list[float],
    tol: float,
    max_iter: int,
    figure,
    log=LOG,
) -> str:
    """The workflow's six most incomplete samples restored with several c (Fig. 9).

    Returns
    -------
    str
        The figure's path.
    """
    shown = np.argsort(-matrix.missing_fraction, kind="stable")[:6]
    restorations = []
    for c in c_values:
        result = restore_group(
            matrix.D,
            matrix.observed,
            matrix.flagged,
            c=c,
            tol=tol,
            max_iter=max_iter,
            sample_ids=matrix.sample_ids,
        )
        log.info("c = %g: %d iterations, rank %d", c, result.iterations, result.rank)
        restorations.append(unstack(result.A[:, shown], matrix.dim))
    return plot_parameter_study(
        list(c_values),
        np.array(restorations),
        figure,
        faces=template.high_faces,
        sample_ids=matrix.sample_ids[shown].tolist(),
        inputs=unstack(matrix.D[:, shown], matrix.dim),
        input_masks=point_mask(matrix.observed[:, shown], matrix.dim),
        title="The most incomplete samples restored by masked RPCA with several c (Fig. 9;"
        " lambda = c / sqrt(max(m, n)))",
    )
