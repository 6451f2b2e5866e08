"""Logging for the rule scripts: everything to the rule's log file, errors also to stderr."""

from __future__ import annotations

import contextlib
import logging
import re
import sys
from collections.abc import Iterator

# numpy scalars print as np.str_('x') inside lists and reprs; a user should read 'x'
_NUMPY_SCALAR = re.compile(r"np\.(?:str_|bytes_|int\d*|uint\d*|float\d*|bool_?)\((.*?)\)")


def plain(message: object) -> str:
    """``str(message)`` with numpy scalar reprs (``np.str_('x')``, ``np.int64(3)``) unwrapped."""
    return _NUMPY_SCALAR.sub(r"\1", str(message))


def log_uncaught(log: logging.Logger, name: str, path: str) -> None:
    """Write any exception that ends the script to the rule's log file before exiting.

    A :class:`ValueError` (bad input; the library's messages name the sample, the file and
    what to do) is written as its message, to the log and to stderr, without a traceback.
    Any other exception (a bug, or a dependency's failure the library did not foresee) is
    written with its traceback and a pointer to the log. The script still exits with 1.
    """

    def hook(kind, exc, tb):
        if issubclass(kind, KeyboardInterrupt):
            return sys.__excepthook__(kind, exc, tb)
        if issubclass(kind, ValueError):
            log.error("%s", plain(exc))
            return None
        log.error(
            "%s failed with an unexpected %s: %s (not a known bad input; please report it with "
            "this log file, %s)",
            name,
            kind.__name__,
            plain(exc),
            path,
            exc_info=(kind, exc, tb),
        )
        return None

    sys.excepthook = hook


def rule_logger(path: str, name: str) -> logging.Logger:
    """A logger writing to ``path`` (the rule's ``log:``) and warnings/errors to stderr.

    Also installs :func:`log_uncaught`, so an exception that ends the script is in the log
    file, not only in Snakemake's stderr.

    Parameters
    ----------
    path : str
        Log file of the rule.
    name : str
        Logger name, e.g. the rule and the sample.

    Returns
    -------
    logging.Logger
    """
    logger = logging.getLogger(name)
    logger.setLevel(logging.INFO)
    logger.handlers.clear()
    to_file = logging.FileHandler(path, mode="w")
    to_file.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s"))
    to_stderr = logging.StreamHandler(sys.stderr)
    to_stderr.setLevel(logging.WARNING)
    to_stderr.setFormatter(logging.Formatter(f"{name}: %(levelname)s %(message)s"))
    logger.addHandler(to_file)
    logger.addHandler(to_stderr)
    logging.captureWarnings(True)
    log_uncaught(logger, name, path)
    return logger


@contextlib.contextmanager
def stage_errors(log: logging.Logger, context: str) -> Iterator[None]:
    """Turn a ValueError of the enclosed stage into a clean exit naming ``context``.

    Bad input (a :class:`ValueError`, e.g. a :class:`~intrashape.io.ShapeError`) is logged and
    ends the rule with ``SystemExit("<context>: <problem>")``, without a traceback.
    """
    try:
        yield
    except ValueError as err:
        log.error("%s: %s", context, plain(err))
        raise SystemExit(f"{context}: {plain(err)}") from None
