"""Stage evaluate (Sec. 3.4.1): errors of the restored damaged samples against the truth."""

from __future__ import annotations

import logging

import pandas as pd

from intrashape.artifacts import RestoredRecord, TemplateRecord
from intrashape.evaluate import restoration_error
from intrashape.io import Shape

__all__ = ["evaluate", "input_unit"]

LOG = logging.getLogger("intrashape")


def evaluate(
    samples: list[str],
    restored: list[RestoredRecord],
    originals: list[Shape],
    damaged: list[Shape],
    template: TemplateRecord,
    log=LOG,
) -> pd.DataFrame:
    """Each damaged sample's error against its undamaged original, in input units (Sec. 3.4.1).

    Returns
    -------
    pandas.DataFrame
        One row per sample: ``sample``, the keys of
        :func:`intrashape.evaluate.restoration_error` and, last, ``unit``: the unit of its
        distances (:func:`input_unit`).
    """
    rows = []
    for sample, rec, truth, broken in zip(samples, restored, originals, damaged, strict=True):
        errors = restoration_error(
            rec.arrays(),
            truth.points,
            truth.faces,
            damaged_points=broken.points,
            damaged_faces=broken.faces,
            restored_faces=template.high_faces,
        )
        row = {"sample": sample, **errors, "unit": input_unit(truth)}
        log.info("%s", row)
        rows.append(row)
    return pd.DataFrame(rows)


def input_unit(shape: Shape) -> str:
    """The unit of distances in a shape's input coordinates.

    ``px`` for an image silhouette, else ``input units`` (the coordinates of the file: about
    mm for the demo faces).
    """
    return "px" if shape.kind == "silhouette" else "input units"
