"""Measured compaction data: the file format, its reader and adapters for real instrument exports.

A data set is a folder with one sub-folder per material (``data/<set>/<material>/``), each with

- ``metadata.yaml``: ``material`` (long name), ``die_diameter`` (length), ``punch: {shape: flat |
  concave, cup_radius}`` (cup radius, a length >= D/2, for concave punches only),
  ``punch_speed`` (velocity), ``replicates`` (int >= 1), ``synthetic`` (true | false),
  ``source`` (text: where the data come from); optional ``description``, ``notes``,
  ``fill_mass``, ``fill_height``, ``true_density``, ``bulk_density``, ``composition``
  (``{component: mass fraction}``) and ``provenance`` (free mapping).  Quantities carry units
  (:mod:`dem.units`: ``10 mm``, ``0.05 m/s``); they are SI once loaded.
- ``tabletability.csv``: one row per tablet, columns ``compaction_pressure [MPa]``,
  ``tensile_strength [MPa]`` (required), ``replicate`` (int, default 1), optional
  ``solid_fraction [1]``, ``hardness [N]``, ``tablet_diameter [mm]``, ``tablet_thickness [mm]``.
- ``compressibility.csv``: one row per sample of an in-die loading curve, columns
  ``pressure [MPa]``, ``volume_reduction [1]`` (C = (V0 - V) / V0, V0 the volume when the upper
  punch first carries load) and ``replicate`` (int, default 1; one curve per replicate).

Column names are case-insensitive, spaces, ``-`` and ``_`` alike; the unit in brackets may be
any unit of the right dimension (``[kPa]``, ``[psi]`` is not known, ``[%]`` for fractions);
unknown columns are ignored.  Lines starting with ``#`` are comments.  Rows are numbered as a
spreadsheet shows them: the first line of the file is row 1 (the header, when no comment
precedes it).  Pressure must be >= 0 (> 0 for tablets) and strictly increasing within a
replicate, in file order.  Any problem raises :class:`MeasuredDataError` naming the file, the
row and the column.

:func:`from_simulator_export` turns a compaction-simulator export (time, punch forces and
displacements) into a compressibility curve; :func:`from_breaking_force` turns a tablet-tester
export (breaking force, diameter, thickness) into tensile strengths (Fell-Newton, or Pitt et
al. with a band thickness); :func:`write_tabletability` and :func:`write_compressibility` write
the format.  ``data/README.md`` documents all of it.
"""

from __future__ import annotations

import csv
import difflib
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from dem.units import DIMENSIONS, ConfigError, format_dimension, parse_quantity, parse_unit

__all__ = [
    "Compressibility",
    "MeasuredDataError",
    "MeasuredMaterial",
    "SimulatorCurve",
    "BreakingForceData",
    "Tabletability",
    "from_breaking_force",
    "from_simulator_export",
    "interp_nan",
    "load_literature",
    "load_material",
    "load_set",
    "read_table",
    "write_compressibility",
    "write_tabletability",
]

TABLETABILITY_FILE = "tabletability.csv"
COMPRESSIBILITY_FILE = "compressibility.csv"
METADATA_FILE = "metadata.yaml"
LEVEL_TOLERANCE = 0.1  # tablets within 10 % of a level's lowest pressure form one level
MIN_VOLUME_REDUCTION = -0.05  # below: a sign error, not noise


class MeasuredDataError(ValueError):
    """A measured-data file is invalid; ``file``, ``row`` (1-based, as a spreadsheet numbers
    it), ``column`` (the header as written), ``field`` (a YAML key) and ``line`` (its line)
    say where."""

    def __init__(self, message: str, file=None, row: int | None = None, column: str | None = None,
                 field: str | None = None, col_index: int | None = None,
                 line: int | None = None):  # fmt: skip
        self.bare_message, self.file, self.row, self.column, self.field = message, file, row, column, field
        self.line = line
        where = []
        if row is not None:
            where.append(f"row {row}")
        if line is not None:
            where.append(f"line {line}")
        if column is not None:
            letter = f" {_letter(col_index)}" if col_index is not None else ""
            where.append(f"column{letter} '{column}'")
        if field is not None:
            where.append(f"field '{field}'")
        head = f"{file}: " if file is not None else ""
        super().__init__(f"{head}{', '.join(where)}{': ' if where else ''}{message}")


def _letter(i: int) -> str:
    """Spreadsheet column letter of a 0-based index: 0 -> A, 26 -> AA."""
    s = ""
    i += 1
    while i:
        i, r = divmod(i - 1, 26)
        s = chr(65 + r) + s
    return s


# --------------------------------------------------------------------------- tables
_HEADER = re.compile(r"^\s*(?P<name>[^\[\]]*?)\s*(?:\[(?P<unit>[^\[\]]*)\])?\s*$")
_DIMENSIONLESS_UNITS = ("", "1", "-")


def _key(name: str) -> str:
    return re.sub(r"[\s_\-]+", "_", name.strip().lower()).strip("_")


@dataclass
class Table:
    """Columns of a CSV file in SI: ``values[name] (n,)`` (float; ints for ``dimension=None``
    columns), ``rows (n,)`` the spreadsheet row of each record, ``labels[name]`` the header as
    written, ``index[name]`` its 0-based column and ``factors[name]`` its unit in SI."""

    path: Path
    values: dict
    rows: np.ndarray
    labels: dict
    index: dict
    factors: dict = field(default_factory=dict)

    def error(self, message: str, name: str | None = None, k: int | None = None) -> MeasuredDataError:
        """An error at record ``k`` (None: the header row) of column ``name``."""
        row = int(self.rows[k]) if k is not None else self.header_row
        col = self.labels.get(name) if name is not None else None
        return MeasuredDataError(message, self.path, row, col, col_index=self.index.get(name))

    header_row: int = 1


