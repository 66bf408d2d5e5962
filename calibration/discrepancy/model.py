"""The model protocol, candidate effects and the parameter packing used by the fits.

A model (the Tier-A toy here; later a DEM-backed surrogate) provides::

    theta_names: list[str]                  # calibrated parameters
    theta_low, theta_high: np.ndarray (p,)  # bounds, SI units
    candidates: list[Candidate]             # the effect library (off value 0, phi >= 0)
    predict(theta: np.ndarray (p,), phi: dict[str, float], layout: Layout) -> np.ndarray (n_obs,)
        # mean prediction of the layout's vector (Layout.mean_vector of noise-free simulated curves);
        # phi holds the strengths of switched-on effects, missing names are off (0)
    model_covariance(theta, layout) -> np.ndarray (n_obs, n_obs) | None
        # DEM seed scatter + surrogate variance of the *mean* vector; None: none
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Candidate:
    """A candidate missing effect of strength ``phi`` in ``[0, upper]`` [``units``], off at 0.

    ``probe``: one-sided finite step for its fingerprint; ``requires``: layout features needed to
    separate it (segments such as ``"S6"``, or ``"multi_speed"``), else it is untestable;
    ``kind``: ``"mean"`` (signal ~ phi) or ``"variance"`` (signal ~ phi^2, zero slope at 0);
    ``experiment``: the measurement that would make it testable; ``needs``: effects that must be
    in the model already (added by an earlier iteration) for this one to act at all (the EEPA
    surface energy acts only on plastic contacts), else it is untestable in that iteration."""

    name: str
    units: str
    upper: float
    probe: float
    requires: tuple = ()
    kind: str = "mean"
    description: str = ""
    experiment: str = ""
    needs: tuple = ()

    def __post_init__(self):
        if not 0 < self.probe <= self.upper:
            raise ValueError(f"candidate {self.name}: probe {self.probe} must lie in (0, upper={self.upper}]")
        if self.kind not in ("mean", "variance"):
            raise ValueError(f"candidate {self.name}: kind {self.kind!r} must be 'mean' or 'variance'")


@dataclass
class Packing:
    """Free parameters of one fit: theta plus effects ``free`` (estimated), ``fixed`` effects held."""

    model: object
    free: tuple = ()
    fixed: dict = field(default_factory=dict)

    def __post_init__(self):
        by = {c.name: c for c in self.model.candidates}
        self.low = np.concatenate([np.asarray(self.model.theta_low, float), np.zeros(len(self.free))])
        self.high = np.concatenate(
            [np.asarray(self.model.theta_high, float), np.array([by[k].upper for k in self.free], float)]
        )
        self.p = len(self.model.theta_low)

    @property
    def names(self) -> list[str]:
        return list(self.model.theta_names) + list(self.free)

    def to_x(self, u: np.ndarray) -> np.ndarray:
        return self.low + np.asarray(u) * (self.high - self.low)

    def to_u(self, x: np.ndarray) -> np.ndarray:
        return (np.asarray(x) - self.low) / (self.high - self.low)

    def split(self, x: np.ndarray) -> tuple[np.ndarray, dict]:
        phi = dict(self.fixed)
        phi.update({k: float(v) for k, v in zip(self.free, x[self.p :], strict=True)})
        return x[: self.p], phi

    def predict(self, x: np.ndarray, layout) -> np.ndarray:
        theta, phi = self.split(x)
        return np.asarray(self.model.predict(theta, phi, layout), float)
