"""Snapshots of a press run at characteristic moments: particles with their micromechanical
fields and the contact network, as xarray Datasets (SI units, compression-positive stress).

Per particle: position [m], radius [m], species, cluster, velocity [m s-1], the most
compressive principal Love-Weber stress sigma_1 [Pa] and its direction, the compressive force
(sum of the normal forces of its compressive contacts) [N], and whether it belongs to a strong
force chain (Peters et al. 2005, ``dem.analysis.force_chains``).  Per contact: the two
particles and the force on i [N]; per intact bond: the two particles.  Snapshots in the die also
hold the voxel solid-fraction map on an r-z grid.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from ..analysis.density_field import cylindrical_voxel_fraction
from ..analysis.force_chains import find_force_chains
from ..analysis.particle_stress import (
    compressive_force,
    contact_arrays,
    most_compressive,
    particle_stress,
)


def solid_fraction_map(sim, die_radius: float, n_rings: int = 8, voxel_fraction: float = 0.4):
    """Voxel solid fraction on an r-z grid about the die axis: ``n_rings`` rings to
    ``die_radius`` [m], layers one mean diameter high over the particles' z extent; voxels of
    ``voxel_fraction`` x the smallest radius.  Returns (field (rings, layers), ring edges [m],
    layer edges [m])."""
    lo = float((sim.positions[:, 2] - sim.radii).min())
    hi = float((sim.positions[:, 2] + sim.radii).max())
    dz = 2.0 * float(sim.radii.mean())
    n_layers = max(1, int(np.ceil((hi - lo) / dz)))
    dr = die_radius / n_rings
    field = cylindrical_voxel_fraction(sim.positions, sim.radii, (0.0, 0.0), lo, dr, n_rings, dz, n_layers,
                                       voxel_size=voxel_fraction * float(sim.radii.min()))  # fmt: skip
    return field, dr * np.arange(n_rings + 1), lo + dz * np.arange(n_layers + 1)


def snapshot(sim, cluster=None, axis=(0.0, 0.0, 1.0), solid_volume=None, die_radius=None) -> xr.Dataset:
    """The state of ``sim`` now (see the module docstring); ``cluster (n,)`` ids (default
    each particle its own), ``axis`` the compaction axis for the chain orientations; with
    ``die_radius`` [m] also the r-z solid-fraction map (:func:`solid_fraction_map`)."""
    net = sim.contacts()
    arrays = contact_arrays(net)
    stress = particle_stress(sim.positions, sim.radii, solid_volume, **arrays)
    sigma1, direction = most_compressive(stress)
    fc = compressive_force(sim.positions, **arrays)
    chains = find_force_chains(sim.positions, stress, net.i, net.j, axis=axis)
    in_chain = np.zeros(sim.n, np.int8)
    for c in chains.chains:
        in_chain[np.asarray(c)] = 1
    n = sim.n
    cl = np.arange(n) if cluster is None else np.asarray(cluster)
    ds = xr.Dataset(
        {
            "position": (("particle", "xyz"), sim.positions.copy(), {"units": "m"}),
            "radius": (("particle",), sim.radii.copy(), {"units": "m"}),
            "species": (("particle",), sim.species.copy(), {"units": "1"}),
            "cluster": (("particle",), cl, {"units": "1"}),
            "velocity": (("particle", "xyz"), sim.velocities.copy(), {"units": "m s-1"}),
            "sigma_1": (("particle",), sigma1, {"units": "Pa", "long_name": "most compressive "
                                                "principal Love-Weber stress (compression > 0)"}),
            "sigma_1_direction": (("particle", "xyz"), direction, {"units": "1"}),
            "compressive_force": (("particle",), fc, {"units": "N"}),
            "in_force_chain": (("particle",), in_chain, {"units": "1"}),
            "contact_i": (("contact",), net.i, {"units": "1"}),
            "contact_j": (("contact",), net.j, {"units": "1"}),
            "contact_force": (("contact", "xyz"), net.force, {"units": "N", "long_name": "force on i"}),
            "bond_i": (("bond",), net.bond_i, {"units": "1"}),
            "bond_j": (("bond",), net.bond_j, {"units": "1"}),
        },
        attrs={"time": sim.time, "step": sim.step, "force_chains": chains.count,
               "force_chain_mean_length": float(chains.mean_length) if chains.count else 0.0,
               "fraction_in_force_chains": float(chains.fraction_in_chains)},  # fmt: skip
    )
    if die_radius is not None:
        field, r_edges, z_edges = solid_fraction_map(sim, die_radius)
        ds["solid_fraction_map"] = (("ring", "layer"), field, {"units": "1", "long_name":
                                    "voxel solid fraction on an r-z grid about the die axis"})  # fmt: skip
        ds["ring_edge"] = (("ring_edge",), r_edges, {"units": "m"})
        ds["layer_edge"] = (("layer_edge",), z_edges, {"units": "m"})
    return ds


def chain_summary(sim, net=None, axis=(0.0, 0.0, 1.0), solid_volume=None) -> dict:
    """Strong force chains now: count, mean length (particles, and m), mean orientation to
    ``axis`` [rad], fraction of particles in chains (``net``: the contact network, default
    read from ``sim``)."""
    net = sim.contacts() if net is None else net
    stress = particle_stress(sim.positions, sim.radii, solid_volume, **contact_arrays(net))
    ch = find_force_chains(sim.positions, stress, net.i, net.j, axis=axis)
    return {"force_chains": ch.count,
            "force_chain_mean_length": float(ch.mean_length) if ch.count else 0.0,
            "force_chain_mean_extent": float(ch.mean_geometric_length) if ch.count else 0.0,
            "force_chain_orientation": float(np.mean(ch.orientations)) if ch.count else float("nan"),
            "fraction_in_force_chains": float(ch.fraction_in_chains)}  # fmt: skip