def _delimiter(line: str) -> str:
    for d in ("\t", ";"):
        if d in line and "," not in line:
            return d
    return ","


def read_table(path, columns: dict, optional: dict | None = None, aliases: dict | None = None) -> Table:
    """Read a CSV file with units in the header (``name [unit]``).

    ``columns`` / ``optional``: ``{name: dimension}`` required / optional columns; a dimension
    is a :data:`dem.units.DIMENSIONS` name (``"pressure"``), ``"dimensionless"`` (unit may be
    omitted) or ``None`` for an integer column without unit.  ``aliases``: ``{name: [other
    header names]}``.  Values come back in SI; blank lines and ``#`` comments are skipped.
    Raises :class:`MeasuredDataError` naming file, row and column."""
    path = Path(path)
    optional = optional or {}
    wanted = {**columns, **optional}
    names = {_key(n): n for n in wanted}
    for n, alts in (aliases or {}).items():
        names.update({_key(a): n for a in alts})
    if not path.is_file():
        raise MeasuredDataError("file not found", path)
    with open(path, newline="", encoding="utf-8-sig") as fh:
        text = fh.read()
    lines = text.splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")), None)
    if first is None:
        raise MeasuredDataError("no header row (the file is empty or only comments)", path)
    reader = csv.reader(lines, delimiter=_delimiter(lines[first]))
    header, header_row, records, rows = None, 0, [], []
    for cells in reader:
        line = reader.line_num
        if not any(c.strip() for c in cells) or cells[0].lstrip().startswith("#"):
            continue
        if header is None:
            header, header_row = cells, line
        else:
            records.append(cells)
            rows.append(line)
    found, labels, index, factors, dims = {}, {}, {}, {}, {}
    for j, cell in enumerate(header):
        m = _HEADER.match(cell)
        if not m or not m.group("name"):
            raise MeasuredDataError(f"header cell {cell!r} is not 'name [unit]'", path, header_row, cell,
                                    col_index=j)  # fmt: skip
        key = _key(m.group("name"))
        if key not in names:
            continue
        name = names[key]
        if name in found:
            raise MeasuredDataError(f"column '{name}' appears twice (also column {_letter(index[name])} "
                                    f"'{labels[name]}')", path, header_row, cell, col_index=j)  # fmt: skip
        found[name], labels[name], index[name] = j, cell.strip(), j
        factors[name], dims[name] = _unit_factor(m.group("unit"), wanted[name], path, header_row,
                                                 cell.strip(), j)
    missing = [n for n in columns if n not in found]
    if missing:
        have = ", ".join(repr(c.strip()) for c in header)
        hint = difflib.get_close_matches(missing[0], [_key(_HEADER.match(c).group("name") or "")
                                                      for c in header if _HEADER.match(c)], n=1)  # fmt: skip
        hint = f"; did you mean '{hint[0]}'?" if hint else ""
        unit = _example_unit(wanted[missing[0]])
        raise MeasuredDataError(f"missing column '{missing[0]}{unit}' (header: {have}){hint}", path,
                                header_row, missing[0])  # fmt: skip
    table = Table(path, {}, np.array(rows, int), labels, index, factors, header_row)
    for name, j in found.items():
        out = np.empty(len(records), float if dims[name] is not None else np.int64)
        for k, cells in enumerate(records):
            cell = cells[j].strip() if j < len(cells) else ""
            if cell == "":
                raise table.error("empty cell", name, k)
            try:
                if dims[name] is None:
                    v = float(cell)
                    if v != int(v):
                        raise ValueError
                    out[k] = int(v)
                else:
                    v = float(cell)
                    if not math.isfinite(v):
                        raise ValueError
                    out[k] = v * factors[name]
            except (ValueError, OverflowError):
                what = "an integer" if dims[name] is None else "a finite number"
                raise table.error(f"{cell!r} is not {what}", name, k) from None
        table.values[name] = out
    return table


def _example_unit(dim) -> str:
    return {"pressure": " [MPa]", "force": " [N]", "length": " [mm]", "time": " [s]",
            "dimensionless": " [1]"}.get(dim, "")  # fmt: skip


def _unit_factor(unit, dim, path, row, label, j):
    """``(factor to SI, dim)`` of a header unit for a column of dimension ``dim``."""
    unit = (unit or "").strip()
    if dim is None:
        if unit not in _DIMENSIONLESS_UNITS:
            raise MeasuredDataError(f"an integer column takes no unit (got [{unit}])", path, row, label,
                                    col_index=j)  # fmt: skip
        return 1.0, None
    expected, example = DIMENSIONS[dim]
    if unit in _DIMENSIONLESS_UNITS:
        if dim == "dimensionless":
            return 1.0, dim
        raise MeasuredDataError(f"needs a unit in brackets, e.g. '{label.strip()} [{example.split()[1]}]' "
                                f"(expected {dim}, {format_dimension(expected)})", path, row, label,
                                col_index=j)  # fmt: skip
    try:
        factor, got = parse_unit(unit)
    except (KeyError, ValueError) as err:
        msg = f"cannot read unit [{unit}] ({err}); expected {dim}, e.g. [{example.split()[1]}]"
        raise MeasuredDataError(msg, path, row, label, col_index=j) from None
    if got != expected:
        raise MeasuredDataError(f"unit [{unit}] has dimension {format_dimension(got)}, expected {dim} "
                                f"({format_dimension(expected)}), e.g. [{example.split()[1]}]", path, row,
                                label, col_index=j)  # fmt: skip
    return factor, dim


