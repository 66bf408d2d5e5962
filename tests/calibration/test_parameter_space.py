"""ParameterSpace: validation that names the bad field, and the unit-cube maps (linear, log)."""

import numpy as np
import pytest

from calibration.parameters import Parameter, ParameterSpace

ENTRIES = [
    {"name": "bond_strength", "low": 1e5, "high": 1e7, "units": "Pa", "scale": "log",
     "target": "bonds.strength", "description": "tensile strength of a bond"},
    {"name": "friction_coefficient", "low": 0.1, "high": 0.7, "units": "1", "scale": "linear",
     "target": "interactions.p-p.friction"},
]


def test_linear_and_log_maps_round_trip():
    space = ParameterSpace.from_dict(ENTRIES)
    assert space.names == ("bond_strength", "friction_coefficient")
    assert space.dim == 2 and len(space) == 2
    np.testing.assert_array_equal(space.bounds, [[1e5, 1e7], [0.1, 0.7]])
    u = np.array([[0.0, 0.0], [0.5, 0.5], [1.0, 1.0]])
    x = space.from_unit(u)
    # Log maps uniformly in log: the midpoint is the geometric mean.
    np.testing.assert_allclose(x, [[1e5, 0.1], [1e6, 0.4], [1e7, 0.7]], rtol=1e-12)
    rng = np.random.default_rng(0)
    u = rng.random((50, 2))
    np.testing.assert_allclose(space.to_unit(space.from_unit(u)), u, atol=1e-12)
    np.testing.assert_allclose(space.from_unit(u[0]), space.from_unit(u[:1])[0])  # 1-D in, 1-D out
    assert space.to_dict()[0] == ENTRIES[0]
    assert space["friction_coefficient"].target == "interactions.p-p.friction"


@pytest.mark.parametrize(
    "change, message",
    [
        ({"low": 2.0, "high": 1.0}, "low"),
        ({"low": 1.0, "high": 1.0}, "low"),
        ({"scale": "log", "low": 0.0}, "must be > 0"),
        ({"scale": "cubic"}, "scale"),
        ({"low": float("nan")}, "low must be finite"),
        ({"high": "7"}, "high must be a number"),
        ({"target": ""}, "target"),
    ],
)
def test_invalid_parameter_names_the_field(change, message):
    entry = {**ENTRIES[1], **change}
    with pytest.raises((ValueError, TypeError), match=message) as err:
        Parameter(**entry)
    assert "friction_coefficient" in str(err.value)


def test_from_dict_rejects_missing_unknown_and_duplicates():
    with pytest.raises(ValueError, match=r"parameters\[0\].*missing.*scale"):
        ParameterSpace.from_dict([{k: v for k, v in ENTRIES[0].items() if k != "scale"}])
    with pytest.raises(ValueError, match="unknown.*lo"):
        ParameterSpace.from_dict([{**ENTRIES[0], "lo": 1.0}])
    with pytest.raises(ValueError, match="duplicated"):
        ParameterSpace.from_dict([ENTRIES[0], ENTRIES[0]])
    with pytest.raises(ValueError, match="at least one"):
        ParameterSpace([])


def test_maps_reject_bad_input():
    space = ParameterSpace.from_dict(ENTRIES)
    with pytest.raises(ValueError, match="shape"):
        space.from_unit(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="unit cube"):
        space.from_unit([[0.5, 1.1]])
    with pytest.raises(ValueError, match="bond_strength"):
        space.to_unit([[-1.0, 0.2]])
