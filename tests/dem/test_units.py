"""Quantities with units in config strings (dem.units)."""

import math

import pytest

from dem.units import ConfigError, format_dimension, parse_quantity, parse_unit


@pytest.mark.parametrize(
    "text, dim, si",
    [
        ("0.5 mm", "length", 5e-4),
        ("5e7 Pa", "pressure", 5e7),
        ("1500 kg/m3", "density", 1500.0),
        ("1.5 g/cm3", "density", 1500.0),
        ("2e-6 s", "time", 2e-6),
        ("0.1 m/s", "velocity", 0.1),
        ("9.81 m/s2", "acceleration", 9.81),
        ("-0.0092 N", "force", -0.0092),
        ("2.42e9 N/m3", "N m-3", 2.42e9),
        ("0.05 J/m2", "surface_energy", 0.05),
        ("30 deg", "angle", math.pi / 6),
        ("100 MPa", "pressure", 1e8),
        ("1500 kg m-3", "density", 1500.0),
        ("1500 kg*m^-3", "density", 1500.0),
        ("1500 kg m**-3", "density", 1500.0),
        ("0.1 m s-1", "velocity", 0.1),
        ("1 kg/(m s2)", "pressure", 1.0),
        ("2 µm", "length", 2e-6),
        ("2 um", "length", 2e-6),
        ("3 kN", "force", 3e3),
        ("1 GPa", "pressure", 1e9),
        ("5 ms", "time", 5e-3),
        ("1 mm²", "area", 1e-6),
        ("1 hPa", "pressure", 100.0),
        ("2 min", "time", 120.0),
        ("1e5 N m-1.5", "N m-1.5", 1e5),
        ("5e-5N", "force", 5e-5),
    ],
)
def test_parses_to_si(text, dim, si):
    assert parse_quantity(text, dim, "f") == pytest.approx(si, rel=1e-12)


def test_decimal_prefix_shift_is_exact():
    assert parse_quantity("0.1 um", "length", "f") == 1e-7
    assert parse_quantity("1.5 g/cm3", "density", "f") == 1500.0
    assert parse_quantity("0.5 mm", "length", "f") == 0.0005


def test_equivalent_spellings_agree():
    a = parse_unit("kg/m3")
    assert parse_unit("kg m-3") == a == parse_unit("kg*m^-3") == parse_unit("kg / m^3")
    assert parse_unit("m/s")[1] == parse_unit("m s-1")[1]
    assert parse_unit("N")[1] == parse_unit("kg m s-2")[1]
    assert parse_unit("J/m2")[1] == parse_unit("N/m")[1]


def test_dimensionless_takes_plain_numbers_and_strings():
    assert parse_quantity(0.3, "dimensionless", "f") == 0.3
    assert parse_quantity("1e-3", "dimensionless", "f") == 1e-3  # YAML reads 1e-3 as a string
    assert parse_quantity("50 %", "dimensionless", "f") == 0.5


def test_plain_zero_needs_no_unit():
    assert parse_quantity(0, "force", "f") == 0.0


def test_missing_unit_message():
    with pytest.raises(ConfigError) as err:
        parse_quantity(1500, "density", "species[0].density")
    assert "field 'species[0].density' needs a unit, e.g. '1500 kg/m3'" in str(err.value)
    assert err.value.field == "species[0].density"


def test_wrong_dimension_names_field_value_and_expected():
    with pytest.raises(ConfigError) as err:
        parse_quantity("0.75 kg", "length", "geometry[1].radius")
    msg = str(err.value)
    assert "geometry[1].radius" in msg and "'0.75 kg'" in msg and "length (m)" in msg


@pytest.mark.parametrize("bad", ["3 furlong", "3 mm/", "3 (mm", "abc", "1 m//s", "nan m", True, [1]])
def test_bad_values_raise_config_error(bad):
    with pytest.raises(ConfigError, match="field 'x'"):
        parse_quantity(bad, "length", "x")


def test_unknown_unit_is_named():
    with pytest.raises(ConfigError, match="unknown unit 'furlong'"):
        parse_quantity("3 furlong", "length", "x")


def test_config_error_is_value_error_and_takes_a_file():
    err = ConfigError("field 'a' is bad", "a").in_file("run.yaml")
    assert isinstance(err, ValueError)
    assert str(err) == "run.yaml: field 'a' is bad"
    assert str(err.in_file("other.yaml")) == str(err)


def test_format_dimension():
    assert format_dimension(parse_unit("kg/m3")[1]) == "kg m-3"
    assert format_dimension(parse_unit("N m-1.5")[1]) == "kg m-0.5 s-2"
    assert format_dimension(parse_unit("1")[1]) == "1"
