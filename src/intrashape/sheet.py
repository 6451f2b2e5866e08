"""The sample sheet: reading, validation and the file each sample enters the group with.

All checks run when the workflow builds its DAG, so a bad sheet fails before any job runs, with
a message naming the sheet, the sample and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from intrashape.io import has_faces
from intrashape.sheetcheck import (
    check_required_fields,
    mixed_dimensions,
    read_sheet_table,
    row_problem,
)

#: Extensions by dimension, and the format a damaged copy is written in.
EXTENSIONS_2D = {
    ".png": "png",
    ".gif": "png",
    ".bmp": "png",
    ".tif": "png",
    ".tiff": "png",
    ".csv": "csv",
}
EXTENSIONS_3D = {".ply": "ply", ".obj": "ply", ".stl": "ply", ".off": "ply", ".xyz": "ply"}
COLUMNS = ("sample", "path", "group", "x", "y", "label", "scale", "landmarks")
MIN_SAMPLES = 4


class SheetError(ValueError):
    """A problem with the sample sheet; the message names the sheet and the sample."""


@dataclass
class SampleSheet:
    """Validated sample sheet.

    Attributes
    ----------
    table : pandas.DataFrame
        One row per sample, ``path`` made absolute.
    dim : int
        2 or 3, from the file extensions.
    damaged : list of str
        Samples replaced in the group by a synthetic damaged copy.
    template : str
        The configured template sample id; "" for ``auto`` (chosen by the group, see
        :func:`intrashape.template.consensus_template`).
    damage_mode : str
        The damage mode of the damaged copies (decides a 2D copy's format).
    """

    table: pd.DataFrame
    dim: int
    damaged: list[str] = field(default_factory=list)
    template: str = ""
    damage_mode: str = "cut"

    @property
    def ids(self) -> list[str]:
        """Sample ids in sheet order."""
        return self.table["sample"].tolist()

    @classmethod
    def from_tsv(
        cls, path, *, schema=None, damaged=(), template="auto", damage_mode="cut"
    ) -> SampleSheet:
        """Read and validate a sample sheet.

        Parameters
        ----------
        path : str or Path
            TSV with columns ``sample``, ``path`` and optionally ``group``, ``x``, ``y``,
            ``label``, ``scale``.
        schema : str, optional
            JSON schema of one row, checked with jsonschema.
        damaged : sequence of str
            Samples to replace by damaged copies.
        template : str
            ``auto`` or a sample id.
        damage_mode : str
            Config ``damage.mode`` (see :meth:`damaged_format`).

        Returns
        -------
        SampleSheet

        Raises
        ------
        SheetError
            For a missing or unreadable sheet, unknown columns, invalid or duplicate ids,
            missing files, unknown formats, mixed 2D and 3D, fewer than 4 samples, or a
            template or damaged sample that is not in the sheet.
        """
        path = Path(path)
        if not path.is_file():
            raise SheetError(f"sample sheet {path}: file not found")
        table = read_sheet_table(path)
        unknown = [c for c in table.columns if c not in COLUMNS]
        if unknown:
            raise SheetError(
                f"sample sheet {path}: unknown column(s) {unknown}; allowed: {list(COLUMNS)}"
            )
        for required in ("sample", "path"):
            if required not in table.columns:
                raise SheetError(f"sample sheet {path}: missing column {required!r}")
        check_required_fields(path, table)
        if schema is not None:
            import jsonschema
            import yaml

            with open(schema) as handle:
                row_schema = yaml.safe_load(handle)
            # One validator for all rows: jsonschema.validate re-checks the schema itself on
            # every call, which made a 1,000-row sheet cost 17 s at every DAG build (issue 12).
            validator_class = jsonschema.validators.validator_for(row_schema)
            validator_class.check_schema(row_schema)
            validator = validator_class(row_schema)
            for record in table.to_dict("records"):
                clean = {k: v for k, v in record.items() if not pd.isnull(v)}
                err = jsonschema.exceptions.best_match(validator.iter_errors(clean))
                if err is not None:  # the error jsonschema.validate would raise
                    raise SheetError(row_problem(path, clean, err.message)) from None
        duplicated = table["sample"][table["sample"].duplicated()].unique().tolist()
        if duplicated:
            raise SheetError(f"sample sheet {path}: duplicate sample id(s) {duplicated}")
        if len(table) < MIN_SAMPLES:
            raise SheetError(
                f"sample sheet {path}: {len(table)} sample(s); the method restores "
                f"a group from its low-rank structure and needs at least "
                f"{MIN_SAMPLES}"
            )
        base = path.resolve().parent
        absolute, dims = [], set()
        for sample, file in zip(table["sample"], table["path"], strict=True):
            full = Path(file) if Path(file).is_absolute() else base / file
            if not full.is_file():
                raise SheetError(f"sample sheet {path}: sample {sample!r}: file {full} not found")
            suffix = full.suffix.lower()
            if suffix in EXTENSIONS_2D:
                dims.add(2)
            elif suffix in EXTENSIONS_3D:
                dims.add(3)
            else:
                raise SheetError(
                    f"sample sheet {path}: sample {sample!r}: file {full}: unknown "
                    f"format {suffix!r}; use one of "
                    f"{sorted({**EXTENSIONS_2D, **EXTENSIONS_3D})}"
                )
            absolute.append(str(full))
        if len(dims) > 1:
            raise SheetError(mixed_dimensions(path, table["sample"], absolute))
        table = table.assign(path=absolute)
        if "landmarks" in table.columns:
            marks = []
            for sample, file in zip(table["sample"], table["landmarks"], strict=True):
                if pd.isnull(file) or not str(file).strip():
                    marks.append("")
                    continue
                full = Path(file) if Path(file).is_absolute() else base / file
                if not full.is_file():
                    raise SheetError(
                        f"sample sheet {path}: sample {sample!r}: landmark file {full} not found"
                    )
                marks.append(str(full))
            table = table.assign(landmarks=marks)
        ids = table["sample"].tolist()
        missing = [s for s in damaged if s not in ids]
        if missing:
            raise SheetError(f"config damage.samples: {missing} not in sample sheet {path}")
        sheet = cls(table, dims.pop(), list(damaged), damage_mode=damage_mode)
        if template == "auto":
            sheet.template = ""  # chosen by group consensus, by the choose_template rule
            return sheet
        if template not in ids:
            raise SheetError(f"config template: {template!r} is not a sample of {path}")
        elif template in damaged:
            raise SheetError(f"config template: {template!r} is scheduled for damage")
        else:
            sheet.template = template
        sheet._check_template_faces(path)
        return sheet

    def _check_template_faces(self, sheet_path) -> None:
        """A group of meshes needs a mesh template: restorations take its triangles."""
        if self.dim != 3:
            return
        template_file = self.original_path(self.template)
        if has_faces(template_file):
            return
        meshes = [s for s, p in zip(self.ids, self.table["path"], strict=True) if has_faces(p)]
        if meshes:
            raise SheetError(
                f"sample sheet {sheet_path}: template {self.template!r}: file {template_file} "
                f"is a point cloud with no faces, but the group holds meshes (e.g. "
                f"{meshes[0]!r}); restored meshes are exported with the template's triangles, "
                f"so choose a mesh as `template`"
            )

    def _row(self, sample):
        return self.table.loc[self.table["sample"] == sample].iloc[0]

    def original_path(self, sample) -> str:
        """The sample's file as listed in the sheet."""
        return self._row(sample)["path"]

    @property
    def restored_formats(self) -> list[str]:
        """Formats a restored sample is exported in.

        ply (3D); csv, and png when the group holds silhouette images (a png of a contour
        given as coordinates has no image size).
        """
        if self.dim == 3:
            return ["ply"]
        images = any(EXTENSIONS_2D[Path(p).suffix.lower()] == "png" for p in self.table["path"])
        return ["csv", "png"] if images else ["csv"]

    def damaged_format(self, sample) -> str:
        """Extension of the sample's damaged copy: ply (3D), csv (contour) or png (image).

        A 2D ``cut`` is always written as an ordered contour (csv) with a gap where the arc was:
        a silhouette image would close the gap along the chord, which is a smooth refill, not a
        loss (use mode ``smooth`` for that).
        """
        if self.dim == 2 and self.damage_mode == "cut":
            return "csv"
        suffix = Path(self.original_path(sample)).suffix.lower()
        return {**EXTENSIONS_2D, **EXTENSIONS_3D}[suffix]

    def group_path(self, sample, damaged_pattern: str) -> str:
        """The file the sample enters the group with: its damaged copy or the original.

        Parameters
        ----------
        sample : str
        damaged_pattern : str
            Where the workflow writes damaged copies, with ``{sample}`` and ``{ext}``
            placeholders (``rules/common.smk`` owns the path).

        Returns
        -------
        str
        """
        if sample in self.damaged:
            return damaged_pattern.format(sample=sample, ext=self.damaged_format(sample))
        return self.original_path(sample)

    def landmarks(self, sample) -> str:
        """The sample's landmark file, or "" when it has none."""
        if "landmarks" not in self.table.columns:
            return ""
        return self._row(sample)["landmarks"]

    def scale(self, sample) -> float | None:
        """Manual Eq. (8) scale override, or None."""
        if "scale" not in self.table.columns:
            return None
        value = self._row(sample)["scale"]
        return None if pd.isnull(value) else float(value)

    def column(self, name) -> np.ndarray:
        """A column as an array (empty strings for a missing optional column)."""
        if name not in self.table.columns:
            return np.array([""] * len(self.table))
        return self.table[name].fillna("").astype(str).to_numpy()

    @property
    def has_groups(self) -> bool:
        """Whether the sheet has a ``group`` column (the groups stage then runs)."""
        return "group" in self.table.columns

    def groups(self) -> dict[str, str]:
        """Sample -> group; a sample with an empty ``group`` is a group of one, named by its id."""
        return {s: g or s for s, g in zip(self.ids, self.column("group"), strict=True)}

    def group_positions(self) -> dict[str, tuple[float, float]]:
        """Group -> its (x, y) on the plan, NaN where the sheet gives none.

        Raises
        ------
        SheetError
            If two samples of one group give different positions.
        """
        out: dict[str, tuple[float, float]] = {}
        xs = self.table["x"] if "x" in self.table.columns else [np.nan] * len(self.table)
        ys = self.table["y"] if "y" in self.table.columns else [np.nan] * len(self.table)
        for (sample, group), x, y in zip(self.groups().items(), xs, ys, strict=True):
            xy = (float(x), float(y))
            if any(np.isnan(xy)):
                out.setdefault(group, (np.nan, np.nan))
                continue
            old = out.get(group)
            if old is not None and not any(np.isnan(old)) and old != xy:
                raise SheetError(
                    f"sample sheet: sample {sample} puts group {group} at {xy}, another of its "
                    f"samples at {old}; give one position per group"
                )
            out[group] = xy
        return out