def _check_increasing(table: Table, name: str, rep: np.ndarray) -> None:
    """Strictly increasing ``name`` within each replicate, in file order."""
    v = table.values[name]
    last: dict = {}
    for k in range(len(v)):
        r = int(rep[k])
        if r in last and v[k] <= v[last[r]]:
            raise table.error(f"not increasing within replicate {r}: {table_cell(table, name, k)} after "
                              f"{table_cell(table, name, last[r])} at row {table.rows[last[r]]} (sort each "
                              "replicate by pressure)", name, k)  # fmt: skip
        last[r] = k


def _check_range(table: Table, name: str, lo: float, strict: bool, why: str = "") -> None:
    v = table.values[name]
    bad = np.flatnonzero(v <= lo if strict else v < lo)
    if bad.size:
        k = int(bad[0])
        op = ">" if strict else ">="
        raise table.error(f"value {table_cell(table, name, k)} must be {op} {lo:g}{why}", name, k)


def table_cell(table: Table, name: str, k: int) -> str:
    """Record ``k`` of column ``name`` as written (in the column's unit)."""
    return f"{table.values[name][k] / table.factors.get(name, 1.0):.6g}"


# --------------------------------------------------------------------------- curves
@dataclass
class Tabletability:
    """Tensile strength vs compaction pressure.  Levels (tablets within :data:`LEVEL_TOLERANCE`
    of a level's lowest pressure): ``pressure (k,)`` [Pa] mean pressure, ``strength_mean (k,)``,
    ``strength_std (k,)`` [Pa] (sample std, ddof 1; NaN for a one-tablet level), ``n_tablets
    (k,)``.  Every tablet: ``points_pressure (n,)``, ``points_strength (n,)`` [Pa],
    ``points_replicate (n,)``, ``points_level (n,)``; ``extra``: optional columns (n,) in SI."""

    pressure: np.ndarray
    strength_mean: np.ndarray
    strength_std: np.ndarray
    n_tablets: np.ndarray
    points_pressure: np.ndarray
    points_strength: np.ndarray
    points_replicate: np.ndarray
    points_level: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def replicates(self) -> dict:
        """``{replicate: (pressure (m,), strength (m,))}`` [Pa], in file order."""
        return {int(r): (self.points_pressure[self.points_replicate == r],
                         self.points_strength[self.points_replicate == r])
                for r in np.unique(self.points_replicate)}  # fmt: skip

    def on_grid(self, pressure_grid) -> tuple[np.ndarray, np.ndarray]:
        """``(mean, std)`` [Pa] linearly interpolated between levels at ``pressure_grid`` [Pa];
        NaN outside the measured levels."""
        return interp_nan(self.pressure, self.strength_mean, pressure_grid), interp_nan(
            self.pressure, self.strength_std, pressure_grid)


@dataclass
class Compressibility:
    """Volume reduction C = (V0 - V) / V0 [1] vs upper punch pressure [Pa] on the loading.

    ``replicates``: ``{replicate: (pressure (m,), C (m,))}``; ``pressure (g,)`` the common
    samples when every replicate has the same pressures, else an even grid over the sampled
    range (at most 200 points); ``c_mean``, ``c_std (g,)`` mean and sample std over the replicates
    defined at each pressure (std NaN with fewer than two)."""

    pressure: np.ndarray
    c_mean: np.ndarray
    c_std: np.ndarray
    replicates: dict

    @classmethod
    def from_replicates(cls, replicates: dict) -> Compressibility:
        curves = list(replicates.values())
        p0 = curves[0][0]
        if all(len(p) == len(p0) and np.array_equal(p, p0) for p, _ in curves):
            grid = np.asarray(p0, float)
        else:
            lo = min(float(p[0]) for p, _ in curves)
            hi = max(float(p[-1]) for p, _ in curves)
            grid = np.linspace(lo, hi, min(200, max(len(p) for p, _ in curves)))
        mean, std = _mean_std(curves, grid)
        return cls(grid, mean, std, dict(replicates))

    def on_grid(self, pressure_grid) -> tuple[np.ndarray, np.ndarray]:
        """``(mean, std)`` [1] of the replicates interpolated at ``pressure_grid`` [Pa]; NaN
        where no replicate is sampled (std: fewer than two)."""
        return _mean_std(list(self.replicates.values()), np.asarray(pressure_grid, float))


def interp_nan(x, y, grid) -> np.ndarray:
    """Linear interpolation, NaN outside [x[0], x[-1]] (x increasing)."""
    grid = np.asarray(grid, float)
    x, y = np.asarray(x, float), np.asarray(y, float)
    if x.size == 0:
        return np.full(grid.shape, math.nan)
    out = np.interp(grid, x, y)
    out[(grid < x[0]) | (grid > x[-1]) | np.isnan(grid)] = math.nan
    return out


