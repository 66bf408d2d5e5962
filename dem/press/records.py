"""Micromechanics of a press run, recorded at a set interval (diagnostics stay out of the
force loop: everything here reads the state and the contact network between steps).

Per record (SI; compressive loads positive): upper and lower punch force [N] and pressure [Pa],
axial force on the die wall [N] (+z), radial die-wall force (sum of the outward normal forces)
[N], punch rim positions and gap (thickness) [m], tablet (cavity) volume [m3], solid fraction
(solid volume of the particles between the punches / cavity volume) [1], particle-particle
contacts, coordination number Z = 2 Nc / Np and the mechanical Z_m = (2 Nc - N1) / (Np - N0 - N1)
without rattlers (Thornton 2000), intact bonds per species pair, kinetic energy [J] and the
inertial number I = (v / H) d / sqrt(P / rho) of the compaction (physics.md §6.2), and the strong
force chains (count, mean length and orientation, fraction of particles in chains).
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from .snapshots import chain_summary
from .tooling import DIE, LOWER, UPPER, Tooling

STAGES = ("fill", "compaction", "unloading", "ejection", "rest", "hardness")

UNITS = {
    "time": ("s", "simulated time"),
    "stage": ("1", "protocol stage (index into the stages attribute)"),
    "upper_punch_force": ("N", "compressive force on the upper punch"),
    "lower_punch_force": ("N", "compressive force on the lower punch"),
    "upper_punch_pressure": ("Pa", "upper punch force / face area"),
    "lower_punch_pressure": ("Pa", "lower punch force / face area"),
    "die_axial_force": ("N", "axial (z) force of the particles on the die wall"),
    "die_radial_force": ("N", "sum of the outward normal forces on the die wall"),
    "upper_punch_z": ("m", "upper punch rim height"),
    "lower_punch_z": ("m", "lower punch rim height"),
    "thickness": ("m", "rim gap between the punches"),
    "tablet_volume": ("m3", "cavity volume between the punch faces"),
    "solid_fraction": ("1", "particle solid volume between the punches / cavity volume"),
    "n_contacts": ("1", "particle-particle contacts with overlap"),
    "coordination_number": ("1", "2 Nc / Np"),
    "mechanical_coordination_number": ("1", "(2 Nc - N1) / (Np - N0 - N1), rattlers excluded"),
    "intact_bonds": ("1", "intact bonds"),
    "kinetic_energy": ("J", "translational and rotational kinetic energy"),
    "inertial_number": ("1", "(|v_punch| / H) d / sqrt(P / rho_s); NaN without load"),
    "force_chains": ("1", "strong force chains (Peters et al. 2005)"),
    "force_chain_mean_length": ("1", "mean particles per force chain"),
    "force_chain_mean_extent": ("m", "mean end-to-end length of the force chains"),
    "force_chain_orientation": ("rad", "mean angle of the force chains to the z axis"),
    "fraction_in_force_chains": ("1", "fraction of particles in force chains"),
}

CHAIN_FIELDS = ("force_chains", "force_chain_mean_length", "force_chain_mean_extent",
                "force_chain_orientation", "fraction_in_force_chains")  # fmt: skip
NO_CHAINS = dict.fromkeys(CHAIN_FIELDS, math.nan)


def bond_pair_names(species_names) -> list[tuple[int, int, str]]:
    """Unordered species pairs (a <= b) and their names ``"A-B"``."""
    k = len(species_names)
    return [(a, b, f"{species_names[a]}-{species_names[b]}") for a in range(k) for b in range(a, k)]


class PressRecorder:
    """Rows of micromechanics of a :class:`~dem.simulation.Simulation` in a :class:`Tooling`.

    ``solid_volume (n,)`` [m3]: each particle's solid volume (default 4/3 pi r^3);
    ``mean_diameter`` [m] for the inertial number (default the mean particle diameter);
    ``chain_every``: record the strong force chains (``dem.press.snapshots.chain_summary``, the
    costliest part of a row) on every ``chain_every``-th row, from the first; NaN on the others
    and on every row with 0.
    """

    def __init__(self, sim, tooling: Tooling, species_names, solid_volume=None, mean_diameter=None,
                 chain_every: int = 1):  # fmt: skip
        if int(chain_every) != chain_every or chain_every < 0:
            raise ValueError(f"chain_every must be an integer >= 0, got {chain_every!r}")
        self.chain_every = int(chain_every)
        self.tooling = tooling
        self.species_names = list(species_names)
        self.solid_volume = (4.0 / 3.0 * math.pi * sim.radii**3 if solid_volume is None
                             else np.asarray(solid_volume, float))  # fmt: skip
        self.mean_diameter = float(mean_diameter or 2.0 * sim.radii.mean())
        dens = np.array([m.density for m in sim.materials])[sim.species]
        self.solid_density = float((dens * self.solid_volume).sum() / self.solid_volume.sum())
        self.pairs = bond_pair_names(self.species_names)
        self.rows: list[dict] = []

    def _walls(self, sim) -> dict:
        names = sim.wall_names
        return {n: names.index(n) for n in (DIE, LOWER, UPPER) if n in names}

    def measure(self, sim, stage: str, chains: bool = True) -> dict:
        """One row of the current state (see the module docstring); the force-chain fields are
        NaN unless ``chains``."""
        t = self.tooling
        w = self._walls(sim)
        net = sim.contacts()
        row = {"time": sim.time, "stage": STAGES.index(stage)}
        fu = sim.wall_load[w[UPPER], 2] if UPPER in w else 0.0
        fl = -sim.wall_load[w[LOWER], 2] if LOWER in w else 0.0
        row.update(upper_punch_force=fu, lower_punch_force=fl, upper_punch_pressure=fu / t.face_area,
                   lower_punch_pressure=fl / t.face_area)  # fmt: skip
        radial = 0.0
        if DIE in w:
            row["die_axial_force"] = sim.wall_load[w[DIE], 2]
            m = net.wall_index == w[DIE]
            pt, f = net.wall_point[m], net.wall_force[m]
            rr = np.hypot(pt[:, 0], pt[:, 1])
            radial = float(-(f[:, 0] * pt[:, 0] + f[:, 1] * pt[:, 1]).sum() / max(rr.mean(), 1e-300)) \
                if m.any() else 0.0  # fmt: skip
        else:
            row["die_axial_force"] = 0.0
        row["die_radial_force"] = radial
        zu = sim.wall_position(UPPER)[2] if UPPER in w else math.nan
        zl = sim.wall_position(LOWER)[2] if LOWER in w else math.nan
        gap = zu - zl
        vol = t.cavity_volume(gap) if np.isfinite(gap) else math.nan
        z = sim.positions[:, 2]
        inside = (z > zl - t.cup_depth) & (z < zu + t.cup_depth) if np.isfinite(gap) else np.ones(sim.n, bool)
        phi = float(self.solid_volume[inside].sum() / vol) if vol > 0 else math.nan
        row.update(upper_punch_z=zu, lower_punch_z=zl, thickness=gap, tablet_volume=vol, solid_fraction=phi)
        nc = net.n_contacts
        deg = np.bincount(np.concatenate([net.i, net.j]), minlength=sim.n)
        n0, n1 = int((deg == 0).sum()), int((deg == 1).sum())
        row.update(n_contacts=nc, coordination_number=2.0 * nc / sim.n,
                   mechanical_coordination_number=(2.0 * nc - n1) / (sim.n - n0 - n1)
                   if sim.n - n0 - n1 > 0 else 0.0)  # fmt: skip
        b = sim.bonds
        live = b.intact != 0
        row["intact_bonds"] = int(live.sum())
        si, sj = np.sort(np.stack([sim.species[b.i], sim.species[b.j]]), axis=0)
        for a, c, name in self.pairs:
            row[f"intact_bonds_{name}"] = int((live & (si == a) & (sj == c)).sum())
        row["kinetic_energy"] = sim.kinetic_energy()
        row.update(chain_summary(sim, net, solid_volume=self.solid_volume) if chains else NO_CHAINS)
        v = abs(sim.wall_velocity(UPPER)[2]) if UPPER in w else 0.0
        p = max(fu, 0.0) / t.face_area
        row["inertial_number"] = (v / gap * self.mean_diameter / math.sqrt(p / self.solid_density)
                                  if p > 0 and gap > 0 else math.nan)  # fmt: skip
        return row

    def record(self, sim, stage: str) -> dict:
        k = self.chain_every
        row = self.measure(sim, stage, chains=k > 0 and len(self.rows) % k == 0)
        self.rows.append(row)
        return row

    def dataset(self) -> xr.Dataset:
        """The rows as an xarray Dataset on a ``record`` dimension, with units."""
        data = {}
        for key in self.rows[0] if self.rows else ():
            vals = np.array([r[key] for r in self.rows])
            units, long = UNITS.get(key, ("1", "intact bonds between species " + key[len("intact_bonds_"):]))
            data[key] = (("record",), vals, {"units": units, "long_name": long})
        return xr.Dataset(data, attrs={"stages": " ".join(STAGES)})
