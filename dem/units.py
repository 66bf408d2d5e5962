"""Quantities with units in config files: ``"0.5 mm"``, ``"1.5 g/cm3"``, ``"9.81 m s-2"``.

A small table-driven parser, no dependency.  A dimension is a tuple of exponents of the SI
base units ``(m, kg, s, K)`` held as :class:`fractions.Fraction` (EEPA stiffness has units
``N m^-n`` with a fractional ``n``).  A unit expression is a product of factors separated by
spaces or ``*``; ``/`` divides by the one factor that follows it (``J/m2``, ``kg/(m s)``);
a factor is a prefixed symbol with an optional integer or decimal power written ``m3``,
``m-3``, ``m^-3``, ``m**3`` or ``m³``.  Examples: ``"1500 kg/m3"``, ``"1500 kg m-3"``,
``"2.42e9 N/m3"``, ``"0.1 m/s"``, ``"30 deg"``, ``"100 MPa"``.

:func:`parse_quantity` turns a config value into an SI float and raises :class:`ConfigError`
naming the field, the value and what was expected.  Dimensionless fields take plain numbers
(a unit such as ``"deg"`` or ``"1"`` is accepted too).  A plain ``0`` is accepted for any
field, since zero is the same in every (non-offset) unit; any other plain number for a
dimensional field is an error, because a missing unit is how ``0.5`` meant as mm becomes
0.5 m.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal
from fractions import Fraction

__all__ = [
    "ConfigError",
    "DIMENSIONS",
    "dimension_of",
    "format_dimension",
    "parse_quantity",
    "parse_unit",
]

Dim = tuple  # (m, kg, s, K) exponents as Fractions


class ConfigError(ValueError):
    """A config value is invalid.  The message names the field and what is allowed.

    ``file`` (when known) is prefixed to the message by :meth:`in_file`.
    """

    def __init__(self, message: str, field: str | None = None, file: str | None = None):
        self.bare_message = message
        self.field = field
        self.file = file
        super().__init__(f"{file}: {message}" if file else message)

    def in_file(self, file) -> ConfigError:
        """The same error with the config file name prefixed (idempotent)."""
        if self.file:
            return self
        return ConfigError(self.bare_message, self.field, str(file))


def _d(m=0, kg=0, s=0, K=0) -> Dim:
    return (Fraction(m), Fraction(kg), Fraction(s), Fraction(K))


DIMENSIONLESS = _d()

# name -> (dimension, example shown in error messages)
DIMENSIONS: dict[str, tuple[Dim, str]] = {
    "dimensionless": (DIMENSIONLESS, "0.5"),
    "angle": (DIMENSIONLESS, "30 deg"),
    "length": (_d(m=1), "0.5 mm"),
    "area": (_d(m=2), "1 mm2"),
    "volume": (_d(m=3), "1 mm3"),
    "mass": (_d(kg=1), "1 mg"),
    "time": (_d(s=1), "2e-6 s"),
    "frequency": (_d(s=-1), "100 Hz"),
    "velocity": (_d(m=1, s=-1), "0.1 m/s"),
    "acceleration": (_d(m=1, s=-2), "9.81 m/s2"),
    "angular_velocity": (_d(s=-1), "10 rad/s"),
    "force": (_d(m=1, kg=1, s=-2), "-0.0092 N"),
    "pressure": (_d(m=-1, kg=1, s=-2), "5e7 Pa"),
    "stiffness_per_area": (_d(m=-2, kg=1, s=-2), "2.42e9 N/m3"),  # bond S_n, S_t
    "density": (_d(m=-3, kg=1), "1500 kg/m3"),
    "energy": (_d(m=2, kg=1, s=-2), "1e-9 J"),
    "surface_energy": (_d(kg=1, s=-2), "0.05 J/m2"),
    "torque": (_d(m=2, kg=1, s=-2), "1e-9 N m"),
    "temperature": (_d(K=1), "293 K"),
}

# symbol -> (factor to SI as (mantissa, power of ten), dimension, takes SI prefixes).  Powers
# of ten are kept apart so that "1.5 g/cm3" is exactly 1500.0 and "0.5 mm" exactly 0.0005.
_UNITS: dict[str, tuple[tuple[float, int], Dim, bool]] = {
    "m": ((1.0, 0), _d(m=1), True),
    "g": ((1.0, -3), _d(kg=1), True),
    "s": ((1.0, 0), _d(s=1), True),
    "K": ((1.0, 0), _d(K=1), True),
    "N": ((1.0, 0), _d(m=1, kg=1, s=-2), True),
    "Pa": ((1.0, 0), _d(m=-1, kg=1, s=-2), True),
    "J": ((1.0, 0), _d(m=2, kg=1, s=-2), True),
    "W": ((1.0, 0), _d(m=2, kg=1, s=-3), True),
    "Hz": ((1.0, 0), _d(s=-1), True),
    "L": ((1.0, -3), _d(m=3), True),
    "l": ((1.0, -3), _d(m=3), True),
    "bar": ((1.0, 5), _d(m=-1, kg=1, s=-2), True),
    "t": ((1.0, 3), _d(kg=1), False),
    "min": ((60.0, 0), _d(s=1), False),
    "h": ((3600.0, 0), _d(s=1), False),
    "rad": ((1.0, 0), DIMENSIONLESS, True),
    "deg": ((math.pi / 180.0, 0), DIMENSIONLESS, False),
    "°": ((math.pi / 180.0, 0), DIMENSIONLESS, False),
    "rpm": ((2.0 * math.pi / 60.0, 0), _d(s=-1), False),
    "1": ((1.0, 0), DIMENSIONLESS, False),
    "%": ((1.0, -2), DIMENSIONLESS, False),
}

_PREFIXES = {
    "Y": 24, "Z": 21, "E": 18, "P": 15, "T": 12, "G": 9, "M": 6, "k": 3, "h": 2, "da": 1,
    "d": -1, "c": -2, "m": -3, "u": -6, "µ": -6, "μ": -6, "n": -9, "p": -12, "f": -15, "a": -18,
}  # fmt: skip

_SUPERSCRIPTS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_TOKEN = re.compile(
    r"\s*(?:(?P<op>[*/·()])|(?P<sym>[A-Za-zµμ°%]+|1(?![\d.]))"
    r"(?:(?:\^|\*\*)?(?P<pow>[+-]?\d+(?:\.\d+)?))?)"
)


def _lookup(symbol: str) -> tuple[float, Fraction, Dim]:
    """``(mantissa, power of ten, dimension)`` of a possibly prefixed unit symbol."""
    if symbol in _UNITS:
        (mant, e10), dim, _ = _UNITS[symbol]
        return mant, Fraction(e10), dim
    for plen in (2, 1):  # "da" before one-letter prefixes
        pre, base = symbol[:plen], symbol[plen:]
        if pre in _PREFIXES and base in _UNITS and _UNITS[base][2]:
            (mant, e10), dim, _ = _UNITS[base]
            return mant, Fraction(e10 + _PREFIXES[pre]), dim
    raise KeyError(symbol)


def _scale(dim: Dim, power: Fraction) -> Dim:
    return tuple(e * power for e in dim)


def _mul(a: Dim, b: Dim) -> Dim:
    return tuple(x + y for x, y in zip(a, b, strict=True))


def _apply(number, mant: float, e10: Fraction) -> float:
    """number * mant * 10**e10; for a decimal string and an integer power of ten the shift is
    done in decimal, so "0.1 um" is exactly float("0.1e-6")."""
    if e10.denominator == 1:
        return float(Decimal(str(number)).scaleb(int(e10))) * mant
    return float(number) * mant * 10.0 ** float(e10)


def _parse_unit(expr: str) -> tuple[float, Fraction, Dim]:
    text = expr.strip().translate(_SUPERSCRIPTS)
    if not text:
        return 1.0, Fraction(0), DIMENSIONLESS
    tokens = []
    pos = 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ValueError(f"cannot read unit {expr!r} at {text[pos:]!r}")
        tokens.append(m)
        pos = m.end()
        while pos < len(text) and text[pos].isspace():
            pos += 1

    def group(i: int, depth: int):
        mant, e10, dim, invert = 1.0, Fraction(0), DIMENSIONLESS, False
        while i < len(tokens):
            tok = tokens[i]
            op = tok.group("op")
            if op == ")":
                if depth == 0:
                    raise ValueError(f"unbalanced ')' in unit {expr!r}")
                return mant, e10, dim, i + 1
            if op == "/":
                if invert:
                    raise ValueError(f"'//' in unit {expr!r}")
                invert = True
                i += 1
                continue
            if op in ("*", "·"):
                i += 1
                continue
            if op == "(":
                f, e, d, i = group(i + 1, depth + 1)
            else:
                f, e, d = _lookup(tok.group("sym"))
                p = Fraction(tok.group("pow") or 1)
                f, e, d = f ** float(p), e * p, _scale(d, p)
                i += 1
            if invert:
                f, e, d, invert = 1.0 / f, -e, _scale(d, Fraction(-1)), False
            mant, e10, dim = mant * f, e10 + e, _mul(dim, d)
        if depth:
            raise ValueError(f"missing ')' in unit {expr!r}")
        if invert:
            raise ValueError(f"unit {expr!r} ends with '/'")
        return mant, e10, dim, i

    mant, e10, dim, _ = group(0, 0)
    return mant, e10, dim


def parse_unit(expr: str) -> tuple[float, Dim]:
    """Parse a unit expression into ``(factor to SI, dimension)``.

    ``parse_unit("g/cm3") == (1000.0, (-3, 1, 0, 0))``.  Raises ``KeyError`` for an unknown
    symbol and ``ValueError`` for a malformed expression.
    """
    mant, e10, dim = _parse_unit(expr)
    return _apply(1.0, mant, e10), dim


def format_dimension(dim: Dim) -> str:
    """SI base-unit spelling of a dimension, UDUNITS style: ``kg m-3``, ``1`` if none."""
    parts = []
    for sym, e in zip(("kg", "m", "s", "K"), (dim[1], dim[0], dim[2], dim[3]), strict=True):
        if e == 0:
            continue
        es = "" if e == 1 else (str(e.numerator) if e.denominator == 1 else f"{float(e):g}")
        parts.append(f"{sym}{es}")
    return " ".join(parts) or "1"


def dimension_of(expected) -> tuple[Dim, str]:
    """``(dimension, example)`` of a dimension name, a unit expression or a dimension tuple."""
    if isinstance(expected, tuple):
        dim = tuple(Fraction(e).limit_denominator(1000) for e in expected)
        for d, ex in DIMENSIONS.values():
            if d == dim:
                return dim, ex
        return dim, f"1 {format_dimension(dim)}"
    if expected in DIMENSIONS:
        return DIMENSIONS[expected]
    _, dim = parse_unit(expected)
    return dim, f"1 {expected}"


def _describe(expected, dim: Dim) -> str:
    name = expected if isinstance(expected, str) and expected in DIMENSIONS else None
    base = format_dimension(dim)
    return f"{name} ({base})" if name else base


def parse_quantity(value, expected_dimension, field_path: str) -> float:
    """Convert a config value to an SI float of the expected dimension.

    Parameters
    ----------
    value : str or number
        ``"0.5 mm"``, ``"1.5 g/cm3"``, ``"-0.0092 N"``; a plain number only for a
        dimensionless field (or a plain zero).
    expected_dimension : str or tuple
        A name from :data:`DIMENSIONS` (``"density"``), a unit expression whose dimension is
        meant (``"N m-1.5"``), or an exponent tuple ``(m, kg, s, K)``.
    field_path : str
        Where the value sits in the config (``"species[0].density"``), for messages.

    Returns
    -------
    float
        The value in SI units.

    Raises
    ------
    ConfigError
        When the unit is missing, unknown, malformed or of the wrong dimension, or the value
        is not a finite number.
    """
    dim, example = dimension_of(expected_dimension)
    want = _describe(expected_dimension, dim)
    if isinstance(value, bool) or value is None or isinstance(value, list | dict):
        raise ConfigError(
            f"field '{field_path}' = {value!r} is not a quantity; expected {want}, "
            f"e.g. '{example}'",
            field_path,
        )
    if isinstance(value, int | float):
        text, number, unit = repr(float(value)), float(value), None
    else:
        m = _NUMBER.match(str(value))
        if not m:
            raise ConfigError(
                f"field '{field_path}' = {value!r} does not start with a number; expected "
                f"{want}, e.g. '{example}'",
                field_path,
            )
        text, unit = m.group(1), m.group(2) or None
        number = float(text)
    if not math.isfinite(number):
        raise ConfigError(f"field '{field_path}' = {value!r} is not finite", field_path)
    if unit is None:
        if dim != DIMENSIONLESS and number != 0.0:
            raise ConfigError(
                f"field '{field_path}' needs a unit, e.g. '{example}' (got {value!r}; "
                f"expected {want})",
                field_path,
            )
        return number
    try:
        mant, e10, got = _parse_unit(unit)
    except KeyError as err:
        raise ConfigError(
            f"field '{field_path}' = {value!r}: unknown unit {err.args[0]!r}; expected {want}, "
            f"e.g. '{example}'",
            field_path,
        ) from None
    except ValueError as err:
        raise ConfigError(
            f"field '{field_path}' = {value!r}: {err}; expected {want}, e.g. '{example}'",
            field_path,
        ) from None
    if got != dim:
        raise ConfigError(
            f"field '{field_path}' = {value!r} has dimension {format_dimension(got)}, "
            f"expected {want}, e.g. '{example}'",
            field_path,
        )
    return _apply(text, mant, e10)
