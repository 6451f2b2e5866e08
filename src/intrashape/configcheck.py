"""Checks of the workflow configuration at DAG build, with short messages naming the key.

:func:`check_config` runs the JSON schema itself so that a typo gives one line (the key, the
nearest valid key and where it was found) instead of Snakemake's dump of the whole schema;
:func:`check_settings` checks what the schema cannot express: settings that only make sense
together or with the sample sheet (``resolution.low <= high``, ``n_clusters`` against the
number of samples, a point-cloud template's size against ``resolution.high``).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from pathlib import Path

__all__ = ["ConfigError", "MIN_GROUP", "check_config", "check_settings"]

#: Smallest group masked RPCA restores (``intrashape.restore.MIN_GROUP``).
MIN_GROUP = 4


class ConfigError(ValueError):
    """A problem with the configuration; the message names the key and what to do."""


def _load(schema) -> dict:
    if isinstance(schema, Mapping):
        return dict(schema)
    import yaml

    with open(schema) as handle:
        return yaml.safe_load(handle)


def _key(path) -> str:
    return ".".join(str(p) for p in path) or "(top level)"


def _unknown_keys(config, schema, path=()):
    """(path, key, valid keys) of every key the schema's ``properties`` do not know."""
    if not isinstance(config, Mapping) or not isinstance(schema, Mapping):
        return
    props = schema.get("properties")
    if props is None:
        return
    for key, value in config.items():
        if key not in props:
            if schema.get("additionalProperties", True) is False:
                yield path, key, sorted(props)
        else:
            yield from _unknown_keys(value, props[key], (*path, key))


def check_config(config: Mapping, schema) -> None:
    """Validate a config against its schema with a short message.

    Parameters
    ----------
    config : mapping
        The workflow's ``config``.
    schema : str, Path or mapping
        The config schema (YAML or JSON, draft 2020-12).

    Raises
    ------
    ConfigError
        ``"config: unknown key 'resolutoin'; did you mean 'resolution'? (valid keys: ...)"``
        or ``"config key resolution.low: -1 is less than the minimum of 10 (<the key's
        description>)"``.
    """
    import jsonschema

    schema = _load(schema)
    for path, key, valid in _unknown_keys(config, schema):
        where = f"config key {_key(path)}" if path else "config"
        close = difflib.get_close_matches(str(key), valid, n=1, cutoff=0.5)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ConfigError(f"{where}: unknown key {key!r}; {hint}(valid keys: {', '.join(valid)})")
    validator = jsonschema.Draft202012Validator(schema)
    error = jsonschema.exceptions.best_match(validator.iter_errors(dict(config)))
    if error is None:
        return
    described = schema
    for part in error.absolute_path:
        props = described.get("properties", {}) if isinstance(described, dict) else {}
        described = props.get(part, {})
    about = described.get("description", "") if isinstance(described, dict) else ""
    about = f" ({' '.join(about.split())[:200]})" if about else ""
    message = error.message if len(error.message) <= 200 else error.message[:200] + "..."
    raise ConfigError(f"config key {_key(error.absolute_path)}: {message}{about}")


