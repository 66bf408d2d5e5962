"""Tooling geometry against hand calculations."""

import math

import pytest

from dem.press.tooling import Tooling


def test_flat_cavity_volume():
    t = Tooling(diameter=2e-3)
    assert t.cavity_volume(1e-3) == pytest.approx(math.pi * 1e-6 * 1e-3, rel=1e-12)
    assert t.cup_depth == 0.0


def test_concave_cups_add_two_spherical_caps():
    """Source study tooling: D = 2 mm, cup radius 2.6 mm: h = 2.6 - sqrt(2.6^2 - 1) = 0.2 mm;
    cap volume pi h (3 a^2 + h^2) / 6 with a = 1 mm."""
    t = Tooling(diameter=2e-3, cup_radius=2.6e-3)
    h = 2.6e-3 - math.sqrt(2.6e-3**2 - 1e-3**2)
    assert t.cup_depth == pytest.approx(0.2e-3, rel=1e-9) and t.cup_depth == pytest.approx(h, rel=1e-12)
    cap = math.pi * h * (3 * 1e-6 + h * h) / 6
    assert t.cavity_volume(1e-3) == pytest.approx(math.pi * 1e-9 + 2 * cap, rel=1e-12)


@pytest.mark.parametrize("kw, field", [({"diameter": 0.0}, "diameter"), ({"die_height": -1.0}, "die_height"),
                                       ({"cup_radius": 0.5e-3}, "cup_radius")])
def test_bad_tooling_is_named(kw, field):
    with pytest.raises(ValueError, match=field):
        Tooling(**kw)
