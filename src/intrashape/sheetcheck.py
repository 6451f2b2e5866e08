"""Reading the sample-sheet TSV and the messages of its checks.

Kept apart from :mod:`intrashape.sheet` (which decides what the sheet means) so that the
parsing rules are in one place:

- a line is a comment only when it *starts* with ``#``; a ``#`` inside a field (a path such
  as ``scans/#12.ply``) is kept;
- only an empty field is missing: ``NA``, ``nan``, ``null`` or ``None`` are kept as the
  strings they are (pandas would turn them into NaN, and a sample called ``NA`` would lose
  its id).
"""

from __future__ import annotations

import io
from collections.abc import Iterable
from pathlib import Path

import pandas as pd

__all__ = ["check_required_fields", "mixed_dimensions", "read_sheet_table", "row_problem"]

_TEXT_COLUMNS = ("sample", "path", "group", "label", "landmarks")


def read_sheet_table(path: str | Path) -> pd.DataFrame:
    """The sheet's rows as a DataFrame, text columns as str, empty fields as NaN.

    Parameters
    ----------
    path : str or Path
        An existing tab-separated file.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    ValueError
        ``"sample sheet <path>: unreadable TSV (...)"`` for a file that is not UTF-8 text or
        not a table.
    """
    from intrashape.sheet import SheetError

    try:
        text = Path(path).read_text(encoding="utf-8-sig")
    except (UnicodeDecodeError, OSError) as err:
        raise SheetError(
            f"sample sheet {path}: unreadable TSV ({err}); save it as UTF-8 text"
        ) from None
    kept = "".join(
        line for line in text.splitlines(keepends=True) if not line.lstrip().startswith("#")
    )
    try:
        return pd.read_csv(
            io.StringIO(kept),
            sep="\t",
            dtype=dict.fromkeys(_TEXT_COLUMNS, str),
            keep_default_na=False,
            na_values=[""],
        )
    except (pd.errors.ParserError, pd.errors.EmptyDataError, ValueError) as err:
        raise SheetError(
            f"sample sheet {path}: unreadable TSV ({err}); it needs a header row with "
            f"`sample` and `path` and one tab-separated row per sample"
        ) from None


def mixed_dimensions(path, samples: Iterable[str], files: Iterable[str]) -> str:
    """The message for a sheet that mixes 2D and 3D files, naming the samples of each."""
    from intrashape.sheet import EXTENSIONS_2D

    two, three = [], []
    for sample, file in zip(samples, files, strict=True):
        (two if Path(file).suffix.lower() in EXTENSIONS_2D else three).append(str(sample))

    def some(names):
        return ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")

    return (
        f"sample sheet {path}: mixes 2D and 3D shapes (2D: {some(two)}; 3D: {some(three)}); "
        f"one sheet is one group of one dimension: put them in separate sheets"
    )


def check_required_fields(path, table: pd.DataFrame) -> None:
    """Raise naming the row when a row has no ``sample`` id or no ``path``."""
    from intrashape.sheet import SheetError

    for column in ("sample", "path"):
        empty = table[column].isna().to_numpy().nonzero()[0]
        if empty.size:
            k = int(empty[0])
            near = table["sample"].iloc[k] if column == "path" else None
            which = f"sample {near!r}" if isinstance(near, str) else f"data row {k + 1}"
            raise SheetError(
                f"sample sheet {path}: {which} has an empty `{column}` field; every row needs "
                f"a sample id and a path, separated by a tab"
            )


def row_problem(path, record: dict, message: str) -> str:
    """The message of a row the sheet's schema refuses, with what to do for an id."""
    sample = record.get("sample")
    hint = ""
    if "does not match" in message and isinstance(sample, str) and message.startswith(repr(sample)):
        hint = "; an id may hold only letters A-Z a-z, digits, '_', '.' and '-'"
    return f"sample sheet {path}: sample {sample!r}: {message}{hint}"