def check_settings(config: Mapping, sheet) -> None:
    """Settings that fail late or silently unless checked together with the sample sheet.

    Parameters
    ----------
    config : mapping
        The validated config, defaults filled in.
    sheet : intrashape.sheet.SampleSheet

    Raises
    ------
    ConfigError
        When ``resolution.low > resolution.high`` (both numbers); when ``cluster.n_clusters``
        exceeds the number of samples; when the group is of point clouds and a numeric
        ``resolution.high`` exceeds ``resolution.sample_max`` or the points of a sample that
        may be the template; with a ``group`` column, when it names fewer than 2 groups or
        ``groups.n_clusters`` exceeds them (or is null without ``groups.height``); when
        ``match.method`` is ``mls``, the sheet has landmarks and ``restore.iterations`` > 1
        (the later rounds' template is the group's mean, on which no landmark was picked).
    """
    res, clus = config["resolution"], config["cluster"]
    numbers = all(isinstance(res[k], int) for k in ("low", "high"))  # not `auto`
    if numbers and res["low"] > res["high"]:
        raise ConfigError(
            f"config key resolution.low: {res['low']} is above resolution.high "
            f"({res['high']}); the rough restoration uses the coarser template: swap them"
        )
    n = len(sheet.ids)
    if clus.get("height") is None and clus.get("n_clusters") is not None:
        if clus["n_clusters"] > n:
            raise ConfigError(
                f"config key cluster.n_clusters: {clus['n_clusters']} clusters asked of "
                f"{n} samples; set it to at most {n} (or cut by cluster.height)"
            )
    if clus["min_cluster_size"] < MIN_GROUP:
        raise ConfigError(
            f"config key cluster.min_cluster_size: {clus['min_cluster_size']} is below "
            f"{MIN_GROUP}, the smallest group masked RPCA restores; set it to {MIN_GROUP} or more"
        )
    _check_cloud_resolution(config, sheet)
    _check_groups(config.get("groups", {}), sheet)
    rounds = config["restore"]["iterations"]
    if config["match"]["method"] == "mls" and rounds > 1 and any(map(sheet.landmarks, sheet.ids)):
        raise ConfigError(
            f"config key restore.iterations: {rounds} rounds with match.method mls and the "
            "sheet's landmarks: the rounds after the first match against the group's mean, "
            "which holds no landmarks; set restore.iterations to 1 (or drop the sheet's "
            "landmarks column to match without them)"
        )


def _check_groups(groups, sheet) -> None:
    """With a `group` column: at least 2 groups, and a cut the groups can give."""
    if not sheet.has_groups:
        return
    n = len(set(sheet.groups().values()))
    if n < 2:
        raise ConfigError(
            f"sample sheet: the group column names {n} group; the groups stage clusters groups "
            f"and needs at least 2 (or drop the column)"
        )
    if groups.get("height") is None:
        k = groups.get("n_clusters")
        if k is None:
            raise ConfigError(
                "config key groups.n_clusters: null and groups.height null; give one of them"
            )
        if k > n:
            raise ConfigError(
                f"config key groups.n_clusters: {k} clusters asked of {n} groups; set it to at "
                f"most {n} (or cut by groups.height)"
            )


def _check_cloud_resolution(config, sheet) -> None:
    """A point-cloud template is sampled by farthest points: it cannot give more than it has."""
    if sheet.dim != 3:
        return
    from intrashape.io import count_points, has_faces

    high, sample_max = config["resolution"]["high"], config["resolution"]["sample_max"]
    if not isinstance(high, int):  # `auto` is at most the template's own number of points
        return
    chosen = config.get("template", "auto")
    candidates = sheet.ids if chosen == "auto" else [chosen]
    counts = {}
    for sample in candidates:
        if sample in sheet.damaged:
            continue
        path = sheet.original_path(sample)
        try:
            if not has_faces(path):
                counts[sample] = (path, count_points(path))
        except ValueError:  # a bad file: `normalize` reports it, naming sample and file
            continue
    if not counts:
        return
    if high > sample_max:
        raise ConfigError(
            f"config key resolution.high: {high} is above resolution.sample_max ({sample_max}), "
            f"and a point-cloud template is reduced to sample_max points before it is "
            f"sampled; lower resolution.high or raise resolution.sample_max"
        )
    small = {s: v for s, v in counts.items() if v[1] < high}
    if small:
        sample, (path, count) = min(small.items(), key=lambda item: item[1][1])
        what = "the template" if len(candidates) == 1 else "a sample that may be the template"
        raise ConfigError(
            f"config key resolution.high: {high} points asked of point clouds, but {what}, "
            f"{sample!r} ({Path(path)}), has {count}; lower resolution.high to at most "
            f"{count}, or set `template` to a denser sample"
        )
