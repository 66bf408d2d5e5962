"""Per-bond strength scatter: critical stresses drawn from a Weibull distribution.

Brittle bonds (solid bridges between primaries) fail at flaws, so their strengths scatter with
the weakest-link statistics of Weibull (1951); Potyondy & Cundall (2004) scatter sigma_c, tau_c
per bond in the same way with a normal distribution (physics §2.1).  Here the distribution is
parameterised by its **mean** (the value a config gives as the critical stress) and the Weibull
modulus m::

    P(strength <= s) = 1 - exp(-(s / s0)^m),   s0 = mean / Gamma(1 + 1/m)

so the scale s0 [Pa] follows from the mean; :func:`weibull_scale` gives it.  The coefficient of
variation is sqrt(Gamma(1 + 2/m) / Gamma(1 + 1/m)^2 - 1): 0.52 at m = 2, 0.23 at m = 5, 0.12 at
m = 10.  m -> infinity (``None``) is no scatter: every bond gets the mean.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["weibull_scale", "weibull_strengths"]


def weibull_scale(mean: float, modulus: float) -> float:
    """Scale s0 = mean / Gamma(1 + 1/m) [same unit as ``mean``] of the Weibull law of that mean."""
    if not mean > 0:
        raise ValueError(f"mean strength must be > 0, got {mean!r}")
    if not modulus > 0:
        raise ValueError(f"Weibull modulus must be > 0, got {modulus!r}")
    return float(mean) / math.gamma(1.0 + 1.0 / float(modulus))


def weibull_strengths(n: int, mean: float, modulus: float | None = None, rng=None) -> np.ndarray:
    """(n,) critical stresses [Pa] (or any unit of ``mean``) with the given mean and modulus.

    Parameters
    ----------
    n : number of bonds.
    mean : mean strength [Pa], > 0.
    modulus : Weibull modulus m [1], > 0; ``None`` or ``inf`` gives ``n`` copies of ``mean``
        (no draw, the generator is not advanced).
    rng : ``numpy.random.Generator`` or an int seed; the same seed gives the same strengths.

    Draws ``s0 * rng.weibull(m, n)`` with s0 = :func:`weibull_scale` (mean, m).
    """
    n = int(n)
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    if not mean > 0:
        raise ValueError(f"mean strength must be > 0, got {mean!r}")
    if modulus is None or math.isinf(modulus):
        return np.full(n, float(mean))
    scale = weibull_scale(mean, modulus)
    return scale * np.random.default_rng(rng).weibull(float(modulus), n)
