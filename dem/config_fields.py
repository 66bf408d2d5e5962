"""Generic validation helpers for run configs: key checking with did-you-mean, readers.

:class:`_Block` wraps one config mapping at a field path (``geometry[2].motion``): it rejects
unknown keys with a did-you-mean suggestion and reads required or defaulted numbers, integers,
quantities with units (:mod:`dem.units`), vectors, choices, strings and lists, each checked
against an optional range.  Every failure is a :class:`ConfigError` naming the field path.
The config keys themselves are documented in :mod:`dem.config`.
"""

from __future__ import annotations

import difflib
import math

from .units import (
    DIMENSIONLESS,
    DIMENSIONS,
    ConfigError,
    dimension_of,
    format_dimension,
    parse_quantity,
)

INF = math.inf
_REQ = object()  # default of a required field


# --------------------------------------------------------------------------- block helpers
def _range_text(lo, hi, lo_in, hi_in, unit=""):
    u = f" {unit}" if unit and unit != "1" else ""
    if hi == INF:
        return f"{'>=' if lo_in else '>'} {lo:g}{u}"
    if lo == -INF:
        return f"{'<=' if hi_in else '<'} {hi:g}{u}"
    return f"in {'[' if lo_in else '('}{lo:g}, {hi:g}{']' if hi_in else ')'}{u}"


def _in_range(v, lo, hi, lo_in, hi_in):
    return (v >= lo if lo_in else v > lo) and (v <= hi if hi_in else v < hi)


def _describe_dim(dim) -> str:
    d, example = dimension_of(dim)
    name = dim if isinstance(dim, str) and dim in DIMENSIONS else format_dimension(d)
    return f"a {name} such as '{example}'" if d != DIMENSIONLESS else f"a number such as {example}"


class _Block:
    """A config mapping at ``path`` whose keys must be among ``allowed``."""

    def __init__(self, data, path: str, allowed):
        if not isinstance(data, dict):
            raise ConfigError(f"field '{path}' must be a mapping of keys, got {data!r}", path)
        self.data, self.path, self.allowed = data, path, tuple(allowed)
        for k in data:
            if k not in self.allowed:
                near = difflib.get_close_matches(str(k), self.allowed, n=1, cutoff=0.6)
                hint = f"; did you mean '{near[0]}'?" if near else ""
                raise ConfigError(
                    f"unknown key '{self.sub(k)}'{hint} Allowed keys: {', '.join(self.allowed)}",
                    self.sub(k),
                )

    def sub(self, key) -> str:
        return f"{self.path}.{key}" if self.path else str(key)

    def has(self, key) -> bool:
        return key in self.data and self.data[key] is not None

    def raw(self, key, default=_REQ, what=""):
        if not self.has(key):
            if default is _REQ:
                raise ConfigError(f"field '{self.sub(key)}' is required{what}", self.sub(key))
            return default
        return self.data[key]

    def _check(self, key, v, rng, unit, shown):
        if rng and not _in_range(v, *rng):
            raise ConfigError(
                f"field '{self.sub(key)}' = {shown!r} must be {_range_text(*rng, unit)}",
                self.sub(key),
            )
        return v

    def quantity(self, key, dim, default=_REQ, rng=None, unit=""):
        if not self.has(key) and default is not _REQ:
            return default
        value = self.raw(key, default, f": {_describe_dim(dim)}")
        return self._check(key, parse_quantity(value, dim, self.sub(key)), rng, unit, value)

    def number(self, key, default=_REQ, rng=None):
        return self.quantity(key, "dimensionless", default, rng)

    def integer(self, key, default=_REQ, lo=None):
        v = self.raw(key, default)
        if v is default and default is not _REQ:
            return default
        f = parse_quantity(v, "dimensionless", self.sub(key))
        if f != int(f):
            raise ConfigError(f"field '{self.sub(key)}' = {v!r} must be an integer", self.sub(key))
        return int(self._check(key, int(f), (lo, INF, True, False) if lo is not None else None, "", v))

    def choice(self, key, choices, default=_REQ):
        v = self.raw(key, default)
        if v not in choices:
            raise ConfigError(
                f"field '{self.sub(key)}' = {v!r} must be one of: {', '.join(choices)}",
                self.sub(key),
            )
        return v

    def string(self, key, default=_REQ):
        v = self.raw(key, default)
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(f"field '{self.sub(key)}' must be a non-empty string", self.sub(key))
        return v

    def vector(self, key, dim, n=3, default=_REQ):
        v = self.raw(key, default)
        if v is default:
            return default
        if not isinstance(v, list | tuple) or len(v) != n:
            raise ConfigError(
                f"field '{self.sub(key)}' must be a list of {n} values ({dim}), got {v!r}",
                self.sub(key),
            )
        return tuple(parse_quantity(x, dim, f"{self.sub(key)}[{i}]") for i, x in enumerate(v))

    def items(self, key, default=_REQ):
        v = self.raw(key, default)
        if isinstance(v, dict) and key == "particles":
            v = [v]
        if not isinstance(v, list):
            raise ConfigError(f"field '{self.sub(key)}' must be a list, got {v!r}", self.sub(key))
        return [(f"{self.sub(key)}[{i}]", x) for i, x in enumerate(v)]
