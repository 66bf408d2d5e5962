"""Calibration parameters and the map between physical values and the unit cube.

Every stage downstream of the parameter table (design, surrogate, optimiser) works in the unit
cube ``[0, 1]^d``; :class:`ParameterSpace` is the only place that knows the physical bounds.  A
``"log"`` parameter maps uniformly in ``log(x)``, so a design that is space-filling in the cube is
space-filling in orders of magnitude for that parameter.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import asdict, dataclass

import numpy as np

SCALES = ("linear", "log")
_REQUIRED_KEYS = ("name", "low", "high", "units", "scale", "target")
_OPTIONAL_KEYS = ("description",)
_UNIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Parameter:
    """One calibrated quantity.

    Parameters
    ----------
    name : str
        Identifier, unique within a :class:`ParameterSpace` (e.g. ``"bond_strength"``).
    low, high : float
        Bounds in physical units, ``low < high``; both ``> 0`` for ``scale="log"``.
    units : str
        UDUNITS string of the physical value (``"Pa"``, ``"1"``, ...).
    scale : {"linear", "log"}
        How the unit interval maps to ``[low, high]``.
    target : str
        Opaque address of the value in a DEM config (interpreted by the workflow, not here).
    description : str
        Free text for reports.
    """

    name: str
    low: float
    high: float
    units: str
    scale: str
    target: str
    description: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"Parameter name must be a non-empty string, got {self.name!r}")
        where = f"parameter {self.name!r}"
        for field in ("low", "high"):
            value = getattr(self, field)
            if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
                raise TypeError(f"{where}: {field} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"{where}: {field} must be finite, got {value!r}")
            object.__setattr__(self, field, float(value))
        if not self.low < self.high:
            raise ValueError(f"{where}: low ({self.low:g}) must be < high ({self.high:g})")
        if self.scale not in SCALES:
            raise ValueError(f"{where}: scale must be one of {SCALES}, got {self.scale!r}")
        if self.scale == "log" and self.low <= 0.0:
            raise ValueError(f"{where}: low ({self.low:g}) must be > 0 for scale 'log'")
        for field in ("units", "target", "description"):
            if not isinstance(getattr(self, field), str):
                raise TypeError(f"{where}: {field} must be a string, got {getattr(self, field)!r}")
        if not self.target:
            raise ValueError(f"{where}: target must be a non-empty string")


class ParameterSpace:
    """An ordered set of :class:`Parameter` and the affine (or log-affine) map to ``[0, 1]^d``.

    Parameters
    ----------
    parameters : sequence of Parameter
        At least one; names must be unique.  The order fixes the column order of every array.
    """

    def __init__(self, parameters: Iterable[Parameter]):
        parameters = tuple(parameters)
        if not parameters:
            raise ValueError("ParameterSpace needs at least one parameter")
        for p in parameters:
            if not isinstance(p, Parameter):
                raise TypeError(f"ParameterSpace takes Parameter objects, got {type(p).__name__}")
        names = [p.name for p in parameters]
        duplicated = sorted({n for n in names if names.count(n) > 1})
        if duplicated:
            raise ValueError(f"duplicated parameter names: {duplicated}")
        self.parameters = parameters
        is_log = np.array([p.scale == "log" for p in parameters])
        low = np.array([p.low for p in parameters])
        high = np.array([p.high for p in parameters])
        self._is_log = is_log
        # Bounds in the transformed (linear or log) coordinate.
        self._t_low = np.where(is_log, np.log(np.where(is_log, low, 1.0)), low)
        self._t_span = np.where(is_log, np.log(np.where(is_log, high, 1.0)), high) - self._t_low

    @classmethod
    def from_dict(cls, entries: Sequence[Mapping]) -> ParameterSpace:
        """Build from config entries, each a mapping with keys ``name, low, high, units, scale,
        target`` and optionally ``description``; unknown or missing keys raise ``ValueError``
        naming the entry and the key."""
        if isinstance(entries, Mapping) or isinstance(entries, str):
            raise TypeError("ParameterSpace.from_dict takes a list of mappings")
        parameters = []
        for i, entry in enumerate(entries):
            label = f"parameters[{i}]" + (f" ({entry.get('name')!r})" if isinstance(entry, Mapping) else "")
            if not isinstance(entry, Mapping):
                raise TypeError(f"{label}: expected a mapping, got {type(entry).__name__}")
            missing = [k for k in _REQUIRED_KEYS if k not in entry]
            if missing:
                raise ValueError(f"{label}: missing key(s) {missing}")
            unknown = sorted(set(entry) - set(_REQUIRED_KEYS) - set(_OPTIONAL_KEYS))
            if unknown:
                raise ValueError(f"{label}: unknown key(s) {unknown}")
            parameters.append(Parameter(**entry))
        return cls(parameters)

    def to_dict(self) -> list[dict]:
        """The inverse of :meth:`from_dict`."""
        return [asdict(p) for p in self.parameters]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def dim(self) -> int:
        return len(self.parameters)

    @property
    def bounds(self) -> np.ndarray:
        """Physical bounds, shape ``(d, 2)``: column 0 ``low``, column 1 ``high``."""
        return np.array([[p.low, p.high] for p in self.parameters])

    def __len__(self) -> int:
        return self.dim

    def __iter__(self) -> Iterator[Parameter]:
        return iter(self.parameters)

    def __getitem__(self, name: str) -> Parameter:
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(f"no parameter named {name!r}; have {list(self.names)}")

    def _check(self, a, what: str) -> tuple[np.ndarray, bool]:
        a = np.asarray(a, dtype=float)
        single = a.ndim == 1
        a = np.atleast_2d(a)
        if a.ndim != 2 or a.shape[1] != self.dim:
            raise ValueError(f"{what} must have shape (n, {self.dim}) or ({self.dim},), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"{what} contains non-finite values")
        return a, single

    def to_unit(self, x) -> np.ndarray:
        """Physical values ``x (n, d)`` (or ``(d,)``) -> unit-cube coordinates of the same shape.

        Values outside the bounds map outside ``[0, 1]`` (no clipping); a log parameter must be
        ``> 0``."""
        x, single = self._check(x, "x")
        if np.any(x[:, self._is_log] <= 0.0):
            bad = [n for n, log, col in zip(self.names, self._is_log, x.T, strict=True)
                   if log and np.any(col <= 0)]
            raise ValueError(f"log-scale parameter(s) {bad} must be > 0")
        t = np.where(self._is_log, np.log(np.where(self._is_log, x, 1.0)), x)
        u = (t - self._t_low) / self._t_span
        return u[0] if single else u

    def from_unit(self, u) -> np.ndarray:
        """Unit-cube coordinates ``u (n, d)`` (or ``(d,)``) in ``[0, 1]`` -> physical values.

        Round-off up to 1e-9 outside the cube is clipped; more raises ``ValueError``."""
        u, single = self._check(u, "u")
        if np.any(u < -_UNIT_TOLERANCE) or np.any(u > 1.0 + _UNIT_TOLERANCE):
            raise ValueError("u must lie in the unit cube [0, 1]^d")
        u = np.clip(u, 0.0, 1.0)
        t = self._t_low + u * self._t_span
        x = np.where(self._is_log, np.exp(t), t)
        # Exact end points (exp(log(a)) may differ from a by one ulp).
        x = np.where(u == 0.0, self.bounds[:, 0], np.where(u == 1.0, self.bounds[:, 1], x))
        return x[0] if single else x

    def __repr__(self) -> str:
        inner = ", ".join(f"{p.name}[{p.low:g}, {p.high:g}] {p.units} ({p.scale})" for p in self.parameters)
        return f"ParameterSpace({inner})"