def _mean_std(curves, grid) -> tuple[np.ndarray, np.ndarray]:
    vals = np.array([interp_nan(p, c, grid) for p, c in curves]).reshape(len(curves), -1)
    n = np.sum(~np.isnan(vals), axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        total = np.nansum(vals, axis=0)
        mean = np.where(n > 0, total / np.maximum(n, 1), math.nan)
        dev = np.nansum((vals - mean) ** 2, axis=0)
        std = np.where(n > 1, np.sqrt(dev / np.maximum(n - 1, 1)), math.nan)
    return mean.reshape(np.shape(grid)), std.reshape(np.shape(grid))


def levels(pressure, tolerance: float = LEVEL_TOLERANCE) -> np.ndarray:
    """Level index (n,) of each pressure [Pa]: sorted, a new level starts above (1 + tolerance)
    times the lowest pressure of the current one."""
    p = np.asarray(pressure, float)
    out = np.empty(len(p), np.int64)
    k, start = -1, None
    for i in np.argsort(p, kind="stable"):
        if start is None or p[i] > start * (1.0 + tolerance):
            k, start = k + 1, p[i]
        out[i] = k
    return out


def tabletability_from_points(pressure, strength, replicate=None, extra=None,
                              tolerance: float = LEVEL_TOLERANCE) -> Tabletability:  # fmt: skip
    """:class:`Tabletability` of tablets at ``pressure (n,)`` with ``strength (n,)`` [Pa]."""
    p, s = np.asarray(pressure, float), np.asarray(strength, float)
    rep = np.ones(len(p), np.int64) if replicate is None else np.asarray(replicate, np.int64)
    lev = levels(p, tolerance)
    k = int(lev.max()) + 1 if len(lev) else 0
    n = np.bincount(lev, minlength=k)
    pm = np.array([p[lev == i].mean() for i in range(k)])
    sm = np.array([s[lev == i].mean() for i in range(k)])
    sd = np.array([s[lev == i].std(ddof=1) if n[i] > 1 else math.nan for i in range(k)])
    return Tabletability(pm, sm, sd, n, p, s, rep, lev, dict(extra or {}))


# --------------------------------------------------------------------------- material files
TABLET_COLUMNS = {"compaction_pressure": "pressure", "tensile_strength": "pressure"}
TABLET_OPTIONAL = {"replicate": None, "solid_fraction": "dimensionless", "hardness": "force",
                   "tablet_diameter": "length", "tablet_thickness": "length"}  # fmt: skip
COMPRESS_COLUMNS = {"pressure": "pressure", "volume_reduction": "dimensionless"}
COMPRESS_OPTIONAL = {"replicate": None}


def read_tabletability(path, replicates: int | None = None) -> Tabletability:
    """Read ``tabletability.csv`` (module docstring); SI values."""
    t = read_table(path, TABLET_COLUMNS, TABLET_OPTIONAL)
    if len(t.rows) == 0:
        raise MeasuredDataError("no data rows", t.path, t.header_row)
    rep = _replicates(t, replicates)
    _check_range(t, "compaction_pressure", 0.0, True, " (a tablet needs a compaction pressure)")
    _check_range(t, "tensile_strength", 0.0, False)
    for name in ("solid_fraction", "hardness", "tablet_diameter", "tablet_thickness"):
        if name in t.values:
            _check_range(t, name, 0.0, name != "hardness")
    if "solid_fraction" in t.values and np.any(t.values["solid_fraction"] > 1):
        k = int(np.argmax(t.values["solid_fraction"] > 1))
        raise t.error(f"value {table_cell(t, 'solid_fraction', k)} must be <= 1", "solid_fraction", k)
    _check_increasing(t, "compaction_pressure", rep)
    extra = {k: v for k, v in t.values.items() if k in TABLET_OPTIONAL and k != "replicate"}
    v = t.values
    return tabletability_from_points(v["compaction_pressure"], v["tensile_strength"], rep, extra)


def read_compressibility(path, replicates: int | None = None) -> Compressibility:
    """Read ``compressibility.csv`` (module docstring); SI values."""
    t = read_table(path, COMPRESS_COLUMNS, COMPRESS_OPTIONAL)
    if len(t.rows) == 0:
        raise MeasuredDataError("no data rows", t.path, t.header_row)
    rep = _replicates(t, replicates)
    _check_range(t, "pressure", 0.0, False)
    c = t.values["volume_reduction"]
    bad = np.flatnonzero((c < MIN_VOLUME_REDUCTION) | (c >= 1.0))
    if bad.size:
        k = int(bad[0])
        raise t.error(f"value {table_cell(t, 'volume_reduction', k)} must lie in "
                      f"[{MIN_VOLUME_REDUCTION:g}, 1) (C = (V0 - V) / V0 grows with pressure; a large "
                      "negative value is a sign error)", "volume_reduction", k)  # fmt: skip
    _check_increasing(t, "pressure", rep)
    curves = {}
    for r in dict.fromkeys(rep.tolist()):
        sel = rep == r
        if sel.sum() < 2:
            raise t.error(f"replicate {r} has a single sample; a curve needs at least two", "replicate",
                          int(np.flatnonzero(sel)[0]))  # fmt: skip
        curves[int(r)] = (t.values["pressure"][sel], c[sel])
    return Compressibility.from_replicates(curves)


def _replicates(t: Table, expected: int | None) -> np.ndarray:
    if "replicate" not in t.values:
        return np.ones(len(t.rows), np.int64)
    rep = t.values["replicate"]
    _check_range(t, "replicate", 0, True)
    ids = list(dict.fromkeys(rep.tolist()))
    if expected is not None and len(ids) > expected:
        k = int(np.flatnonzero(rep == ids[expected])[0])
        raise t.error(f"{len(ids)} replicates but metadata.yaml says replicates: {expected}", "replicate", k)
    return rep


@dataclass
class MeasuredMaterial:
    """One material of a data set: ``name`` (its folder name, e.g. ``"pgs"``), ``metadata``
    (``metadata.yaml`` with quantities in SI: ``die_diameter`` [m], ``punch = {shape,
    cup_radius [m] or None}``, ``punch_speed`` [m s-1], ...), ``tabletability``,
    ``compressibility``, ``path`` (the folder)."""

    name: str
    metadata: dict
    tabletability: Tabletability
    compressibility: Compressibility
    path: Path | None = None

    @property
    def synthetic(self) -> bool:
        return bool(self.metadata["synthetic"])

    def on_grid(self, pressure_grid) -> dict:
        """Mean and std of both curves at ``pressure_grid (g,)`` [Pa] for the objectives:
        ``{"pressure_grid", "tensile_strength_mean", "tensile_strength_std" [Pa],
        "volume_reduction_mean", "volume_reduction_std" [1]}``, NaN outside the measured range
        (and std NaN with fewer than two replicates)."""
        grid = np.asarray(pressure_grid, float)
        sm, ss = self.tabletability.on_grid(grid)
        cm, cs = self.compressibility.on_grid(grid)
        return {"pressure_grid": grid, "tensile_strength_mean": sm, "tensile_strength_std": ss,
                "volume_reduction_mean": cm, "volume_reduction_std": cs}  # fmt: skip


METADATA_REQUIRED = ("material", "die_diameter", "punch", "punch_speed", "replicates", "synthetic", "source")
METADATA_QUANTITIES = {"die_diameter": "length", "punch_speed": "velocity", "fill_mass": "mass",
                       "fill_height": "length", "true_density": "density",
                       "bulk_density": "density"}  # fmt: skip
METADATA_OPTIONAL = ("description", "notes", "fill_mass", "fill_height", "true_density", "bulk_density",
                     "composition", "provenance")  # fmt: skip


def _yaml_lines(text: str) -> dict:
    """``{key path: 1-based line}`` of the mapping keys of a YAML document."""
    out: dict = {}

    def walk(node, prefix):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                path = f"{prefix}{k.value}"
                out[path] = k.start_mark.line + 1
                walk(v, path + ".")

    try:
        walk(yaml.compose(text), "")
    except yaml.YAMLError:
        pass
    return out


def read_metadata(path) -> dict:
    """Read and check ``metadata.yaml`` (module docstring); quantities to SI floats."""
    path = Path(path)
    if not path.is_file():
        raise MeasuredDataError("file not found", path)
    text = path.read_text()
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        raise MeasuredDataError(f"not valid YAML: {getattr(err, 'problem', err)}", path,
                                line=mark.line + 1 if mark else None) from None  # fmt: skip
    lines = _yaml_lines(text)

    def fail(message, key):
        return MeasuredDataError(message, path, field=key, line=lines.get(key))

    if not isinstance(raw, dict):
        raise MeasuredDataError("must be a mapping of keys", path)
    for key in raw:
        if key not in METADATA_REQUIRED + METADATA_OPTIONAL:
            near = difflib.get_close_matches(str(key), METADATA_REQUIRED + METADATA_OPTIONAL, n=1)
            hint = f"; did you mean '{near[0]}'?" if near else ""
            raise fail(f"unknown key{hint} Known: {', '.join(METADATA_REQUIRED + METADATA_OPTIONAL)}", key)
    for key in METADATA_REQUIRED:
        if key not in raw:
            raise MeasuredDataError(f"missing key '{key}'", path, field=key)
    meta = dict(raw)
    for key in ("material", "source"):
        if not isinstance(raw[key], str) or not raw[key].strip():
            raise fail("must be a non-empty text", key)
    for key, dim in METADATA_QUANTITIES.items():
        if key in raw:
            try:
                meta[key] = parse_quantity(raw[key], dim, key)
            except ConfigError as err:
                raise fail(err.bare_message, key) from None
            if meta[key] <= 0:
                raise fail(f"must be > 0 (got {raw[key]!r})", key)
    if not isinstance(raw["synthetic"], bool):
        raise fail(f"must be true or false (got {raw['synthetic']!r})", "synthetic")
    n = raw["replicates"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise fail(f"must be an integer >= 1 (got {n!r})", "replicates")
    punch = raw["punch"]
    if not isinstance(punch, dict) or punch.get("shape") not in ("flat", "concave"):
        raise fail(f"must be {{shape: flat}} or {{shape: concave, cup_radius: <length>}} (got {punch!r})",
                   "punch.shape" if isinstance(punch, dict) else "punch")  # fmt: skip
    unknown = set(punch) - {"shape", "cup_radius"}
    if unknown:
        raise fail(f"unknown key(s) {sorted(unknown)}; known: shape, cup_radius", "punch")
    cup = None
    if punch["shape"] == "concave":
        if "cup_radius" not in punch:
            raise fail("a concave punch needs cup_radius (a length >= die_diameter / 2)", "punch")
        try:
            cup = parse_quantity(punch["cup_radius"], "length", "punch.cup_radius")
        except ConfigError as err:
            raise fail(err.bare_message, "punch.cup_radius") from None
        if cup < 0.5 * meta["die_diameter"]:
            raise fail(f"must be >= die_diameter / 2 = {0.5 * meta['die_diameter']:g} m", "punch.cup_radius")
    elif "cup_radius" in punch:
        raise fail("cup_radius is for concave punches only (shape: concave)", "punch.cup_radius")
    meta["punch"] = {"shape": punch["shape"], "cup_radius": cup}
    comp = raw.get("composition")
    if comp is not None:
        ok = isinstance(comp, dict) and all(isinstance(v, int | float) and 0 <= v <= 1 for v in comp.values())
        if not ok or abs(sum(comp.values()) - 1.0) > 1e-6:
            raise fail("must map components to mass fractions in [0, 1] that sum to 1", "composition")
    return meta


def load_material(path) -> MeasuredMaterial:
    """Load one material folder (``metadata.yaml``, ``tabletability.csv``,
    ``compressibility.csv``); raises :class:`MeasuredDataError`."""
    path = Path(path)
    if not path.is_dir():
        raise MeasuredDataError("not a folder", path)
    meta = read_metadata(path / METADATA_FILE)
    tab = read_tabletability(path / TABLETABILITY_FILE, meta["replicates"])
    comp = read_compressibility(path / COMPRESSIBILITY_FILE, meta["replicates"])
    return MeasuredMaterial(path.name, meta, tab, comp, path)


def load_set(path) -> dict[str, MeasuredMaterial]:
    """``{folder name: MeasuredMaterial}`` of every sub-folder of ``path`` that holds a
    ``metadata.yaml`` (others, e.g. ``templates/``, are skipped), sorted by name."""
    path = Path(path)
    if not path.is_dir():
        raise MeasuredDataError("not a folder", path)
    out = {d.name: load_material(d) for d in sorted(path.iterdir()) if (d / METADATA_FILE).is_file()}
    if not out:
        raise MeasuredDataError(f"no material folders (sub-folders with {METADATA_FILE})", path)
    return out


# --------------------------------------------------------------------------- writers
def _fmt(v: float) -> str:
    return f"{v:.6g}"


def _write_csv(path, header: list[str], rows, comment: str | None) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    with open(tmp, "w", newline="") as fh:
        for line in (comment or "").splitlines():
            fh.write(f"# {line}\n")
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    os.replace(tmp, path)
    return path


def _unit_scale(unit: str, dim: str) -> float:
    factor, got = parse_unit(unit)
    if got != DIMENSIONS[dim][0]:
        raise ValueError(f"unit {unit!r} is not a {dim}")
    return factor


def write_tabletability(path, pressure, strength, replicate=None, *, pressure_unit: str = "MPa",
                        strength_unit: str = "MPa", extra: dict | None = None,
                        comment: str | None = None) -> Path:  # fmt: skip
    """Write ``tabletability.csv`` from SI arrays (n,): pressure, tensile strength [Pa],
    replicate ids, ``extra = {column: (values SI (n,), unit)}``; ``comment``: ``#`` lines on top."""
    p, s = np.asarray(pressure, float), np.asarray(strength, float)
    rep = np.ones(len(p), int) if replicate is None else np.asarray(replicate, int)
    fp, fs = _unit_scale(pressure_unit, "pressure"), _unit_scale(strength_unit, "pressure")
    extra = extra or {}
    header = [f"compaction_pressure [{pressure_unit}]", f"tensile_strength [{strength_unit}]", "replicate"]
    header += [f"{k} [{u}]" for k, (_, u) in extra.items()]
    scales = [parse_unit(u)[0] for _, u in extra.values()]
    rows = [[_fmt(p[i] / fp), _fmt(s[i] / fs), int(rep[i])]
            + [_fmt(v[i] / f) for (v, _), f in zip(extra.values(), scales, strict=True)]
            for i in range(len(p))]  # fmt: skip
    return _write_csv(path, header, rows, comment)


def write_compressibility(path, curves: Sequence, *, pressure_unit: str = "MPa",
                          comment: str | None = None) -> Path:  # fmt: skip
    """Write ``compressibility.csv`` from replicate curves ``[(pressure (m,) [Pa], C (m,) [1]),
    ...]`` (replicates numbered from 1)."""
    fp = _unit_scale(pressure_unit, "pressure")
    rows = [[_fmt(p / fp), _fmt(c), r]
            for r, (ps, cs) in enumerate(curves, start=1) for p, c in zip(ps, cs, strict=True)]  # fmt: skip
    header = [f"pressure [{pressure_unit}]", "volume_reduction [1]", "replicate"]
    return _write_csv(path, header, rows, comment)


# --------------------------------------------------------------------------- adapters
EXPORT_COLUMNS = {  # role: (dimension, accepted header names)
    "time": ("time", ("time", "t")),
    "upper_force": ("force", ("upper_punch_force", "upper_force", "force_upper", "upper_compression_force",
                              "compression_force", "fu")),
    "lower_force": ("force", ("lower_punch_force", "lower_force", "force_lower", "fl")),
    "upper_displacement": ("length", ("upper_punch_displacement", "upper_displacement",
                                      "upper_punch_position", "displacement_upper", "su")),
    "lower_displacement": ("length", ("lower_punch_displacement", "lower_displacement",
                                      "lower_punch_position", "displacement_lower", "sl")),
    "thickness": ("length", ("thickness", "in_die_thickness", "punch_gap", "punch_separation", "gap")),
}  # fmt: skip


@dataclass
class SimulatorCurve:
    """A compaction-simulator record: the whole series (``time (n,)`` [s], ``upper_pressure``,
    ``lower_pressure`` [Pa] (NaN without a lower force), ``thickness`` [m] in-die rim gap,
    ``volume`` [m3]) and the loading curve on its pressure envelope: ``pressure (m,)`` [Pa]
    strictly increasing from the first sample with upper force > ``contact_force`` to the peak,
    ``volume_reduction (m,)`` [1] with V0 = ``v0`` [m3] the volume at that first sample (as
    :func:`dem.press.figures.volume_reduction` does for a run), ``solid_fraction (m,)`` [1]
    (NaN without fill mass and true density), ``rows (m,)`` their spreadsheet rows."""

    path: Path
    time: np.ndarray
    upper_pressure: np.ndarray
    lower_pressure: np.ndarray
    thickness: np.ndarray
    volume: np.ndarray
    pressure: np.ndarray
    volume_reduction: np.ndarray
    solid_fraction: np.ndarray
    rows: np.ndarray
    v0: float

    def curve(self) -> tuple[np.ndarray, np.ndarray]:
        """``(pressure [Pa], C [1])`` of the loading, as :func:`write_compressibility` takes."""
        return self.pressure, self.volume_reduction


def _si(value, dim: str, name: str) -> float | None:
    """A float [SI] or a quantity text such as ``"10 mm"``; ValueError for a bad one."""
    if value is None:
        return None
    if isinstance(value, str):
        try:
            return parse_quantity(value, dim, name)
        except ConfigError as err:
            raise ValueError(str(err)) from None
    return float(value)


def _die_volume(gap, diameter: float, cup_radius: float | None):
    """In-die volume [m3] at rim gap ``gap`` [m]: flat, or two spherical cups of ``cup_radius``."""
    from dem.analysis.tablet_strength import cup_depth_from_radius

    v = math.pi * diameter**2 / 4 * np.asarray(gap, float)
    if cup_radius is not None:
        h = float(cup_depth_from_radius(diameter, cup_radius))
        a = diameter / 2
        v = v + 2 * math.pi * h * (3 * a**2 + h**2) / 6
    return v


def from_simulator_export(csv_path, die_diameter, *, fill_height=None, fill_mass=None, bulk_density=None,
                          true_density=None, cup_radius=None, contact_force=None,
                          columns: dict | None = None) -> SimulatorCurve:  # fmt: skip
    """Read a compaction-simulator export (one compaction) into a compressibility curve.

    Columns (header names as :data:`EXPORT_COLUMNS` or mapped by ``columns = {role: header
    name}``): ``time [s]``, ``upper punch force [N]`` and either ``thickness [mm]`` (the in-die
    rim gap) or ``upper punch displacement [mm]`` (optional ``lower punch displacement [mm]``),
    both positive into the powder and zero where the gap is ``fill_height``; optional ``lower
    punch force [N]``.  Arguments are SI floats or quantity texts (``"10 mm"``):
    ``die_diameter``; ``fill_height`` [m], or ``fill_mass`` [kg] with ``bulk_density`` [kg m-3]
    (then the gap at zero displacement holds the mass at bulk density); ``true_density`` [kg
    m-3] with ``fill_mass`` gives the solid fraction; ``cup_radius`` [m] for concave punches;
    ``contact_force`` [N] (default 1 % of the peak upper force) marks the first loaded sample.
    Raises :class:`MeasuredDataError` for a bad file, ValueError for bad arguments."""
    d = _si(die_diameter, "length", "die_diameter")
    cup = _si(cup_radius, "length", "cup_radius")
    h0, m = _si(fill_height, "length", "fill_height"), _si(fill_mass, "mass", "fill_mass")
    rho_b, rho_t = _si(bulk_density, "density", "bulk_density"), _si(true_density, "density", "true_density")
    if d is None or d <= 0:
        raise ValueError(f"die_diameter must be > 0, got {die_diameter!r}")
    area = math.pi * d**2 / 4
    dims = {role: dim for role, (dim, _) in EXPORT_COLUMNS.items()}
    aliases = {role: list(names) for role, (_, names) in EXPORT_COLUMNS.items()}
    for role, name in (columns or {}).items():
        if role not in dims:
            raise ValueError(f"columns: unknown role {role!r}; known: {', '.join(dims)}")
        aliases[role] = [name]
    required = {"time": "time", "upper_force": "force"}
    t = read_table(csv_path, required, {k: v for k, v in dims.items() if k not in required}, aliases)
    if len(t.rows) < 2:
        raise MeasuredDataError("fewer than two samples", t.path, t.header_row)
    vals = t.values
    time = vals["time"]
    bad = np.flatnonzero(np.diff(time) <= 0)
    if bad.size:
        raise t.error("time does not increase", "time", int(bad[0]) + 1)
    if "thickness" in vals:
        gap = vals["thickness"]
    else:
        if "upper_displacement" not in vals:
            raise MeasuredDataError("needs a 'thickness [mm]' (in-die gap) or an 'upper punch "
                                    "displacement [mm]' column", t.path, t.header_row)  # fmt: skip
        if h0 is None:
            if m is None or rho_b is None:
                raise ValueError("give fill_height, or fill_mass and bulk_density, to turn punch "
                                 "displacements into the in-die gap")  # fmt: skip
            h0 = float((m / rho_b - _die_volume(0.0, d, cup)) / area)
            if h0 <= 0:
                raise ValueError(f"fill_mass / bulk_density = {m / rho_b:.4g} m3 does not fill the cups")
        gap = h0 - vals["upper_displacement"] - vals.get("lower_displacement", 0.0)
    fu = vals["upper_force"]
    peak = int(np.argmax(fu))
    f_contact = _si(contact_force, "force", "contact_force")
    f_contact = 0.01 * float(fu[peak]) if f_contact is None else f_contact
    loaded = np.flatnonzero(fu[: peak + 1] > f_contact)
    if fu[peak] <= 0 or loaded.size == 0:
        raise MeasuredDataError(f"the upper punch force never exceeds {f_contact:g} N", t.path, t.header_row,
                                t.labels["upper_force"], col_index=t.index["upper_force"])  # fmt: skip
    sel = np.arange(loaded[0], peak + 1)
    gap_col = "thickness" if "thickness" in vals else "upper_displacement"
    nonpos = sel[gap[sel] <= 0]
    if nonpos.size:
        raise t.error(f"in-die gap {gap[nonpos[0]]:.4g} m <= 0 (check fill_height and the displacement "
                      "sign: positive into the powder)", gap_col, int(nonpos[0]))  # fmt: skip
    vol = _die_volume(gap, d, cup)
    p = fu / area
    env = sel[np.r_[True, p[sel][1:] > np.maximum.accumulate(p[sel])[:-1]]]
    v0 = float(vol[sel[0]])
    c = (v0 - vol[env]) / v0
    sf = m / (rho_t * vol[env]) if (m is not None and rho_t is not None) else np.full(len(env), math.nan)
    lower = vals["lower_force"] / area if "lower_force" in vals else np.full(len(time), math.nan)
    return SimulatorCurve(t.path, time, p, lower, gap, vol, p[env], c, sf, t.rows[env], v0)


@dataclass
class BreakingForceData:
    """Tablet-tester results (n,): ``compaction_pressure`` [Pa], ``tensile_strength`` [Pa],
    ``replicate``, ``force`` [N], ``diameter``, ``thickness`` [m], ``rows`` (spreadsheet rows)."""

    compaction_pressure: np.ndarray
    tensile_strength: np.ndarray
    replicate: np.ndarray
    force: np.ndarray
    diameter: np.ndarray
    thickness: np.ndarray
    rows: np.ndarray

    def tabletability(self) -> Tabletability:
        return tabletability_from_points(self.compaction_pressure, self.tensile_strength, self.replicate)


def from_breaking_force(csv_path, compaction_pressure=None) -> BreakingForceData:
    """Tensile strengths from a tablet-tester export: ``force [N]`` (breaking force),
    ``diameter [mm]``, ``thickness [mm]`` (overall), optional ``band_thickness [mm]`` (convex
    tablets: Pitt et al.; else Fell-Newton, :mod:`dem.analysis.tablet_strength`), optional
    ``compaction_pressure [MPa]`` and ``replicate``.  Without the pressure column give
    ``compaction_pressure`` [Pa] (a number or one per row)."""
    from dem.analysis.tablet_strength import fell_newton_tensile_strength, pitt_tensile_strength

    t = read_table(csv_path, {"force": "force", "diameter": "length", "thickness": "length"},
                   {"band_thickness": "length", "compaction_pressure": "pressure", "replicate": None},
                   {"force": ["breaking_force", "crushing_force", "hardness"],
                    "diameter": ["tablet_diameter"], "thickness": ["tablet_thickness"]})  # fmt: skip
    n = len(t.rows)
    if n == 0:
        raise MeasuredDataError("no data rows", t.path, t.header_row)
    for name in ("diameter", "thickness", "band_thickness"):
        if name in t.values:
            _check_range(t, name, 0.0, True)
    _check_range(t, "force", 0.0, False)
    v = t.values
    if "band_thickness" in v:
        over = np.flatnonzero(v["band_thickness"] > v["thickness"])
        if over.size:
            raise t.error("band thickness above the overall thickness", "band_thickness", int(over[0]))
        sigma = pitt_tensile_strength(v["force"], v["diameter"], v["thickness"], v["band_thickness"])
    else:
        sigma = fell_newton_tensile_strength(v["force"], v["diameter"], v["thickness"])
    if "compaction_pressure" in v:
        _check_range(t, "compaction_pressure", 0.0, True)
        p = v["compaction_pressure"]
    elif compaction_pressure is None:
        raise MeasuredDataError("no 'compaction_pressure [MPa]' column; pass compaction_pressure=", t.path,
                                t.header_row)  # fmt: skip
    else:
        p = np.broadcast_to(np.asarray(compaction_pressure, float), (n,)).copy()
    rep = v["replicate"] if "replicate" in v else np.ones(n, np.int64)
    return BreakingForceData(p, np.asarray(sigma, float), rep, v["force"], v["diameter"], v["thickness"],
                             t.rows)


# --------------------------------------------------------------------------- literature
LITERATURE_DIMENSIONS = {"tensile_strength": "pressure", "heckel_yield_pressure": "pressure",
                         "true_density": "density", "bulk_density": "density", "tapped_density": "density",
                         "particle_size": "length", "solid_fraction": "dimensionless"}  # fmt: skip


def load_literature(path) -> list[dict]:
    """Anchor points of ``literature.yaml``: each ``{material, quantity, grade, value [SI] or
    None, range (lo, hi) [SI] or None, at {quantity: SI}, approximate, note, source}``; values
    are real literature figures for plausibility checks.  MeasuredDataError for a bad entry."""
    path = Path(path)
    if not path.is_file():
        raise MeasuredDataError("file not found", path)
    raw = yaml.safe_load(path.read_text())
    if not isinstance(raw, dict) or not isinstance(raw.get("anchors"), list):
        raise MeasuredDataError("must hold 'anchors: [...]'", path, field="anchors")
    out = []
    for k, a in enumerate(raw["anchors"]):
        where = f"anchors[{k}]"
        if not isinstance(a, dict) or a.get("quantity") not in LITERATURE_DIMENSIONS or "material" not in a:
            raise MeasuredDataError(f"needs material and a quantity among {', '.join(LITERATURE_DIMENSIONS)}",
                                    path, field=where)  # fmt: skip
        dim = LITERATURE_DIMENSIONS[a["quantity"]]
        try:
            value = parse_quantity(a["value"], dim, f"{where}.value") if "value" in a else None
            rng = (tuple(parse_quantity(v, dim, f"{where}.range") for v in a["range"]) if "range" in a
                   else None)  # fmt: skip
            at = {q: parse_quantity(v, LITERATURE_DIMENSIONS.get(q, "dimensionless"), f"{where}.at.{q}")
                  for q, v in (a.get("at") or {}).items()}  # fmt: skip
        except (ConfigError, TypeError) as err:
            raise MeasuredDataError(str(err), path, field=where) from None
        if (value is None) == (rng is None):
            raise MeasuredDataError("give exactly one of value and range", path, field=where)
        out.append({"material": a["material"], "quantity": a["quantity"], "grade": a.get("grade"),
                    "value": value, "range": rng, "at": at, "approximate": bool(a.get("approximate", False)),
                    "note": a.get("note"), "source": a.get("source", raw.get("source"))})  # fmt: skip
    return out
